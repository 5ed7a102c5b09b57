"""Checks of a scene that validates field by field but cannot be designed
or rendered, and values that look like the wrong unit.

Each check returns ``(field path, problem)`` pairs; :func:`slsim.config.load_scene`
names the file that set the field and raises or warns.
"""

from __future__ import annotations

import math
import os

import numpy as np

from slsim.config.models import Scene

#: The unit heuristics behind :class:`ConfigWarning`: (field, rule, likely
#: mistake). Angles of fans and mounts below 1 deg are rare, radians typed
#: as degrees are not (28 deg = 0.49 rad). Roll, yaw and Sun elevation are
#: not checked: small values there are ordinary.
UNIT_WARNINGS = (
    ("projectors[i].wavelength_nm", "< 100", "micrometres typed as nm (0.66 for 660)"),
    ("rig.pitch_deg", "0 < x < 1", "radians typed as degrees"),
    ("projectors[i].beams.inter_beam_angle_deg, pitch_x_deg, pitch_y_deg", "< 1", "radians"),
    ("projectors[i].toe_in_x_deg, toe_in_y_deg", "0 < |x| < 1", "radians"),
    ("projectors[i].power_w", "> 10", "milliwatts typed as W"),
    ("projectors[i].waist_radius_x_mm, waist_radius_y_mm", "> 50", "micrometres typed as mm"),
    ("camera.sensor.pixel_pitch_x_um, pixel_pitch_y_um", "< 0.5", "millimetres typed as um"),
    ("camera.lens.focal_length_mm", "< 0.1", "metres typed as mm"),
    ("rig.baseline_m", "> 5", "millimetres or centimetres typed as m"),
    ("rig.slant_range_m", "> 50", "millimetres or centimetres typed as m"),
)

#: Memory per pixel of a render (see :func:`render_memory_bytes`): one
#: float32 [e-/s] for each pass, kept for the whole render.
PASS_BYTES_PER_PIXEL = 4
#: Mitsuba's film while a pass renders (four float32 accumulators: a
#: 100000 x 100000 px sensor failed on a 149 GiB = 16 B/px allocation).
FILM_BYTES_PER_PIXEL = 16
#: float64 working frames of exposure and the detector chain (mean signal,
#: charge, noise, digital numbers).
WORKING_FRAMES_FLOAT64 = 4


def physical_memory_bytes() -> int | None:
    """This machine's physical memory (``None`` where the OS does not say)."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):
        return None


def render_memory_bytes(scene: Scene) -> int:
    """Estimated peak memory [bytes] of rendering and exposing ``scene``.

    Per pixel: one float32 [e-/s] per pass kept for the whole render
    (:data:`PASS_BYTES_PER_PIXEL` x the number of passes: Sun, sky,
    one per projector, LEDs), Mitsuba's film of the pass being rendered
    (:data:`FILM_BYTES_PER_PIXEL`) and a handful of float64 working frames
    of exposure and the detector chain (:data:`WORKING_FRAMES_FLOAT64`).
    A lower bound: geometry, textures and Python copies come on top.
    """
    sensor = scene.camera.sensor
    per_pixel = (PASS_BYTES_PER_PIXEL * len(_pass_names(scene)) + FILM_BYTES_PER_PIXEL
                 + 8 * WORKING_FRAMES_FLOAT64)
    return sensor.width_px * sensor.height_px * per_pixel


def _gib(n: float) -> str:
    return f"{n / 2**30:.3g} GiB"


def scene_problems(scene: Scene) -> list[tuple[tuple, str]]:
    """Faults of a scene that validates field by field but cannot be
    designed or rendered: (field path, problem)."""
    problems = _sun_problems(scene) + _geometry_problems(scene) + _response_problems(scene)
    if scene.world.holes and scene.world.terrain_mesh is None:
        problems.append((("world", "holes"), "holes are dug into a terrain mesh; this scene has none "
                         "(world.terrain_mesh is null): give world.terrain_mesh or remove world.holes"))
    if scene.world.target is not None and scene.world.terrain_mesh is not None:
        problems.append((("world", "target"), "a scene has a PIXL target or a terrain mesh, not both "
                         "(set world.terrain_mesh: null)"))
    problems += _obstacle_problems(scene)
    if not any(loc[0] == "projectors" and loc[-1] == "wavelength_nm" for loc, _ in problems):
        problems += _speckle_problems(scene)  # a wavelength refused already says enough
    return problems


def render_problems(scene: Scene) -> list[tuple[tuple, str]]:
    """Faults that stop a render only (a closed-form design of the same
    scene is a valid question): a sensor whose render needs more than this
    machine's physical memory."""
    need, have = render_memory_bytes(scene), physical_memory_bytes()
    if not have or need <= have:
        return []
    s, n = scene.camera.sensor, len(_pass_names(scene))
    return [(("camera", "sensor", "width_px"),
             f"a {s.width_px} x {s.height_px} px sensor needs about {_gib(need)} to render "
             f"(estimate: {n} float32 pass{'es' if n != 1 else ''} plus working frames), more than this "
             f"machine's {_gib(have)} of physical memory: lower camera.sensor.width_px and height_px, or "
             f"render on a larger machine")]


