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
"""

from __future__ import annotations

import itertools

import numpy as np

from slsim.scoring.confusion import Confusion

#: The offsets of one end of an encounter's label [frames], with their
#: probabilities as functions of q.
END_OFFSETS = (-1, 0, 1)


def encounters(truth) -> list[tuple[int, int]]:
    """(first, last) frame of every run of obstacle frames, inclusive."""
    t = np.asarray(truth, bool).astype(int)
    edges = np.diff(np.concatenate([[0], t, [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1))


def _end_weights(q: float) -> tuple[float, float, float]:
    return q / 2, 1.0 - q, q / 2


def hand_label_probability(truth, q: float) -> np.ndarray:
    """P_i: the probability that the labeller marks frame i an obstacle
    frame (module doc)."""
    if not 0.0 <= q <= 1.0:
        raise ValueError(f"the labeller's miss rate per end must lie in [0, 1], got {q}")
    n = len(truth)
    clear = np.ones(n)  # prod (1 - P(covers i))
    weights = _end_weights(q)
    for first, last in encounters(truth):
        covers = np.zeros(n)
        for (ds, ws), (de, we) in itertools.product(zip(END_OFFSETS, weights), repeat=2):
            a, b = max(first + ds, 0), min(last + de, n - 1)
            if a <= b and ws * we > 0:
                covers[a:b + 1] += ws * we
        clear *= 1.0 - covers
    return 1.0 - clear


def expected_confusion(truth, predicted, q: float) -> tuple[float, float, float, float]:
    """Expected (TP, FN, FP, TN) against the labeller's labels at miss rate
    ``q``, for the detector's verdicts ``predicted`` (module doc)."""
    p = hand_label_probability(truth, q)
    d = np.asarray(predicted, bool).astype(float)
    return float(p @ d), float(p @ (1 - d)), float((1 - p) @ d), float((1 - p) @ (1 - d))


def rounded_confusion(truth, predicted, q: float) -> Confusion:
    """:func:`expected_confusion` rounded to whole frames, for tables."""
    tp, fn, fp, tn = (int(round(x)) for x in expected_confusion(truth, predicted, q))
    return Confusion(tp=tp, fp=fp, fn=fn, tn=tn)


def log_likelihood(field: Confusion, truth, predicted, q: float) -> float:
    """log L of ``field``'s counts (the paper's) for a condition whose
    frames, in time order, have geometric labels ``truth`` and detector
    verdicts ``predicted``, labelled at miss rate ``q``: the posterior
    predictive law of :mod:`slsim.scoring.likelihood`, with the expected
    counts in place of the simulated ones."""
    from slsim.scoring.likelihood import simulated_log_likelihood

    tp, fn, fp, tn = expected_confusion(truth, predicted, q)
    return simulated_log_likelihood(field, Confusion(tp=tp, tn=tn, fp=fp, fn=fn))  # counts need not be whole


def fit_miss_rate(conditions: dict, field: dict, grid=np.linspace(0.0, 1.0, 41), level: float = 0.95):
    """The labeller's miss rate per end fitted jointly to ``field``'s
    counts (name -> :class:`Confusion`) over ``conditions`` (name ->
    (truth, predicted) in time order): a
    :class:`~slsim.scoring.likelihood.ProfileFit` over ``grid``."""
    from slsim.scoring.likelihood import profile_fit

    ll = [sum(log_likelihood(field[name], *conditions[name], q) for name in conditions) for q in grid]
    return profile_fit(grid, ll, level)
