"""Frame-level scores in the layout of [SEED000] Fig. 13.

A frame is *positive* when its truth label is a hazard. Obstacle accuracy
is TP / (TP + FN) (the share of obstacle frames detected), the false-alarm
rate FP / (FP + TN) (the share of clear frames called obstacles), F1 =
2 TP / (2 TP + FP + FN). The definitions reproduce every derived figure of
Fig. 13 from its counts (tested).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Confusion:
    tp: int
    tn: int
    fp: int
    fn: int

    @property
    def total(self) -> int:
        return self.tp + self.tn + self.fp + self.fn

    @property
    def obstacles(self) -> int:
        return self.tp + self.fn

    @property
    def clear(self) -> int:
        return self.tn + self.fp

    @property
    def obstacle_accuracy(self) -> float:
        """Recall of obstacle frames, TP / (TP + FN) (NaN without obstacles)."""
        return _ratio(self.tp, self.tp + self.fn)

    recall = obstacle_accuracy

    @property
    def false_alarm_rate(self) -> float:
        """FP / (FP + TN) (NaN without clear frames)."""
        return _ratio(self.fp, self.fp + self.tn)

    @property
    def precision(self) -> float:
        return _ratio(self.tp, self.tp + self.fp)

    @property
    def f1(self) -> float:
        return _ratio(2 * self.tp, 2 * self.tp + self.fp + self.fn)

    def to_dict(self) -> dict:
        return {"total": self.total, "obstacles": self.obstacles, "clear": self.clear, "tp": self.tp,
                "tn": self.tn, "fp": self.fp, "fn": self.fn, "obstacle_accuracy": self.obstacle_accuracy,
                "false_alarm_rate": self.false_alarm_rate, "precision": self.precision, "f1": self.f1}


def _ratio(a: int, b: int) -> float:
    return a / b if b else math.nan


def confusion(truth, predicted) -> Confusion:
    """Counts from per-frame truth and predicted hazard flags."""
    t, p = np.asarray(truth, bool), np.asarray(predicted, bool)
    if t.shape != p.shape:
        raise ValueError(f"confusion: {t.size} truth labels but {p.size} predictions")
    return Confusion(int(np.sum(t & p)), int(np.sum(~t & ~p)), int(np.sum(~t & p)), int(np.sum(t & ~p)))


#: [SEED000] Fig. 13, the counts as printed (Roverscape, K-REX2).
PAPER_FIG13 = {
    "bumper_day_0p7m": Confusion(tp=117, tn=395, fp=15, fn=2),
    "bumper_day_1p2m": Confusion(tp=139, tn=462, fp=20, fn=8),
    "bumper_night_1p2m": Confusion(tp=431, tn=1081, fp=19, fn=13),
}
#: Its printed derived rows (obstacle accuracy %, false-alarm rate %, F1).
PAPER_FIG13_PRINTED = {
    "bumper_day_0p7m": (98, 3.6, 0.93),
    "bumper_day_1p2m": (95, 4.1, 0.91),
    "bumper_night_1p2m": (97, 1.7, 0.96),
}
#: Target distance of each condition as printed [m].
PAPER_TARGET_M = {"bumper_day_0p7m": 0.7, "bumper_day_1p2m": 1.2, "bumper_night_1p2m": 1.2}
