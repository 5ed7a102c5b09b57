"""Does a simulated Fig. 13 agree with the paper's? Count tables compared
with their statistics, not by eye ([SEED000] Fig. 13; method in the README,
"Field validation").

* **Obstacle accuracy** TP / (TP + FN) and the **false-alarm rate**
  FP / (FP + TN) are binomial proportions. Each is compared with the
  paper's by the two-sided Fisher exact test of the 2 x 2 table
  [[k_slsim, n_slsim - k_slsim], [k_paper, n_paper - k_paper]]
  (``scipy.stats.fisher_exact``; its two-sided p sums every table with the
  same margins that is no more probable than the observed one). They
  *agree* when p >= :data:`ALPHA`.
* **F1** = 2 TP / (2 TP + FP + FN) is no proportion. Its interval is the
  percentile bootstrap over frames (the four cells redrawn multinomially
  with the observed shares, :data:`BOOTSTRAP_DRAWS` draws of a generator
  seeded by :data:`BOOTSTRAP_SEED`, so a report is the same bytes each
  time). Its p-value is the bootstrap's two-sided test of the difference
  between the two F1s (both tables redrawn); F1 *agrees* when it is within
  :data:`F1_TOLERANCE` of the paper's, the acceptance the field-validation
  issue states.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from slsim.scoring.confusion import Confusion

#: Significance level of "agrees" (two-sided).
ALPHA = 0.05
#: |F1_slsim - F1_paper| that counts as agreement.
F1_TOLERANCE = 0.03
BOOTSTRAP_DRAWS = 4000
BOOTSTRAP_SEED = 20131
#: Central share of the bootstrap interval.
INTERVAL = 0.95


def fisher_p_value(k_a: int, n_a: int, k_b: int, n_b: int) -> float:
    """Two-sided Fisher exact p-value of k_a of n_a against k_b of n_b (1.0
    when either side has no trials: nothing to compare)."""
    for k, n in ((k_a, n_a), (k_b, n_b)):
        if not 0 <= k <= n:
            raise ValueError(f"fisher_p_value: {k} successes of {n} trials")
    if n_a == 0 or n_b == 0:
        return 1.0
    return float(stats.fisher_exact([[k_a, n_a - k_a], [k_b, n_b - k_b]], alternative="two-sided").pvalue)


def _f1_draws(c: Confusion, rng: np.random.Generator, draws: int) -> np.ndarray:
    """F1 of ``draws`` multinomial redraws of ``c``'s frames (NaN where a
    draw has no TP, FP or FN)."""
    n = c.total
    if n == 0:
        return np.full(draws, np.nan)
    cells = rng.multinomial(n, np.array([c.tp, c.fp, c.fn, c.tn], float) / n, size=draws)
    tp, fp, fn = cells[:, 0], cells[:, 1], cells[:, 2]
    den = 2 * tp + fp + fn
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, 2 * tp / np.maximum(den, 1), np.nan)


def f1_interval(c: Confusion, draws: int = BOOTSTRAP_DRAWS, seed: int = BOOTSTRAP_SEED,
                level: float = INTERVAL) -> tuple[float, float]:
    """Percentile-bootstrap interval of ``c``'s F1 (module doc)."""
    f = _f1_draws(c, np.random.default_rng(seed), draws)
    f = f[np.isfinite(f)]
    if f.size == 0:
        return (math.nan, math.nan)
    lo, hi = np.quantile(f, [(1 - level) / 2, (1 + level) / 2])
    return (float(lo), float(hi))


def f1_p_value(a: Confusion, b: Confusion, draws: int = BOOTSTRAP_DRAWS, seed: int = BOOTSTRAP_SEED) -> float:
    """Two-sided bootstrap p-value of F1(a) = F1(b): both tables redrawn,
    p = 2 min(P(d <= 0), P(d >= 0)) for d = F1(a*) - F1(b*), at most 1."""
    rng = np.random.default_rng(seed)
    d = _f1_draws(a, rng, draws) - _f1_draws(b, rng, draws)
    d = d[np.isfinite(d)]
    if d.size == 0:
        return 1.0
    return float(min(1.0, 2 * min(np.mean(d <= 0), np.mean(d >= 0))))


