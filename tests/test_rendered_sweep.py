"""``slsim sweep --rendered``: the detector in the loop, against exposures
of whole frames, renders at the new line, Eq. 1's linearity and closed
form, and the binomial law of the design answer's interval."""

import csv
import math
import json
import shutil
import subprocess
import sys

import numpy as np
import pytest
import yaml
from support import ROOT, load, with_overrides

from slsim.design.sweep import SweepGrid, power_for_rate


# ---------------------------------------------------------------------- no render
def test_a_band_of_rows_keyed_by_its_first_pixel_is_exposed_as_in_the_whole_frame():
    """Exposing only the detector's rows must give the bytes those rows get
    in the whole frame: keyed shot and read noise (inversion and PTRS
    pixels both), PRNU, DSNU and hot pixels."""
    from slsim.camera.chain import DetectorModel, expose, fixed_pattern
    from slsim.camera.noise import NoiseKey

    scene = with_overrides(load("bumper_day_1p2m").model_dump(), {
        "camera.detector.prnu": 0.01, "camera.detector.dsnu": 0.2, "camera.detector.hot_pixel_fraction": 1e-3})
    model = DetectorModel.from_scene(scene)
    h, w = 96, 130
    rate = np.random.default_rng(3).uniform(0, 4e5, (h, w)) * (np.arange(w) % 3 == 0)  # zeros, small and large means
    pattern = fixed_pattern(model, (h, w))
    whole = expose(rate, 1e-3, model, NoiseKey(11, 0), pattern)
    for y0, y1 in ((0, 10), (38, 61), (90, 96)):
        band = expose(rate[y0:y1], 1e-3, model, NoiseKey(11, 0, y0 * w), pattern.rows(y0, y1))
        assert np.array_equal(band.dn, whole.dn[y0:y1])
    other = expose(rate[38:61], 1e-3, model, NoiseKey(11, 0, 0), pattern.rows(38, 61))
    assert not np.array_equal(other.dn, whole.dn[38:61])  # the offset is what lines them up
    with pytest.raises(ValueError, match="even"):
        NoiseKey(1, 0, 3)


def test_the_design_answers_interval_covers_the_true_power_as_often_as_it_claims():
    """Detection counts drawn from a known logistic rate curve (n = 40 dots
    per power): the power where the rate reaches 0.9 lies inside the
    reported 95 % interval in at least ~90 % of 300 draws (a statistical
    property of the Wilson interval; grid interpolation widens it a
    little), and the point estimate is unbiased to 15 %."""
    powers = np.geomspace(1e-3, 1.0, 16)
    p50, slope = 0.02, 2.5
    rate = 1 / (1 + (p50 / powers) ** slope)
    truth = p50 * 9 ** (1 / slope)  # rate(truth) = 0.9
    rng = np.random.default_rng(0)
    inside, estimates = 0, []
    for _ in range(300):
        hits = rng.binomial(40, rate)
        a = power_for_rate(powers, hits, [40] * len(powers), 0.9)
        inside += bool(a["power_low_w"] <= truth <= (a["power_high_w"] if np.isfinite(a["power_high_w"]) else 1e9))
        estimates.append(a["power_w"])
    assert inside / 300 >= 0.93
    assert np.nanmedian(estimates) == pytest.approx(truth, rel=0.15)
    assert power_for_rate(powers, [40] * 16, [40] * 16, 0.9)["bound"] == "below"
    assert power_for_rate(powers, [0] * 16, [40] * 16, 0.9)["bound"] == "above"


def test_a_tabulated_albedo_reaches_mitsuba_as_slsim_extends_it():
    """Sato et al.'s Hapke albedos stop at 689 nm, and slsim extends them
    with their end values; Mitsuba's irregular spectrum would be zero
    beyond (a black Moon to an 800 nm laser), so the samples handed to it
    carry the end values out to 200 and 2000 nm. A curve that is zero
    outside its samples keeps them as they are."""
    from slsim.render.builder import mitsuba_curve_samples
    from slsim.spectral import resolve_curve

    w = resolve_curve("hapke_w_apollo14_sato2014")
    wl, values = mitsuba_curve_samples(w)
    assert wl[0] == 200 and wl[-1] == 2000
    assert np.interp(800.0, wl, values) == pytest.approx(w(800.0)) and w(800.0) > 0
    f = resolve_curve("filter_bumper_660nm")
    assert np.array_equal(mitsuba_curve_samples(f)[0], f.wavelengths_nm)


