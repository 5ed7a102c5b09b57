"""Agreement of Fig. 13 count tables (slsim.scoring.agreement) against
hand-worked statistics: Fisher's exact test from the hypergeometric law
typed out here, and F1's bootstrap spread against the delta method."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slsim.scoring.agreement import Agreement, f1_interval, f1_p_value, fig13_document, fisher_p_value
from slsim.scoring.confusion import PAPER_FIG13, Confusion


def _hypergeometric_two_sided(a: int, b: int, c: int, d: int) -> float:
    """Fisher's two-sided p of [[a, b], [c, d]], summed by hand: every table
    with the same margins no more probable than the observed one."""
    row, col, n = a + b, a + c, a + b + c + d

    def prob(x):
        return math.comb(col, x) * math.comb(n - col, row - x) / math.comb(n, row)

    observed = prob(a)
    return sum(prob(x) for x in range(max(0, row + col - n), min(row, col) + 1) if prob(x) <= observed * (1 + 1e-7))


def test_fisher_matches_the_lady_tasting_tea():
    """Fisher (1935): 3 of 4 cups right on each side, [[3, 1], [1, 3]]:
    p = (1 + 16 + 16 + 1) / 70 = 34/70 two-sided."""
    assert fisher_p_value(3, 4, 1, 4) == pytest.approx(34 / 70, rel=1e-9)


@pytest.mark.parametrize("k_a,n_a,k_b,n_b", [(139, 147, 117, 119), (20, 482, 15, 410), (19, 1100, 60, 1000),
                                             (8, 10, 1, 6), (0, 30, 5, 30)])
def test_fisher_matches_the_hypergeometric_sum(k_a, n_a, k_b, n_b):
    assert fisher_p_value(k_a, n_a, k_b, n_b) == pytest.approx(
        _hypergeometric_two_sided(k_a, n_a - k_a, k_b, n_b - k_b), rel=1e-6)


def test_the_papers_own_table_agrees_with_itself_and_a_tripled_false_alarm_rate_does_not():
    paper = PAPER_FIG13["bumper_day_1p2m"]
    same = Agreement(paper, paper).to_dict()
    assert same["obstacle_accuracy"]["p_value"] == pytest.approx(1.0)
    assert same["false_alarm_rate"]["agrees"] and same["f1"]["agrees"]
    worse = Agreement(Confusion(tp=139, tn=422, fp=60, fn=8), paper).to_dict()
    assert worse["false_alarm_rate"]["p_value"] < 1e-5 and not worse["false_alarm_rate"]["agrees"]
    assert worse["obstacle_accuracy"]["agrees"]  # same TP/FN
    assert worse["false_alarm_rate"]["slsim"] == {"count": 60, "of": 482, "rate": 60 / 482}
    assert not worse["f1"]["agrees"] and worse["f1"]["p_value"] < 0.01


def test_f1_interval_has_the_delta_methods_width():
    """Multinomial frames: Var F1 from the gradient of F = 2a / (2a + b + c)
    (a = TP, b = FP, c = FN counts) and the multinomial covariance
    n (diag p - p p^T), worked out here; the 95 % bootstrap interval is
    2 x 1.96 sigma wide to the bootstrap's own noise (10 %)."""
    c = PAPER_FIG13["bumper_night_1p2m"]
    n = c.total
    a, b, cc = c.tp, c.fp, c.fn
    den = 2 * a + b + cc
    grad = np.array([2 * (b + cc) / den**2, -2 * a / den**2, -2 * a / den**2])
    p = np.array([a, b, cc]) / n
    cov = n * (np.diag(p) - np.outer(p, p))
    sigma = math.sqrt(grad @ cov @ grad)
    lo, hi = f1_interval(c)
    assert lo < c.f1 < hi
    assert hi - lo == pytest.approx(2 * 1.959964 * sigma, rel=0.10)


def test_f1_p_value_is_uniform_ish_for_equal_tables_and_small_for_distant_ones():
    """Two draws of one detector: p large; F1 0.96 against 0.80 on 1,500
    frames: p tiny."""
    c = PAPER_FIG13["bumper_night_1p2m"]
    assert f1_p_value(c, c) > 0.5
    assert f1_p_value(c, Confusion(tp=380, tn=1000, fp=100, fn=64)) < 1e-3


def test_fig13_document_carries_the_entries_and_the_fitted_flag():
    scores = {"detector": "d", "conditions": {"bumper_day_1p2m": {"f1": 0.5, "verdicts": {}},
                                              "other": {"f1": 0.7, "verdicts": {}}}}
    paper = PAPER_FIG13["bumper_day_1p2m"]
    doc = fig13_document(scores, {"bumper_day_1p2m": Agreement(paper, paper)}, {"bumper_day_1p2m": True})
    entry = doc["conditions"]["bumper_day_1p2m"]
    assert set(entry["f1"]) == {"slsim", "paper", "p_value", "agrees"} and entry["fitted"] is True
    assert doc["conditions"]["other"] == {"f1": 0.7, "verdicts": {}, "fitted": False}
    from slsim.scoring.harness import check_scores, regressions

    check_scores(doc)  # usable as a --baseline
    assert regressions(doc, doc) == []
