"""Seed 000 Eq. 5-10 and the scene-level design report."""

import math

import numpy as np
import pytest

from slsim.design import design
from slsim.design import geometry as geo
from slsim.config.adapters import beam_fan, camera_model, rig_mount
from slsim.rig import beam_directions_projector, intersect_plane, rig_pose

F_PX = 3.5e-3 / 4.65e-6  # seed 000: f = 3.5 mm, 4.65 um pixels


def test_min_disparity_matches_seed_000_analytic_value(scene_kit):
    """Seed 000 Sec V: dd = 15.9 px for h = 10 cm (within 5 %).

    Assumptions: r = 1.2 m slant range (the night target distance of
    Fig. 13), 4.65 um pixel pitch, f = 3.5 mm, b = 0.26 m, theta = 28 deg.
    This gives 15.39 px; 15.9 px corresponds to r = 1.18 m.
    """
    d = design(scene_kit.load("bumper_night_1p2m"))
    assert d.min_disparity_px == pytest.approx(15.9, rel=0.05)
    assert d.min_disparity_px == pytest.approx(0.1 * 0.26 * F_PX / (1.2**2 * math.cos(math.radians(28))))


def test_eq7_eq8_round_trip():
    dd = geo.min_disparity_px(0.1, 1.2, 0.26, F_PX, 28.0)
    assert geo.height_change_m(dd, 1.2, 0.26, F_PX, 28.0) == pytest.approx(0.1)
    assert geo.range_change_m(dd, 1.2, 0.26, F_PX) == pytest.approx(0.1 / math.cos(math.radians(28)))


def test_eq7_agrees_with_exact_triangulation():
    """Eq. 7 is the first-order form of triangulation with parallel axes:
    a point at range r is seen at disparity f b / r."""
    b, r, dr = 0.26, 1.2, 0.005
    exact_dd = F_PX * b / (r - dr) - F_PX * b / r
    assert geo.range_change_m(exact_dd, r, b, F_PX) == pytest.approx(dr, rel=0.01)


def test_eq9_beams_for_swath_and_eq10_spacing():
    gamma = math.radians(1.522)
    # A swath exactly spanned by 11 beams at 1.2 m needs 11 beams.
    w = 2 * 1.2 * math.tan(5 * gamma)
    assert geo.beams_for_swath(w, 1.2, gamma) == pytest.approx(11.0, rel=2e-3)
    # 20 px neutral dot spacing (seed 000 Sec V).
    assert geo.dot_spacing_px(gamma, F_PX) == pytest.approx(20.0, rel=1e-3)


def test_stop_distance_arithmetic():
    # 0.1 m/s x (2 s frame interval + 0.5 s processing) + 2 cm braking
    assert geo.stop_distance_m(0.1, 0.5, 0.5, 0.02) == pytest.approx(0.27)
    assert geo.eq6_look_ahead_m(1.2, 28) == pytest.approx(1.2 * math.tan(math.radians(28)))


def test_design_report_for_day_and_closer_configuration(scene_kit):
    day = design(scene_kit.load("bumper_day_1p2m"))
    near = design(scene_kit.load("bumper_day_0p7m"))
    assert day.contrast_ratio > 1
    # Seed 000 Sec VI: the closer target distance makes the dots brighter
    # relative to the terrain (inverse-square falloff and incidence).
    assert near.contrast_ratio > day.contrast_ratio
    assert near.min_disparity_px > day.min_disparity_px
    night = design(scene_kit.load("bumper_night_1p2m"))
    assert night.contrast_ratio is None and night.contrast_ok is True
    assert night.stop_distance_ok is True and night.beams_required == 11


@pytest.mark.parametrize("factor, ok", [(0.99, True), (1.01, False)])
def test_contrast_verdict_follows_the_threshold(scene_kit, factor, ok):
    """Eq. 1's verdict: the same day scene passes with the threshold T just
    below its contrast ratio and fails with T just above it."""
    ratio = design(scene_kit.load("bumper_day_1p2m")).contrast_ratio
    d = design(scene_kit.variant("bumper_day_1p2m", **{"hazard.contrast_threshold": factor * ratio}))
    assert d.contrast_ratio == pytest.approx(ratio, rel=1e-12)
    assert d.contrast_ok == ok  # (a numpy bool: contrast_ratio is a numpy float)


def test_dots_of_a_row_stay_on_one_image_row(scene_kit):
    """The epipolar property seed 000 Sec IV relies on: beams fanned in the
    baseline plane project onto one image row on any plane."""
    s = scene_kit.load("bumper_night_1p2m")
    pose = rig_pose(rig_mount(s.rig))
    proj = s.projectors[0]
    dirs = beam_directions_projector(beam_fan(proj)) @ pose.camera_to_rover.T
    camera = camera_model(s)
    rows = []
    for normal in (np.array([0, 0, 1.0]), np.array([0.3, -0.2, 1.0]) / np.linalg.norm([0.3, -0.2, 1.0])):
        pts = intersect_plane(pose.projector_position_m, dirs, np.array([0, 0.5, 0.05]), normal)
        uv = camera.project((pts - pose.camera_position_m) @ pose.camera_to_rover)
        assert np.ptp(uv[:, 1]) < 1e-6
        rows.append(uv[0, 1])
    # Flat ground at the slant range puts the central dot on the centre row.
    assert rows[0] == pytest.approx(s.camera.sensor.height_px / 2, abs=1e-6)
