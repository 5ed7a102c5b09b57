"""The paper's hand labels fitted to seed 000's counts from a finished
``slsim fig13`` run, the held-out condition predicted with them, and any
condition scored under a given labeller (:mod:`slsim.scoring.labelling`
holds the model).

Nothing is rendered or detected again: the run's ``scores.json`` holds the
detector's verdict on every frame at the condition's threshold, and each
set's ``labels.jsonl`` the geometric label and its contact, in time order.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from slsim.products.dataset import read_finished_set
from slsim.scoring.agreement import Agreement
from slsim.scoring.confusion import PAPER_FIG13
from slsim.scoring.labelling import (CONTACT_GRID_M, MISS_RATE_GRID, HandLabeller, fit_hand_labeller,
                                     frame_contacts)

#: Seed 000's conditions fitted jointly, and the one predicted blind.
FITTED = ("bumper_night_1p2m", "bumper_day_1p2m")
HELD_OUT = "bumper_day_0p7m"


def set_frames(folder: Path, verdicts: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(geometric label, contact [m], detector verdict) of every frame of
    the finished set ``folder``, in frame (time) order; ``verdicts``:
    frame index (int or str) -> the detector's verdict."""
    _, records = read_finished_set(Path(folder))
    records = sorted(records, key=lambda r: r["frame"])
    verdicts = {str(k): bool(v) for k, v in verdicts.items()}
    missing = [r["frame"] for r in records if str(r["frame"]) not in verdicts]
    if missing:
        raise ValueError(f"{folder}: no verdict for frame {missing[0]} ({len(missing)} frames without one)")
    hazard, contact = frame_contacts(records)
    return hazard, contact, np.array([verdicts[str(r["frame"])] for r in records])


def condition_frames(run: Path, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`set_frames` of condition ``name`` of a fig13 run, with the
    verdicts its ``scores.json`` holds."""
    run = Path(run)
    try:
        scores = json.loads((run / "scores.json").read_text(encoding="utf-8"))["conditions"]
    except (OSError, ValueError, KeyError):
        raise ValueError(f"{run / 'scores.json'}: missing or not a fig13 score file "
                         f"(run slsim fig13 -o {run} to finish it)") from None
    if name not in scores or "verdicts" not in scores[name]:
        raise ValueError(f"{run / 'scores.json'}: no per-frame verdicts of {name}")
    try:
        return set_frames(run / name, scores[name]["verdicts"])
    except ValueError as exc:
        raise ValueError(f"{run / 'scores.json'}: {name}: {exc}") from None


def labelled_agreement(name: str, frames: tuple, labeller: HandLabeller) -> dict:
    """Condition ``name``'s counts under ``labeller`` (expected, and
    rounded to frames) with their agreement with the paper's."""
    expected, c = labeller.counts(*frames)
    paper = PAPER_FIG13[name]
    agreement = Agreement(c, paper)
    acc, fa, f1 = agreement.obstacle_accuracy(), agreement.false_alarm_rate(), agreement.f1()
    return {"labeller": labeller.to_dict(), "expected": expected, "slsim": c.to_dict(), "paper": paper.to_dict(),
            "obstacle_accuracy_p_value": acc["p_value"], "false_alarm_rate_p_value": fa["p_value"],
            "f1_agrees": f1["agrees"], "agrees": bool(acc["agrees"] and fa["agrees"] and f1["agrees"]),
            "fitted": name in FITTED}


def fit_labeller(run: Path, miss_rates=MISS_RATE_GRID, contacts_m=CONTACT_GRID_M) -> dict:
    """The labeller fitted to the night and day 1.2 m counts, and every
    condition of the run scored with slsim's exact label and with the
    fitted labeller."""
    frames = {name: condition_frames(run, name) for name in (*FITTED, HELD_OUT)}
    fit = fit_hand_labeller({n: frames[n] for n in FITTED}, PAPER_FIG13, miss_rates, contacts_m)
    return {"fit": fit.to_dict(), "fitted_to": list(FITTED), "held_out": HELD_OUT,
            "exact": {n: labelled_agreement(n, frames[n], HandLabeller()) for n in frames},
            "labelled": {n: labelled_agreement(n, frames[n], fit.best) for n in frames}}


def _interval(profile: dict, scale: float = 1.0) -> str:
    grid = [g["value"] for g in profile["grid"]]
    lo, hi = profile["interval"]
    low = f"{lo * scale:.3g}" if lo is not None else f"<= {grid[0] * scale:.3g}"
    high = f"{hi * scale:.3g}" if hi is not None else f">= {grid[-1] * scale:.3g}"
    return f"{profile['best'] * scale:.3g} [{low}, {high}]"


def fit_text(result: dict) -> str:
    """The fitted labeller with each value's profile interval."""
    f = result["fit"]
    level = 100 * f["miss_rate_per_end"]["level"]
    return (f"labeller fitted to {', '.join(result['fitted_to'])} ({level:g} % profile intervals; an end "
            f"written <= or >= is the grid's):\n"
            f"  miss rate per end  {_interval(f['miss_rate_per_end'])}\n"
            f"  contact height     {_interval(f['min_contact_m'], 100)} cm")


def table(result: dict) -> str:
    """The agreement with the exact label and with the fitted labeller,
    one line per condition."""
    best = result["fit"]["best"]
    lines = []
    for key, title in (("exact", "slsim's exact label"),
                       ("labelled", f"labeller (miss rate per end {best['miss_rate_per_end']:.3g}, contact "
                                    f"{100 * best['min_contact_m']:.3g} cm)")):
        lines.append(f"{title}:")
        for name, a in result[key].items():
            s, p = a["slsim"], a["paper"]
            role = "fitted" if a["fitted"] else "blind"
            lines.append(f"  {name:18s} ({role:6s})  acc {s['tp']}/{s['obstacles']} vs {p['tp']}/{p['obstacles']} "
                         f"p {a['obstacle_accuracy_p_value']:.3f}   FA {s['fp']}/{s['clear']} vs "
                         f"{p['fp']}/{p['clear']} p {a['false_alarm_rate_p_value']:.3f}   F1 {s['f1']:.3f} vs "
                         f"{p['f1']:.3f}   {'agrees' if a['agrees'] else 'NO'}")
    return "\n".join(lines)
