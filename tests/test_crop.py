"""``--crop detector``: only the pixels a detector reads are rendered, and
each of them is the pixel a whole frame would hold -- the same noise draw
and fixed patterns exactly, the same render distribution within Monte
Carlo noise -- while labels stay in sensor coordinates."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from slsim.cli import app
from slsim.products.crop import Crop

runner = CliRunner()


# ---------------------------------------------------------------------- geometry
@pytest.mark.parametrize("region", [(0, 0, 0, 0), (3, 5, 10, 8), (101, 77, 230, 93), (1280, 950, 1291, 963)])
def test_a_crop_holds_its_region_and_is_aligned_for_the_keyed_noise(region):
    c = Crop.around(*region, 1292, 964)
    assert c.holds(*region)
    assert c.x0_px % 2 == 0 and c.width_px % 2 == 0 and c.y0_px % 2 == 0
    assert c.width_px <= region[2] - region[0] + 3 and c.height_px <= region[3] - region[1] + 2
    pixels = c.pixels()
    assert pixels.size == c.width_px * c.height_px and pixels[0] == c.y0_px * 1292 + c.x0_px
    assert np.all(pixels[0::2] % 2 == 0) and np.all(pixels[1::2] == pixels[0::2] + 1)  # whole read-noise pairs


def test_a_crop_of_an_odd_sensor_takes_whole_rows_in_pairs():
    c = Crop.around(10, 3, 20, 7, 75, 9)
    assert (c.x0_px, c.width_px) == (0, 75)
    p = c.pixels()
    assert p[0] % 2 == 0 and p.size % 2 == 0
    assert Crop.around(10, 3, 20, 8, 75, 9).is_full  # the odd last row: the whole sensor


def test_embed_and_of_are_inverse():
    c = Crop.around(4, 6, 15, 11, 32, 24)
    img = np.arange(c.width_px * c.height_px, dtype=np.float32).reshape(c.shape)
    whole = c.embed(img)
    assert whole.shape == (24, 32) and np.array_equal(c.of(whole), img) and whole.sum() == img.sum()


# ---------------------------------------------------------------------- exposure
def _patterned_scene(scene_kit):
    """A small bumper sensor with every fixed pattern on and a fixed shutter."""
    from support import with_overrides

    raw = scene_kit.small(scene_kit.load("bumper_day_1p2m"), 64, 48).model_dump()
    return with_overrides(raw, {"camera.detector.prnu": 0.02, "camera.detector.dsnu": 0.3,
                                "camera.detector.hot_pixel_fraction": 0.01, "camera.detector.exposure_s": 2e-3})


def test_a_cropped_exposure_is_the_crop_of_the_whole_frame_exactly(scene_kit):
    """Every crop pixel draws its sensor pixel's shot and read noise and
    carries its PRNU, DSNU and hot-pixel flag: the crop of a whole frame,
    to the last DN. An offset off by one pixel, a pattern drawn at the
    crop's size or an unkeyed draw would each break it."""
    from slsim.camera.frames import expose_frames

    scene = _patterned_scene(scene_kit)
    rng = np.random.default_rng(3)
    passes = {"sun": rng.uniform(0, 2e6, (48, 64)).astype(np.float32),
              "sky": rng.uniform(0, 2e5, (48, 64)).astype(np.float32),
              "laser_laser": np.where(rng.random((48, 64)) < 0.05, 3e6, 0).astype(np.float32)}
    whole = expose_frames(scene, passes, seed=11)
    for region in [(6, 4, 40, 20), (1, 0, 62, 47), (30, 31, 37, 46)]:
        crop = Crop.around(*region, 64, 48)
        part = expose_frames(scene, {k: crop.of(v) for k, v in passes.items()}, seed=11, crop=crop)
        assert np.array_equal(part.laser_on.dn, crop.of(whole.laser_on.dn))
        assert np.array_equal(part.laser_off.dn, crop.of(whole.laser_off.dn))
        assert part.exposure_s == whole.exposure_s


def test_a_crop_of_the_wrong_shape_is_refused(scene_kit):
    from slsim.camera.frames import PassError, expose_frames

    scene = _patterned_scene(scene_kit)
    crop = Crop.around(6, 4, 40, 20, 64, 48)
    with pytest.raises(PassError, match="the crop is"):
        expose_frames(scene, {"sun": np.zeros((48, 64), np.float32), "sky": np.zeros((48, 64), np.float32),
                              "laser_laser": np.zeros((48, 64), np.float32)}, crop=crop)