# ---------------------------------------------------------------------- rendered
def _small(scene_kit, name="bumper_day_1p2m", **overrides):
    """A half-size sensor with the real field of view (dots 10 px apart),
    a 2-frame traverse."""
    scene = scene_kit.small(load(name), 646, 482)
    raw = scene.model_dump()
    raw["render"]["window_spp"] = 64
    return with_overrides(raw, overrides) if overrides else type(scene).model_validate(raw)


@pytest.mark.render
def test_a_retuned_laser_renders_as_a_scene_built_at_that_line(renderer, scene_kit):
    """The retuned 800 nm sensors of a 660 nm scene give the pass of a
    scene built with its laser at 800 nm (no filter, so the light passes),
    with the same Monte Carlo seeds: the same numbers to float rounding."""
    from slsim.render.builder import RetunedLaser, retuned_group
    from slsim.render.passes import laser_pass, pass_seeds, render_passes
    from slsim.render.scene import RenderScene
    from slsim.world import build_world

    scene = _small(scene_kit, **{"camera.filter": 1.0})
    proj = scene.projectors[0]
    group = "laser_" + proj.name
    rg = retuned_group(group, 800.0)
    world = build_world(scene)
    rs = RenderScene(scene, world, (RetunedLaser(rg, group, proj.model_copy(update={"wavelength_nm": 800.0})),))
    passes = render_passes(rs, seed=3, only_lit=True)
    retuned, _ = laser_pass(rs, rg, passes.dots[group], None, pass_seeds(rs, rg, 3))
    at_800 = with_overrides(scene.model_dump(), {"projectors": [dict(proj.model_dump(), wavelength_nm=800.0)]})
    fresh = render_passes(RenderScene(at_800, world), seed=3, only_lit=True).images[group]
    assert retuned.sum() > 0.2 * passes.images[group].sum()
    assert np.allclose(retuned, fresh, rtol=1e-4, atol=1e-3 * fresh.max())


@pytest.mark.render
@pytest.mark.parametrize("name, tolerance", [("bumper_day_1p2m", 1e-3), ("lunar_polar_day", 0.03)])
def test_refolded_ambient_passes_match_passes_rendered_at_the_new_line(renderer, scene_kit, monkeypatch, name,
                                                                         tolerance):
    """The Sun (and sky) passes refolded from 660 to 800 nm against the same
    passes rendered with the filter moved to 800 nm: exact in law for the
    Lambertian bumper terrain and rocks (measured: under 1e-4, the same
    samples), within a few per cent for Hapke regolith, whose reflectance
    is refolded at the scene's nominal geometry (measured: median 1.5 %,
    95th percentile 3.7 %, the total 0.13 %)."""
    import slsim.render.response as response
    from slsim.config.adapters import camera_response
    from slsim.pipeline.refold import refold, refold_factors, surface_spectra
    from slsim.render.raycast import cast_pixels
    from slsim.render.scene import RenderScene
    from slsim.world import build_world

    scene = _small(scene_kit, name)
    world = build_world(scene)
    rs = RenderScene(scene, world)
    spectra = surface_spectra(scene, rs.world.bodies)
    index = spectra.index_map(cast_pixels(rs)[1])
    ambient = [g for g in rs.groups if g in rs.layout.light_spectrum]
    base = {g: rs.render_group(g, seed=5) for g in ambient}
    monkeypatch.setattr(response, "camera_response", lambda s: camera_response(s, 140.0))
    moved = RenderScene(scene, world)
    for g in ambient:
        exact = moved.render_group(g, seed=5)
        folded = refold(base[g], index, refold_factors(scene, rs.layout.light_spectrum[g], spectra, 140.0))
        lit = exact > 0.05 * np.percentile(exact, 99)
        err = np.abs(folded[lit] / exact[lit] - 1)
        assert np.median(err) < tolerance, (g, np.median(err))
        assert folded[lit].sum() / exact[lit].sum() == pytest.approx(1.0, abs=tolerance)


