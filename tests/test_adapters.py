"""The adapters from scene models to the physics' own inputs.

Each field is given a distinct value, so a swapped or dropped field fails;
the expected numbers are typed in from the scene files and datasheets.
"""

import math

import numpy as np
import pytest

from slsim.config.adapters import (beam_fan, camera_model, lens_distortion, rig_mount, spectrl2_atmosphere,
                                   sun_source, terrain_plane)
from slsim.config.models import Atmosphere, BeamGrid, BeamRow, Distortion, Projector, Rig
from slsim.rig import BeamFan, beam_directions_projector, grating_orders, rig_pose


def test_camera_model_in_si_units(scene_kit):
    """The bumper camera (scenes/_bumper.yaml): 1292 x 964 px of 4.65 um
    behind a 3.5 mm F/5.6 lens."""
    cam = camera_model(scene_kit.load("bumper_day_1p2m"))
    assert (cam.width_px, cam.height_px) == (1292, 964)
    assert cam.focal_length_m == pytest.approx(3.5e-3, rel=1e-12)
    assert cam.pixel_pitch_x_m == pytest.approx(4.65e-6, rel=1e-12)
    assert cam.fx_px == pytest.approx(3.5 / 4.65e-3, rel=1e-12)
    assert cam.f_number == 5.6


def test_every_field_lands_in_its_place():
    d = lens_distortion(Distortion(k1=0.1, k2=0.2, k3=0.3, p1=0.4, p2=0.5))
    assert (d.k1, d.k2, d.k3, d.p1, d.p2) == (0.1, 0.2, 0.3, 0.4, 0.5)
    assert lens_distortion(None) is None
    a = spectrl2_atmosphere(Atmosphere(surface_pressure_pa=90000.0, precipitable_water_cm=2.5, ozone_atm_cm=0.3,
                                       aerosol_turbidity_500nm=0.2, ground_albedo=0.15, day_of_year=40))
    assert (a.surface_pressure_pa, a.precipitable_water_cm, a.ozone_atm_cm, a.aerosol_turbidity_500nm,
            a.ground_albedo, a.day_of_year) == (90000.0, 2.5, 0.3, 0.2, 0.15, 40)
    m = rig_mount(Rig(baseline_m=0.11, pitch_deg=35.0, roll_deg=2.0, yaw_deg=-3.0, slant_range_m=1.2))
    assert (m.baseline_m, m.pitch_deg, m.roll_deg, m.yaw_deg, m.slant_range_m) == (0.11, 35.0, 2.0, -3.0, 1.2)
    assert m.mount_height_m == pytest.approx(1.2 * math.cos(math.radians(35.0)), rel=1e-12)


def _projector(beams, **kw):
    return Projector(name="p", wavelength_nm=808.0, power_w=0.1, beams=beams, waist_radius_x_mm=1.0,
                     waist_radius_y_mm=1.0, **kw)


def test_a_row_is_a_one_row_grid():
    """[SEED000] Fig. 5's fan of 11 beams 3 deg apart: orders -5..5 on one
    row; order m leaves at sin(theta_m) = m sin(3 deg) (the grating equation)."""
    row = beam_fan(_projector(BeamRow(layout="row", count=11, inter_beam_angle_deg=3.0)))
    grid = beam_fan(_projector(BeamGrid(layout="grid", rows=1, columns=11, pitch_x_deg=3.0, pitch_y_deg=7.0)))
    np.testing.assert_array_equal(grating_orders(row), np.column_stack([np.arange(-5, 6), np.zeros(11)]))
    d = beam_directions_projector(row)
    np.testing.assert_allclose(d[:, 0], np.arange(-5, 6) * math.sin(math.radians(3.0)), atol=1e-12)
    np.testing.assert_allclose(d, beam_directions_projector(grid), atol=1e-12)


def test_grid_layout_and_toe_in():
    """A 3 x 5 grid (rows x columns) comes out row-major from the top left,
    and the toe-ins reach the fan."""
    fan = beam_fan(_projector(BeamGrid(layout="grid", rows=3, columns=5, pitch_x_deg=2.0, pitch_y_deg=4.0),
                              toe_in_x_deg=6.0, toe_in_y_deg=-1.5))
    assert (fan.rows, fan.columns, fan.pitch_x_deg, fan.pitch_y_deg) == (3, 5, 2.0, 4.0)
    assert (fan.toe_in_x_deg, fan.toe_in_y_deg, fan.wavelength_nm) == (6.0, -1.5, 808.0)
    orders = grating_orders(fan)
    assert orders[0].tolist() == [-2, -1] and orders[4].tolist() == [2, -1] and orders[-1].tolist() == [2, 1]
    # Order 0 turned by the toe-in alone: first about camera x (towards -y
    # by -1.5 deg), then about camera y (towards -x by 6 deg).
    d0 = beam_directions_projector(fan)[7]
    assert math.degrees(math.atan2(-d0[0], d0[2])) == pytest.approx(6.0, abs=1e-9)
    assert math.degrees(math.asin(-d0[1])) == pytest.approx(-1.5, abs=1e-9)


def test_physics_runs_without_a_scene():
    """The rig's physics from its own dataclasses: a rig pitched 30 deg at
    r = 1 m sees the central beam land r sin(theta) = 0.5 m ahead."""
    from slsim.rig import RigMount, central_ground_point
    mount = RigMount(pitch_deg=30.0, slant_range_m=1.0, baseline_m=0.1)
    np.testing.assert_allclose(central_ground_point(mount), [0.0, 0.5, 0.0], atol=1e-12)
    pose = rig_pose(mount)
    np.testing.assert_allclose(pose.projector_position_m - pose.camera_position_m, [0.1, 0, 0], atol=1e-12)
    assert BeamFan(660.0, 11, 3.0).pitch_y_deg is None  # a row by default


def test_sun_and_terrain_from_the_scene(scene_kit):
    day = scene_kit.load("bumper_day_1p2m")
    src = sun_source(day)
    assert (src.body, src.spectrum, src.elevation_deg) == (day.environment.body, day.environment.sun.spectrum,
                                                           day.environment.sun.elevation_deg)
    assert sun_source(scene_kit.load("bumper_night_1p2m")) is None
    point, normal = terrain_plane(day)
    r, theta = day.rig.slant_range_m, math.radians(day.rig.pitch_deg)
    np.testing.assert_allclose(point[1], r * math.sin(theta), rtol=1e-9)
    np.testing.assert_allclose(normal, day.terrain.normal)