def test_the_detector_on_a_crop_finds_the_whole_frames_dots(scene_kit):
    """A calibration moved into a window gives the same ROI pixels, so the
    detector's dots plus the window's origin are the whole frame's."""
    from slsim.perception import calibration_from_scene, detect

    scene = scene_kit.load("bumper_night_1p2m")
    cal = calibration_from_scene(scene)
    frame = np.random.default_rng(0).integers(0, 20, (964, 1292)).astype(np.uint8)
    for x, y in cal.expected_px:
        frame[int(y) - 1:int(y) + 2, int(x) + 3:int(x) + 6] = 200  # every dot 4 px right of flat ground
    x0, y0, x1, y1 = cal.roi()
    crop = Crop.around(x0 - 9, y0 - 5, x1 + 7, y1 + 3, 1292, 964)
    inner = cal.in_window(crop.x0_px, crop.y0_px, crop.width_px, crop.height_px)
    assert np.array_equal(np.array(inner.roi()) + [crop.x0_px, crop.y0_px] * 2, cal.roi())
    full, part = detect(frame, cal), detect(crop.of(frame), inner)
    assert (full.hazard, full.rule) == (part.hazard, part.rule)
    assert np.allclose(part.dots_px + crop.origin_px, full.dots_px)
    with pytest.raises(ValueError, match="does not hold"):
        cal.in_window(x0 + 2, y0 - y0 % 2, 50, 30)


# ---------------------------------------------------------------------- rendering
def _small_day(scene_kit, **detector):
    from support import with_overrides

    raw = scene_kit.small(scene_kit.load("bumper_day_1p2m"), 646, 482).model_dump()
    return with_overrides(raw, {f"camera.detector.{k}": v for k, v in detector.items()})


@pytest.mark.render
@pytest.mark.slow
def test_cropped_passes_are_the_whole_frames_pixels_within_monte_carlo_noise(renderer, scene_kit):
    """On one pose, over six render seeds, each ROI pixel's mean in the
    cropped Sun and sky passes agrees with the whole frame's within their
    standard errors, the laser passes (the same windows and seeds) are
    the same light pixel for pixel, and the dot truth is the same bytes."""
    from slsim.pipeline.crop import frame_crop
    from slsim.render.passes import render_passes
    from slsim.render.scene import RenderScene
    from slsim.world import build_world

    scene = _small_day(scene_kit)
    crop = frame_crop(scene, "detector")
    world = build_world(scene)
    full, part = RenderScene(scene, world), RenderScene(scene, world, crop=crop)
    seeds = range(6)
    a = [render_passes(full, seed=s) for s in seeds]
    b = [render_passes(part, seed=s) for s in seeds]
    from slsim.products.io import to_json

    assert to_json({k: t.to_record() for k, t in a[0].dots.items()}) == \
        to_json({k: t.to_record() for k, t in b[0].dots.items()})
    from slsim.perception import calibration_from_scene

    x0, y0, x1, y1 = calibration_from_scene(scene).roi()
    cal_rows, cal_cols = slice(y0 - crop.y0_px, y1 + 1 - crop.y0_px), slice(x0 - crop.x0_px, x1 + 1 - crop.x0_px)
    for name in a[0].images:
        fa = np.stack([p.images[name][y0:y1 + 1, x0:x1 + 1] for p in a]).astype(np.float64)
        fb = np.stack([p.images[name][cal_rows, cal_cols] for p in b]).astype(np.float64)
        if name.startswith("laser"):
            # The same windows on the same dots with the same seeds: the same light, pixel for pixel.
            assert np.allclose(fa, fb, rtol=1e-6, atol=1e-6 * fa.max()), name
            continue
        se = np.sqrt(fa.var(axis=0, ddof=1) / len(seeds) + fb.var(axis=0, ddof=1) / len(seeds))
        diff = fa.mean(axis=0) - fb.mean(axis=0)
        lit = se > 0
        z = diff[lit] / se[lit]
        assert lit.mean() > 0.5, name
        assert np.median(np.abs(z)) < 1.0, name  # 0.67 for normal errors; a pixel's shift gives many
        # The ROI's total light: its mean over seeds within 4 standard errors.
        ta, tb = fa.sum(axis=(1, 2)), fb.sum(axis=(1, 2))
        total_se = np.sqrt(ta.var(ddof=1) / len(seeds) + tb.var(ddof=1) / len(seeds))
        assert abs(ta.mean() - tb.mean()) <= 4 * total_se + 1e-6 * ta.mean(), name
        # Where the whole frame is noise-free, the crop is that same number.
        exact = ~lit & (fa.std(axis=0) == 0) & (fb.std(axis=0) == 0)
        assert np.allclose(fa.mean(axis=0)[exact], fb.mean(axis=0)[exact], rtol=1e-5), name


