"""The virtual-bumper detector (seed 000 Sec IV) step by step, on
constructed images whose answers are known."""

import numpy as np
import pytest

from slsim.perception import BumperCalibration, DetectorParams, calibration_from_scene, detect
from slsim.perception.bumper import binarize, cluster_centroids, components, decide, roi_signal, size_filter

W, H = 320, 240
EXPECTED = np.column_stack([60.5 + 20.0 * np.arange(11), np.full(11, 120.5)])


def _calibration(**kw):
    return BumperCalibration(kw.pop("expected", EXPECTED), kw.pop("dd", 15.0), kw.pop("rows_d", 8), W, H)


def _frame(dots, peak=200.0, sigma=1.0, background=10.0):
    """Gaussian dots (x, y) on a flat background, DN, rounded to uint8."""
    v, u = np.mgrid[0:H, 0:W] + 0.5
    img = np.full((H, W), background)
    for x, y in dots:
        img += peak * np.exp(-((u - x) ** 2 + (v - y) ** 2) / (2 * sigma**2))
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def test_the_roi_follows_the_papers_corners():
    """(LEFT_COL - dd, ROW_INDEX - D) to (RIGHT_COL + dd, ROW_INDEX + D)."""
    cal = _calibration(dd=15.4, rows_d=6)
    assert (cal.row_index, cal.left_col, cal.right_col) == (120, 60, 261)
    assert cal.roi() == (60 - 16, 114, 261 + 16, 126)
    assert _calibration(dd=200.0).roi()[0] == 0 and _calibration(dd=200.0).roi()[2] == W - 1


def test_clusters_are_eight_connected_and_centroids_are_pixel_means():
    img = np.zeros((20, 30))
    img[2:5, 3:6] = 1            # 3x3 square: centre of pixels (4, 3) -> (4.5, 3.5)
    img[10, 10] = img[11, 11] = 1  # diagonal pair: one cluster under 8-connectivity
    img[15, 20] = 1              # a single pixel
    labels, count = components(binarize(img, 0.5))
    assert count == 3
    c, sizes = cluster_centroids(labels, count)
    by_size = dict(zip(sizes.tolist(), c.tolist()))
    assert by_size[9] == pytest.approx([4.5, 3.5])
    assert by_size[2] == pytest.approx([11.0, 11.0])
    kept, kept_sizes = size_filter(c, sizes, 2)
    assert sorted(kept_sizes.tolist()) == [2, 9]


def test_intensity_centroids_weight_by_the_signal():
    labels = np.zeros((5, 5), int)
    labels[2, 1:4] = 1
    signal = np.zeros((5, 5))
    signal[2, 1:4] = [1.0, 1.0, 2.0]  # columns 1, 2, 3 -> x = (1.5 + 2.5 + 2 * 3.5) / 4
    c, _ = cluster_centroids(labels, 1, signal)
    assert c[0] == pytest.approx([11.0 / 4, 2.5])
    c, _ = cluster_centroids(labels, 1)
    assert c[0] == pytest.approx([2.5, 2.5])


def test_dots_on_flat_ground_are_found_where_expected():
    cal = _calibration()
    result = detect(_frame(EXPECTED), cal, params=DetectorParams(threshold_dn=60))
    assert not result.hazard and result.rule is None
    np.testing.assert_allclose(result.dots_px, EXPECTED, atol=0.05)
    np.testing.assert_allclose(result.disparities_px, 0.0, atol=0.05)
    shifted = EXPECTED + [0.3, -0.2]  # off the pixel centres: intensity weighting follows
    weighted = detect(_frame(shifted, background=0.0), cal, params=DetectorParams(threshold_dn=5,
                                                                                    centroid="intensity"))
    np.testing.assert_allclose(weighted.dots_px, shifted, atol=0.05)