@dataclass(frozen=True)
class Agreement:
    """slsim's Fig. 13 column against the paper's, for one condition."""

    slsim: Confusion
    paper: Confusion

    def obstacle_accuracy(self) -> dict:
        s, p = self.slsim, self.paper
        pv = fisher_p_value(s.tp, s.obstacles, p.tp, p.obstacles)
        return {"slsim": _rate(s.tp, s.obstacles), "paper": _rate(p.tp, p.obstacles), "p_value": pv,
                "agrees": pv >= ALPHA}

    def false_alarm_rate(self) -> dict:
        s, p = self.slsim, self.paper
        pv = fisher_p_value(s.fp, s.clear, p.fp, p.clear)
        return {"slsim": _rate(s.fp, s.clear), "paper": _rate(p.fp, p.clear), "p_value": pv, "agrees": pv >= ALPHA}

    def f1(self) -> dict:
        s, p = self.slsim, self.paper
        lo, hi = f1_interval(s)
        agrees = bool(math.isfinite(s.f1) and abs(s.f1 - p.f1) <= F1_TOLERANCE)
        return {"slsim": {"value": s.f1, "interval": [lo, hi]}, "paper": {"value": p.f1},
                "p_value": f1_p_value(s, p), "agrees": agrees}

    def to_dict(self) -> dict:
        return {"obstacle_accuracy": self.obstacle_accuracy(), "false_alarm_rate": self.false_alarm_rate(),
                "f1": self.f1()}


def fig13_document(scores: dict, agreements: dict[str, Agreement], fitted: dict[str, bool]) -> dict:
    """``slsim fig13``'s scores document: :func:`~slsim.scoring.harness.scores_to_dict`'s,
    with each condition the paper reports carrying its agreement entries in
    place of the bare figures (``conditions.<name>.{obstacle_accuracy,
    false_alarm_rate, f1}.{slsim, paper, p_value, agrees}``) and ``fitted``:
    whether the scene's values were inferred from that condition's counts."""
    out = dict(scores, conditions={})
    for name, c in scores["conditions"].items():
        entry = dict(c, fitted=bool(fitted.get(name, False)))
        if name in agreements:
            entry.update(agreements[name].to_dict())
        out["conditions"][name] = entry
    return out


def _rate(k: int, n: int) -> dict:
    return {"count": int(k), "of": int(n), "rate": k / n if n else math.nan}


def agreement_table(agreements: dict[str, Agreement], fitted: dict[str, bool]) -> str:
    """The agreement rows for each condition: slsim's count and rate beside
    the paper's, the p-value and the verdict."""
    width = max([20] + [len(n) + 11 for n in agreements])
    lines = [f"{'condition':<{width}}{'figure':<18}{'slsim':>20}{'paper':>20}{'p':>8}  agrees"]
    for name, a in agreements.items():
        tag = name + {True: " (fitted)", False: " (blind)"}.get(fitted.get(name), "")
        d = a.to_dict()
        for key, label in (("obstacle_accuracy", "obstacle acc."), ("false_alarm_rate", "false alarms")):
            row = d[key]
            lines.append(f"{tag:<{width}}{label:<18}{_count(row['slsim']):>20}{_count(row['paper']):>20}"
                         f"{row['p_value']:>8.3f}  {'yes' if row['agrees'] else 'NO'}")
            tag = ""
        f = d["f1"]
        lo, hi = f["slsim"]["interval"]
        mine = f"{f['slsim']['value']:.3f} [{lo:.2f}, {hi:.2f}]"
        lines.append(f"{'':<{width}}{'F1':<18}{mine:>20}{f['paper']['value']:>20.3f}{f['p_value']:>8.3f}  "
                     f"{'yes' if f['agrees'] else 'NO'} (within {F1_TOLERANCE:g})")
    return "\n".join(lines)


def _count(rate: dict) -> str:
    pct = "-" if math.isnan(rate["rate"]) else f"{100 * rate['rate']:.1f} %"
    return f"{rate['count']}/{rate['of']} {pct}"
