"""PIXL ranging on rendered frames ([SEED001] Sec III-VI): identification
of every visible spot, centroids against the Cramér-Rao bound, a
calibration sweep against the rendered rig, and the command line's
refusals. Small sweeps and few noise draws keep it to about a minute."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from support import ROOT, load

from slsim.pipeline.pixl import PixlBench, design_calibration
from slsim.pipeline.pixl_calibrate import StageSweep, run_calibration
from slsim.pipeline.pixl_experiments import TARGETS, Ranging, centroid_accuracy

pytestmark = pytest.mark.render


def test_identification_on_the_shipped_tilted_basalt_frame():
    """The shipped dense scene as rendered: abraded basalt 37 deg off the
    camera's axis in Mars daylight, so each row's spots step 1.4 mm in
    depth, and the dimple hides beam 9's centre. Every spot ranged is its
    own beam's -- the ray-cast centre nearest its centroid, within 2 px --
    and no beam is ranged from a spot that is not there."""
    from slsim.perception.pixl_identify import location_maps
    from slsim.perception.pixl_ranging import measure

    scene = load("pixl_dense")
    bench = PixlBench(scene)
    frame = bench.frame(bench.home, seed=2)
    cal = design_calibration(scene, bench.camera, (0.043, 0.063), 9.0)
    m = measure(frame.difference_dn, bench.camera, cal, location_maps(cal, bench.camera))
    truth = frame.truth.pixel_uv
    ranged = np.flatnonzero(m.trusted)
    assert len(ranged) >= 14
    for b in ranged:
        d = np.hypot(*(truth - m.centroid_px[b]).T)
        assert int(np.argmin(d)) == b and d[b] < 2.0
    seen = frame.truth.visible
    assert set(np.flatnonzero(seen)) <= set(ranged)
    assert np.all(np.isnan(m.points_m[~m.trusted]))


def test_centroids_reach_the_cramer_rao_bound_without_speckle():
    """A uniform plane at 53 mm, one render, 24 noise draws: the Gaussian
    fit's scatter is within 1.5x each spot's Cramér-Rao bound (rendered
    spot, background, read noise and the ADC's codes) -- and not below
    0.7x of it: a bound the estimator beats would be wrong; Eq. 9-10's
    moments stay within 1.5x at the median. 24 draws estimate a sigma to
    +-15 % (1 sigma), so the worst of 30 may reach 1.5 x 1.45."""
    scene = load("pixl_dense")
    fit = centroid_accuracy(Ranging(scene, TARGETS["plane"], method="gaussian"), frames=24, seed=1)
    ratio = fit.scatter_px / fit.crlb_px
    assert 0.7 < np.median(ratio) < 1.5
    assert np.max(ratio) < 1.5 * 1.45
    moments = centroid_accuracy(Ranging(scene, TARGETS["plane"]), frames=24, seed=1)
    assert np.median(moments.scatter_px / moments.crlb_px) < 1.5
    # and both land on the ray-cast spot centres to a few hundredths of a pixel
    assert fit.error_rms_px < 0.05 and moments.error_rms_px < 0.05


def test_a_rendered_calibration_sweep_recovers_the_rig():
    """A rig built off its design -- baseline 0.4 mm long, lasers toed in
    0.25 deg less -- swept over nine stage positions 2.5 mm apart (20-40
    mm, 64 spp), identified and fitted from the nominal design: the
    residuals beat the paper's 0.224 px and 15.85 um, the rank check finds
    the stage angle unobservable, and every beam's B_x, B_y, beta_x and
    beta_y land on the built rig's within 4 of their own sigmas, while the
    design the fit started from misses the logged spots by more than ten
    times the fit's residual."""
    from support import with_overrides

    nominal = load("pixl_dense")
    raw = nominal.model_dump()
    built = with_overrides(raw, {"rig.baseline_m": nominal.rig.baseline_m + 0.4e-3,
                                 "projectors.0.toe_in_x_deg": nominal.projectors[0].toe_in_x_deg - 0.25})
    assert built.projectors[0].name == "dense"
    run = run_calibration(built, StageSweep(step_m=2.5e-3, seed=3), laser_spp=64, nominal=nominal)
    r = run.report()
    assert r["centroid_residual_px"] < 0.224 and r["distance_residual_um"] < 15.85
    assert r["rank"] == 5 and abs(r["unobservable"][0]["gamma_rad"]) > 0.99
    from slsim.perception.pixl_calibration import model_centroids

    for k, (fit, truth, design) in enumerate(zip(run.lm.fits, run.truth_lines, run.design_beams)):
        p, s = fit.parameters, fit.sigmas
        for j, want in enumerate((truth.baseline_x_m, truth.baseline_y_m, truth.beta_x_rad, truth.beta_y_rad)):
            assert abs(p[j] - want) < 4 * s[j] + 1e-7, (k, j, p[j], want, s[j])
        # The design's track misses the logged spots by pixels; the fit's by its residual.
        logged = run.measured_px[:, k]
        ok = np.all(np.isfinite(logged), axis=1)
        start = [design.baseline_x_m, design.baseline_y_m, design.beta_x_rad, design.beta_y_rad,
                 run.depth_start_m, run.gamma_rad]
        off = model_centroids(start, run.steps, run.step_m, run.calibration.focal_px) - logged
        assert np.sqrt(np.mean(np.sum(off[ok] ** 2, axis=1))) > 10 * fit.residual_px
    nm = r["solvers"]["nelder-mead"]
    assert nm["centroid_residual_px"] == pytest.approx(r["centroid_residual_px"], rel=1e-3)


def _slsim(*args, cwd):
    return subprocess.run([sys.executable, "-m", "slsim.cli", *args], capture_output=True, text=True, cwd=cwd)


def test_cli_refuses_bad_calibration_files_and_options(tmp_path):
    """One ``slsim: error:`` line naming the file and field, exit 2, no
    traceback and no output folder."""
    scene = str(ROOT / "scenes" / "pixl_dense.yaml")
    bad = tmp_path / "cal.json"
    bad.write_text(json.dumps({"format": "slsim.pixl_calibration/1", "projector": "dense", "beams": []}))
    from slsim.perception.pixl_instrument import PixlCalibration
    from slsim.config.adapters import camera_model

    dense = load("pixl_dense")
    three = design_calibration(dense, camera_model(dense), (0.043, 0.063), 9.0).to_dict()
    three["beams"] = three["beams"][:3]
    short = tmp_path / "three.json"
    short.write_text(json.dumps(three))
    assert len(PixlCalibration.load(short).beams) == 3
    cases = [
        (["pixl", "measure", scene, "--target", "basalt", "-o", "out", "--calibration", str(bad)], "cal.json: beams"),
        (["pixl", "measure", scene, "--target", "plane", "-o", "out", "--calibration", str(short)], "3 beams"),
        (["pixl", "thermal", scene, "-o", "out", "--calibration", str(tmp_path)], "cannot be read"),
        (["pixl", "measure", scene, "--target", "plane", "-o", "out", "--seed", "-1"], "--seed"),
        (["pixl", "measure", scene, "--target", "rock", "-o", "out"], "--target"),
        (["pixl", "calibrate", scene, "-o", "out", "--step-mm", "0"], "--step-mm"),
        (["pixl", "calibrate", scene, "-o", "out", "--range-mm", "20"], "--range-mm"),
        (["pixl", "budget", scene, "--samples", "3"], "--samples"),
    ]
    for args, message in cases:
        r = _slsim(*args, cwd=tmp_path)
        assert r.returncode == 2, (args, r.stderr)
        assert r.stderr.startswith("slsim: error:") and message in r.stderr and "Traceback" not in r.stderr
        assert not (tmp_path / "out").exists()


def test_cli_budget_prints_table_2_beside_slsim():
    """The budget's terms against first-order triangulation, typed out.

    PIXL dense (scenes/_pixl.yaml): baseline b = 40 mm, f = 12 mm on 8.6 um
    columns (f_x = 1395.35 px), aluminium 23.1e-6 /K calibrated at 20 C and
    run at -60 C +- 10 C, lasers 832 nm drifting 0.3 nm/C over +- 10 C,
    toed in 37.04 deg towards the camera, 3 x 5 grid 2 deg apart. The depth
    of a laser spot is Z = b / (x - a), x = u / f_x its normalised image
    column and a = dX/dZ of its beam, so dZ = -Z^2/b dx = Z^2/b da, at
    Z = stand-off + 23 mm (pinhole behind the tip):

    * thermal: a baseline b' = b (1 + alpha dT) read with b gives
      Z (b / b' - 1) ~ -Z alpha dT: mean Z alpha 80 K, sigma Z alpha 10 K;
    * calibration: 15.85 um at every stand-off;
    * centroiding: Z^2 / (f_x b) x 0.29 px;
    * wavelength: Z^2 / b |da/dlambda| 3 nm, for the corner beam whose a a
      drift turns most (orders (-2, -1): sin = m lambda / Lambda, then the
      toe-in);
    * gravity: 0.1 mm / 3 at the nominal 53 mm, growing as Z^2 (a pointing
      error, like the wavelength's);
    * total: the draws are independent, so the sigmas add in quadrature and
      the mean is the thermal one.

    20000 draws: a sample sigma is good to 1/sqrt(2n) = 0.5 %, 2 % at 4
    standard errors, and the first-order forms are good to 0.5 % here
    (their neglected terms: (alpha dT)^2, the image row's slight pull on the
    3-D closest point), hence 2.5 %; a mean's standard error is sigma /
    sqrt(n)."""
    n = 20000
    r = _slsim("pixl", "budget", str(ROOT / "scenes" / "pixl_dense.yaml"), "--json", "--samples", str(n),
               cwd=ROOT)
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    # Seed 001 Table 2 as printed beside slsim, 3 sigma [mm].
    assert data["table_2_mm"] == pytest.approx({"thermal": 0.4, "calibration": 0.3, "centroiding": 0.4,
                                                "wavelength": 0.2, "gravity": 0.1})
    assert data["table_2_total_mm"] == 0.7
    assert {row["standoff_mm"] for row in data["standoffs"]} == {20.0, 30.0, 40.0}

    b, alpha, fx = 0.040, 23.1e-6, 12e-3 / 8.6e-6
    s2, toe = math.sin(math.radians(2.0)), math.radians(37.04)

    def slope(mx, my, lam_nm):
        u, v = mx * s2 * lam_nm / 832, my * s2 * lam_nm / 832
        w = math.sqrt(1 - u * u - v * v)
        return (u * math.cos(toe) - w * math.sin(toe)) / (u * math.sin(toe) + w * math.cos(toe))

    da_dlam = max(abs(slope(mx, my, 832.001) - slope(mx, my, 831.999)) / 0.002
                  for mx in (-2, 2) for my in (-1, 1))
    rel = 0.025
    for row in data["standoffs"]:
        z = row["standoff_mm"] * 1e-3 + 0.023
        expected_sigma_mm = {"thermal": z * alpha * 10.0 * 1e3, "calibration": 15.85e-3,
                             "centroiding": z * z / (fx * b) * 0.29 * 1e3,
                             "wavelength": z * z / b * da_dlam * 3.0 * 1e3,
                             "gravity": 0.1 / 3 * (z / 0.053) ** 2}
        terms = row["terms"]
        for term, sigma in expected_sigma_mm.items():
            t = terms[term]
            assert t["sigma_mm"] == pytest.approx(sigma, rel=rel), (row["standoff_mm"], term)
            mean = z * alpha * 80.0 * 1e3 if term == "thermal" else 0.0
            assert abs(t["mean_mm"] - mean) < 4 * sigma / math.sqrt(n) + 0.005 * mean, (row["standoff_mm"], term)
            assert t["three_sigma_mm"] == pytest.approx(abs(t["mean_mm"]) + 3 * t["sigma_mm"], rel=1e-9)
        total = row["total"]
        assert total["sigma_mm"] == pytest.approx(math.sqrt(sum(v**2 for v in expected_sigma_mm.values())), rel=rel)
        assert total["mean_mm"] == pytest.approx(z * alpha * 80.0 * 1e3, rel=0.02)
    # At the nominal 30 mm stand-off (typed from the forms above): thermal
    # 0.053 x 23.1e-6 x (80 + 3 x 10) = 0.1347 mm, centroiding 3 x 14.6 um.
    nominal = next(row for row in data["standoffs"] if row["standoff_mm"] == 30.0)["terms"]
    assert nominal["thermal"]["three_sigma_mm"] == pytest.approx(0.1347, rel=0.01)
    assert nominal["centroiding"]["three_sigma_mm"] == pytest.approx(0.0438, rel=0.025)
    assert nominal["gravity"]["three_sigma_mm"] == pytest.approx(0.1, rel=0.025)


@pytest.mark.slow
def test_basalt_scan_recovers_the_dimple_and_the_abrasion_edge():
    """Fig. 21 on a sparse scan (rock outside the disc, the flat disc, the
    dimple's deepest part): the dimple's depth and the edge's step within
    0.3 mm of the modelled sample (2.4 mm, and 2 mm plus the rock's
    roughness: the ray-cast geometry under the spot) and of the paper."""
    import numpy as np

    from slsim.pipeline.pixl_experiments import WIDE_WINDOWS, basalt_summary, lateral_scan

    window, spp = WIDE_WINDOWS["basalt"]
    ranging = Ranging(load("pixl_dense"), TARGETS["basalt"], laser_spp=spp, window_px=window)
    offsets = np.array([-20, -19.5, -19, -18.5, -3, -2, -1, 0, 1, 7.0, 7.5, 8.0]) * 1e-3
    s = basalt_summary(lateral_scan(ranging, offsets))
    m, g = s["measured"], s["geometry"]
    assert abs(m["dimple_depth_mm"] - g["dimple_depth_mm"]) < 0.3 and abs(m["dimple_depth_mm"] - 2.4) < 0.3
    assert abs(m["edge_step_mm"] - g["edge_step_mm"]) < 0.3 and abs(m["edge_step_mm"] - 2.0) < 0.3
    assert m["plane_rms_um"] < 100
