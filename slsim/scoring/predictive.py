"""The held-out condition's prediction with the fit's uncertainty carried
into it: a posterior predictive check (README, "Field validation").

A fit leaves its unknowns uncertain, and a blind prediction made only at
the best values hides that. Here every cell c of the fit's grid (rendered
point x laser power) is weighted by its likelihood under the *fitted*
conditions' counts,

    w_c = exp(log L_c - max log L) / sum_c' exp(log L_c' - max log L),

a flat prior over the grid's cells (a log-spaced grid is a log-uniform
prior on that unknown). The held-out condition is simulated at each cell,
k_c of n_c obstacle frames detected and j_c of m_c clear frames alarmed.
The paper-sized count K of N is then predicted by the mixture of each
cell's posterior predictive law (the beta-binomial of
:mod:`slsim.scoring.likelihood`, Jeffreys' prior):

    P(K) = sum_c w_c BetaBinom(K; N, k_c + 1/2, n_c - k_c + 1/2).

The paper's count is placed on that law by its two-sided tail
probability, p = min(1, 2 min(P(K <= K_paper), P(K >= K_paper))): the
paper's count is *inside* the prediction when p >= 0.05. F1 is no count:
its predictive law is drawn (a cell by its weight, each rate from its Beta
posterior, TP and FP binomial on the paper's frame numbers, FN = N_obs -
TP) with a seeded generator, so a report is the same bytes each time.

The paper's frame numbers (how many obstacle and clear frames it scored)
are figures of the experiment's design, as in the fit; its detections and
false alarms enter only the comparison at the end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from slsim.scoring.agreement import F1_TOLERANCE
from slsim.scoring.confusion import Confusion

#: Central share of the predictive intervals.
LEVEL = 0.95
#: The tail probability below which the paper's figure lies outside.
ALPHA = 0.05
F1_DRAWS = 20000
F1_SEED = 20261225


def cell_weights(log_likelihood) -> np.ndarray:
    """Normalised exp(log L - max log L) over the cells (module doc); NaN cells weigh 0."""
    ll = np.asarray(log_likelihood, float).ravel()
    if ll.size == 0 or not np.any(np.isfinite(ll)):
        raise ValueError("cell_weights: no cell has a finite log-likelihood")
    w = np.where(np.isfinite(ll), np.exp(ll - np.nanmax(ll)), 0.0)
    return w / w.sum()


def mixture_pmf(n_field: int, simulated: list[tuple[int, int]], weights) -> np.ndarray:
    """P(K) for K = 0..n_field: the weighted mixture of each cell's
    beta-binomial given its simulated k of n (module doc)."""
    w = np.asarray(weights, float)
    if len(simulated) != w.size:
        raise ValueError(f"mixture_pmf: {len(simulated)} cells but {w.size} weights")
    k_field = np.arange(n_field + 1)
    pmf = np.zeros(n_field + 1)
    for (k, n), wc in zip(simulated, w):
        if not 0 <= k <= n:
            raise ValueError(f"mixture_pmf: {k} events of {n} trials")
        if wc > 0:
            pmf += wc * stats.betabinom.pmf(k_field, n_field, k + 0.5, n - k + 0.5)
    return pmf / pmf.sum()


def tail_p_value(pmf: np.ndarray, k: int) -> float:
    """Two-sided tail probability of the count ``k`` under ``pmf`` (module doc)."""
    cdf = np.cumsum(pmf)
    below = float(cdf[k])
    above = float(1.0 - (cdf[k - 1] if k > 0 else 0.0))
    return min(1.0, 2.0 * min(below, above))


def central_interval(pmf: np.ndarray, level: float = LEVEL) -> tuple[int, int]:
    """The counts holding the central ``level`` of ``pmf`` (each tail at most (1 - level) / 2)."""
    cdf = np.cumsum(pmf)
    tail = (1.0 - level) / 2.0
    return int(np.searchsorted(cdf, tail, side="right")), int(np.searchsorted(cdf, 1.0 - tail - 1e-12))


def f1_draws(cells: list[Confusion], weights, n_obstacles: int, n_clear: int, draws: int = F1_DRAWS,
             seed: int = F1_SEED) -> np.ndarray:
    """Draws of the paper-sized F1 under the predictive law (module doc)."""
    rng = np.random.default_rng(seed)
    pick = rng.choice(len(cells), size=draws, p=np.asarray(weights, float))
    tp_, fn_, fp_, tn_ = (np.array([getattr(c, f) for c in cells], float)[pick] for f in ("tp", "fn", "fp", "tn"))
    tp = rng.binomial(n_obstacles, rng.beta(tp_ + 0.5, fn_ + 0.5))
    fp = rng.binomial(n_clear, rng.beta(fp_ + 0.5, tn_ + 0.5))
    den = 2 * tp + fp + (n_obstacles - tp)
    return np.where(den > 0, 2 * tp / np.maximum(den, 1), np.nan)


@dataclass(frozen=True)
class PredictiveCheck:
    """The held-out condition's predictive laws beside the paper's counts."""

    paper: Confusion
    cells: tuple[Confusion, ...]
    weights: tuple[float, ...]

    def _count_figure(self, k_paper: int, n_paper: int, simulated: list[tuple[int, int]]) -> dict:
        pmf = mixture_pmf(n_paper, simulated, self.weights)
        lo, hi = central_interval(pmf)
        p = tail_p_value(pmf, k_paper)
        mean = float(np.dot(np.arange(n_paper + 1), pmf))
        return {"paper": {"count": k_paper, "of": n_paper, "rate": k_paper / n_paper},
                "predicted": {"mean_count": mean, "mean_rate": mean / n_paper, "interval_count": [lo, hi],
                              "interval_rate": [lo / n_paper, hi / n_paper], "level": LEVEL},
                "p_value": p, "inside": p >= ALPHA, "pmf": pmf.tolist()}

    def obstacle_accuracy(self) -> dict:
        return self._count_figure(self.paper.tp, self.paper.obstacles,
                                  [(c.tp, c.obstacles) for c in self.cells])

    def false_alarm_rate(self) -> dict:
        return self._count_figure(self.paper.fp, self.paper.clear, [(c.fp, c.clear) for c in self.cells])

    def f1(self) -> dict:
        f = f1_draws(list(self.cells), self.weights, self.paper.obstacles, self.paper.clear)
        f = f[np.isfinite(f)]
        lo, hi = np.quantile(f, [(1 - LEVEL) / 2, (1 + LEVEL) / 2])
        target = self.paper.f1
        p = float(min(1.0, 2 * min(np.mean(f <= target), np.mean(f >= target))))
        return {"paper": {"value": target},
                "predicted": {"median": float(np.median(f)), "interval": [float(lo), float(hi)], "level": LEVEL},
                "p_value": p, "inside": p >= ALPHA,
                "share_within_tolerance": float(np.mean(np.abs(f - target) <= F1_TOLERANCE)),
                "draws": f.size}

    def to_dict(self) -> dict:
        return {"obstacle_accuracy": self.obstacle_accuracy(), "false_alarm_rate": self.false_alarm_rate(),
                "f1": self.f1()}


def effective_cells(weights) -> float:
    """Kish's effective number of cells, 1 / sum w^2: how many carry the prediction."""
    w = np.asarray(weights, float)
    return float(1.0 / np.sum(w * w)) if w.size else math.nan
