"""PIXL ranging without rendering: spots, identification, the calibration
file, the plane fit, the quantised Cramér-Rao bound and Table 2's budget
([SEED001] Sec III-VI), each against numbers the code does not make."""

import json
import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar
from scipy.special import ndtr
from support import load

from slsim.perception.crlb import quantised_information
from slsim.perception.pixl_identify import identify, location_maps
from slsim.perception.pixl_instrument import CalibrationFileError, PixlCalibration, fit_plane
from slsim.perception.pixl_spots import Spot, detect_spots
from slsim.config.adapters import camera_model


@pytest.fixture(scope="module")
def dense():
    """The dense grid's design calibration and location maps (no render)."""
    from slsim.pipeline.pixl import design_calibration

    scene = load("pixl_dense")
    camera = camera_model(scene)
    cal = design_calibration(scene, camera, (0.043, 0.063), 9.0)
    return scene, camera, cal, location_maps(cal, camera)


def _spots_on_plane(camera, cal, normal, depth_m=0.053, drop=(), rng=None, scene=None, in_image=False):
    """Exact spots of every beam on the plane n . x = n . (0, 0, depth):
    each beam leaves the projector (baseline b along camera x) in its
    grating direction (slsim.rig, not the calibration under test), and
    its hit is imaged by the pinhole f_x, f_y, c and the lens distortion."""
    from slsim.rig import beam_directions_projector
    from slsim.config.adapters import beam_fan, lit_projector

    scene = scene or load("pixl_dense")
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    o = np.array([scene.rig.baseline_m, 0.0, 0.0])
    spots = []
    for k, v in enumerate(beam_directions_projector(beam_fan(lit_projector(scene)))):
        if k in drop:
            continue
        t = (n @ np.array([0, 0, depth_m]) - n @ o) / (n @ v)
        p = o + t * v
        uv = np.array([camera.principal_point_px[0] + camera.fx_px * p[0] / p[2],
                       camera.principal_point_px[1] + camera.fy_px * p[1] / p[2]])
        raw = camera.distort(uv[None])[0]
        r = cal.spot_radius_px
        if in_image and not (r <= raw[0] <= camera.width_px - r and r <= raw[1] <= camera.height_px - r):
            continue
        spots.append((k, Spot(raw, uv, 1e4, 200.0, 300, (0, 1, 0, 1)), p))
    if rng is not None:
        rng.shuffle(spots)
    return spots


def test_maps_of_a_grid_along_the_baseline_overlap_within_rows(dense):
    """Each row shares an epipolar line ([SEED001] Sec III): maps overlap
    within a row and never across rows (rows 67 px apart, maps 22 px wide)."""
    _, _, cal, maps = dense
    rows = [set(range(r * 5, r * 5 + 5)) for r in range(3)]
    assert sorted(map(sorted, maps.groups())) == sorted(map(sorted, rows))
    for i, j in maps.overlaps:
        assert i // 5 == j // 5


@pytest.mark.parametrize("tilt_deg", [0.0, 37.0])
def test_identification_untangles_shuffled_spots_with_one_missing(dense, tilt_deg):
    """A shuffled frame with beam 7 gone: every other spot gets its own
    beam (order along the row, then the neighbours' depths), beam 7 is
    reported missing; on a plane tilted 37 deg as the shipped scene's."""
    _, camera, cal, maps = dense
    a = math.radians(tilt_deg)
    truth = _spots_on_plane(camera, cal, (math.sin(a), 0.0, -math.cos(a)), drop=(7,),
                            rng=np.random.default_rng(1))
    ident = identify([s for _, s, _ in truth], maps, cal)
    assert ident.beam_of_spot.tolist() == [k for k, _, _ in truth]
    assert ident.missing_beams == (7,)
    assert all(ident.trusted)
    # and the triangulation returns the plane's points (Eq. 11-12 on exact rays)
    for (k, s, p) in truth:
        assert np.allclose(cal.triangulate(k, s.undistorted_px)[0], p, atol=1e-9)


@pytest.mark.parametrize("depth_m", [0.053, 0.080])
def test_sparse_grid_with_columns_off_the_image(depth_m):
    """The sparse grid (5 x 7) on a plane facing the camera: at 53 mm two
    of each row's seven spots fall off the image, so order alone allows 21
    assignments per row and a whole-frame shift fits a plane as well as
    the truth. The empty places decide: a shifted frame leaves beams
    without a spot where the plane puts them inside the image. Every spot
    trusted is its own beam's, and most are trusted."""
    from slsim.pipeline.pixl import design_calibration

    scene = load("pixl_sparse")
    camera = camera_model(scene)
    cal = design_calibration(scene, camera, (0.043, 0.123), 7.0)
    maps = location_maps(cal, camera)
    truth = _spots_on_plane(camera, cal, (0, 0, -1), depth_m=depth_m, rng=np.random.default_rng(2), scene=scene,
                            in_image=True)
    assert len(truth) < 35
    ident = identify([s for _, s, _ in truth], maps, cal)
    for (k, _, _), b, ok in zip(truth, ident.beam_of_spot, ident.trusted):
        assert not ok or b == k
    assert ident.trusted.sum() >= 0.8 * len(truth)


