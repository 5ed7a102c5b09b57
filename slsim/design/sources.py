"""Per-pixel photo-electron rates of each light source, in closed form.

[SEED001] Eq. 4-8 for a pixel that images the centre dot of a projector on
flat ground (or a flat target), and [SEED000] Eq. 2-3 for the same pixel's
laser and Sun signals. Geometry comes from :mod:`slsim.rig`; spectra from
:mod:`slsim.spectral`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from slsim.config.models import Projector, Scene
from slsim.physics.photometry import reflectance_per_sr
from slsim.physics import radiometry as rad
from slsim.config.adapters import beam_fan, camera_model, rig_mount, solar_spectra, sun_direction
from slsim.physics.response import CameraResponse
from slsim.rig import beam_directions_projector, central_ground_point, grating_orders, intersect_plane, rig_pose
from slsim.spectral import load_curve, resolve_curve


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    c = float(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)))
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


@dataclass(frozen=True)
class DotGeometry:
    """Where a projector's central beam meets flat ground, and the angles there."""

    point_m: np.ndarray
    camera_range_m: float
    projector_range_m: float
    emission_deg: float
    laser_incidence_deg: float
    laser_phase_deg: float
    sun_incidence_deg: float | None
    sun_phase_deg: float | None


def central_dot_geometry(scene: Scene, projector: Projector) -> DotGeometry:
    mount, fan = rig_mount(scene.rig), beam_fan(projector)
    pose = rig_pose(mount)
    dirs_proj = beam_directions_projector(fan)
    central = int(np.argmin(np.abs(grating_orders(fan)).sum(axis=1)))
    d = pose.camera_to_rover @ dirs_proj[central]
    normal = scene.terrain.normal
    ground = central_ground_point(mount)
    point = intersect_plane(pose.projector_position_m, d[None, :], ground, normal)[0]
    if not np.all(np.isfinite(point)):
        raise ValueError(f"projector {projector.name!r}: central beam never meets the ground")
    to_cam = pose.camera_position_m - point
    s = sun_direction(scene.environment.sun)
    return DotGeometry(
        point_m=point,
        camera_range_m=float(np.linalg.norm(to_cam)),
        projector_range_m=float(np.linalg.norm(point - pose.projector_position_m)),
        emission_deg=_angle_deg(normal, to_cam),
        laser_incidence_deg=_angle_deg(normal, -d),
        laser_phase_deg=_angle_deg(-d, to_cam),
        sun_incidence_deg=None if s is None else _angle_deg(normal, s),
        sun_phase_deg=None if s is None else _angle_deg(s, to_cam),
    )


@dataclass(frozen=True)
class LaserSpot:
    """Power and irradiance of one beam at the central dot."""

    beam_power_w: float
    beam_radius_x_m: float
    beam_radius_y_m: float
    peak_irradiance_w_per_m2: float
    pixel_mean_irradiance_w_per_m2: float


def laser_spot(scene: Scene, projector: Projector, geometry: DotGeometry) -> LaserSpot:
    """[SEED001] Sec II: beam power, Gaussian spot size and irradiance
    (normal to the beam), peak and averaged over the centre pixel's
    footprint. The footprint is taken in the plane normal to the beam at
    the camera range (exact for a surface normal to both)."""
    p = rad.beam_power_w(projector.power_w, projector.grating_efficiency, projector.optics_efficiency,
                         projector.beam_count)
    div = projector.divergence_mrad * 1e-3
    wx = rad.beam_radius_m(projector.waist_radius_x_mm * 1e-3, div, geometry.projector_range_m)
    wy = rad.beam_radius_m(projector.waist_radius_y_mm * 1e-3, div, geometry.projector_range_m)
    box_x, box_y = camera_model(scene).footprint_m(geometry.camera_range_m)
    return LaserSpot(p, wx, wy, rad.gaussian_peak_irradiance_w_per_m2(p, wx, wy),
                     rad.gaussian_box_average_irradiance_w_per_m2(p, wx, wy, box_x, box_y))


def sun_rate_e_per_s(scene: Scene, geometry: DotGeometry, response: CameraResponse) -> float:
    """[SEED000] Eq. 3 / [SEED001] Eq. 6-7: Sun photo-electrons per second
    in the pixel, direct beam through the surface's photometric function
    plus any diffuse sky (Lambertian)."""
    spectra = solar_spectra(scene)
    if spectra is None:
        return 0.0
    wl = rad.BROADBAND_GRID_NM
    surface = scene.terrain.surface
    albedo = resolve_curve(surface.albedo)(wl)
    radiance = reflectance_per_sr(surface, geometry.sun_incidence_deg, geometry.emission_deg,
                                  geometry.sun_phase_deg, albedo) * spectra.direct_normal(wl)
    if spectra.diffuse_horizontal is not None:
        # Isotropic sky seen by a plane tilted by the slope: (1 + cos s) / 2 (Lambertian).
        view = (1.0 + math.cos(math.radians(scene.terrain.slope_deg))) / 2.0
        radiance = radiance + albedo * view * spectra.diffuse_horizontal(wl) / math.pi
    return camera_model(scene).etendue_m2_sr() * rad.integrate(radiance * response.electrons_per_joule(wl), wl)


def laser_rate_e_per_s(scene: Scene, projector: Projector, geometry: DotGeometry, spot: LaserSpot,
                       response: CameraResponse) -> float:
    """[SEED000] Eq. 2 / [SEED001] Eq. 6-7 for the laser: the centre pixel's
    rate from the beam's pixel-mean irradiance, spread over the laser line."""
    wl = rad.line_grid_nm(projector.wavelength_nm, projector.line_width_nm)
    g = rad.gaussian_line_shape_per_nm(wl, projector.wavelength_nm, projector.line_width_nm)
    surface = scene.terrain.surface
    albedo = resolve_curve(surface.albedo)(wl)
    radiance_per_w = reflectance_per_sr(surface, geometry.laser_incidence_deg, geometry.emission_deg,
                                        geometry.laser_phase_deg, albedo) * g
    return (camera_model(scene).etendue_m2_sr() * spot.pixel_mean_irradiance_w_per_m2
            * rad.integrate(radiance_per_w * response.electrons_per_joule(wl), wl))


def led_irradiance_w_per_m2(scene: Scene) -> float:
    leds = scene.leds
    return 0.0 if leds is None else rad.led_irradiance_w_per_m2(
        leds.count, leds.radiant_intensity_w_per_sr, leds.distance_m)


def led_rate_e_per_s(scene: Scene, response: CameraResponse) -> float:
    """[SEED001] Sec II: the LED bank's rate, its spectrum normalised to the
    bank's on-axis irradiance, at normal incidence on a Lambertian target."""
    if scene.leds is None:
        return 0.0
    shape = load_curve(scene.leds.spectrum)
    wl = rad.BROADBAND_GRID_NM
    rel = shape(wl)
    spectral = rel / rad.integrate(rel, wl) * led_irradiance_w_per_m2(scene)
    albedo = resolve_curve(scene.terrain.surface.albedo)(wl)
    return camera_model(scene).etendue_m2_sr() * rad.integrate(albedo * spectral / math.pi * response.electrons_per_joule(wl), wl)
