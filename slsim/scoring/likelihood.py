"""How likely the field's Fig. 13 counts are under a simulated condition,
and the interval of a fitted value (README, "Field validation").

The paper's obstacle frames are detected with probability a (obstacle
accuracy) and its clear frames alarm with probability f (false-alarm
rate). Given those rates, its counts are binomial:

    log L = log Binom(TP | TP + FN, a) + log Binom(FP | FP + TN, f),

summed over the conditions fitted jointly. A simulation does not give a
and f, only counts of its own frames, k of n: a few hundred frames leave
a false-alarm rate of a few per cent uncertain by half its value. So the
simulated rate is not plugged in; the paper's count is scored by its
posterior predictive law, the binomial averaged over the rate's posterior
Beta(k + 1/2, n - k + 1/2) (Jeffreys' prior): the beta-binomial

    P(K | N; k, n) = C(N, K) B(K + k + 1/2, N - K + n - k + 1/2) / B(k + 1/2, n - k + 1/2).

It never makes the paper's counts impossible (a simulation with no false
alarm still allows some), and as n grows it becomes the binomial at
k / n. A value's interval is where the profile 2 (log L_max - log L)
stays below the chi-square quantile of one degree of freedom (3.84 at
95 %), read off a grid by linear interpolation; where the profile has
more than one peak the interval is the hull of every stretch under the
cut, so a second mode is never left out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

from slsim.scoring.confusion import Confusion


def smoothed_rate(k: int, n: int) -> float:
    """(k + 1/2) / (n + 1): a simulated rate that is never exactly 0 or 1."""
    return (k + 0.5) / (n + 1.0)


def log_likelihood(field: Confusion, obstacle_accuracy: float, false_alarm_rate: float) -> float:
    """log L of ``field``'s counts at the given rates (module doc)."""
    return float(stats.binom.logpmf(field.tp, field.tp + field.fn, obstacle_accuracy)
                 + stats.binom.logpmf(field.fp, field.fp + field.tn, false_alarm_rate))


def predictive_log_pmf(k_field: int, n_field: int, k_sim: int, n_sim: int) -> float:
    """log P(k_field of n_field) under the posterior predictive law of a
    simulated k_sim of n_sim (module doc: the beta-binomial, scipy's)."""
    return float(stats.betabinom.logpmf(k_field, n_field, k_sim + 0.5, n_sim - k_sim + 0.5))


def simulated_log_likelihood(field: Confusion, simulated: Confusion) -> float:
    """log L of ``field``'s counts given a simulated condition's counts
    (module doc): obstacle accuracy and false alarms, each beta-binomial."""
    return (predictive_log_pmf(field.tp, field.tp + field.fn, simulated.tp, simulated.tp + simulated.fn)
            + predictive_log_pmf(field.fp, field.fp + field.tn, simulated.fp, simulated.fp + simulated.tn))


@dataclass(frozen=True)
class ProfileFit:
    """A one-parameter fit over a grid: the best value, the interval's
    ends (None where the interval runs off the grid) and the profile."""

    values: tuple[float, ...]
    log_likelihood: tuple[float, ...]
    best: float
    low: float | None
    high: float | None
    level: float

    def to_dict(self) -> dict:
        return {"best": self.best, "interval": [self.low, self.high], "level": self.level,
                "grid": [{"value": v, "log_likelihood": ll} for v, ll in zip(self.values, self.log_likelihood)]}


def profile_fit(values, log_likelihood, level: float = 0.95) -> ProfileFit:
    """The maximum of a log-likelihood tabulated on ``values`` (ascending)
    and its profile-likelihood interval at ``level`` (module doc)."""
    x, ll = np.asarray(values, float), np.asarray(log_likelihood, float)
    if x.ndim != 1 or x.size < 2 or x.shape != ll.shape or np.any(np.diff(x) <= 0):
        raise ValueError("profile_fit: values must ascend, with one log-likelihood each (at least two)")
    k = int(np.nanargmax(ll))
    cut = float(stats.chi2.ppf(level, 1)) / 2.0
    drop = ll[k] - ll  # >= 0

    def crossing(start: int, indices) -> float | None:
        prev = start
        for i in indices:
            if drop[i] > cut:
                t = (cut - drop[prev]) / (drop[i] - drop[prev])
                return float(x[prev] + t * (x[i] - x[prev]))
            prev = i
        return None

    under = np.flatnonzero(drop <= cut)
    first, last = int(under[0]), int(under[-1])  # the hull of every stretch under the cut
    return ProfileFit(tuple(x.tolist()), tuple(ll.tolist()), float(x[k]), crossing(first, range(first - 1, -1, -1)),
                      crossing(last, range(last + 1, x.size)), level)


def interval_text(fit: ProfileFit, unit: str = "") -> str:
    """``best [low, high] unit`` with open ends marked as beyond the grid."""
    lo = "<" + f"{fit.values[0]:.4g}" if fit.low is None else f"{fit.low:.4g}"
    hi = ">" + f"{fit.values[-1]:.4g}" if fit.high is None else f"{fit.high:.4g}"
    return f"{fit.best:.4g} [{lo}, {hi}]{(' ' + unit) if unit else ''} ({100 * fit.level:g} %)"
