"""slsim fit-labels on a fig13 run's files (slsim.pipeline.label_fit):
the per-frame wiring, the table, and one-line refusals."""

import json

import numpy as np
from typer.testing import CliRunner

from slsim.cli import app
from slsim.pipeline.label_fit import FITTED, HELD_OUT, fit_labeller


def _run_folder(tmp_path, shift=0, contacts=True):
    """Three conditions of 60 frames: obstacle runs of 3 frames every 10
    (their dots 1 cm up the rock's foot at the ends, 15 cm up between),
    and a detector that fires one frame late (``shift``) on each."""
    scores = {}
    for name in (*FITTED, HELD_OUT):
        truth = np.zeros(60, bool)
        for start in range(5, 60, 10):
            truth[start:start + 3] = True
        predicted = np.roll(truth, shift)
        folder = tmp_path / name
        folder.mkdir()
        (folder / "dataset.json").write_text(json.dumps({"complete": True, "frames": 60}))
        contact = [None if not t else 0.15 if truth[i - 1] and truth[i + 1] else 0.01 for i, t in enumerate(truth)]
        records = [{"frame": i, "hazard": {"hazard": bool(t), **({"obstacle_contact_m": c} if contacts else {})}}
                   for i, (t, c) in enumerate(zip(truth, contact))]
        (folder / "labels.jsonl").write_text("\n".join(json.dumps(r) for r in records[::-1]) + "\n")  # any order
        scores[name] = {"verdicts": {str(i): bool(p) for i, p in enumerate(predicted)}}
    (tmp_path / "scores.json").write_text(json.dumps({"conditions": scores}))
    return tmp_path


def test_the_exact_label_is_the_frames_confusion(tmp_path):
    """Six runs of 3 frames, a detector one frame late: per run 2 hits, 1
    miss and 1 false alarm, so TP 12, FN 6, FP 6, TN 36."""
    result = fit_labeller(_run_folder(tmp_path, shift=1))
    exact = result["exact"][HELD_OUT]["slsim"]
    assert (exact["tp"], exact["fn"], exact["fp"], exact["tn"]) == (12, 6, 6, 36)
    assert result["held_out"] == HELD_OUT and not result["labelled"][HELD_OUT]["fitted"]
    assert 0.0 <= result["fit"]["best"]["miss_rate_per_end"] <= 1.0


def test_the_contact_height_drops_the_runs_ends(tmp_path):
    """A detector that fires on the runs' middles only: with the exact
    label it misses both ends of every run (12 of 18); a labeller who
    asks for 2 cm up the rock sees only the middles, and every count is
    then a perfect detector's."""
    from slsim.pipeline.label_fit import labelled_agreement, condition_frames
    from slsim.scoring.labelling import HandLabeller

    run = _run_folder(tmp_path)
    scores = json.loads((run / "scores.json").read_text())
    for name in scores["conditions"]:
        hazard, contact, _ = condition_frames(run, name)
        scores["conditions"][name]["verdicts"] = {str(i): bool(c >= 0.1) for i, c in enumerate(contact)}
    (run / "scores.json").write_text(json.dumps(scores))
    frames = condition_frames(run, HELD_OUT)
    exact = labelled_agreement(HELD_OUT, frames, HandLabeller())["slsim"]
    assert (exact["tp"], exact["fn"], exact["fp"]) == (6, 12, 0)
    high = labelled_agreement(HELD_OUT, frames, HandLabeller(0.0, 0.02))["slsim"]
    assert (high["tp"], high["fn"], high["fp"], high["tn"]) == (6, 0, 0, 54)


def test_a_set_made_before_the_contact_was_recorded_is_refused(tmp_path):
    run = _run_folder(tmp_path, contacts=False)
    result = CliRunner().invoke(app, ["fit-labels", str(run)])
    assert result.exit_code == 2
    assert "obstacle_contact_m" in result.output and "Traceback" not in result.output


def test_the_command_prints_both_tables_and_refuses_a_broken_run(tmp_path):
    run = _run_folder(tmp_path)
    result = CliRunner().invoke(app, ["fit-labels", str(run)])
    assert result.exit_code == 0, result.output
    assert "miss rate per end" in result.output and "contact height" in result.output
    assert "(blind )" in result.output
    scores = json.loads((run / "scores.json").read_text())
    del scores["conditions"][FITTED[0]]["verdicts"]["7"]
    (run / "scores.json").write_text(json.dumps(scores))
    result = CliRunner().invoke(app, ["fit-labels", str(run)])
    assert result.exit_code == 2
    assert "no verdict for frame 7" in result.output and "Traceback" not in result.output