def _speckle_problems(scene: Scene) -> list[tuple[tuple, str]]:
    """Speckle is simulated on the supersampled laser windows, whose fine
    pitch must resolve the speckle (p / k <= lambda N / 2)."""
    if scene.camera.speckle is None:
        return []
    loc = ("camera", "speckle")
    r, psf = scene.render, scene.camera.psf
    if r.laser_full_frame or r.thin_lens:
        return [(loc, "speckle is simulated in the laser dot windows; render.laser_full_frame and "
                      "render.thin_lens render without them: set both false, or camera.speckle: null")]
    if psf is None or not psf.diffraction:
        return [(loc, "speckle is the coherent image through the pupil: it needs camera.psf with diffraction on "
                      "(camera.psf.diffraction: true), or camera.speckle: null")]
    pitch = max(scene.camera.sensor.pixel_pitch_x_um, scene.camera.sensor.pixel_pitch_y_um)
    for p in scene.projectors:
        if p.wavelength_nm < 100:
            continue  # micrometres by mistake: the unit warning says so, not a speckle sampling problem
        lam_n = p.wavelength_nm * 1e-3 * scene.camera.lens.f_number
        need = 2 * pitch / lam_n
        if psf.supersample < need:
            k = next(k for k in (1, 2, 4, 8) if k >= need) if need <= 8 else None
            fix = f"set camera.psf.supersample: {k}" if k else "no supersampling of 8 or less resolves it"
            return [(loc, f"the speckle of {p.name!r} (lambda N = {lam_n:.2f} um) needs render pixels of at most "
                          f"{lam_n / 2:.2f} um, finer than {pitch:g} um / {psf.supersample}: {fix}")]
    return []


def _fewer_beams(beams) -> str:
    """What to edit for a fan too wide: the beam fields of its layout."""
    if beams.layout == "row":
        return "lower beams.count or beams.inter_beam_angle_deg"
    return "lower beams.rows and beams.columns, or beams.pitch_x_deg and pitch_y_deg"


def _obstacle_problems(scene: Scene) -> list[tuple[tuple, str]]:
    obstacles = scene.world.obstacles
    if obstacles is None:
        return []
    out = []
    if scene.hazard is None:
        out.append((("world", "obstacles"), "obstacles line the hazard swath; this scene has no `hazard` "
                    "section (hazard.swath_width_m)"))
    if scene.world.target is not None:
        out.append((("world", "obstacles"), "obstacles go on rover terrain, not on a PIXL target: remove "
                    "world.obstacles or world.target"))
    return out


def _pass_names(scene: Scene) -> list[str]:
    from slsim.products.passes import scene_pass_names

    return scene_pass_names(scene)


def _sun_problems(scene: Scene) -> list[tuple[tuple, str]]:
    from slsim.physics.sunlight import TERRESTRIAL_SPECTRA

    sun, body = scene.environment.sun, scene.environment.body
    if sun is not None and sun.spectrum in TERRESTRIAL_SPECTRA and body != "earth":
        where = {"moon": "the Moon", "mars": "Mars"}.get(body, body)
        return [(("environment", "sun", "spectrum"),
                 f"{sun.spectrum!r} is a spectrum under the Earth's atmosphere; on {where} set "
                 f"environment.sun.spectrum to blackbody or astm_g173_extraterrestrial")]
    return []


