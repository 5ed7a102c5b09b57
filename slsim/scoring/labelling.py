"""Hand labels with uncertain ends: the Fig. 13 counts a labeller would get.

Seed 000 labelled its obstacles by hand, "with guidance from flagged
timestamps where obstacles were encountered" (Sec V), and says of the
result that "many false negative errors stemmed from labeling at the
transition between clear ground terrain and rock obstacles. These labels
have great uncertainty" (Sec VI). slsim's label is exact geometry: a
frame is an obstacle frame when its dots fall on an obstacle. This module
models the labeller on top of it.

Model. The frames are taken in time order; an *encounter* is a run of
consecutive obstacle frames of the geometric label. The labeller places
each end of each encounter one frame early or one frame late, each with
probability ``q / 2``, and right with probability ``1 - q``, the ends of
all encounters independently (``q``, the labeller's miss rate per end,
is an unknown of its own: 0 is slsim's exact label). A run that shrinks
to nothing is not labelled at all. One frame is 2 s at the paper's
0.5 Hz.

Every Fig. 13 count is a sum over frames, so its expectation under the
model is the sum of each frame's probability of being labelled an
obstacle, P_i, against the detector's verdict d_i:

    E[TP] = sum P_i d_i,  E[FN] = sum P_i (1 - d_i),
    E[FP] = sum (1 - P_i) d_i,  E[TN] = sum (1 - P_i)(1 - d_i),

with P_i = 1 - prod over encounters (1 - P(encounter's label covers i)).

Contact. The geometric label counts a frame whose dots touch a rock
anywhere, its foot included, where a dot lands a few millimetres up the
flank and sits in the image where it would sit on the gravel. A labeller
working from the images marks the rock where the dots are seen on it;
``min_contact_m`` is that: the frame is an obstacle frame of the labeller
only when a dot lands at least that high on the obstacle (the record's
``hazard.obstacle_contact_m``; :mod:`slsim.pipeline.hazard`). 0 is the
geometric label. The encounters are then the runs of that label, and the
ends move as above.

Both are unknowns of the labeller (:class:`HandLabeller`), fitted jointly
(:func:`fit_hand_labeller`) by the posterior predictive likelihood of
:mod:`slsim.scoring.likelihood` on a grid, each with the profile
interval (the other maximised at each value).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from slsim.scoring.confusion import Confusion
from slsim.scoring.likelihood import ProfileFit, profile_fit, simulated_log_likelihood


def encounters(truth) -> list[tuple[int, int]]:
    """(first, last) frame of every run of obstacle frames, inclusive."""
    t = np.asarray(truth, bool).astype(int)
    edges = np.diff(np.concatenate([[0], t, [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1))


def hand_label_probability(truth, q: float) -> np.ndarray:
    """P_i: the probability that the labeller marks frame i an obstacle
    frame (module doc).

    The ends move independently, so an encounter (first, last) covers
    frame k with P(start <= k) P(end >= k): q/2 at first - 1 and at
    last + 1, 1 - q/2 at first and at last (both for a one-frame run), 1
    between. Runs are a clear frame apart or more, so only the frame
    between two runs one frame apart can be covered by two."""
    if not 0.0 <= q <= 1.0:
        raise ValueError(f"the labeller's miss rate per end must lie in [0, 1], got {q}")
    t = np.asarray(truth, bool)
    n, half = t.size, q / 2
    runs = np.array(encounters(t), int).reshape(-1, 2)
    firsts, lasts = runs[:, 0], runs[:, 1]
    p = t.astype(float)
    np.multiply.at(p, firsts, 1.0 - half)
    np.multiply.at(p, lasts, 1.0 - half)
    early = np.zeros(n)  # a clear frame just before a run: its start comes early
    late = np.zeros(n)   # just after one: its end comes late
    early[firsts[firsts > 0] - 1] = half
    late[lasts[lasts < n - 1] + 1] = half
    clear = ~t
    p[clear] = 1.0 - (1.0 - early[clear]) * (1.0 - late[clear])
    return p


def expected_confusion(truth, predicted, q: float) -> tuple[float, float, float, float]:
    """Expected (TP, FN, FP, TN) against the labeller's labels at miss rate
    ``q``, for the detector's verdicts ``predicted`` (module doc)."""
    p = hand_label_probability(truth, q)
    d = np.asarray(predicted, bool).astype(float)
    return float(p @ d), float(p @ (1 - d)), float((1 - p) @ d), float((1 - p) @ (1 - d))


