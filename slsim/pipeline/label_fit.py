"""The labeller's miss rate fitted to seed 000's counts from a finished
``slsim fig13`` run, and the held-out condition predicted with it
(:mod:`slsim.scoring.labelling` holds the model).

Nothing is rendered or detected again: the run's ``scores.json`` holds the
detector's verdict on every frame at the condition's threshold, and each
set's ``labels.jsonl`` the geometric label, in time order.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from slsim.products.dataset import read_finished_set
from slsim.scoring.agreement import Agreement
from slsim.scoring.confusion import PAPER_FIG13
from slsim.scoring.labelling import expected_confusion, fit_miss_rate, rounded_confusion

#: Seed 000's conditions fitted jointly, and the one predicted blind.
FITTED = ("bumper_night_1p2m", "bumper_day_1p2m")
HELD_OUT = "bumper_day_0p7m"


def condition_frames(run: Path, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(geometric label, detector verdict) of every frame of condition
    ``name`` of a fig13 run, in frame (time) order."""
    run = Path(run)
    try:
        scores = json.loads((run / "scores.json").read_text(encoding="utf-8"))["conditions"]
    except (OSError, ValueError, KeyError):
        raise ValueError(f"{run / 'scores.json'}: missing or not a fig13 score file "
                         f"(run slsim fig13 -o {run} to finish it)") from None
    if name not in scores or "verdicts" not in scores[name]:
        raise ValueError(f"{run / 'scores.json'}: no per-frame verdicts of {name}")
    _, records = read_finished_set(run / name)
    records = sorted(records, key=lambda r: r["frame"])
    verdicts = scores[name]["verdicts"]
    missing = [r["frame"] for r in records if str(r["frame"]) not in verdicts]
    if missing:
        raise ValueError(f"{run / 'scores.json'}: {name}: no verdict for frame {missing[0]} "
                         f"({len(missing)} frames without one)")
    truth = np.array([bool(r["hazard"]["hazard"]) for r in records])
    return truth, np.array([bool(verdicts[str(r["frame"])]) for r in records])


def _agreement(name: str, truth, predicted, q: float) -> dict:
    c, paper = rounded_confusion(truth, predicted, q), PAPER_FIG13[name]
    tp, fn, fp, tn = expected_confusion(truth, predicted, q)
    agreement = Agreement(c, paper)
    acc, fa = agreement.obstacle_accuracy(), agreement.false_alarm_rate()
    return {"expected": {"tp": tp, "fn": fn, "fp": fp, "tn": tn}, "slsim": c.to_dict(), "paper": paper.to_dict(),
            "obstacle_accuracy_p_value": acc["p_value"], "false_alarm_rate_p_value": fa["p_value"],
            "agrees": bool(acc["agrees"] and fa["agrees"]), "fitted": name in FITTED}


def fit_labeller(run: Path, grid=np.linspace(0.0, 1.0, 41)) -> dict:
    """The miss rate fitted to the night and day 1.2 m counts, and every
    condition of the run scored at q = 0 (slsim's exact label) and at the
    fitted q."""
    frames = {name: condition_frames(run, name) for name in (*FITTED, HELD_OUT)}
    fit = fit_miss_rate({n: frames[n] for n in FITTED}, PAPER_FIG13, grid)
    return {"fit": fit.to_dict(), "fitted_to": list(FITTED), "held_out": HELD_OUT,
            "exact": {n: _agreement(n, *frames[n], 0.0) for n in frames},
            "labelled": {n: _agreement(n, *frames[n], fit.best) for n in frames}}


def table(result: dict) -> str:
    """The agreement at q = 0 and at the fitted q, one line per condition."""
    lines = []
    for key, title in (("exact", "slsim's exact label (q = 0)"),
                       ("labelled", f"labeller, q = {result['fit']['best']:.3g}")):
        lines.append(f"{title}:")
        for name, a in result[key].items():
            s, p = a["slsim"], a["paper"]
            role = "fitted" if a["fitted"] else "blind"
            lines.append(f"  {name:18s} ({role:6s})  acc {s['tp']}/{s['obstacles']} vs {p['tp']}/{p['obstacles']} "
                         f"p {a['obstacle_accuracy_p_value']:.3f}   FA {s['fp']}/{s['clear']} vs "
                         f"{p['fp']}/{p['clear']} p {a['false_alarm_rate_p_value']:.3f}   F1 {s['f1']:.3f} vs "
                         f"{p['f1']:.3f}   {'agrees' if a['agrees'] else 'NO'}")
    return "\n".join(lines)