@pytest.fixture(scope="module")
def small_sweep(scene_kit):
    """The sweep, its frames' records, and what each frame's exposure was
    given (watched, not changed): per frame and line, the detector's rows,
    their laser-off and laser-per-watt rates [e-/s] and the shutter; per
    grid point, the truth dots scored."""
    pytest.importorskip("mitsuba")
    import slsim.pipeline.rendered_sweep as rendered_sweep
    from slsim.pipeline.rendered_sweep import RenderedSweep, RenderedSweepRequest

    inputs = {"exposures": [], "truth": []}
    frame_sweep, frame_record = rendered_sweep.FrameSweep, rendered_sweep.frame_record

    class Watched(frame_sweep):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            inputs["exposures"].append((self.rows, self.ambient.copy(), self.laser_per_w.copy(), self.exposure_s))

    def watched_record(detection, truth_px, *args):
        inputs["truth"].append(np.array(truth_px, float).reshape(-1, 2))
        return frame_record(detection, truth_px, *args)

    # Incoherent dots, diffraction-limited: Eq. 1 and the closed form know no speckle and no lens blur.
    scene = _small(scene_kit, **{"camera.speckle": None, "camera.psf.aberration_sigma_um": 0.0})
    grid = SweepGrid((0.01, 0.03, 0.1), (660.0, 760.0))
    sweep = RenderedSweep(scene, grid, RenderedSweepRequest(frames=2, seed=4))
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(rendered_sweep, "FrameSweep", Watched)
        mp.setattr(rendered_sweep, "frame_record", watched_record)
        records = [sweep.score_frame(i) for i in range(2)]
    for r in records:
        sweep.add(r)
    return scene, grid, sweep, records, inputs


def _peak_pixel_fraction(dx_px: float, dy_px: float, wx_px: float, wy_px: float, lam_n_px: float,
                         sub: int = 16, half: int = 6) -> float:
    """Share of a dot's energy in its brightest pixel, worked out here: an
    elliptical Gaussian of 1/e^2 radii (wx, wy) [px] centred at (dx, dy)
    in [0, 1)^2 of a pixel, convolved with the Airy pattern of a circular pupil
    (lambda N in pixels), integrated over pixels (scipy's J1, numpy)."""
    from scipy.signal import fftconvolve
    from scipy.special import j1

    x = (np.arange(-half * sub, half * sub) + 0.5) / sub
    xx, yy = np.meshgrid(x, x)
    spot = np.exp(-2 * ((xx - dx_px) ** 2 / wx_px**2 + (yy - dy_px) ** 2 / wy_px**2))
    v = np.pi * np.hypot(xx, yy) / lam_n_px
    airy = np.where(v > 1e-9, (2 * j1(v) / np.where(v > 1e-9, v, 1.0)) ** 2, 1.0)
    img = fftconvolve(spot / spot.sum(), airy / airy.sum(), mode="same")
    return float(img.reshape(2 * half, sub, 2 * half, sub).sum(axis=(1, 3)).max())


