"""The held-out condition predicted over a fit's grid
(slsim.pipeline.held_out, ``slsim predict``): each cell scored at the
threshold the day condition chose there, weighted by the fit's
likelihood, negligible cells not simulated, scored cells resumed."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from support import ROOT

from slsim.pipeline import field_fit, held_out, joint_fit, label_fit
from slsim.pipeline.cell_cache import StaleCell
from slsim.scoring.confusion import Confusion

POWERS = [0.05, 0.1, 0.2]


def _fit_doc():
    """Two rendered points (spread 0.1, 0.2) x three powers; log L typed so
    that point 0 at 0.1 and 0.2 W carry weights 1 : 3 : ... and point 1
    lies 40 below (never simulated)."""
    ll = [[-50.0, -2.0, -2.0 + math.log(3.0)], [-40.0, -42.0, -45.0]]
    points = []
    for k in range(2):
        for j, p in enumerate(POWERS):
            for cond, t in (("day", 100.0 + 10 * k + j), ("night", 200.0)):
                points.append({"point": k, "condition": cond, "power_w": p, "threshold_dn": t})
    return {"conditions": ["day", "night"], "frames": 30, "seed": 4,
            "rendered": {"gravel_albedo_spread": [0.1, 0.2]}, "laser_power_w": POWERS,
            "fitted_laser_power_w": POWERS, "log_likelihood": ll, "points": points}


def _scene(**changes):
    """The shipped held-out scene (its frames are never made here: the set
    and the scoring are stand-ins), with ``changes`` to its unknowns."""
    from slsim.config import load_scene
    from slsim.config.unknowns import with_values

    return with_values(load_scene(ROOT / "scenes" / "bumper_day_0p7m.yaml"), changes)


def _fakes(monkeypatch, calls):
    def fake_set(scene, values, frames, folder, seed, crop):
        calls["sets"].append((values["gravel_albedo_spread"], frames, seed))
        return Path(folder)

    def fake_score(folder, power_w, work_dir, seed=None, params=None, condition=None, threshold_dn=None):
        calls["scores"].append((power_w, threshold_dn))
        fp = int(threshold_dn) - 95  # the count tells which threshold was used
        c = Confusion(tp=90, fn=10, fp=fp, tn=200 - fp)
        return field_fit.PowerPoint(condition, power_w, None, threshold_dn, c, dict(enumerate(VERDICTS)))

    def fake_frames(folder, verdicts):
        return np.array(HAZARD), np.array(CONTACT_M, float), np.array([verdicts[i] for i in range(len(HAZARD))])

    monkeypatch.setattr(joint_fit, "condition_set", fake_set)
    monkeypatch.setattr(field_fit, "score_at_power", fake_score)
    monkeypatch.setattr(label_fit, "set_frames", fake_frames)


#: Ten frames in time order: one encounter, frames 3-6, whose dots reach
#: 1 cm, 10 cm, 10 cm and 1 cm up the rock; the detector calls frames 3-6.
HAZARD = [False] * 3 + [True] * 4 + [False] * 3
CONTACT_M = [None] * 3 + [0.01, 0.1, 0.1, 0.01] + [None] * 3
VERDICTS = HAZARD


def test_each_cell_is_scored_at_the_day_threshold_of_that_cell_and_weighted_by_the_fit(monkeypatch, tmp_path):
    calls = {"sets": [], "scores": []}
    _fakes(monkeypatch, calls)
    paper = Confusion(tp=117, fn=2, fp=15, tn=395)
    r = held_out.predict_held_out(_fit_doc(), _scene(), paper, tmp_path, "day")
    # point 1 lies 38 below the best: not rendered; point 0 at 0.05 W (48 below) not scored
    assert calls["sets"] == [(0.1, 30, 4)]
    assert sorted(calls["scores"]) == [(0.1, 101.0), (0.2, 102.0)]
    assert [c.power_w for c in r.cells] == [0.1, 0.2]
    assert list(r.weights) == pytest.approx([0.25, 0.75])
    assert r.neglected_weight < 1e-15
    assert [c.fp for c in r.counts] == [6, 7]
    assert r.cells[r.best].power_w == 0.2
    # the predictive false alarms: 410 x (0.25 x 6.5 / 201 + 0.75 x 7.5 / 201)
    mean = r.check.false_alarm_rate()["predicted"]["mean_count"]
    assert mean == pytest.approx(410 * (0.25 * 6.5 + 0.75 * 7.5) / 201, rel=1e-9)
    # a rerun resumes from the scored cells: nothing is scored or made twice
    calls["scores"].clear()
    calls["sets"].clear()
    again = held_out.predict_held_out(_fit_doc(), _scene(), paper, tmp_path, "day")
    assert calls["scores"] == calls["sets"] == [] and again.to_dict() == r.to_dict()
    # one lost cell is scored again, and only it
    next((tmp_path / "cells" / "gravel_albedo_spread=0.1").glob("0.1W_*")).unlink()
    held_out.predict_held_out(_fit_doc(), _scene(), paper, tmp_path, "day")
    assert calls["scores"] == [(0.1, 101.0)] and calls["sets"] == [(0.1, 30, 4)]
    # cells scored for another scene are refused, not reused
    with pytest.raises(StaleCell, match="cells/gravel_albedo_spread=0.1/0.1W_101DN.json: scored for another scene"):
        held_out.predict_held_out(_fit_doc(), _scene(beam_waist=1.5), paper, tmp_path, "day")


def test_a_fitted_condition_or_a_broken_fit_is_refused(tmp_path):
    doc = _fit_doc()
    with pytest.raises(ValueError, match="was fitted"):
        held_out.predict_held_out(dict(doc, conditions=["day", "bumper_day_0p7m"]), _scene(),
                                  Confusion(1, 1, 1, 1), tmp_path, "day")
    with pytest.raises(ValueError, match="'night2' was not fitted"):
        held_out.fit_cells(doc, "night2")
    broken = dict(doc, log_likelihood=[[0.0]])
    with pytest.raises(ValueError, match="log_likelihood: shape"):
        held_out.fit_cells(broken, "day")
    with pytest.raises(ValueError, match="rendered: missing"):
        held_out.fit_cells({k: v for k, v in doc.items() if k != "rendered"}, "day")
    assert not any(tmp_path.iterdir())


def _invoke(*args):
    from typer.testing import CliRunner

    from slsim.cli import app

    return CliRunner().invoke(app, ["predict", *args])


@pytest.mark.parametrize("case, message", [
    ("no fit", "no fit here"),
    ("fitted scene", "was fitted"),
    ("bad threshold", "--threshold-from: 'dusk'"),
    ("not json", "not a readable fit"),
])
def test_slsim_predict_refuses_bad_input_with_one_line(tmp_path, case, message):
    fit = tmp_path / "fit"
    fit.mkdir()
    doc = dict(_fit_doc(), conditions=["bumper_day_1p2m", "bumper_night_1p2m"])
    for cell in doc["points"]:
        cell["condition"] = {"day": "bumper_day_1p2m", "night": "bumper_night_1p2m"}[cell["condition"]]
    if case != "no fit":
        (fit / "fit.json").write_text("{" if case == "not json" else json.dumps(doc))
    scene = "bumper_day_1p2m" if case == "fitted scene" else "bumper_day_0p7m"
    extra = ["--threshold-from", "dusk"] if case == "bad threshold" else []
    out = tmp_path / "o"
    result = _invoke(str(fit), str(ROOT / "scenes" / f"{scene}.yaml"), "-o", str(out), *extra)
    assert result.exit_code == 2 and message in result.output, result.output
    assert "Traceback" not in result.output and not out.exists()
    assert len(result.output.strip().splitlines()) == 1


def test_the_text_and_plot_of_a_prediction(monkeypatch, tmp_path):
    calls = {"sets": [], "scores": []}
    _fakes(monkeypatch, calls)
    r = held_out.predict_held_out(_fit_doc(), _scene(), Confusion(tp=117, fn=2, fp=15, tn=395), tmp_path, "day")
    text = held_out.prediction_text(r)
    assert "false alarms" in text and "15/410" in text and "1.6 effective" in text
    png = held_out.plot_held_out(r, tmp_path / "p.png")
    assert png.stat().st_size > 1000
    d = r.to_dict()
    assert d["at_best"]["power_w"] == 0.2 and np.isclose(sum(c["weight"] for c in d["cells"]), 1.0)


def test_the_labeller_scores_each_cell_from_its_frames(monkeypatch, tmp_path):
    """With the scene's labeller at no end errors and a 5 cm contact
    height, frames 3 and 6 (dots 1 cm up) are clear to it: the detector's
    calls there become false alarms -- TP 2, FP 2, FN 0, TN 6 of the ten
    typed frames -- while the exact label keeps them obstacles. A rerun
    from the stored cells gives the same."""
    calls = {"sets": [], "scores": []}
    _fakes(monkeypatch, calls)
    scene = _scene(label_miss_rate=0.0, label_contact_height=0.05)
    paper = Confusion(tp=117, fn=2, fp=15, tn=395)
    r = held_out.predict_held_out(_fit_doc(), scene, paper, tmp_path, "day")
    assert r.labeller == {"miss_rate_per_end": 0.0, "min_contact_m": 0.05}
    assert r.hand_counts == (Confusion(tp=2, tn=6, fp=2, fn=0),) * 2
    assert r.to_dict()["hand_label"]["at_best"]["fp"] == 2
    again = held_out.predict_held_out(_fit_doc(), scene, paper, tmp_path, "day")
    assert again.hand_counts == r.hand_counts and len(calls["scores"]) == 2
    assert "with the paper's hand labels modelled" in held_out.prediction_text(r)


def test_a_second_point_is_scored_at_its_own_thresholds(monkeypatch, tmp_path):
    """Both points carry weight: each cell gets the day threshold of its
    own point and power (typed in :func:`_fit_doc`: 100 + 10 k + j)."""
    calls = {"sets": [], "scores": []}
    _fakes(monkeypatch, calls)
    doc = _fit_doc()
    doc["log_likelihood"] = [[-50.0, -2.0, -2.0], [-50.0, -50.0, -2.0]]
    r = held_out.predict_held_out(doc, _scene(), Confusion(tp=117, fn=2, fp=15, tn=395), tmp_path, "day")
    assert calls["sets"] == [(0.1, 30, 4), (0.2, 30, 4)]
    assert [(c.point, c.power_w, c.threshold_dn) for c in r.cells] == [(0, 0.1, 101.0), (0, 0.2, 102.0),
                                                                        (1, 0.2, 112.0)]
    assert sorted(calls["scores"]) == [(0.1, 101.0), (0.2, 102.0), (0.2, 112.0)]
    assert list(r.weights) == pytest.approx([1 / 3] * 3)
