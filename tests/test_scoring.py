"""Scores (seed 000 Fig. 13 arithmetic, dot matching) and the regression
harness on a small rendered night set, with external detectors."""

import json
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from slsim.cli import app
from slsim.scoring.confusion import PAPER_FIG13, PAPER_FIG13_PRINTED, confusion
from slsim.scoring.dots import DotScore, match_dots


def test_the_papers_counts_give_its_printed_rates():
    """Fig. 13's own counts reproduce its accuracy, false-alarm and F1 rows
    (the 0.7 m false-alarm rate, 15 / 410 = 3.66 %, is printed 3.6)."""
    for name, c in PAPER_FIG13.items():
        acc, far, f1 = PAPER_FIG13_PRINTED[name]
        assert round(100 * c.obstacle_accuracy) == acc, name
        assert 100 * c.false_alarm_rate == pytest.approx(far, abs=0.07), name
        assert round(c.f1, 2) == f1, name
    assert [c.total for c in PAPER_FIG13.values()] == [529, 629, 1544]


def test_a_hand_computed_confusion_table():
    truth = [True, True, True, False, False, False, False, True]
    predicted = [True, False, True, True, False, False, False, True]
    c = confusion(truth, predicted)
    assert (c.tp, c.tn, c.fp, c.fn) == (3, 3, 1, 1)
    assert c.obstacle_accuracy == pytest.approx(3 / 4)
    assert c.false_alarm_rate == pytest.approx(1 / 4)
    assert c.precision == pytest.approx(3 / 4)
    assert c.f1 == pytest.approx(6 / 8)
    assert np.isnan(confusion([False], [False]).f1)


def test_dots_are_matched_one_to_one_within_the_radius():
    truth = np.array([[10.0, 5.0], [30.0, 5.0], [50.0, 5.0]])
    detected = np.array([[10.3, 5.4], [31.0, 5.0], [80.0, 5.0], [29.0, 5.0]])
    rows, cols = match_dots(detected, truth, radius_px=3.0)
    assert sorted(zip(rows.tolist(), cols.tolist())) in ([(0, 0), (1, 1)], [(0, 0), (3, 1)])
    s = DotScore(radius_px=3.0)
    s.add(detected, truth)
    d = s.to_dict()
    assert (d["matched"], d["missed"], d["spurious"]) == (2, 1, 2)
    assert d["median_error_px"] == pytest.approx(np.median([0.5, 1.0]))


SCENE = """\
extends: {base}
name: test_bumper_night
camera:
  sensor: {{width_px: 646, height_px: 484}}
  lens: {{focal_length_mm: 1.75}}
  speckle: null
world:
  terrain_mesh: {{size_x_m: 3.6, size_y_m: 5.0, centre_y_m: 2.0, grid_spacing_m: 0.01}}
  rock_field: {{density_per_m2: 0}}
  obstacles: {{share: 0.35}}
render: {{window_px: 10, laser_spp: 64, window_spp: 16}}
traverse: {{speed_m_per_s: 0.05}}
"""


#: The detector's threshold for this half-resolution set: its dots are about
#: a pixel across, and the optics' PSF (Airy core ~1 px at F/5.6) spreads
#: them; at 30 DN one obstacle frame away from any transition is missed.
THRESHOLD_DN = 40


@pytest.fixture(scope="module")
def night_set(tmp_path_factory, scene_dir):
    """60 half-resolution night frames, 5 cm apart, with laser-off frames."""
    pytest.importorskip("mitsuba")
    from slsim.config import load_scene
    from slsim.pipeline.dataset import DatasetRequest, run_dataset

    root = tmp_path_factory.mktemp("scoring")
    path = root / "night.yaml"
    path.write_text(SCENE.format(base=scene_dir / "bumper_night_1p2m.yaml"))
    run_dataset(load_scene(path), root / "set", DatasetRequest(frames=60, seed=4, reference_frames=True))
    return root / "set"


def _score(*args):
    result = CliRunner().invoke(app, ["score", *map(str, args)])
    return result.exit_code, result.output