@pytest.mark.render
@pytest.mark.slow
def test_rendered_contrast_is_linear_in_power_and_near_eq_1(small_sweep):
    """The measured contrast's C - 1 is exactly proportional to the power
    (passes are linear in it). Against the closed form, which averages a
    centred spot over the pixel's footprint normal to the line of sight,
    with no PSF: the rendered peak pixel holds the share of the dot that
    this test predicts from the geometry -- the beam's 1/e^2 radius
    sqrt(w0^2 + (theta z)^2) at 1.2 m, stretched 1 / cos(i) along the
    ground and foreshortened as the camera sees it, each dot at its own
    ray-cast sub-pixel place, through the f/5.6 Airy pattern and the
    pixel -- times cos(e) / cos(i) (a Lambertian spot's energy). That
    prediction holds the measured ratio to 10 % at both lines; the ratio
    between 760 and 660 nm -- QE, albedo, the Sun's spectrum, the tracking
    filter -- matches the closed form's to 10 %."""
    import math

    from scipy.special import erf

    from slsim.design.sweep import analytic_sweep
    from slsim.pipeline.traverse import posed_rig
    from slsim.render.raycast import cast_all_dots

    scene, grid, sweep, _, _ = small_sweep
    th = math.radians(scene.rig.pitch_deg)
    cam = np.array([0.0, 0.0, 1.2 * math.cos(th)])
    los = cam - np.array([0.26, 1.2 * math.sin(th), 0.0])
    r_cam = float(np.linalg.norm(los))
    los /= r_cam
    px_m = scene.camera.sensor.pixel_pitch_x_um * 1e-6
    scale = scene.camera.lens.focal_length_mm * 1e-3 / r_cam / px_m  # ground metres -> pixels
    w = math.hypot(1.5e-3, 1.0e-3 * 1.2)
    # Foreshortening of ground x and ground y as seen along the line of sight.
    wx = w * scale * math.sqrt(1 - los[0] ** 2)
    wy = w / math.cos(th) * scale * math.sqrt(1 - los[1] ** 2)
    centred = erf(math.sqrt(2) * 0.5 / (w * scale)) ** 2  # the closed form's box average, in pixel shares
    m = sweep.maker
    places = []
    for i in range(2):
        rover = m.rover(i)
        m.rs.set_pose(posed_rig(m.body_pose, rover))
        for t in cast_all_dots(m.rs, (rover.position_m, rover.rotation()[:, 2])).values():
            places += [(u % 1, v % 1) for (u, v), seen in zip(t.pixel_uv, t.visible) if seen]
    analytic = {(r["wavelength_nm"], r["laser_power_w"]): r["contrast_ratio"] for r in analytic_sweep(scene, grid)}
    measured = {}
    for lam in grid.wavelengths_nm:
        c = np.array([sweep.scores[(lam, p)].contrasts for p in grid.powers_w])
        finite = np.isfinite(c).all(axis=0)
        assert finite.sum() >= 10
        k = (c[:, finite] - 1) / np.array(grid.powers_w)[:, None]
        assert np.allclose(k, k[0], rtol=1e-9)
        measured[lam] = np.median(c[0, finite]) - 1
        ratio = measured[lam] / (analytic[(lam, grid.powers_w[0])] - 1)
        lam_n_px = lam * 1e-9 * scene.camera.lens.f_number / px_m
        share = np.median([_peak_pixel_fraction(dx, dy, wx, wy, lam_n_px) for dx, dy in places])
        predicted = los[2] / math.cos(th) * share / centred
        assert ratio == pytest.approx(predicted, rel=0.10), (lam, ratio, predicted)
    p0 = grid.powers_w[0]
    expected = (analytic[(760.0, p0)] - 1) / (analytic[(660.0, p0)] - 1)
    assert measured[760.0] / measured[660.0] == pytest.approx(expected, rel=0.1)