@pytest.mark.render
def test_a_distorted_crop_is_the_whole_frames_pixels(renderer, scene_kit):
    """With lens distortion the crop renders the pinhole window whose light
    the distortion carries into it: the laser light in the ROI is the whole
    frame's (the same windows and seeds, the same splats), the Sun's within
    its Monte Carlo noise, and a dot's pixels sit where the truth says."""
    from support import with_overrides

    from slsim.perception import calibration_from_scene
    from slsim.pipeline.crop import frame_crop
    from slsim.render.passes import render_passes
    from slsim.render.scene import RenderScene
    from slsim.world import build_world

    raw = scene_kit.small(scene_kit.load("bumper_day_1p2m"), 646, 482).model_dump()
    scene = with_overrides(raw, {"render.distortion": {"k1": -0.25, "k2": 0.05, "p1": 0.002}})
    crop = frame_crop(scene, "detector")
    world = build_world(scene)
    full, part = RenderScene(scene, world), RenderScene(scene, world, crop=crop)
    assert part.out_crop == crop and part.crop != crop  # the pinhole window the distortion maps onto the crop
    x0, y0, x1, y1 = calibration_from_scene(scene).roi()
    roi = (slice(y0, y1 + 1), slice(x0, x1 + 1))
    local = (slice(y0 - crop.y0_px, y1 + 1 - crop.y0_px), slice(x0 - crop.x0_px, x1 + 1 - crop.x0_px))
    a, b = [render_passes(full, seed=s) for s in range(4)], [render_passes(part, seed=s) for s in range(4)]
    for pa, pb in zip(a, b):
        la, lb = pa.images["laser_laser"][roi], pb.images["laser_laser"][local]
        assert lb.shape == la.shape and la.max() > 0
        assert np.allclose(la, lb, rtol=1e-6, atol=1e-6 * la.max())
    sun_a = np.stack([p.images["sun"][roi] for p in a]).astype(float)
    sun_b = np.stack([p.images["sun"][local] for p in b]).astype(float)
    se = np.sqrt(sun_a.var(axis=0, ddof=1) / 4 + sun_b.var(axis=0, ddof=1) / 4)
    lit = se > 0
    assert lit.mean() > 0.5 and np.median(np.abs((sun_a.mean(0) - sun_b.mean(0))[lit] / se[lit])) < 1.0


@pytest.fixture(scope="module")
def day_sets(tmp_path_factory, scene_kit, renderer):
    """A 40-frame small day set at a fixed shutter, whole and cropped
    (laser-on and laser-off frames)."""
    from slsim.pipeline.dataset import DatasetRequest, run_dataset

    scene = _small_day(scene_kit, exposure_s=1.5e-3)
    root = tmp_path_factory.mktemp("crop_sets")
    out = {}
    for crop in (None, "detector"):
        request = DatasetRequest(frames=40, seed=4, reference_frames=True, crop=crop)
        out[crop] = run_dataset(scene, root / str(crop), request), root / str(crop)
    return scene, out


def _weakest_dot_margin(folder, record, origin, threshold_dn, gain_dn_per_e, read_noise_e):
    """The weakest seen dot's laser-on minus laser-off peak in a frame, and
    how many noise standard deviations it lies from the threshold."""
    from slsim.products.io import read_dn_frame

    on = read_dn_frame(folder / record["files"]["frame"]["path"]).astype(float)
    off = read_dn_frame(folder / record["files"]["reference"]["path"]).astype(float)
    peaks = []
    for x, y, v in record["dots"]["laser_laser"]["keypoints"]:
        if v != 2:
            continue
        c, r = int(x - origin[0]), int(y - origin[1])
        if 0 < r < on.shape[0] - 1 and 0 < c < on.shape[1] - 1:
            peaks.append(((on - off)[r - 1:r + 2, c - 1:c + 2].max(), on[r - 1:r + 2, c - 1:c + 2].max()))
    if not peaks:
        return None
    diff, level = min(peaks)
    sigma = np.sqrt(2 * (gain_dn_per_e * max(level, 1.0) + (gain_dn_per_e * read_noise_e) ** 2 + 1 / 12))
    return abs(diff - threshold_dn) / sigma