@pytest.mark.render
def test_slsims_detector_scores_a_rendered_night_set(night_set):
    """End to end: every error is at an obstacle's edge (F1 1 without
    transition frames, which are a minority of the obstacle frames' runs),
    few false alarms, the dots centred within a fifth of a pixel of the
    truth."""
    code, out = _score(night_set, "--json", "--threshold", THRESHOLD_DN)
    assert code == 0, out
    result = json.loads(out)["conditions"]["test_bumper_night"]
    for key in ("tp", "tn", "fp", "fn", "obstacle_accuracy", "false_alarm_rate", "f1"):
        assert key in result
    assert result["total"] == 60 and 0 < result["obstacles"] < 60
    assert result["f1"] >= 0.8 and result["false_alarm_rate"] <= 0.05
    assert result["without_transitions"]["f1"] == pytest.approx(1.0)
    assert result["without_transitions"]["obstacles"] >= 0.5 * result["obstacles"]
    assert result["dots"]["median_error_px"] < 0.2
    assert result["dots"]["matched"] >= 0.95 * result["dots"]["truth"]


DETECTORS = '''\
import json, sys


def always_clear(frame, reference, calibration):
    assert frame.shape == (calibration.height_px, calibration.width_px)
    return {"hazard": False, "dots": calibration.expected_px.tolist()}


def not_a_verdict(frame, reference, calibration):
    return 42


if __name__ == "__main__":  # the command-line detector: FRAME REFERENCE CALIBRATION
    frame, reference, calibration = sys.argv[1:4]
    cal = json.load(open(calibration))
    print(json.dumps({"hazard": False, "dots": cal["expected_px"]}))
'''


@pytest.fixture
def detectors_module(tmp_path, monkeypatch):
    name = "slsim_test_detectors"
    (tmp_path / f"{name}.py").write_text(DETECTORS)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, name, raising=False)
    return name, tmp_path / f"{name}.py"


@pytest.mark.render
def test_external_detectors_plug_in_as_callables_and_commands(night_set, detectors_module):
    name, script = detectors_module
    code, out = _score(night_set, "--json", "--detector", f"{name}:always_clear")
    assert code == 0, out
    by_callable = json.loads(out)["conditions"]["test_bumper_night"]
    assert by_callable["tp"] == 0 and by_callable["fp"] == 0 and by_callable["fn"] == by_callable["obstacles"]
    code, out = _score(night_set, "--json", "--detector-cmd",
                       f"{sys.executable} {script} {{frame}} {{reference}} {{calibration}}")
    assert code == 0, out
    by_command = json.loads(out)["conditions"]["test_bumper_night"]
    assert by_command == by_callable
    code, out = _score(night_set, "--detector", f"{name}:not_a_verdict")
    assert code == 1 and "must return a Detection" in out
    code, out = _score(night_set, "--detector-cmd", f"{sys.executable} -c 'import sys; sys.exit(3)' {{frame}}")
    assert code == 1 and "exited 3" in out


@pytest.mark.render
def test_a_worse_detector_fails_against_the_baseline(night_set, detectors_module, tmp_path):
    name, _ = detectors_module
    code, out = _score(night_set, "--json", "--threshold", THRESHOLD_DN)
    baseline = tmp_path / "baseline.json"
    baseline.write_text(out)
    code, out = _score(night_set, "--threshold", THRESHOLD_DN, "--baseline", baseline)
    assert code == 0, out
    code, out = _score(night_set, "--detector", f"{name}:always_clear", "--baseline", baseline)
    assert code == 1
    assert "regression: test_bumper_night: F1" in out and "frames that changed verdict: " in out
    hazards = [i for i, v in json.loads(baseline.read_text())["conditions"]["test_bumper_night"]["verdicts"].items()
               if v]
    assert hazards[0] in out.split("frames that changed verdict: ")[1]


def test_bad_score_arguments_are_refused(tmp_path):
    code, out = _score(tmp_path)
    assert code == 2 and "not an slsim set" in out
    code, out = _score(tmp_path, "--detector", "no_such_module_xyz:fn")
    assert code == 2 and "--detector no_such_module_xyz:fn: cannot load it" in out
    code, out = _score(tmp_path, "--detector-cmd", "echo hello")
    assert code == 2 and "{frame}" in out
    code, out = _score(tmp_path, "--background", "median")
    assert code == 2 and "--background" in out
    bad = tmp_path / "bad.json"
    for text, problem in (("[1, 2]", "conditions: missing"), ("{not json", "not a readable JSON"),
                          ('{"conditions": {"night": {"f1": "high"}}}', "conditions.night.f1: not a number")):
        bad.write_text(text)
        code, out = _score(tmp_path, "--baseline", bad)
        assert code == 2 and "--baseline" in out and problem in out, out


