"""Scene-level design and budget reports (what ``slsim design`` and
``slsim budget`` print). Plain data; every figure cites its equation."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

from slsim.config.models import BeamRow, Projector, Scene
from slsim.design import geometry as geo
from slsim.design import noise, sources, thermal
from slsim.physics import radiometry as rad
from slsim.config.adapters import beam_fan, camera_model, camera_response, solar_spectra
from slsim.physics.sensor import quantisation_noise_e, scene_dark_current_e_per_s, system_gain_dn_per_e
from slsim.physics.sunlight import total_irradiance_w_per_m2
from slsim.rig import grating_orders, grating_period_nm
from slsim.spectral.solar import mars_sun_distance_au, solar_total_irradiance_w_per_m2


def active_projectors(scene: Scene) -> list[Projector]:
    return [p for p in scene.projectors if p.enabled]


def _primary_projector(scene: Scene) -> Projector:
    active = active_projectors(scene)
    return active[0] if active else scene.projectors[0]


def _inter_beam_angle_rad(projector: Projector) -> float:
    b = projector.beams
    return math.radians(b.inter_beam_angle_deg if isinstance(b, BeamRow) else b.pitch_x_deg)


def _finite(x: float) -> float | None:
    return None if x is None or not math.isfinite(x) else x


# --------------------------------------------------------------------------- budget
@dataclass(frozen=True)
class ProjectorBudget:
    name: str
    enabled: bool
    beam_count: int
    beam_power_w: float
    beam_radius_mm: float
    peak_irradiance_w_per_m2: float
    pixel_mean_irradiance_w_per_m2: float
    incidence_deg: float
    electron_rate_e_per_s: float


@dataclass(frozen=True)
class Budget:
    """[SEED001] Sec II radiometric and noise budget for the centre dot pixel."""

    scene: str
    camera_range_m: float
    sun_irradiance_w_per_m2: float | None
    sun_irradiance_stefan_boltzmann_w_per_m2: dict[str, float] | None
    led_irradiance_w_per_m2: float
    projectors: list[ProjectorBudget]
    electron_rate_e_per_s: dict[str, float]
    exposure_s: float | None
    exposure_to_full_well_s: float | None
    signal_e: float
    noise_e: dict[str, float]
    snr: float | None
    laser_snr: float | None

    def to_dict(self) -> dict:
        return asdict(self)


def budget(scene: Scene) -> Budget:
    response = camera_response(scene)
    sensor = scene.camera.sensor
    per_projector, laser_rates = [], []
    camera_range = None
    for proj in scene.projectors:
        g = sources.central_dot_geometry(scene, proj)
        spot = sources.laser_spot(scene, proj, g)
        rate = sources.laser_rate_e_per_s(scene, proj, g, spot, response)
        camera_range = camera_range if camera_range is not None else g.camera_range_m
        if proj.enabled:
            laser_rates.append((rate, g))
        per_projector.append(ProjectorBudget(
            proj.name, proj.enabled, proj.beam_count, spot.beam_power_w, spot.beam_radius_x_m * 1e3,
            spot.peak_irradiance_w_per_m2, spot.pixel_mean_irradiance_w_per_m2, g.laser_incidence_deg, rate))
    laser_rate, geom = max(laser_rates, key=lambda t: t[0]) if laser_rates else (
        0.0, sources.central_dot_geometry(scene, scene.projectors[0]))
    sun_rate = sources.sun_rate_e_per_s(scene, geom, response)
    led_rate = sources.led_rate_e_per_s(scene, response)
    dark_rate = scene_dark_current_e_per_s(scene)
    gain = system_gain_dn_per_e(scene)
    photo_rate = sun_rate + laser_rate + (led_rate if scene.leds and scene.leds.enabled else 0.0)
    t_full = noise.exposure_to_full_well_s(sensor.full_well_e, photo_rate + dark_rate)
    fixed = scene.camera.detector.exposure_s
    exposure = fixed if fixed is not None else t_full
    nb = noise.noise_budget(photo_rate, exposure, sensor.read_noise_e, sensor.full_well_e, gain,
                            dark_rate) if math.isfinite(exposure) else None

    spectra = solar_spectra(scene)
    sb = None
    if scene.environment.sun is not None and scene.environment.sun.spectrum == "blackbody":
        t_sun = scene.environment.sun.temperature_k
        if scene.environment.body == "mars" and scene.environment.sun.distance_au is None:
            sb = {pos: solar_total_irradiance_w_per_m2(mars_sun_distance_au(pos), t_sun)
                  for pos in ("mean", "perihelion", "aphelion")}
        else:
            sb = {"at_scene_distance": solar_total_irradiance_w_per_m2(
                scene.environment.sun.distance_au or 1.0, t_sun)}
    laser_e = laser_rate * exposure if nb else 0.0
    return Budget(
        scene=scene.name,
        camera_range_m=camera_range,
        sun_irradiance_w_per_m2=None if spectra is None else total_irradiance_w_per_m2(spectra.direct_normal),
        sun_irradiance_stefan_boltzmann_w_per_m2=sb,
        led_irradiance_w_per_m2=sources.led_irradiance_w_per_m2(scene),
        projectors=per_projector,
        electron_rate_e_per_s={"sun": sun_rate, "laser": laser_rate, "led": led_rate, "dark": dark_rate},
        exposure_s=_finite(exposure),
        exposure_to_full_well_s=_finite(t_full),
        signal_e=nb.signal_e if nb else 0.0,
        noise_e=({"shot": nb.shot_e, "read": nb.read_e, "quantisation": nb.quantisation_e,
                  "dark": nb.dark_e, "total": nb.total_e} if nb else
                 {"shot": 0.0, "read": sensor.read_noise_e,
                  "quantisation": quantisation_noise_e(gain),
                  "dark": 0.0, "total": math.nan}),
        snr=_finite(nb.snr) if nb else None,
        laser_snr=_finite(laser_e / nb.total_e) if nb else None,
    )


# --------------------------------------------------------------------------- design
@dataclass(frozen=True)
class Design:
    """[SEED000] Eq. 1-10 for the scene's rig, plus [SEED001]'s thermal terms."""

    scene: str
    slant_range_m: float
    ground_distance_m: float
    mount_height_m: float
    focal_length_px: float
    pixel_footprint_m2: float
    range_resolution_m_per_px: float
    height_resolution_m_per_px: float
    min_obstacle_height_m: float | None
    min_disparity_px: float | None
    inter_beam_angle_deg: float
    beams_available: int
    swath_width_m: float | None
    beams_required: int | None
    beams_ok: bool | None
    dot_spacing_px: float
    dot_spacing_ok: bool | None
    stop_distance_m: float
    eq6_look_ahead_m: float
    stop_distance_ok: bool | None
    laser_rate_e_per_s: float
    sun_rate_e_per_s: float
    contrast_ratio: float | None
    contrast_threshold: float | None
    contrast_ok: bool | None
    thermal: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return asdict(self)


def design(scene: Scene, budget_report: Budget | None = None) -> Design:
    rig = scene.rig
    f_px = camera_model(scene).fx_px
    r = rig.slant_range_m
    proj = _primary_projector(scene)
    gamma = _inter_beam_angle_rad(proj)
    hz, tr = scene.hazard, scene.traverse
    dd = geo.min_disparity_px(hz.min_obstacle_height_m, r, rig.baseline_m, f_px, rig.pitch_deg) if hz else None
    n_req = geo.beams_for_swath(hz.swath_width_m, r, gamma) if hz else None
    spacing = geo.dot_spacing_px(gamma, f_px)
    d_stop = geo.stop_distance_m(tr.speed_m_per_s, tr.frame_rate_hz, tr.processing_latency_s,
                                 tr.braking_distance_m)
    ground = geo.ground_distance_m(r, rig.pitch_deg)
    b = budget_report or budget(scene)
    rates = b.electron_rate_e_per_s
    contrast = _finite(float(rad.contrast_ratio(rates["laser"], rates["sun"])))
    threshold = hz.contrast_threshold if hz else None
    contrast_ok = None if threshold is None else bool(contrast is None or contrast > threshold)
    n_req_int = None if n_req is None else int(math.ceil(n_req - 1e-9))
    return Design(
        scene=scene.name, slant_range_m=r, ground_distance_m=ground, mount_height_m=rig.mount_height_m,
        focal_length_px=f_px, pixel_footprint_m2=geo.pixel_footprint_m2(r, f_px),
        range_resolution_m_per_px=geo.range_change_m(1.0, r, rig.baseline_m, f_px),
        height_resolution_m_per_px=geo.height_change_m(1.0, r, rig.baseline_m, f_px, rig.pitch_deg),
        min_obstacle_height_m=hz.min_obstacle_height_m if hz else None, min_disparity_px=dd,
        inter_beam_angle_deg=math.degrees(gamma), beams_available=proj.beam_count,
        swath_width_m=hz.swath_width_m if hz else None, beams_required=n_req_int,
        beams_ok=None if n_req_int is None else n_req_int <= proj.beam_count,
        dot_spacing_px=spacing, dot_spacing_ok=None if dd is None else bool(spacing > dd),
        stop_distance_m=d_stop, eq6_look_ahead_m=geo.eq6_look_ahead_m(r, rig.pitch_deg),
        stop_distance_ok=None if tr.speed_m_per_s == 0 else bool(ground > d_stop),
        laser_rate_e_per_s=rates["laser"], sun_rate_e_per_s=rates["sun"],
        contrast_ratio=contrast, contrast_threshold=threshold, contrast_ok=contrast_ok,
        thermal=thermal_terms(scene, proj),
    )


def thermal_terms(scene: Scene, projector: Projector) -> dict:
    """[SEED001] Table 2 / Fig. 3 terms at the scene's operating temperature."""
    rig = scene.rig
    b_op = thermal.length_at_temperature_m(rig.baseline_m, rig.structure_cte_per_k,
                                           rig.calibration_temperature_c, rig.operating_temperature_c)
    g = sources.central_dot_geometry(scene, projector)
    z = g.camera_range_m
    # Wavelength drift: the outermost order along the baseline turns most.
    orders = grating_orders(beam_fan(projector))
    m = float(abs(orders[:, 0]).max()) or 1.0
    period_x, _ = grating_period_nm(beam_fan(projector))
    dl = projector.wavelength_drift_nm_per_c * projector.temperature_uncertainty_c
    dz = thermal.wavelength_drift_range_error_m(z, rig.baseline_m, m, projector.wavelength_nm, period_x, dl,
                                                math.radians(projector.toe_in_x_deg))
    perceived = thermal.perceived_distance_m(z, rig.baseline_m, b_op)
    return {
        "operating_temperature_c": rig.operating_temperature_c,
        "baseline_at_operating_m": b_op,
        "dot_angle_shift_deg": math.degrees(thermal.dot_angle_shift_rad(rig.baseline_m - b_op, z)),
        "true_distance_m": z,
        "perceived_distance_m": perceived,
        "thermal_range_error_m": perceived - z,
        "wavelength_uncertainty_nm": dl,
        "wavelength_range_error_m": dz,
    }