def _geometry_problems(scene: Scene) -> list[tuple[tuple, str]]:
    """Beam fans that cannot exist, and central beams that never meet the
    ground or target (the checks of the design's central-dot geometry)."""
    from slsim.config.adapters import beam_fan, rig_mount
    from slsim.rig import (beam_directions_projector, central_ground_point, grating_orders,
                           grating_period_nm, intersect_plane, rig_pose)

    rig, terrain = scene.rig, scene.terrain
    mount = rig_mount(rig)
    pose = rig_pose(mount)
    normal = terrain.normal
    ground = central_ground_point(mount)
    slope = (f" with terrain.slope_deg {terrain.slope_deg:g} towards azimuth {terrain.slope_azimuth_deg:g}"
             if terrain.slope_deg else "")
    if pose.camera_to_rover[:, 2] @ normal >= 0:
        return [(("rig", "pitch_deg"), f"the optical axis (pitch_deg {rig.pitch_deg:g}{slope}) meets the "
                                       "terrain plane from behind: the camera would look at the underside "
                                       "of the ground; raise rig.pitch_deg (the camera's depression below "
                                       "the horizon)" + (" or lower terrain.slope_deg" if slope else ""))]
    if (pose.projector_position_m - ground) @ normal <= 0:
        return [(("rig", "baseline_m"), f"the projector, {rig.baseline_m:g} m along camera +x (roll_deg "
                                        f"{rig.roll_deg:g}{slope}), sits on or below the ground/target plane; "
                                        f"shorten rig.baseline_m or change rig.roll_deg")]
    problems = []
    for i, proj in enumerate(scene.projectors):
        fan = beam_fan(proj)
        orders = grating_orders(fan)
        period_x, period_y = grating_period_nm(fan)
        u = orders[:, 0] * proj.wavelength_nm / period_x
        v = orders[:, 1] * proj.wavelength_nm / period_y
        reach = float(np.max(np.hypot(u, v)))
        if reach >= 1:
            problems.append((("projectors", i, "beams"),
                             f"the fan is too wide: the outermost grating orders would need a direction "
                             f"sine of {reach:.3g} (> 1, evanescent); {_fewer_beams(proj.beams)}"))
            continue
        d = pose.camera_to_rover @ beam_directions_projector(fan)[int(np.argmin(np.abs(orders).sum(axis=1)))]
        point = intersect_plane(pose.projector_position_m, d[None, :], ground, normal)[0]
        if np.all(np.isfinite(point)):
            continue
        what = ("points above the horizon, at the sky" if d[2] >= 0
                else "never meets the ground/target plane")
        if proj.toe_in_x_deg or proj.toe_in_y_deg:
            problems.append((("projectors", i),
                             f"the central beam {what}: toe_in_x_deg {proj.toe_in_x_deg:g} and "
                             f"toe_in_y_deg {proj.toe_in_y_deg:g} turn it away from the ground "
                             f"(rig.pitch_deg {rig.pitch_deg:g}); bring projectors[{i}].toe_in_x_deg and "
                             f"toe_in_y_deg towards 0"))
        else:
            problems.append((("rig", "pitch_deg"), f"projector {proj.name!r}: the central beam {what} "
                                                   f"(pitch_deg {rig.pitch_deg:g}{slope}); raise rig.pitch_deg"))
    return problems


#: Wide grid on which the camera's sensitive band is reported [nm].
_BAND_GRID_NM = np.arange(100.0, 3000.0 + 0.5, 1.0)