def test_slsim_detect_on_a_constructed_frame(tmp_path, scene_dir):
    """`slsim detect` on a frame with the bumper's dots drawn where the
    calibration expects them: clear, 11 dots, their positions."""
    from slsim.config import load_scene
    from slsim.perception import calibration_from_scene
    from slsim.products.io import write_dn_frame

    scene = scene_dir / "bumper_night_1p2m.yaml"
    cal = calibration_from_scene(load_scene(scene))
    v, u = np.mgrid[0:cal.height_px, 0:cal.width_px] + 0.5
    img = np.full(u.shape, 5.0)
    for x, y in cal.expected_px:
        img += 220 * np.exp(-((u - x) ** 2 + (v - y) ** 2) / 2.0)
    frame = tmp_path / "f.png"
    write_dn_frame(frame, img, 8)
    result = CliRunner().invoke(app, ["detect", str(frame), "--scene", str(scene), "--json"])
    assert result.exit_code == 0, result.output
    d = json.loads(result.output)
    assert d["hazard"] is False and len(d["dots"]) == 11
    np.testing.assert_allclose(d["dots"], cal.expected_px, atol=0.3)  # binary centroids of sampled spots
    result = CliRunner().invoke(app, ["detect", str(tmp_path / "none.png"), "--scene", str(scene)])
    assert result.exit_code == 2 and "not a readable image" in result.output


def test_the_harness_interface_is_documented(scene_kit):
    page = (scene_kit.root / "docs" / "commands" / "score.md").read_text()
    for needle in ("--detector-cmd", "{calibration}", "def test_", "slsim score", "--detector-timeout-s"):
        assert needle in page, needle
    assert "slsim fig13" in (scene_kit.root / "docs" / "commands" / "fig13.md").read_text()


@pytest.mark.render
def test_reference_subtraction_needs_laser_off_frames(night_set, tmp_path):
    """On a set without laser-off frames `--background reference` is a usage
    error (exit 2, naming the remedy); with them it scores."""
    import shutil

    bare = tmp_path / "bare"
    shutil.copytree(night_set, bare)
    lines = []
    for line in (bare / "labels.jsonl").read_text().splitlines():
        record = json.loads(line)
        record["files"].pop("reference")
        lines.append(json.dumps(record))
    (bare / "labels.jsonl").write_text("\n".join(lines) + "\n")
    code, out = _score(bare, "--background", "reference")
    assert code == 2 and "--reference-frames" in out
    code, out = _score(night_set, "--background", "reference", "--threshold", THRESHOLD_DN, "--json")
    assert code == 0 and json.loads(out)["conditions"]["test_bumper_night"]["f1"] >= 0.8


