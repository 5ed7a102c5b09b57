"""The labeller with uncertain ends (slsim.scoring.labelling), against
counts worked out by hand and against a labeller simulated frame by frame."""

import numpy as np
import pytest

from slsim.scoring.confusion import Confusion
from slsim.scoring.labelling import (HandLabeller, encounters, expected_confusion, fit_hand_labeller, fit_miss_rate,
                                     frame_contacts, hand_label_probability,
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


def _records(hazard, contact):
    return [{"hazard": {"hazard": bool(h), "obstacle_contact_m": None if c is None else float(c)}}
            for h, c in zip(hazard, contact)]


def test_a_contact_height_keeps_the_frames_whose_dots_climb_the_rock():
    """Five frames by hand: clear, a dot 4 mm up the rock's foot, 3 cm up,
    12 cm up, clear. At 0 the label is the geometric one; at 1 cm the foot
    frame goes; at 5 cm only the 12 cm frame is left; the rate's ends move
    on the runs that are left."""
    hazard, contact = frame_contacts(_records([0, 1, 1, 1, 0], [None, 0.004, 0.03, 0.12, None]))
    assert np.isnan(contact[0]) and contact[1] == 0.004
    assert HandLabeller().truth(hazard, contact).tolist() == [False, True, True, True, False]
    assert HandLabeller(0.0, 0.01).truth(hazard, contact).tolist() == [False, False, True, True, False]
    assert HandLabeller(0.0, 0.05).truth(hazard, contact).tolist() == [False, False, False, True, False]
    # One run of one frame (frame 3) at 5 cm: with q, E[TP] = (1 - q/2)^2 for a detector firing there only.
    predicted = np.array([False, False, False, True, False])
    q = 0.2
    tp, fn, fp, tn = HandLabeller(q, 0.05).expected_confusion(hazard, contact, predicted)
    assert tp == pytest.approx((1 - q / 2) ** 2) and fn == pytest.approx(q)  # q/2 each side, early or late
    assert tp + fp == pytest.approx(1.0) and tp + fn + fp + tn == pytest.approx(5.0)


def test_a_contact_height_needs_the_records_contact_and_a_sane_value():
    hazard, contact = frame_contacts(_records([0, 1], [None, None]))  # a set made before the field
    assert HandLabeller().truth(hazard, contact).tolist() == [False, True]
    with pytest.raises(ValueError, match="obstacle_contact_m"):
        HandLabeller(0.0, 0.02).truth(hazard, contact)
    for bad in (-0.01, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="contact height"):
            HandLabeller(0.0, bad)
    with pytest.raises(ValueError, match="miss rate"):
        HandLabeller(-0.1, 0.0)


def _simulated_labeller(hazard, contact, q, h, rng):
    """One labeller drawn frame by frame, written apart from the module:
    the runs of frames whose contact reaches h, each end moved by -1, 0
    or +1 with probabilities q/2, 1 - q, q/2."""
    keep = [bool(z) and c >= h for z, c in zip(hazard, contact)]
    hand = np.zeros(len(keep), bool)
    i = 0
    while i < len(keep):
        if not keep[i]:
            i += 1
            continue
        j = i
        while j + 1 < len(keep) and keep[j + 1]:
            j += 1
        da, db = rng.choice([-1, 0, 1], p=[q / 2, 1 - q, q / 2], size=2)
        lo, hi = max(i + da, 0), min(j + db, len(keep) - 1)
        if lo <= hi:
            hand[lo:hi + 1] = True
        i = j + 1
    return hand


def test_the_joint_fit_recovers_the_labeller_it_was_given():
    """Two synthetic conditions of 3,000 frames: encounters of 3-7 frames
    that climb a rock (the ends' dots 0-4 cm up its foot, the middle 8-20
    cm), a detector that fires where a dot stands 5 cm or more up (Eq. 8's
    limit, about 8 px) and on 1 % of the rest. Their 'paper' counts come
    from one labeller at q = 0.1, h = 2.5 cm, drawn frame by frame; the
    joint fit's intervals hold both, and leave out the exact label (q = 0,
    h = 0) and the grids' far ends."""
    rng = np.random.default_rng(21)
    conditions, field = {}, {}
    for name in ("night", "day"):
        hazard, contact = [], []
        while len(hazard) < 3000:
            gap, run = rng.integers(3, 12), rng.integers(3, 8)
            hazard += [False] * gap + [True] * run
            ends = rng.uniform(0.0, 0.04, 2)
            middle = rng.uniform(0.08, 0.2, run - 2)
            contact += [np.nan] * gap + [ends[0], *middle, ends[1]]
        hazard, contact = np.array(hazard), np.array(contact)
        predicted = (np.nan_to_num(contact) >= 0.05) | (rng.random(hazard.size) < 0.01)
        hand = _simulated_labeller(hazard, contact, 0.1, 0.025, rng)
        conditions[name] = (hazard, contact, predicted)
        field[name] = Confusion(tp=int(np.sum(hand & predicted)), fn=int(np.sum(hand & ~predicted)),
                                fp=int(np.sum(~hand & predicted)), tn=int(np.sum(~hand & ~predicted)))
    fit = fit_hand_labeller(conditions, field)
    q, h = fit.miss_rate_per_end, fit.min_contact_m
    assert q.low is not None and q.high is not None and q.low < 0.1 < q.high and q.low > 0.0
    assert h.low is not None and h.high is not None and h.low < 0.025 < h.high and h.low > 0.0
    assert h.high < 0.045 and q.high < 0.3
    assert fit.best.miss_rate_per_end == pytest.approx(0.1, abs=0.05)
    assert fit.best.min_contact_m == pytest.approx(0.025, abs=0.01)