@pytest.mark.render
@pytest.mark.slow
def test_more_power_finds_more_dots(small_sweep):
    """The day detector keeps the frame as it is (``background: single``):
    a pixel counts when its DN passes 50, a dot when two of its pixels do.
    A pixel's mean DN is K t (A + P L): A the laser-off rate, L the laser's
    rate per watt, t the frame's shutter (one for every power), K the
    full-scale gain 255 DN / 1e4 e- (no offset, PRNU or DSNU in the bumper
    scene). The dots each power should find are the detector's dots on
    that mean frame, worked out here from the rates the frame was exposed
    with; the noisy frames may differ by a dot per frame and point (shot
    noise at 50 DN is sqrt(50 / K) = 44 e-, 1.1 DN: only pixels within a
    few DN of the threshold can flip).

    Measured: the mean frames find 5, 8, 13 of the 22 dots at 10, 30, 100 mW
    at 660 nm and 4, 5, 13 at 760 nm. The first frame's dots sit on about
    35-45 DN of sunlit gravel, so 10 mW (+5-10 DN) lifts few of them over
    50 and 100 mW (+40-50 DN) nearly all; the second frame's brighter
    ground passes 50 DN around its dots at every power and merges them
    with it, so few are found there at any power. Common random numbers
    and a laser linear in power make each frame's finds grow with the
    power."""
    from slsim.perception import detect
    from slsim.scoring.dots import match_dots

    scene, grid, sweep, records, inputs = small_sweep
    powers, lines = grid.powers_w, grid.wavelengths_nm
    assert powers == (0.01, 0.03, 0.1)
    cal, gain = sweep.calibration, 255 / 1e4
    predicted = {key: 0 for key in sweep.scores}
    for i, frame_records in enumerate(records):
        for k, lam in enumerate(lines):
            (y0, y1), ambient, laser_per_w, shutter_s = inputs["exposures"][i * len(lines) + k]
            found = []
            for j, p in enumerate(powers):
                point = k * len(powers) + j
                truth = inputs["truth"][i * len(records[0]) + point]
                mean = np.zeros((cal.height_px, cal.width_px), np.uint16)
                charge = np.minimum(shutter_s * (ambient + p * laser_per_w), 1e4)  # the full well
                mean[y0:y1] = np.clip(np.rint(gain * charge), 0, 255)
                expected = len(match_dots(detect(mean, cal, None, sweep.request.detector).dots_px, truth)[0])
                predicted[(lam, p)] += expected
                got = frame_records[point]["matched"]
                assert abs(got - expected) <= 1, (i, lam, p, got, expected)
                found.append(got)
            assert found == sorted(found), (i, lam, found)
    rows = sweep.scores
    for lam in lines:
        low, mid, high = (rows[(lam, p)] for p in powers)
        assert low.truth == high.truth == 22
        # Strictly more at each step, as the mean frames predict.
        assert predicted[(lam, 0.01)] < predicted[(lam, 0.03)] < predicted[(lam, 0.1)]
        assert low.matched < mid.matched < high.matched, (lam, low.matched, mid.matched, high.matched)
        # 10 mW finds well under half of what 100 mW finds: the predicted
        # margin (8 or 9 dots of 22), less a dot per frame for the noise.
        assert high.matched - low.matched >= predicted[(lam, 0.1)] - predicted[(lam, 0.01)] - 2
        assert low.matched / low.truth < 0.5 * high.matched / high.truth


def test_each_powers_frame_is_the_whole_frames_exposure_and_shares_its_noise():
    """A frame's powers are exposed as the detector's rows without the
    laser, plus the columns the laser lights for every power in one keyed
    call: each must be the bytes of that power's whole-frame exposure --
    dots blooming along their columns at 30 W included, and the slow path
    taken when a pixel outside the rows could bloom into them -- and two
    powers the same bytes wherever the laser adds no light."""
    from slsim.camera.chain import DetectorModel, expose, fixed_pattern
    from slsim.camera.frames import LASER_ON
    from slsim.camera.noise import NoiseKey
    from slsim.perception import DetectorParams, calibration_from_scene
    from slsim.pipeline.sweep_frames import FrameSweep

    scene = with_overrides(load("bumper_day_1p2m").model_dump(), {
        "camera.detector.prnu": 0.01, "camera.detector.dsnu": 0.1})
    model = DetectorModel.from_scene(scene)
    cal = calibration_from_scene(scene)
    h, w = cal.height_px, cal.width_px
    rng = np.random.default_rng(1)
    ambient = rng.uniform(1e4, 5e4, (h, w))
    laser = np.zeros((h, w))
    for x, y in cal.expected_px:
        laser[int(y) - 2:int(y) + 3, int(x) - 2:int(x) + 3] = rng.uniform(1e5, 1e6, (5, 5))
    ambient[10, 10] = 5e6  # far outside the rows: blooms at any power at this shutter
    pattern = fixed_pattern(model, (h, w))
    y0, y1 = 470, 498
    t = 2e-3
    for bright in (False, True):
        a = ambient if bright else np.where(ambient > 1e6, 1e4, ambient)
        fs = FrameSweep(model, pattern, cal, DetectorParams(), (y0, y1), a[y0:y1], laser[y0:y1], t,
                        (float(laser[:y0].max()), float(max(a[:y0].max(), a[y1:].max()))), lambda: (a, laser), 9)
        got = {p: f[y0:y1].copy() for p, f in fs.frames([0.01, 0.03, 0.1, 30.0])}  # 30 W: the dots bloom
        for p, rows in got.items():
            whole = expose(a + p * laser, t, model, NoiseKey(9, LASER_ON), pattern).dn
            assert np.array_equal(rows, whole[y0:y1]), (bright, p)
        dark = laser[y0:y1] == 0
        assert np.array_equal(got[0.01][dark], got[0.1][dark]) and (got[0.1][~dark] >= got[0.01][~dark]).all()