@pytest.mark.render
def test_fig13_renders_scores_and_prints_the_table_beside_the_papers(tmp_path, scene_dir):
    """`slsim fig13` on a small stand-in for the night condition: the sets,
    scores.json and plots are written, the table has the paper's column,
    and a second run reuses the finished set."""
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    (scenes / "bumper_night_1p2m.yaml").write_text(SCENE.format(base=scene_dir / "bumper_night_1p2m.yaml"))
    args = ["fig13", "-o", str(tmp_path / "out"), "--frames", "6", "--conditions", "bumper_night_1p2m",
            "--scenes", str(scenes)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "paper 1.2 m" in result.output and "F1 Score" in result.output and "1544" in result.output
    scores = json.loads((tmp_path / "out" / "scores.json").read_text())
    night = scores["conditions"]["bumper_night_1p2m"]
    assert night["total"] == 6 and night["fitted"] is True  # the shipped unknowns were fitted to it
    assert set(night["false_alarm_rate"]) == {"slsim", "paper", "p_value", "agrees"}
    assert night["false_alarm_rate"]["paper"] == {"count": 19, "of": 1100, "rate": 19 / 1100}
    assert "agreement with the paper" in result.output and "Fisher" in result.output
    assert (tmp_path / "out" / "plots" / "f1_vs_threshold.png").is_file()
    frame = tmp_path / "out" / "bumper_night_1p2m" / "frames" / "000000.png"
    stamp = frame.stat().st_mtime_ns
    assert CliRunner().invoke(app, args).exit_code == 0
    assert frame.stat().st_mtime_ns == stamp  # not made again
    # The shipped scene models the paper's labeller; the exact label's agreement stays beside it.
    labeller = night["hand_label"]
    assert labeller["miss_rate_per_end"] > 0 and labeller["min_contact_m"] > 0
    assert sum(labeller["expected"].values()) == pytest.approx(6.0)
    assert night["obstacle_accuracy"]["slsim"]["count"] == labeller["counts"]["tp"]  # agreement on the labeller's
    assert night["false_alarm_rate"]["slsim"]["of"] == labeller["counts"]["fp"] + labeller["counts"]["tn"]
    assert set(night["exact_label"]) == {"obstacle_accuracy", "false_alarm_rate", "f1"}
    assert night["exact_label"]["obstacle_accuracy"]["slsim"]["of"] == night["obstacles"]
    assert "slsim's exact label" in result.output
    # Refitting the labeller keeps the set: at 0 and 0 it is the geometric label.
    (scenes / "bumper_night_1p2m.yaml").write_text(SCENE.format(base=scene_dir / "bumper_night_1p2m.yaml")
                                                   + "hazard: {hand_label: {miss_rate_per_end: 0, min_contact_m: 0}}\n")
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert frame.stat().st_mtime_ns == stamp
    night = json.loads((tmp_path / "out" / "scores.json").read_text())["conditions"]["bumper_night_1p2m"]
    counts = night["hand_label"]["counts"]
    assert [counts[k] for k in ("tp", "fn", "fp", "tn")] == [night[k] for k in ("tp", "fn", "fp", "tn")]
    result = CliRunner().invoke(app, args[:-3] + ["no_such_scene", "--scenes", str(scenes)])
    assert result.exit_code == 2 and "no scene file" in result.output
    # --world-seed: another world under the same rig (the prediction's spread over worlds).
    other = ["fig13", "-o", str(tmp_path / "other"), "--frames", "2", "--conditions", "bumper_night_1p2m",
             "--scenes", str(scenes), "--world-seed", "7"]
    assert CliRunner().invoke(app, other).exit_code == 0
    manifest = json.loads((tmp_path / "other" / "bumper_night_1p2m" / "dataset.json").read_text())
    assert manifest["identity"]["scene"]["world"]["seed"] == 7
    heights = [[json.loads(line)["rover"]["z_m"] for line in (tmp_path / d / "bumper_night_1p2m" / "labels.jsonl")
                .read_text().splitlines()[:2]] for d in ("out", "other")]
    assert heights[0] != heights[1]  # the ground under the wheels is another
    result = CliRunner().invoke(app, other[:-1] + ["-1"])
    assert result.exit_code == 2 and "--world-seed: must be >= 0" in result.output


def test_a_detector_named_by_its_file(tmp_path):
    """--detector path/file.py:function loads the file (which may import
    its neighbours); a missing file or function is one clear error."""
    from slsim.scoring.harness import load_detector

    (tmp_path / "helper.py").write_text("VERDICT = {'hazard': True, 'dots': []}\n")
    (tmp_path / "mine.py").write_text("from helper import VERDICT\n\ndef detect(frame, reference, calibration):\n"
                                      "    return VERDICT\n")
    fn = load_detector(f"{tmp_path / 'mine.py'}:detect")
    assert fn(None, None, None) == {"hazard": True, "dots": []}
    assert load_detector("json:dumps")({"a": 1}) == '{"a": 1}'  # and a module by name, as before
    for spec, problem in ((f"{tmp_path / 'none.py'}:detect", "no file"),
                          (f"{tmp_path / 'mine.py'}:nothing", "has no attribute 'nothing'"),
                          ("mine.py", "expected package.module:callable or file.py:callable")):
        with pytest.raises(ValueError, match=problem):
            load_detector(spec)
