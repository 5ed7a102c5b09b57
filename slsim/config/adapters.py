"""From a scene file's models to the plain inputs of the physics rooms.

:mod:`slsim.physics`, :mod:`slsim.rig` and :mod:`slsim.spectral` take
numbers and small dataclasses of their own and never see a
:class:`~slsim.config.models.Scene`. This module is the one place where a
scene's fields are read into them, so a rename in the schema touches only
the schema and this file.
"""

from __future__ import annotations

import numpy as np

from slsim.config.models import Atmosphere, BeamRow, Distortion, Projector, Rig, Scene, Sun
from slsim.physics.optics import CameraModel, LensDistortion
from slsim.physics.response import CameraResponse, chain_response
from slsim.physics.sunlight import SolarSpectra, SunSource, sun_direction_rover, surface_spectra
from slsim.rig import BeamFan, RigMount, central_ground_point
from slsim.spectral.solar import Spectrl2Atmosphere


# --------------------------------------------------------------------------- camera
def lens_distortion(distortion: Distortion | None) -> LensDistortion | None:
    """``render.distortion`` as Brown-Conrady coefficients (None: a pinhole)."""
    if distortion is None:
        return None
    return LensDistortion(distortion.k1, distortion.k2, distortion.k3, distortion.p1, distortion.p2)


def camera_model(scene: Scene) -> CameraModel:
    """The scene's camera in SI units: ``camera.sensor`` (size, pixel
    pitch), ``camera.lens`` (focal length, f-number) and ``render.distortion``."""
    s, lens = scene.camera.sensor, scene.camera.lens
    return CameraModel(s.width_px, s.height_px, lens.focal_length_mm * 1e-3, s.pixel_pitch_x_um * 1e-6,
                       s.pixel_pitch_y_um * 1e-6, lens.f_number, lens_distortion(scene.render.distortion))


def camera_response(scene: Scene, filter_shift_nm: float = 0.0) -> CameraResponse:
    """The scene's camera chain (QE x filter x lens), the filter moved by
    ``filter_shift_nm`` (see :func:`slsim.physics.response.chain_response`)."""
    cam = scene.camera
    return chain_response(cam.sensor.quantum_efficiency, cam.filter, cam.lens.transmission, filter_shift_nm)


# --------------------------------------------------------------------------- Sun
def spectrl2_atmosphere(atmosphere: Atmosphere) -> Spectrl2Atmosphere:
    """``environment.sun.atmosphere`` as SPECTRL2's inputs."""
    return Spectrl2Atmosphere(atmosphere.surface_pressure_pa, atmosphere.precipitable_water_cm,
                              atmosphere.ozone_atm_cm, atmosphere.aerosol_turbidity_500nm,
                              atmosphere.ground_albedo, atmosphere.day_of_year)


def sun_source(scene: Scene) -> SunSource | None:
    """``environment`` as a :class:`~slsim.physics.sunlight.SunSource`
    (None at night, ``sun: null``)."""
    sun, body = scene.environment.sun, scene.environment.body
    if sun is None:
        return None
    return SunSource(body, sun.elevation_deg, sun.spectrum, sun.temperature_k, sun.distance_au,
                     sun.orbit_position, spectrl2_atmosphere(sun.atmosphere))


def solar_spectra(scene: Scene) -> SolarSpectra | None:
    """The scene's Sun as direct-normal and diffuse-horizontal spectra
    (None at night)."""
    source = sun_source(scene)
    return None if source is None else surface_spectra(source)


def sun_direction(sun: Sun | None) -> np.ndarray | None:
    """Unit vector towards ``sun`` in the rover frame (None at night)."""
    return None if sun is None else sun_direction_rover(sun.elevation_deg, sun.azimuth_deg)


# --------------------------------------------------------------------------- rig
def rig_mount(rig: Rig) -> RigMount:
    """``rig`` as the geometry :mod:`slsim.rig` poses."""
    return RigMount(rig.pitch_deg, rig.slant_range_m, rig.baseline_m, rig.yaw_deg, rig.roll_deg)


def beam_fan(projector: Projector) -> BeamFan:
    """A projector's beams (row or grid) as grating orders."""
    b = projector.beams
    if isinstance(b, BeamRow):
        layout = dict(columns=b.count, pitch_x_deg=b.inter_beam_angle_deg)
    else:
        layout = dict(columns=b.columns, pitch_x_deg=b.pitch_x_deg, rows=b.rows, pitch_y_deg=b.pitch_y_deg)
    return BeamFan(projector.wavelength_nm, toe_in_x_deg=projector.toe_in_x_deg,
                   toe_in_y_deg=projector.toe_in_y_deg, name=projector.name, **layout)


def terrain_plane(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """The scene's reference ground plane (point, unit normal): the
    ``terrain`` plane through the point the rig's axis meets at the slant
    range (the flat ground of [SEED000] Sec IV's reference positions)."""
    return central_ground_point(rig_mount(scene.rig)), np.asarray(scene.terrain.normal, float)


def lit_projector(scene: Scene) -> Projector:
    """The one enabled projector of a PIXL scene (ValueError otherwise:
    [SEED001]'s grids are never on together)."""
    on = [p for p in scene.projectors if p.enabled]
    if len(on) != 1:
        raise ValueError(f"{scene.name}: a PIXL bench needs exactly one enabled projector "
                         f"(the grids are never on together); enabled: {[p.name for p in on] or 'none'}")
    return on[0]