@pytest.mark.render
@pytest.mark.slow
def test_a_rendered_sweep_is_the_same_bytes_twice(small_sweep):
    from slsim.pipeline.rendered_sweep import RenderedSweep

    scene, grid, sweep, records, _ = small_sweep
    again = RenderedSweep(scene, grid, sweep.request).score_frame(1)
    assert json.dumps(again) == json.dumps(records[1])


def _slsim(*args, cwd):
    return subprocess.run([sys.executable, "-m", "slsim.cli", *args], capture_output=True, text=True, cwd=cwd)


@pytest.mark.render
@pytest.mark.slow
def test_cli_rendered_sweep_writes_scores_and_resumes_from_its_frames(tmp_path, scene_kit):
    """``--rendered --frames 1`` adds the measured contrast, detection and
    false-alarm columns and rendered.png; a re-run finds the finished
    frames (here marked by hand) and renders nothing again; bad rendered
    options exit 2 with one line."""
    scene = _small(scene_kit)
    path = tmp_path / "small.yaml"
    path.write_text(yaml.safe_dump(scene.model_dump(mode="json")))
    args = ["sweep", str(path), "--laser-power-w", "0.01:0.1:2", "--wavelength-nm", "660:760:2", "--rendered",
            "--frames", "1"]
    r = _slsim(*args, "-o", "out", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader((tmp_path / "out" / "sweep.csv").open()))
    assert len(rows) == 4 and all(row["detection_rate"] != "" for row in rows)
    assert {"measured_contrast_median", "false_alarms_per_frame", "detection_rate_low"} <= set(rows[0])
    assert (tmp_path / "out" / "rendered.png").stat().st_size > 10_000
    assert "rendered (1 frames each)" in r.stdout
    report = json.loads((tmp_path / "out" / "sweep.json").read_text())["rendered"]
    assert report["shutter"].startswith("protocol")  # the bumper day scene's protocol, at every grid point
    assert report["target_false_alarm_rate"] == pytest.approx(20 / 482)  # seed 000 Fig. 13, day 1.2 m
    for answer in report["power_for_target_rate"]:
        assert "power_for_false_alarm_rate_w" in answer and len(answer["protocol_shutter_s"]) == 2
    # resume: a checkpoint of this sweep is used as it is
    frames = tmp_path / "out" / "frames"
    record = json.loads((frames / "task00_frame0000.json").read_text())
    for point in record:
        point.update(truth=1000, matched=999)
    (frames / "task00_frame0000.json").write_text(json.dumps(record))
    shutil.copytree(frames, tmp_path / ".again.sweep-frames")
    r2 = _slsim(*args, "-o", "again", cwd=tmp_path)
    assert r2.returncode == 0, r2.stderr
    again = list(csv.DictReader((tmp_path / "again" / "sweep.csv").open()))
    assert {row["dots_seen"] for row in again} == {"1000"}
    assert not (tmp_path / ".again.sweep-frames").exists()
    bad = _slsim("sweep", str(path), "--laser-power-w", "0.01", "--wavelength-nm", "660", "--rendered",
                 "--range-m", "1:2:2", "-o", "bad", cwd=tmp_path)
    assert bad.returncode == 2 and bad.stderr.startswith("slsim: error: --range-m")
    assert "Traceback" not in bad.stderr and not (tmp_path / "bad").exists()


