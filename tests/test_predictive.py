"""The held-out condition's predictive laws (slsim.scoring.predictive),
against arithmetic typed into the tests and an exact coverage sum."""

import math

import numpy as np
import pytest
from scipy import stats

from slsim.scoring import predictive
from slsim.scoring.confusion import Confusion


def test_the_weights_are_the_normalised_likelihoods():
    w = predictive.cell_weights([-3.0, -3.0 + math.log(3.0), float("nan")])
    assert w.tolist() == pytest.approx([0.25, 0.75, 0.0])
    with pytest.raises(ValueError, match="finite"):
        predictive.cell_weights([float("nan")])


def test_the_mixture_mean_is_the_weighted_jeffreys_rate():
    """Each cell's beta-binomial has mean N (k + 1/2) / (n + 1); the
    mixture's is their weighted sum: 0.3 x 50 x 5.5 / 21 + 0.7 x 50 x 30.5 / 41."""
    pmf = predictive.mixture_pmf(50, [(5, 20), (30, 40)], [0.3, 0.7])
    assert pmf.sum() == pytest.approx(1.0)
    mean = float(np.dot(np.arange(51), pmf))
    assert mean == pytest.approx(0.3 * 50 * 5.5 / 21 + 0.7 * 50 * 30.5 / 41, rel=1e-9)
    # a cell with no weight does not count; no trial leaves Jeffreys' prior (mean N / 2)
    assert np.dot(np.arange(11), predictive.mixture_pmf(10, [(0, 0), (9, 9)], [1.0, 0.0])) == pytest.approx(5.0)
    with pytest.raises(ValueError):
        predictive.mixture_pmf(10, [(11, 10)], [1.0])


def test_tails_and_the_central_interval_of_a_typed_law():
    pmf = np.array([0.1, 0.2, 0.4, 0.2, 0.1])
    # k = 0: 2 x P(K <= 0); k = 1: 2 x P(K <= 1) = 0.6; k = 2: both tails 0.7, capped at 1
    assert [predictive.tail_p_value(pmf, k) for k in range(5)] == pytest.approx([0.2, 0.6, 1.0, 0.6, 0.2])
    # 60 % central: each tail at most 0.2 -> K in [1, 3]
    assert predictive.central_interval(pmf, 0.6) == (1, 3)
    assert predictive.central_interval(pmf, 0.99) == (0, 4)
    # a tail that holds exactly its share is left out: 50 % of four equal counts is K in [1, 2]
    assert predictive.central_interval(np.full(4, 0.25), 0.5) == (1, 2)


def test_the_predictive_law_covers_counts_drawn_at_its_rate():
    """The exact coverage: with a simulation of 10^5 frames at 4 %, the
    paper's count of 410 clear frames is binomial at 4 %, and the mass of
    the counts called inside (p >= 0.05) is at least 95 % -- a discrete law
    covers a little more -- but not 99 %."""
    n = 410
    pmf = predictive.mixture_pmf(n, [(4000, 100000)], [1.0])
    inside = np.array([predictive.tail_p_value(pmf, k) >= predictive.ALPHA for k in range(n + 1)])
    coverage = float(stats.binom.pmf(np.arange(n + 1), n, 0.04)[inside].sum())
    assert 0.95 <= coverage < 0.99


def test_the_f1_law_centres_on_the_f1_of_its_expected_counts():
    """One cell of 10^5 frames at obstacle accuracy 0.9 and false alarms
    5 %, on the paper's 100 obstacle and 400 clear frames: expected
    TP 90, FP 20, FN 10, F1 = 180 / 210."""
    cell = Confusion(tp=90000, fn=10000, fp=5000, tn=95000)
    f = predictive.f1_draws([cell], [1.0], 100, 400, draws=20000, seed=3)
    assert np.mean(f) == pytest.approx(180 / 210, abs=0.004)
    # the spread is the binomial one: about 0.03 (the delta method on TP and FP)
    assert 0.02 < np.std(f) < 0.04


def test_a_paper_far_from_the_prediction_lies_outside_and_one_at_it_inside():
    cells = (Confusion(tp=280, fn=20, fp=30, tn=670), Confusion(tp=290, fn=10, fp=10, tn=690))
    near = predictive.PredictiveCheck(Confusion(tp=110, fn=6, fp=12, tn=398), cells, (0.5, 0.5)).to_dict()
    far = predictive.PredictiveCheck(Confusion(tp=90, fn=26, fp=80, tn=330), cells, (0.5, 0.5)).to_dict()
    for key in ("obstacle_accuracy", "false_alarm_rate", "f1"):
        assert near[key]["inside"] and not far[key]["inside"], key
    lo, hi = near["false_alarm_rate"]["predicted"]["interval_count"]
    assert lo <= 12 <= hi
    assert predictive.effective_cells((0.5, 0.5)) == pytest.approx(2.0)