def whole_frames(expected) -> Confusion:
    """Expected (TP, FN, FP, TN) rounded to whole frames, for tables."""
    tp, fn, fp, tn = (int(round(x)) for x in expected)
    return Confusion(tp=tp, fp=fp, fn=fn, tn=tn)


def rounded_confusion(truth, predicted, q: float) -> Confusion:
    """:func:`expected_confusion` rounded to whole frames, for tables."""
    return whole_frames(expected_confusion(truth, predicted, q))


def log_likelihood(field: Confusion, truth, predicted, q: float) -> float:
    """log L of ``field``'s counts (the paper's) for a condition whose
    frames, in time order, have geometric labels ``truth`` and detector
    verdicts ``predicted``, labelled at miss rate ``q``: the posterior
    predictive law of :mod:`slsim.scoring.likelihood`, with the expected
    counts in place of the simulated ones."""
    tp, fn, fp, tn = expected_confusion(truth, predicted, q)
    return simulated_log_likelihood(field, Confusion(tp=tp, tn=tn, fp=fp, fn=fn))  # counts need not be whole


def fit_miss_rate(conditions: dict, field: dict, grid=np.linspace(0.0, 1.0, 41), level: float = 0.95):
    """The labeller's miss rate per end fitted jointly to ``field``'s
    counts (name -> :class:`Confusion`) over ``conditions`` (name ->
    (truth, predicted) in time order): a
    :class:`~slsim.scoring.likelihood.ProfileFit` over ``grid``."""
    ll = [sum(log_likelihood(field[name], *conditions[name], q) for name in conditions) for q in grid]
    return profile_fit(grid, ll, level)


@dataclass(frozen=True)
class HandLabeller:
    """The labeller of the module doc: each end of each encounter one frame
    early or late with probability ``miss_rate_per_end / 2`` each, and a
    frame an obstacle frame only where a dot lands ``min_contact_m`` or
    more up the obstacle. The defaults are slsim's exact label."""

    miss_rate_per_end: float = 0.0
    min_contact_m: float = 0.0

    def __post_init__(self):
        if not 0.0 <= self.miss_rate_per_end <= 1.0:
            raise ValueError(f"the labeller's miss rate per end must lie in [0, 1], got {self.miss_rate_per_end}")
        if not (math.isfinite(self.min_contact_m) and self.min_contact_m >= 0):
            raise ValueError(f"the labeller's contact height must be a finite length >= 0 m, got {self.min_contact_m}")

    def truth(self, hazard, contact_m) -> np.ndarray:
        """The frames this labeller would mark with its ends right: the
        geometric ``hazard`` label where a dot lands ``min_contact_m`` up
        the obstacle (``contact_m``: each frame's ``obstacle_contact_m``,
        NaN where the record has none)."""
        hazard = np.asarray(hazard, bool)
        if self.min_contact_m == 0.0:
            return hazard.copy()
        contact = np.asarray(contact_m, float)
        if np.any(hazard & np.isnan(contact)):
            raise ValueError("obstacle frames without hazard.obstacle_contact_m (a set made before it was "
                             "recorded): make the set again to label it with a contact height")
        return hazard & (np.nan_to_num(contact, nan=-np.inf) >= self.min_contact_m)

    def expected_confusion(self, hazard, contact_m, predicted) -> tuple[float, float, float, float]:
        """Expected (TP, FN, FP, TN) of the detector's verdicts ``predicted``
        against this labeller's labels (frames in time order)."""
        return expected_confusion(self.truth(hazard, contact_m), predicted, self.miss_rate_per_end)

    def counts(self, hazard, contact_m, predicted) -> tuple[dict, Confusion]:
        """:meth:`expected_confusion` as a dict, and rounded to whole frames."""
        expected = self.expected_confusion(hazard, contact_m, predicted)
        return dict(zip(("tp", "fn", "fp", "tn"), expected)), whole_frames(expected)

    def to_dict(self) -> dict:
        return {"miss_rate_per_end": self.miss_rate_per_end, "min_contact_m": self.min_contact_m}

    @classmethod
    def of_scene(cls, scene) -> HandLabeller | None:
        """The scene's model of the paper's hand labels (``hazard.hand_label``),
        or None where it has none (the exact label)."""
        h = scene.hazard.hand_label if scene.hazard is not None else None
        return None if h is None else cls(h.miss_rate_per_end, h.min_contact_m)