def test_the_decision_rules_fire_on_missing_shifted_and_extra_dots():
    cal, params = _calibration(dd=10.0), DetectorParams(threshold_dn=60)
    shifted = EXPECTED.copy()
    shifted[4, 0] += 12.0  # beyond dd, 8 px short of its neighbour
    r = detect(_frame(shifted), cal, params=params)
    assert (r.hazard, r.rule) == (True, "disparity")
    assert r.disparities_px[4] == pytest.approx(12.0, abs=0.1)
    merged = EXPECTED.copy()
    merged[4, 0] += 18.0  # onto its neighbour: one blob, a dot fewer
    assert detect(_frame(merged), cal, params=params).rule == "missing"
    small = EXPECTED.copy()
    small[4, 0] += 7.0  # within dd: clear
    assert not detect(_frame(small), cal, params=params).hazard
    r = detect(_frame(np.delete(EXPECTED, 7, axis=0)), cal, params=params)
    assert (r.hazard, r.rule, len(r.dots_px)) == (True, "missing", 10)
    r = detect(_frame(np.vstack([EXPECTED, [[70.5, 124.5]]])), cal, params=params)
    assert (r.hazard, r.rule) == (True, "extra")
    assert decide(EXPECTED, cal, disparity_px=0.01) == (False, None, pytest.approx(np.zeros(11)))


def test_the_three_background_modes():
    """A bright patch in the ROI fools the single image; the laser-off
    reference removes it; the shifted ROI removes a vertical gradient that
    the same threshold would otherwise see as one big cluster."""
    cal = _calibration()
    patch = np.zeros((H, W), np.uint8)
    patch[116:125, 150:153] = 120
    frame = np.clip(_frame(EXPECTED).astype(int) + patch, 0, 255).astype(np.uint8)
    reference = np.clip(_frame([]).astype(int) + patch, 0, 255).astype(np.uint8)
    single = detect(frame, cal, params=DetectorParams(threshold_dn=60))
    assert single.rule in ("extra", "disparity", "missing")
    ref = detect(frame, cal, reference, DetectorParams(background="reference", threshold_dn=60))
    assert not ref.hazard and len(ref.dots_px) == 11
    ramp = np.tile(np.linspace(0, 100, W), (H, 1))  # varies along x only
    sloped = np.clip(_frame(EXPECTED).astype(float) + ramp, 0, 255).astype(np.uint8)
    assert detect(sloped, cal, params=DetectorParams(threshold_dn=60)).hazard
    shifted = detect(sloped, cal, params=DetectorParams(background="shifted", threshold_dn=60))
    assert not shifted.hazard
    signal, origin = roi_signal(sloped, cal, DetectorParams(background="shifted"))
    assert origin == cal.roi()[:2] and signal.shape == (17, cal.roi()[2] - cal.roi()[0] + 1)


def test_bad_settings_and_mismatched_frames_are_refused():
    cal = _calibration()
    for bad in ({"background": "median"}, {"centroid": "peak"}, {"min_pixels": 0}, {"threshold_dn": np.nan}):
        with pytest.raises(ValueError):
            DetectorParams(**bad)
    with pytest.raises(ValueError, match="reference"):
        detect(_frame(EXPECTED), cal, params=DetectorParams(background="reference"))
    with pytest.raises(ValueError, match="calibration is for"):
        detect(np.zeros((10, 10), np.uint8), cal)


def test_the_calibration_of_the_bumper_rig_matches_seed_000(scene_kit):
    """11 dots on one row, 20 px apart (Sec V), dd = 15.39 px at 1.2 m
    (Eq. 8; the paper's 15.9 px is for r = 1.18 m)."""
    cal = calibration_from_scene(scene_kit.load("bumper_night_1p2m"))
    assert cal.beams == 11
    assert np.ptp(cal.expected_px[:, 1]) < 0.5
    assert np.diff(cal.expected_px[:, 0]) == pytest.approx(np.full(10, 20.1), abs=0.4)
    assert cal.delta_d_px == pytest.approx(15.39, abs=0.01)
    again = BumperCalibration.from_dict(cal.to_dict())
    assert again.roi() == cal.roi() and np.array_equal(again.expected_px, cal.expected_px)