@pytest.mark.render
@pytest.mark.slow
def test_the_detector_gives_a_cropped_day_set_the_whole_sets_verdicts(day_sets):
    """Built-in detector (laser-off background) at three thresholds where
    its verdicts vary (11, 20 and 32 of 40 frames flagged): the
    verdicts on cropped and whole frames agree on at least 95 % of the 40
    frames, and every frame where they differ has its weakest dot within
    four noise standard deviations of the threshold."""
    from slsim.perception import DetectorParams
    from slsim.physics.sensor import system_gain_dn_per_e
    from slsim.products.dataset import read_finished_set
    from slsim.scoring.harness import builtin_detector, score_set

    scene, sets = day_sets
    (m_full, full), (m_crop, cropped) = sets[None], sets["detector"]
    assert "crop" in m_crop and "crop" not in m_full
    origin = (m_crop["crop"]["x0_px"], m_crop["crop"]["y0_px"])
    _, records = read_finished_set(full)
    _, crop_records = read_finished_set(cropped)
    for a, b in zip(records, crop_records):  # labels and truth are the same, in sensor coordinates
        assert a["dots"] == b["dots"] and a["hazard"] == b["hazard"] and a["rover"] == b["rover"]
        assert b["crop"] == m_crop["crop"]
    gain, read = system_gain_dn_per_e(scene), scene.camera.sensor.read_noise_e
    agreeing = []
    for t in (10.0, 15.0, 20.0):  # 11, 20 and 32 of the 40 frames flagged, F1 0.85, 0.80, 0.60
        params = DetectorParams(background="reference", threshold_dn=t)
        sf, sc = score_set(full, builtin_detector(params)), score_set(cropped, builtin_detector(params))
        pairs = list(zip(sf.frames, sc.frames))
        agreeing.append(np.mean([f.predicted == c.predicted for f, c in pairs]))
        for (f, c), ra, rb in zip(pairs, records, crop_records):
            if f.predicted != c.predicted:
                margins = [_weakest_dot_margin(full, ra, (0, 0), t, gain, read),
                           _weakest_dot_margin(cropped, rb, origin, t, gain, read)]
                assert min(m for m in margins if m is not None) < 4.0, (t, f.index, margins)
        # The dots the detector found are matched with the labels in both sets.
        assert sc.dots.to_dict()["matched"] > 0.8 * sf.dots.to_dict()["matched"]
    assert min(agreeing) >= 0.95, agreeing


@pytest.mark.render
@pytest.mark.slow
def test_a_cropped_set_exports_coco_in_its_frames_coordinates(day_sets):
    from slsim.products.dataset import coco_annotations
    from slsim.products.io import read_dn_frame

    _, sets = day_sets
    m, folder = sets["detector"]
    coco = coco_annotations(folder)
    c = m["crop"]
    image = coco["images"][0]
    assert (image["width"], image["height"]) == (c["width_px"], c["height_px"])
    assert read_dn_frame(folder / image["file_name"]).shape == (c["height_px"], c["width_px"])
    record = json.loads((folder / "labels" / "000000.json").read_text())
    kp = np.array(coco["annotations"][0]["keypoints"]).reshape(-1, 3)
    truth = np.array(record["dots"]["laser_laser"]["keypoints"])
    seen = truth[:, 2] > 0
    assert np.allclose(kp[seen, :2] + [c["x0_px"], c["y0_px"]], truth[seen, :2])
    assert np.all(kp[:, 0] < c["width_px"]) and np.all(kp[:, 1] < c["height_px"])


@pytest.mark.render
@pytest.mark.slow
def test_a_detector_program_gets_the_crop_and_its_calibration_in_one_frame(day_sets, tmp_path):
    """A ``--detector-cmd`` program reads the cropped frame and the
    calibration JSON slsim writes for it; run through it, slsim's own
    detector gives the verdicts and dot scores it gives in process."""
    from slsim.scoring.harness import CommandDetector, builtin_detector, score_set

    _, sets = day_sets
    _, folder = sets["detector"]
    program = tmp_path / "det.py"
    program.write_text(
        "import json, sys\n"
        "import numpy as np\n"
        "from PIL import Image\n"
        "from slsim.perception import BumperCalibration, detect\n"
        "frame = np.array(Image.open(sys.argv[1]))\n"
        "data = json.load(open(sys.argv[2]))\n"
        "assert (data['height_px'], data['width_px']) == frame.shape, (data, frame.shape)\n"
        "d = detect(frame, BumperCalibration.from_dict(data))\n"
        "print(json.dumps({'hazard': bool(d.hazard), 'dots': d.dots_px.tolist(), "
        "'origin': data['crop_origin_px']}))\n")
    import sys

    cmd = CommandDetector(f"{sys.executable} {program} {{frame}} {{calibration}}")
    by_program, in_process = score_set(folder, cmd), score_set(folder, builtin_detector())
    assert [f.predicted for f in by_program.frames] == [f.predicted for f in in_process.frames]
    assert by_program.dots.to_dict() == in_process.dots.to_dict()