def frame_contacts(records) -> tuple[np.ndarray, np.ndarray]:
    """(geometric label, ``obstacle_contact_m`` with NaN where absent) of a
    set's frame records, in the records' order."""
    hazard = np.array([bool(r["hazard"]["hazard"]) for r in records], bool)
    contact = np.array([np.nan if r["hazard"].get("obstacle_contact_m") is None
                        else float(r["hazard"]["obstacle_contact_m"]) for r in records], float)
    return hazard, contact


@dataclass(frozen=True)
class LabellerFit:
    """The labeller fitted jointly: the best pair on the grid and each
    parameter's profile (the other maximised at each of its values)."""

    best: HandLabeller
    miss_rate_per_end: ProfileFit
    min_contact_m: ProfileFit

    def to_dict(self) -> dict:
        return {"best": self.best.to_dict(), "miss_rate_per_end": self.miss_rate_per_end.to_dict(),
                "min_contact_m": self.min_contact_m.to_dict()}


#: The contact height's prior [m]: from the rock's foot (0: the geometric
#: label) to 6 cm, where a dot has moved 9 px along the row at 1.2 m
#: (Eq. 8: 6.5 mm per pixel with b = 26 cm, f = 3.5 mm, 4.65 um pixels,
#: theta = 28 deg), half the dots' 20 px spacing: a shift no eye misses.
#: Its low end holds the rock's bedding in the 6-13 mm pea gravel, where
#: the dot is on the rock and looks to be on the ground.
CONTACT_PRIOR_M = (0.0, 0.06)
#: The fit's default grids: the miss rate per end over the scenes' prior
#: (0-0.4), and the contact height [m] over :data:`CONTACT_PRIOR_M`.
MISS_RATE_GRID = np.round(np.linspace(0.0, 0.4, 81), 6)
CONTACT_GRID_M = np.round(np.linspace(*CONTACT_PRIOR_M, 31), 6)


def fit_hand_labeller(conditions: dict, field: dict, miss_rates=MISS_RATE_GRID, contacts_m=CONTACT_GRID_M,
                      level: float = 0.95) -> LabellerFit:
    """The labeller fitted jointly to ``field``'s counts (name ->
    :class:`Confusion`) over ``conditions`` (name -> (hazard, contact_m,
    predicted), frames in time order)."""
    q, h = np.asarray(miss_rates, float), np.asarray(contacts_m, float)
    table = np.zeros((h.size, q.size))
    for i, contact in enumerate(h):
        truths = {n: (HandLabeller(0.0, float(contact)).truth(hz, c), d) for n, (hz, c, d) in conditions.items()}
        for j, rate in enumerate(q):
            table[i, j] = sum(log_likelihood(field[n], t, d, float(rate)) for n, (t, d) in truths.items())
    i, j = np.unravel_index(int(np.argmax(table)), table.shape)
    return LabellerFit(HandLabeller(float(q[j]), float(h[i])), profile_fit(q, table.max(axis=0), level),
                       profile_fit(h, table.max(axis=1), level))
