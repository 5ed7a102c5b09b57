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


def test_a_simulation_that_never_alarms_still_allows_the_papers_false_alarms():
    """Jeffreys smoothing: 0 of 200 is a rate of 0.5 / 201, not 0."""
    assert smoothed_rate(0, 200) == pytest.approx(0.5 / 201)
    field = PAPER_FIG13["bumper_night_1p2m"]
    ll = simulated_log_likelihood(field, Confusion(tp=100, tn=200, fp=0, fn=3))
    assert math.isfinite(ll)
    assert ll == pytest.approx(_log_binom(431, 444, 100.5 / 104) + _log_binom(19, 1100, 0.5 / 201), rel=1e-10)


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