def test_the_sun_models_side_by_side_differ_only_in_their_sun():
    """``--suns lunar,terrestrial``: the same rig under an airless Sun and
    under a clear sky, at the scene's elevation. Everything the laser alone
    sets is the same bytes under both; the Sun rate goes as the light the
    two models put on the ground, worked out here from the spectra
    themselves (pvlib's ASTM G173 extraterrestrial table and its SPECTRL2,
    called with the model's clear sky: 1013.25 hPa, 1.42 cm of water,
    0.344 atm-cm of ozone, turbidity 0.084 at 500 nm, ground albedo 0.2,
    day 172), over the camera's band. On flat ground under a Sun 50 deg
    high, a Lambertian ground of albedo a(l) sends a(l) / pi of the
    irradiance E(l) on it: airless E = E_0 sin 50; clear sky E = DNI sin 50
    + DHI (the whole sky dome is seen). So the terrestrial / lunar rate is
    int w (DNI sin 50 + DHI) / int w E_0 sin 50, with w = l QE T_lens F a (the
    photo-electrons per joule, the filter F tracking the line). The sweep
    integrates on its own 0.5 nm grid, this test on 0.2 nm: 1e-4 (measured
    2e-6)."""
    import pandas as pd
    import pvlib

    from slsim.design.sweep import analytic_sweep, sun_variant
    from slsim.spectral import resolve_curve

    scene = load("bumper_day_1p2m")
    lunar, earth = sun_variant(scene, "lunar"), sun_variant(scene, "terrestrial")
    assert lunar.environment.body == "moon" and earth.environment.sun.spectrum == "spectrl2"
    assert lunar.environment.sun.elevation_deg == earth.environment.sun.elevation_deg == 50
    lines = (450.0, 660.0, 900.0)
    rows = analytic_sweep(scene, SweepGrid((0.01, 0.05), lines, filter_mode="track"), suns=("lunar", "terrestrial"))
    assert len(rows) == 12
    by = {(r["sun"], r["wavelength_nm"], r["laser_power_w"]): r for r in rows}

    wl = np.arange(300.0, 1200.0 + 0.1, 0.2)
    e0 = pvlib.spectrum.get_reference_spectra()["extraterrestrial"]
    e0 = np.interp(wl, e0.index.to_numpy(float), e0.to_numpy(float), left=0.0, right=0.0)
    sky = pvlib.spectrum.spectrl2(apparent_zenith=40.0, aoi=40.0, surface_tilt=0.0, ground_albedo=0.2,
                                  surface_pressure=101325.0,
                                  relative_airmass=pvlib.atmosphere.get_relative_airmass(40.0),
                                  precipitable_water=1.42, ozone=0.344, aerosol_turbidity_500nm=0.084,
                                  dayofyear=172)
    sky_wl = np.asarray(sky["wavelength"], float)
    dni, dhi = (np.interp(wl, sky_wl, np.ravel(sky[k]), left=0.0, right=0.0) for k in ("dni", "dhi"))
    filt = pd.read_csv(ROOT / "spectra" / "filter_bumper_660nm.csv", comment="#")
    f_wl, f_t = filt.iloc[:, 0].to_numpy(float), filt.iloc[:, 1].to_numpy(float)
    common = wl * resolve_curve("qe_icx267")(wl) * resolve_curve("lens_multicoated")(wl) \
        * resolve_curve("terrain_pea_gravel")(wl)
    cos_i = math.sin(math.radians(50.0))
    for lam in lines:
        w = common * np.interp(wl - (lam - 660.0), f_wl, f_t, left=0.0, right=0.0)
        predicted = np.trapezoid(w * (dni * cos_i + dhi), wl) / np.trapezoid(w * e0 * cos_i, wl)
        for p in (0.01, 0.05):
            moon, home = by[("lunar", lam, p)], by[("terrestrial", lam, p)]
            # The laser alone: the same numbers.
            for key in ("laser_rate_e_per_s", "range_m", "threshold"):
                assert home[key] == moon[key], (lam, p, key)
            assert moon["laser_rate_e_per_s"] > 0
            # The Sun: the spectra's ratio.
            ratio = home["sun_rate_e_per_s"] / moon["sun_rate_e_per_s"]
            assert ratio == pytest.approx(predicted, rel=1e-4), (lam, ratio, predicted)
            # And what follows from the two: C - 1 = laser / Sun, P_t = (C_t - 1) Sun / (laser per W).
            for r in (moon, home):
                assert r["contrast_ratio"] - 1 == pytest.approx(r["laser_rate_e_per_s"] / r["sun_rate_e_per_s"],
                                                                rel=1e-12)
            assert home["power_for_threshold_w"] / moon["power_for_threshold_w"] == pytest.approx(ratio, rel=1e-12)
        # The atmosphere takes more of the beam than its sky gives back, most in the blue.
        assert 0.5 < predicted < 1.0
    with pytest.raises(ValueError, match="no Sun"):
        sun_variant(load("bumper_night_1p2m"), "lunar")