def test_a_pixl_crop_holds_every_location_map(scene_kit):
    from slsim.perception.pixl_identify import location_maps
    from slsim.config.adapters import camera_model
    from slsim.pipeline.crop import PIXL_RANGE_M, PIXL_SPOT_RADIUS_PX, frame_crop
    from slsim.pipeline.pixl import design_calibration

    scene = scene_kit.load("pixl_dense")
    crop = frame_crop(scene, "detector")
    camera = camera_model(scene)
    maps = location_maps(design_calibration(scene, camera, PIXL_RANGE_M, PIXL_SPOT_RADIUS_PX), camera).maps
    rows, cols = np.nonzero(maps.any(axis=0))
    assert crop.holds(cols.min(), rows.min(), cols.max(), rows.max())
    assert not crop.is_full  # smaller than the sensor: there is something to save


# ---------------------------------------------------------------------- refusals
def _refused(args, out):
    result = runner.invoke(app, args)
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.exit_code == 2, result.output
    assert len(lines) == 1 and lines[0].startswith("slsim: error: ") and "Traceback" not in result.output
    assert not out.exists()
    return lines[0]


def test_an_unknown_crop_is_refused_before_any_work(scene_dir, tmp_path):
    line = _refused(["dataset", str(scene_dir / "bumper_day_1p2m.yaml"), "-o", str(tmp_path / "A"),
                     "--frames", "2", "--crop", "roi"], tmp_path / "A")
    assert "--crop" in line and "'roi'" in line and "detector" in line


def test_a_crop_the_scene_has_no_region_for_is_refused(scene_kit, tmp_path):
    import yaml

    raw = scene_kit.load("bumper_night_1p2m").model_dump(mode="json")
    raw["hazard"] = None
    path = tmp_path / "no_hazard.yaml"
    path.write_text(yaml.safe_dump(raw))
    line = _refused(["dataset", str(path), "-o", str(tmp_path / "A"), "--frames", "2", "--crop", "detector"],
                    tmp_path / "A")
    assert str(path) in line and "hazard" in line
    line = _refused(["fig13", "-o", str(tmp_path / "B"), "--frames", "2", "--conditions", "no_hazard",
                     "--scenes", str(tmp_path), "--crop", "detector"], tmp_path / "B")
    assert str(path) in line and "hazard" in line


def test_a_crop_for_the_closed_form_sweep_is_refused(scene_dir, tmp_path):
    line = _refused(["sweep", str(scene_dir / "bumper_day_1p2m.yaml"), "--laser-power-w", "0.01:0.1:3",
                     "--wavelength-nm", "660", "-o", str(tmp_path / "S"), "--crop", "detector"], tmp_path / "S")
    assert "--crop" in line and "--rendered" in line


@pytest.mark.render
@pytest.mark.slow
def test_a_cropped_rendered_sweep_scores_the_dots(scene_kit, tmp_path):
    """The rendered sweep on cropped frames: the detector sees the dots
    (sensor coordinates matched with the labels) and more power finds at
    least as many."""
    from slsim.design.sweep import SweepGrid
    from slsim.pipeline.rendered_sweep import RenderedSweepRequest, run_rendered_sweep

    scene = _small_day(scene_kit, exposure_s=1.5e-3)
    rows, _ = run_rendered_sweep(scene, SweepGrid((0.02, 0.2), (660.0,)),
                                 RenderedSweepRequest(frames=2, seed=1, crop="detector"), ("scene",), tmp_path / "ck")
    low, high = rows
    assert high["dots_seen"] > 0 and high["dots_detected"] >= low["dots_detected"]
    assert high["detection_rate"] > 0.5


def test_detect_on_a_cropped_frame_needs_its_origin(scene_dir, tmp_path):
    from PIL import Image

    path = tmp_path / "crop.png"
    Image.fromarray(np.zeros((60, 300), np.uint8)).save(path)
    result = runner.invoke(app, ["detect", str(path), "--scene", str(scene_dir / "bumper_night_1p2m.yaml")])
    assert result.exit_code == 2 and "--crop-origin" in result.stderr
    result = runner.invoke(app, ["detect", str(path), "--scene", str(scene_dir / "bumper_night_1p2m.yaml"),
                                 "--crop-origin", "660,440", "--json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["crop_origin_px"] == [660, 440]