def test_a_lone_row_missing_a_spot_is_flagged_not_guessed(dense):
    """Four spots of one row and nothing else: which beam is missing cannot
    be told (the points are collinear, no surface to check them against):
    the spots are flagged ambiguous, never trusted."""
    _, camera, cal, maps = dense
    spots = [s for k, s, _ in _spots_on_plane(camera, cal, (0, 0, -1), drop=(2,)) if k < 5]
    ident = identify(spots, maps, cal)
    assert set(ident.status) == {"ambiguous"}
    assert not ident.trusted.any()


def test_pieces_of_a_split_spot_share_their_beam(dense):
    """A spot split in two by a step's shadow (Fig. 15): both pieces go to
    the one beam, and its centroid is their signal-weighted mean (Eq. 9-10
    over the union)."""
    from slsim.perception.pixl_identify import merged_centroids

    _, camera, cal, maps = dense
    spots = [s for _, s, _ in _spots_on_plane(camera, cal, (0, 0, -1))]
    whole = spots[7]
    y, x = int(whole.centroid_px[1]), int(whole.centroid_px[0])
    left = Spot(whole.centroid_px - [8, 0], whole.undistorted_px - [8, 0], 7e3, 200, 200, (y - 5, y + 5, x - 14, x - 2))
    right = Spot(whole.centroid_px + [12, 0], whole.undistorted_px + [12, 0], 3e3, 90, 80, (y - 4, y + 4, x + 8, x + 16))
    spots = spots[:7] + [left, right] + spots[8:]
    ident = identify(spots, maps, cal)
    assert ident.beam_of_spot.tolist() == list(range(8)) + [7] + list(range(8, 15))
    assert all(ident.trusted)
    assert np.allclose(merged_centroids(spots, [7, 8]), whole.centroid_px + [(-8 * 7 + 12 * 3) / 10, 0])


def test_detected_centroids_of_gaussian_spots(dense):
    """Two exact Gaussian spots on a noisy background: Eq. 9-10's centroid
    and the Gaussian fit find them to 0.02 px; one cut by the border is
    flagged clipped."""
    from slsim.perception.crlb import gaussian_spot

    _, camera, _, _ = dense
    rng = np.random.default_rng(3)
    img = rng.normal(0, 0.5, (200, 300))
    centres = [(100.3, 80.7), (220.6, 120.2)]
    for c in centres:
        img += gaussian_spot(img.shape, c, 4.0, 2e4)
    img += gaussian_spot(img.shape, (2.0, 40.0), 4.0, 2e4)
    for method in ("moments", "gaussian"):
        spots = detect_spots(img, camera, method=method)
        found = sorted((s for s in spots if not s.clipped), key=lambda s: s.centroid_px[0])
        assert len(found) == 2 and sum(s.clipped for s in spots) == 1
        for s, c in zip(found, centres):
            assert np.hypot(*(s.centroid_px - c)) < 0.02


