"""The field fit's statistics (slsim.scoring.likelihood) against
hand-worked values: the binomial law typed out, and a Gaussian profile
whose 95 % interval is mu +- 1.96 sigma."""

import math

import numpy as np
import pytest

from slsim.scoring.confusion import PAPER_FIG13, Confusion
from slsim.scoring.likelihood import log_likelihood, profile_fit, simulated_log_likelihood, smoothed_rate


def _log_binom(k, n, p):
    return math.log(math.comb(n, k)) + k * math.log(p) + (n - k) * math.log(1 - p)


def test_the_log_likelihood_is_two_binomials_typed_out():
    field = PAPER_FIG13["bumper_day_1p2m"]  # 139 of 147 detected, 20 of 482 false alarms
    assert log_likelihood(field, 0.9, 0.05) == pytest.approx(_log_binom(139, 147, 0.9) + _log_binom(20, 482, 0.05),
                                                             rel=1e-10)


def _log_beta(a, b):
    return math.lgamma(a) + math.lgamma(b) - math.lgamma(a + b)


def _log_beta_binom(k, n, k_sim, n_sim):
    """C(n, k) B(k + k_sim + 1/2, n - k + n_sim - k_sim + 1/2) / B(k_sim + 1/2, n_sim - k_sim + 1/2)."""
    a, b = k_sim + 0.5, n_sim - k_sim + 0.5
    return math.log(math.comb(n, k)) + _log_beta(k + a, n - k + b) - _log_beta(a, b)


def test_a_simulation_that_never_alarms_still_allows_the_papers_false_alarms():
    """The posterior predictive law of the simulated counts, typed out with
    gamma functions: finite for 0 of 200 simulated false alarms."""
    assert smoothed_rate(0, 200) == pytest.approx(0.5 / 201)
    field = PAPER_FIG13["bumper_night_1p2m"]
    ll = simulated_log_likelihood(field, Confusion(tp=100, tn=200, fp=0, fn=3))
    assert math.isfinite(ll)
    assert ll == pytest.approx(_log_beta_binom(431, 444, 100, 103) + _log_beta_binom(19, 1100, 0, 200), rel=1e-10)


def test_the_predictive_law_widens_with_few_simulated_frames_and_becomes_the_binomial():
    """4 of 100 simulated against the paper's 20 of 482: the predictive law
    is broader than the binomial at 4.5 / 101 (a lower peak), and at
    400,000 of 10 million simulated frames it is that binomial to 1e-4."""
    from slsim.scoring.likelihood import predictive_log_pmf

    few = [predictive_log_pmf(k, 482, 4, 100) for k in range(483)]
    plug = [_log_binom(k, 482, 4.5 / 101) for k in range(483)]
    assert sum(math.exp(v) for v in few) == pytest.approx(1.0, abs=1e-9)
    assert max(few) < max(plug) - 0.3
    assert predictive_log_pmf(20, 482, 400_000, 10_000_000) == pytest.approx(_log_binom(20, 482, 0.04), abs=1e-4)


def test_the_profile_interval_of_a_gaussian_is_mu_plus_minus_1_96_sigma():
    mu, sigma = 0.082, 0.011
    x = np.linspace(0.02, 0.2, 181)
    fit = profile_fit(x, -0.5 * ((x - mu) / sigma) ** 2)
    assert fit.best == pytest.approx(mu, abs=1e-3 / 2)
    assert fit.low == pytest.approx(mu - 1.959964 * sigma, abs=2e-4)
    assert fit.high == pytest.approx(mu + 1.959964 * sigma, abs=2e-4)
    edge = profile_fit(x, -0.5 * ((x - 0.195) / sigma) ** 2)
    assert edge.high is None and edge.low == pytest.approx(0.195 - 1.959964 * sigma, abs=2e-4)
    with pytest.raises(ValueError):
        profile_fit([0.1, 0.05], [0.0, 1.0])


def test_a_second_peak_under_the_cut_stays_inside_the_interval():
    """Peaks at 2 (log L 0) and 5 (-1): the cut at -1.92 keeps both, so the
    interval is their hull, interpolated on the outer flanks, with the
    valley at 3.5 (-4) inside it."""
    x = [0, 1, 2, 3, 3.5, 4, 5, 6, 7]
    ll = [-9, -3, 0, -3, -4, -3, -1, -4, -9]
    fit = profile_fit(x, ll)
    assert fit.best == 2
    assert fit.low == pytest.approx(1 + (3 - 1.920729) / 3, rel=1e-5)  # between x = 1 (-3) and 2 (0)
    assert fit.high == pytest.approx(5 + (1.920729 - 1) / 3, rel=1e-5)  # between x = 5 (-1) and 6 (-4)