def _response_problems(scene: Scene) -> list[tuple[tuple, str]]:
    """Lasers the camera cannot see: QE x filter x lens is zero over the
    laser line +/- 4 line widths (the renderer's laser grid)."""
    from slsim.physics import radiometry as rad
    from slsim.config.adapters import camera_response

    resp = camera_response(scene)

    def chain(wl: np.ndarray) -> np.ndarray:
        return resp.quantum_efficiency(wl) * resp.filter(wl) * resp.lens(wl)

    problems, band = [], None
    for i, proj in enumerate(scene.projectors):
        wl = rad.line_grid_nm(proj.wavelength_nm, proj.line_width_nm, samples=161)
        wl = wl[wl > 0]
        if wl.size and np.any(chain(wl) > 0):
            continue
        if band is None:
            seen = _BAND_GRID_NM[chain(_BAND_GRID_NM) > 0]
            band = (f"it responds from {seen[0]:g} to {seen[-1]:g} nm" if seen.size
                    else "it responds at no wavelength: check camera.sensor.quantum_efficiency, "
                         "camera.filter and camera.lens.transmission")
        unit = " (micrometres? wavelengths are in nm)" if proj.wavelength_nm < 100 else ""
        problems.append((("projectors", i, "wavelength_nm"),
                         f"the camera sees nothing at {proj.wavelength_nm:g} nm{unit}: QE x filter x lens "
                         f"transmission is zero over the laser line +/- 4 line widths "
                         f"({proj.wavelength_nm - 4 * proj.line_width_nm:g} to "
                         f"{proj.wavelength_nm + 4 * proj.line_width_nm:g} nm); {band}"))
    return problems


def unit_warnings(scene: Scene) -> list[tuple[tuple, str]]:
    """Valid values that look like the wrong unit (:data:`UNIT_WARNINGS`)."""
    out: list[tuple[tuple, str]] = []

    def radians(loc: tuple, value: float) -> None:
        if 0 < abs(value) < 1:
            out.append((loc, f"{value:g} looks like radians; this angle is in degrees "
                             f"({value:g} rad = {math.degrees(value):.4g} deg)"))

    rig, cam = scene.rig, scene.camera
    radians(("rig", "pitch_deg"), rig.pitch_deg)
    for i, p in enumerate(scene.projectors):
        if p.wavelength_nm < 100:
            out.append((("projectors", i, "wavelength_nm"),
                        f"{p.wavelength_nm:g} nm looks like micrometres; wavelengths are in nm "
                        f"({p.wavelength_nm:g} um = {p.wavelength_nm * 1000:g} nm)"))
        beams = p.beams
        angles = (("inter_beam_angle_deg",) if hasattr(beams, "inter_beam_angle_deg")
                  else ("pitch_x_deg", "pitch_y_deg"))
        for name in angles:
            radians(("projectors", i, "beams", name), getattr(beams, name))
        for name in ("toe_in_x_deg", "toe_in_y_deg"):
            radians(("projectors", i, name), getattr(p, name))
        if p.power_w > 10:
            out.append((("projectors", i, "power_w"), f"{p.power_w:g} W looks like milliwatts; power is in W "
                                                      f"({p.power_w:g} mW = {p.power_w / 1000:g} W)"))
        for name in ("waist_radius_x_mm", "waist_radius_y_mm"):
            if getattr(p, name) > 50:
                out.append((("projectors", i, name), f"{getattr(p, name):g} mm looks like micrometres; "
                                                     "waist radii are in mm"))
    for name in ("pixel_pitch_x_um", "pixel_pitch_y_um"):
        v = getattr(cam.sensor, name)
        if v < 0.5:
            out.append((("camera", "sensor", name), f"{v:g} um looks like millimetres (or metres); "
                                                    "pixel pitches are in um"))
    if cam.lens.focal_length_mm < 0.1:
        out.append((("camera", "lens", "focal_length_mm"),
                    f"{cam.lens.focal_length_mm:g} mm looks like metres; focal lengths are in mm"))
    if rig.baseline_m > 5:
        out.append((("rig", "baseline_m"), f"{rig.baseline_m:g} m looks like millimetres or centimetres; "
                                           "the baseline is in m"))
    if rig.slant_range_m > 50:
        out.append((("rig", "slant_range_m"), f"{rig.slant_range_m:g} m looks like millimetres or "
                                              "centimetres; the slant range is in m"))
    return out