def test_plane_fit_recovers_a_known_plane():
    rng = np.random.default_rng(0)
    n = np.array([0.2, -0.1, -1.0]) / np.linalg.norm([0.2, -0.1, -1.0])
    uv = rng.uniform(-0.01, 0.01, (40, 2))
    e1 = np.cross(n, [1, 0, 0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    pts = np.array([0, 0, 0.05]) + uv[:, :1] * e1 + uv[:, 1:] * e2 + rng.normal(0, 1e-5, (40, 1)) * n
    plane = fit_plane(pts)
    assert abs(abs(plane.normal @ n) - 1) < 1e-6
    assert plane.rms_m == pytest.approx(1e-5, rel=0.3)
    with pytest.raises(ValueError, match="collinear"):
        fit_plane(np.outer(np.arange(5), [1.0, 2.0, 3.0]))


def test_calibration_file_round_trip_and_errors(tmp_path, dense):
    _, _, cal, _ = dense
    good = cal.to_dict()
    from slsim.products.io import to_json

    back = PixlCalibration.from_dict(json.loads(to_json(good)))
    key = lambda c: [(b.baseline_x_m, b.baseline_y_m, b.beta_x_rad, b.beta_y_rad) for b in c.beams]  # noqa: E731
    assert key(back) == key(cal) and back.focal_px == cal.focal_px
    cases = {
        "format": ({**good, "format": "other/2"}, "format"),
        "nan": ({**good, "beams": [{**good["beams"][0], "beta_x_rad": float("nan")}]}, r"beams\[0\]\.beta_x_rad"),
        "missing": ({**good, "beams": [{k: v for k, v in good["beams"][0].items() if k != "baseline_x_m"}]},
                    r"beams\[0\]\.baseline_x_m: missing"),
        "range": ({**good, "depth_range_m": [0.06, 0.04]}, "depth_range_m: must rise"),
        "empty": ({**good, "beams": []}, "beams"),
    }
    for name, (data, match) in cases.items():
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps(data))
        with pytest.raises(CalibrationFileError, match=match) as exc:
            PixlCalibration.load(path)
        assert str(path) in str(exc.value)
    (tmp_path / "junk.json").write_text("{not json")
    with pytest.raises(CalibrationFileError, match="not a JSON file"):
        PixlCalibration.load(tmp_path / "junk.json")


def test_quantised_information_limits_and_a_maximum_likelihood_check():
    """Fisher information of a rounded Gaussian reading: 1 / (sigma^2 +
    1/12) for sigma >> 1 DN (Sheppard); nothing midway between codes with
    no noise; and the variance of the maximum-likelihood estimate of the
    mean from 100 readings (Monte Carlo) matches 1 / (100 I) at sigma =
    0.25 DN near a code edge, where the plain 1 / (sigma^2 + 1/12) is 30 %
    off."""
    assert quantised_information(10.3, 4.0) == pytest.approx(1 / (16 + 1 / 12), rel=1e-3)
    assert quantised_information(10.0, 0.02) < 1e-12
    m0, s, n = 10.4, 0.25, 100
    rng = np.random.default_rng(7)

    def nll(m, d):
        p = ndtr((d + 0.5 - m) / s) - ndtr((d - 0.5 - m) / s)
        return -np.sum(np.log(np.maximum(p, 1e-300)))

    est = [minimize_scalar(nll, bounds=(9, 11.5), args=(np.floor(m0 + s * rng.standard_normal(n) + 0.5),),
                           method="bounded").x for _ in range(400)]
    bound = 1 / (n * quantised_information(m0, s))
    assert np.var(est) == pytest.approx(bound, rel=0.2)
    assert abs(bound / (1 / (n / (s**2 + 1 / 12))) - 1) > 0.2


def test_table_2_budget_against_closed_forms():
    """[SEED001] Table 2's own RSS is its 0.7 mm; slsim's Monte Carlo terms
    against their first-order closed forms at the 30 mm stand-off (53 mm
    from the pinhole): thermal depth bias Z (b_cal / b - 1) from the CTE,
    centroiding sigma Z^2 sigma_px / (f_x b), wavelength sigma
    |dZ/dlambda| sigma_lambda from seed 001's grating equation
    (slsim.design.thermal)."""
    from slsim.design.pixl_budget import TABLE_2_M, TABLE_2_TOTAL_M, BudgetInputs, run_budget
    from slsim.design.thermal import wavelength_drift_range_error_m
    from slsim.rig import grating_period_nm
    from slsim.config.adapters import beam_fan

    assert math.sqrt(sum(v**2 for v in TABLE_2_M.values())) == pytest.approx(TABLE_2_TOTAL_M, abs=0.03e-3)
    scene = load("pixl_dense")
    rig, proj = scene.rig, scene.projectors[0]
    r = run_budget(scene, BudgetInputs(standoffs_m=(0.030,), samples=40000))["standoffs"][0]["terms"]
    z, b = 0.053, rig.baseline_m
    b_cold = b * (1 + rig.structure_cte_per_k * (rig.operating_temperature_c - rig.calibration_temperature_c))
    assert r["thermal"]["mean_mm"] == pytest.approx(z * (b / b_cold - 1) * 1e3, rel=0.02)
    f_x = camera_model(scene).fx_px
    assert r["centroiding"]["sigma_mm"] == pytest.approx(z**2 * 0.29 / (f_x * b) * 1e3, rel=0.03)
    period_x = grating_period_nm(beam_fan(proj))[0]
    dl = 0.01
    slope = wavelength_drift_range_error_m(z, b, -2, proj.wavelength_nm, period_x, dl,
                                           math.radians(proj.toe_in_x_deg)) / dl
    assert r["wavelength"]["sigma_mm"] == pytest.approx(abs(slope) * 3.0 * 1e3, rel=0.05)


def test_two_spots_run_together_are_flagged_not_shifted(dense):
    """Relief moves beam 0's spot onto beam 1's in every row (a rim 2 mm
    proud): one blob as bright as two. It takes both beams, unranged
    (``blended``), and the rest keep their own beams -- not the whole row
    shifted by one, which fits a plane just as well."""
    _, camera, cal, maps = dense
    truth = _spots_on_plane(camera, cal, (0, 0, -1))
    spots = []
    for k, s, _ in truth:
        if k % 5 == 0:
            continue
        if k % 5 == 1:
            first = truth[k - 1][1]
            c = (s.centroid_px + first.centroid_px) / 2
            s = Spot(c, (s.undistorted_px + first.undistorted_px) / 2, 2e4, 200, 600, s.box)
        spots.append(s)
    ident = identify(spots, maps, cal)
    for j, s in enumerate(spots):
        row = round((s.centroid_px[1] - 223) / 66)
        if s.signal_dn > 1.5e4:
            assert ident.status[j] == "blended" and set(ident.blends[j]) == {5 * row, 5 * row + 1}
        else:
            assert ident.trusted[j]
    assert ident.missing_beams == ()
    assert sorted(ident.beam_of_spot[[j for j, s in enumerate(spots) if s.signal_dn < 1.5e4]].tolist()) == \
        sorted(k for k in range(15) if k % 5 > 1)