@pytest.mark.render
def test_the_sweeps_protocol_shutter_is_the_one_a_set_at_that_line_and_power_would_get(renderer, scene_kit):
    """Under the protocol every grid point gets the shutter that puts the
    clear-ground dots at 230 DN. The sweep meters once, on retuned laser
    windows, and scales by power; a set made at that line and power meters
    its own clear world with a full render (slsim.pipeline.protocol.meter).
    Both must give the same shutter: at the scene's line, at 800 nm (no
    filter, so the light passes; a different quantum efficiency) and at
    three times the power."""
    from slsim.pipeline.protocol import meter
    from slsim.pipeline.rendered_sweep import RenderedSweepRequest, sweep_meterings

    scene = _small(scene_kit, **{"camera.filter": 1.0, "camera.speckle": None, "protocol.metering_frames": 2})
    grid = SweepGrid((0.05, 0.15), (660.0, 800.0), filter_mode="fixed")
    meterings = sweep_meterings(scene, grid, RenderedSweepRequest(frames=2, seed=4))
    proj = scene.projectors[0]

    def direct(wavelength_nm, power_w):
        moved = with_overrides(scene.model_dump(), {"projectors": [dict(proj.model_dump(), wavelength_nm=wavelength_nm,
                                                                        power_w=power_w)]})
        return meter(moved).shutter_s(moved)

    for lam, power in ((660.0, proj.power_w), (800.0, proj.power_w), (660.0, 3 * proj.power_w)):
        swept = meterings[lam].shutter_s(scene, laser_scale=power / proj.power_w)
        assert swept == pytest.approx(direct(lam, power), rel=0.01), (lam, power)
    # what is compared moves: the laser is fainter at 800 nm (the QE falls), and 3x the power shortens the shutter
    assert np.nanmedian(meterings[800.0].laser_e_per_s) < 0.8 * np.nanmedian(meterings[660.0].laser_e_per_s)
    assert meterings[660.0].shutter_s(scene, laser_scale=3.0) < 0.9 * meterings[660.0].shutter_s(scene)


def test_the_power_for_a_false_alarm_rate_is_interpolated_in_log_power():
    """Rates 100 %, 60 %, 2 % at 10, 20, 40 mW: 4.1 % is reached between 20
    and 40 mW, (0.60 - 0.041) / (0.60 - 0.02) of the way in log power; a
    rate met at the lowest power gives it, one never met gives None, and a
    rise after the crossing does not move it."""
    from slsim.pipeline.rendered_sweep import power_for_false_alarm_rate

    f = (0.60 - 0.041) / (0.60 - 0.02)
    expected = math.exp(math.log(0.02) + f * (math.log(0.04) - math.log(0.02)))
    assert power_for_false_alarm_rate([0.01, 0.02, 0.04, 0.08], [1.0, 0.6, 0.02, 0.3], 0.041) == \
        pytest.approx(expected, rel=1e-12)
    assert power_for_false_alarm_rate([0.01, 0.02], [0.03, 0.6], 0.041) == 0.01
    assert power_for_false_alarm_rate([0.01, 0.02], [0.5, 0.3], 0.041) is None
    assert power_for_false_alarm_rate([0.01, 0.02], [float("nan"), 0.01], 0.041) == 0.02
