"""The labeller with uncertain ends (slsim.scoring.labelling), against
counts worked out by hand and against a labeller simulated frame by frame."""

import numpy as np
import pytest

from slsim.scoring.confusion import Confusion
from slsim.scoring.labelling import (encounters, expected_confusion, fit_miss_rate, hand_label_probability,
                                     rounded_confusion)


def _sequence(runs, n):
    truth = np.zeros(n, bool)
    for a, b in runs:
        truth[a:b + 1] = True
    return truth


def test_one_encounter_by_hand():
    """A run of 3 obstacle frames among 20, a detector that is right on
    every frame. An early start (q/2) or a late end (q/2) labels one clear
    frame an obstacle: E[FN] = q; a late start or an early end labels one
    obstacle frame clear: E[FP] = q."""
    truth = _sequence([(8, 10)], 20)
    for q in (0.0, 0.3, 1.0):
        tp, fn, fp, tn = expected_confusion(truth, truth, q)
        assert (tp, fn, fp, tn) == pytest.approx((3 - q, q, q, 17 - q), abs=1e-12)
    assert encounters(truth) == [(8, 10)]


def test_a_one_frame_encounter_vanishes_when_either_end_moves_in():
    """Its frame is labelled only when the start stays or comes early and
    the end stays or comes late, (1 - q/2)^2; the frame before it whenever
    the start comes early, q/2 (the end may come early too: the label then
    moves one frame back whole)."""
    truth = _sequence([(5, 5)], 12)
    q = 0.6
    p = hand_label_probability(truth, q)
    assert p[5] == pytest.approx((1 - q / 2) ** 2, abs=1e-12)
    assert p[4] == pytest.approx(q / 2, abs=1e-12)
    assert p[3] == 0.0


def test_two_encounters_share_the_frame_between_them():
    truth = _sequence([(3, 5), (7, 9)], 14)
    q = 0.5
    assert hand_label_probability(truth, q)[6] == pytest.approx(1 - (1 - q / 2) ** 2, abs=1e-12)


def test_the_expectation_is_what_a_simulated_labeller_averages():
    """An independent implementation: draw each end's offset, label, count;
    4,000 labellers average to the expected counts within 4 standard errors."""
    rng = np.random.default_rng(3)
    truth = rng.random(200) < 0.3
    predicted = np.where(rng.random(200) < 0.9, truth, ~truth)
    q = 0.4
    runs = encounters(truth)
    counts = []
    for _ in range(4000):
        hand = np.zeros(truth.size, bool)
        for a, b in runs:
            da, db = rng.choice([-1, 0, 1], p=[q / 2, 1 - q, q / 2], size=2)
            lo, hi = max(a + da, 0), min(b + db, truth.size - 1)
            if lo <= hi:
                hand[lo:hi + 1] = True
        counts.append([np.sum(hand & predicted), np.sum(hand & ~predicted), np.sum(~hand & predicted),
                       np.sum(~hand & ~predicted)])
    counts = np.asarray(counts, float)
    mean, sem = counts.mean(axis=0), counts.std(axis=0) / np.sqrt(len(counts))
    assert np.all(np.abs(mean - expected_confusion(truth, predicted, q)) < 4 * sem + 1e-9)


def test_q_zero_is_the_geometric_label_and_bad_rates_are_refused():
    truth = _sequence([(2, 4), (9, 9)], 12)
    predicted = np.zeros(12, bool)
    predicted[[3, 4, 7]] = True
    assert rounded_confusion(truth, predicted, 0.0) == Confusion(tp=2, tn=7, fp=1, fn=2)
    with pytest.raises(ValueError, match="miss rate"):
        hand_label_probability(truth, 1.5)


def test_the_fit_finds_the_labellers_rate_it_was_given():
    """A 'paper' labelled at q = 0.4 by a perfect detector: its counts are
    the expected ones at 0.4 (rounded); the fit's interval holds 0.4 and
    leaves out 0 and 1."""
    rng = np.random.default_rng(8)
    truth = np.repeat(rng.random(400) < 0.3, 3)  # encounters of 3 frames and more
    conditions = {"a": (truth, truth)}
    field = {"a": rounded_confusion(truth, truth, 0.4)}
    fit = fit_miss_rate(conditions, field)
    assert fit.best == pytest.approx(0.4, abs=0.05)
    assert fit.low is not None and fit.high is not None and fit.low < 0.4 < fit.high
    assert fit.low > 0.1 and fit.high < 0.8
