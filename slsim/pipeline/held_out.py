"""Predict the held-out Fig. 13 condition over the fit's grid, each cell
weighted by the fitted conditions' likelihood: the blind prediction with
the fit's uncertainty carried into it (README, "Field validation";
statistics in :mod:`slsim.scoring.predictive`).

The fit (``slsim fit``, :mod:`slsim.pipeline.joint_fit`) leaves a table of
log L over (rendered point, laser power), made from the fitted conditions
alone. This module reads that table and nothing else of theirs but one
rule: the held-out condition's threshold at a cell is the F1-best T that
the ``threshold_from`` condition (day 1.2 m) chose at the same cell, the
rule the shipped 0.7 m scene fixes at the best cell. At every rendered
point that carries weight, the held-out condition gets its protocol set
(the fit's frames and seed: common random numbers along each unknown), in
``OUT/sets/<point>/<condition>`` (the point named by its values,
:mod:`slsim.pipeline.cell_cache`); each of the fit's powers re-exposes it (no
render) and is scored on the exact label, the scored cell kept in
``OUT/cells/<point>`` (with its per-frame verdicts and labels, and a digest of
what it depends on, :func:`cell_key`) so an interrupted run resumes where
it stopped. Where the scene models the paper's labeller
(``hazard.hand_label``), each cell is scored with it too, from the kept
verdicts, as ``slsim fig13`` does. A cell whose log L lies more
than :data:`NEGLIGIBLE_LOG_L` below the maximum weighs under 5e-5 and is
not simulated (its share is reported).

The held-out condition's counts of the paper enter only the comparison at
the end; nothing here feeds back into the fit or the scenes.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from slsim.config.models import Scene
from slsim.pipeline.cell_cache import cell_key as cache_key
from slsim.pipeline.cell_cache import point_name, read_cell, set_folder, write_cell
from slsim.scoring.agreement import F1_TOLERANCE
from slsim.scoring.confusion import Confusion
from slsim.scoring.predictive import PredictiveCheck, cell_weights, effective_cells

#: Cells this far below the best log L are not simulated (weight < 5e-5 each).
NEGLIGIBLE_LOG_L = 10.0


@dataclass(frozen=True)
class FitCell:
    """One cell of the fit's grid: its rendered values, power, log L and
    the threshold the ``threshold_from`` condition chose there."""

    point: int
    values: dict
    power_w: float
    log_likelihood: float
    threshold_dn: float


def fit_cells(fit_doc: dict, threshold_from: str) -> list[FitCell]:
    """The fit's cells over its fitted powers (``fit.json``: ``rendered``,
    ``laser_power_w``, ``fitted_laser_power_w``, ``log_likelihood``,
    ``points``); ValueError naming the field that is missing or wrong."""
    from slsim.pipeline.joint_fit import grid_points

    for key in ("rendered", "laser_power_w", "log_likelihood", "points", "frames", "seed", "conditions"):
        if key not in fit_doc:
            raise ValueError(f"{key}: missing (not a `slsim fit` result)")
    if threshold_from not in fit_doc["conditions"]:
        raise ValueError(f"conditions: {threshold_from!r} was not fitted (the fit has "
                         f"{', '.join(fit_doc['conditions'])}), so it chose no threshold")
    points = grid_points(fit_doc["rendered"])
    powers = [float(p) for p in fit_doc["laser_power_w"]]
    fitted = [float(p) for p in (fit_doc.get("fitted_laser_power_w") or powers)]
    table = np.asarray(fit_doc["log_likelihood"], float)
    if table.shape != (len(points), len(powers)):
        raise ValueError(f"log_likelihood: shape {table.shape}, but the grid is {len(points)} x {len(powers)}")
    chosen = {(c["point"], float(c["power_w"])): float(c["threshold_dn"]) for c in fit_doc["points"]
              if c["condition"] == threshold_from}
    cells = []
    for k, point in enumerate(points):
        for p in fitted:
            if (k, p) not in chosen:
                raise ValueError(f"points: no {threshold_from} cell at point {k}, {p:g} W")
            cells.append(FitCell(k, dict(zip(fit_doc["rendered"], point)), p, float(table[k, powers.index(p)]),
                                 chosen[(k, p)]))
    return cells


@dataclass(frozen=True)
class HeldOutPrediction:
    """The held-out condition at every weighted cell, and its predictive
    check on the exact label and, where the scene models the paper's
    labeller (``hazard.hand_label``), on that labeller's counts too."""

    condition: str
    threshold_from: str
    cells: tuple[FitCell, ...]
    counts: tuple[Confusion, ...]
    weights: tuple[float, ...]
    neglected_weight: float
    check: PredictiveCheck
    best: int  # index of the fit's best cell among ``cells``
    labeller: dict | None = None
    hand_counts: tuple[Confusion, ...] | None = None

    @property
    def hand_check(self) -> PredictiveCheck | None:
        """The check on the labeller's counts (rounded to whole frames, as ``slsim fig13`` scores them)."""
        return None if self.hand_counts is None else PredictiveCheck(self.check.paper, self.hand_counts, self.weights)

    def to_dict(self) -> dict:
        rows = []
        for i, (c, n, w) in enumerate(zip(self.cells, self.counts, self.weights)):
            row = {"point": c.point, **c.values, "power_w": c.power_w, "threshold_dn": c.threshold_dn,
                   "fit_log_likelihood": c.log_likelihood, "weight": w, **n.to_dict()}
            if self.hand_counts is not None:
                row["hand_label"] = self.hand_counts[i].to_dict()
            rows.append(row)
        b = self.cells[self.best]
        doc = {"condition": self.condition, "threshold_from": self.threshold_from,
               "effective_cells": effective_cells(self.weights), "neglected_weight": self.neglected_weight,
               "at_best": {"point": b.point, **b.values, "power_w": b.power_w, "threshold_dn": b.threshold_dn,
                           **self.counts[self.best].to_dict()},
               "predictive": self.check.to_dict()}
        if self.hand_check is not None:
            doc["hand_label"] = {**self.labeller, "at_best": self.hand_counts[self.best].to_dict(),
                                 "predictive": self.hand_check.to_dict()}
        return {**doc, "cells": rows}


def _cell_path(out: Path, cell: FitCell) -> Path:
    return out / "cells" / point_name(cell.values) / f"{cell.power_w:.6g}W_{cell.threshold_dn:g}DN.json"


def cell_key(scene: Scene, cell: FitCell, frames: int, seed: int, crop: str | None) -> str:
    """What a scored cell depends on (:func:`slsim.pipeline.cell_cache.cell_key`):
    the scene at the cell's values, the set's frames, seed and crop, the
    power and the threshold."""
    return cache_key(scene, cell.values, frames, seed, crop, power_w=cell.power_w, threshold_dn=cell.threshold_dn)


@dataclass(frozen=True)
class ScoredCell:
    """A held-out set scored at one cell: its counts on the exact label,
    and per frame (time order) the geometric label, the dot's contact
    height up the obstacle [m] (NaN: none recorded) and the verdict, from
    which a model of the paper's labeller scores it too."""

    confusion: Confusion
    hazard: np.ndarray
    contact_m: np.ndarray
    predicted: np.ndarray

    def to_dict(self) -> dict:
        return {**self.confusion.to_dict(),
                "frames": {"hazard": self.hazard.tolist(), "predicted": self.predicted.tolist(),
                           "contact_m": [None if np.isnan(v) else float(v) for v in self.contact_m]}}

    @classmethod
    def from_dict(cls, d: dict) -> ScoredCell:
        f = d["frames"]
        contact = np.array([np.nan if v is None else v for v in f["contact_m"]], float)
        return cls(Confusion(d["tp"], d["tn"], d["fp"], d["fn"]), np.array(f["hazard"], bool), contact,
                   np.array(f["predicted"], bool))


def _cached(out: Path, cell: FitCell, key: str) -> ScoredCell | None:
    kept = read_cell(_cell_path(out, cell), key, needs=("frames",))
    return None if kept is None else ScoredCell.from_dict(kept)


def _scored_cell(set_folder: Path, cell: FitCell, out: Path, condition: str, key: str) -> ScoredCell:
    """The held-out set at ``cell``'s power and threshold, re-exposed,
    scored and kept in ``out/cells/<point>``."""
    from slsim.pipeline.field_fit import score_at_power
    from slsim.pipeline.label_fit import set_frames

    s = score_at_power(set_folder, cell.power_w, out / "reexposed", condition=condition,
                       threshold_dn=cell.threshold_dn)
    scored = ScoredCell(s.confusion, *set_frames(set_folder, s.verdicts))
    write_cell(_cell_path(out, cell), {**s.to_dict(), **scored.to_dict()}, key)
    return scored


def predict_held_out(fit_doc: dict, scene: Scene, paper: Confusion, out: Path, threshold_from: str,
                     crop: str | None = "detector", progress=None) -> HeldOutPrediction:
    """Simulate ``scene`` (the held-out condition) at every weighted cell of
    the fit ``fit_doc`` and compare its predictive laws with ``paper``'s
    counts (module doc). ``progress(done, total)`` counts cells."""
    from slsim.pipeline.joint_fit import condition_set

    if scene.name in fit_doc.get("conditions", ()):
        raise ValueError(f"{scene.name}: was fitted, so it cannot be predicted blind")
    cells = fit_cells(fit_doc, threshold_from)
    for name in fit_doc["rendered"]:
        if not any(u.name == name for u in scene.unknowns):
            raise ValueError(f"{scene.name}: has no unknown {name!r}, which the fit rendered")
    top = max(c.log_likelihood for c in cells)
    negligible = np.array([c.log_likelihood < top - NEGLIGIBLE_LOG_L for c in cells])
    kept = [c for c, n in zip(cells, negligible) if not n]
    neglected = float(cell_weights([c.log_likelihood for c in cells])[negligible].sum())
    out = Path(out)
    counts, done = [], 0
    for k in sorted({c.point for c in kept}):
        mine = [c for c in kept if c.point == k]
        keys = {id(c): cell_key(scene, c, int(fit_doc["frames"]), int(fit_doc["seed"]), crop) for c in mine}
        known = {id(c): _cached(out, c, keys[id(c)]) for c in mine}
        folder = None
        if any(v is None for v in known.values()):  # a point whose cells are all scored needs no set
            folder = condition_set(scene, mine[0].values, int(fit_doc["frames"]),
                                   set_folder(out, mine[0].values, scene.name), int(fit_doc["seed"]), crop)
        for c in mine:
            counts.append((c, known[id(c)] or _scored_cell(folder, c, out, scene.name, keys[id(c)])))
            done += 1
            if progress:
                progress(done, len(kept))
    work = out / "reexposed"
    if work.is_dir() and not any(work.iterdir()):
        work.rmdir()
    ordered = tuple(c for c, _ in counts)  # the fit's order: point, then power
    confusions = tuple(n.confusion for _, n in counts)
    weights = tuple(cell_weights([c.log_likelihood for c in ordered]).tolist())
    best = int(np.argmax([c.log_likelihood for c in ordered]))  # the first maximum, as the fit's best()
    from slsim.scoring.labelling import HandLabeller

    labeller, hand = HandLabeller.of_scene(scene), None
    if labeller is not None:
        hand = tuple(labeller.counts(n.hazard, n.contact_m, n.predicted)[1] for _, n in counts)
    return HeldOutPrediction(scene.name, threshold_from, ordered, confusions, weights, neglected,
                             PredictiveCheck(paper, confusions, weights), best,
                             None if labeller is None else labeller.to_dict(), hand)



def plot_held_out(result: HeldOutPrediction, path: Path) -> Path:
    """The predictive laws of obstacle accuracy, false alarms and F1, with
    the paper's figure and the point prediction at the fit's best; the
    labeller's laws as outlines where the scene models it (PNG)."""
    from slsim.pipeline.figures import pyplot, save_png
    from slsim.scoring.predictive import f1_draws

    plt = pyplot()
    d = result.check.to_dict()
    hand = None if result.hand_check is None else result.hand_check.to_dict()
    fig, axes = plt.subplots(1, 3, figsize=(11.0, 3.3))
    best = result.counts[result.best]
    for ax, key, label, at_best in ((axes[0], "obstacle_accuracy", "obstacle accuracy", best.obstacle_accuracy),
                                    (axes[1], "false_alarm_rate", "false-alarm rate", best.false_alarm_rate)):
        e = d[key]
        n = e["paper"]["of"]
        ax.bar(np.arange(n + 1) / n, e["pmf"], width=1.0 / n, color="0.6", label="exact label")
        if hand is not None:
            ax.step(np.arange(n + 1) / n, hand[key]["pmf"], where="mid", color="C0", lw=0.9,
                    label=f"labeller modelled, p {hand[key]['p_value']:.2g}")
        ax.axvline(e["paper"]["rate"], color="C3", label=f"paper; exact-label p {e['p_value']:.2g}")
        ax.axvline(at_best, color="k", ls="--", lw=0.8, label="at the fit's best")
        lo, hi = e["predicted"]["interval_rate"]
        ax.set_xlim(max(0.0, min(lo, e["paper"]["rate"]) - 0.05), min(1.0, max(hi, e["paper"]["rate"]) + 0.05))
        ax.set_xlabel(label)
        ax.legend(fontsize=7)
    f = f1_draws(list(result.counts), result.weights, result.check.paper.obstacles, result.check.paper.clear)
    axes[2].hist(f[np.isfinite(f)], bins=60, density=True, color="0.6", label="exact label")
    if hand is not None:
        g = f1_draws(list(result.hand_counts), result.weights, result.check.paper.obstacles,
                     result.check.paper.clear)
        axes[2].hist(g[np.isfinite(g)], bins=60, density=True, histtype="step", color="C0",
                     label=f"labeller modelled, p {hand['f1']['p_value']:.2g}")
    axes[2].set_ylabel("predictive density")
    axes[2].axvline(d["f1"]["paper"]["value"], color="C3", label=f"paper; exact-label p {d['f1']['p_value']:.2g}")
    axes[2].axvline(best.f1, color="k", ls="--", lw=0.8, label="at the fit's best")
    axes[2].set_xlabel("F1")
    axes[2].legend(fontsize=7)
    axes[0].set_ylabel("predictive probability")
    fig.suptitle(f"{result.condition} predicted blind over the fit's grid "
                 f"({effective_cells(result.weights):.1f} effective cells)", fontsize=9)
    return save_png(fig, path)


def _check_lines(check: PredictiveCheck, at_best: Confusion) -> list[str]:
    d = check.to_dict()
    lines = [f"{'figure':<18}{'paper':>10}{'at best':>10}{'predicted, 95 %':>24}{'p':>8}  inside"]
    for key, label, rate in (("obstacle_accuracy", "obstacle accuracy", at_best.obstacle_accuracy),
                             ("false_alarm_rate", "false alarms", at_best.false_alarm_rate)):
        e = d[key]
        lo, hi = e["predicted"]["interval_count"]
        paper = f"{e['paper']['count']}/{e['paper']['of']}"
        predicted = f"{e['predicted']['mean_rate']:.3f} [{lo}, {hi}]"
        lines.append(f"{label:<18}{paper:>10}{rate:>10.3f}{predicted:>24}{e['p_value']:>8.3f}  "
                     f"{'yes' if e['inside'] else 'NO'}")
    e = d["f1"]
    lo, hi = e["predicted"]["interval"]
    predicted = f"{e['predicted']['median']:.3f} [{lo:.3f}, {hi:.3f}]"
    lines.append(f"{'F1':<18}{e['paper']['value']:>10.3f}{at_best.f1:>10.3f}{predicted:>24}{e['p_value']:>8.3f}  "
                 f"{'yes' if e['inside'] else 'NO'}")
    lines.append(f"F1 within {F1_TOLERANCE:g} of the paper's in {100 * e['share_within_tolerance']:.0f} % "
                 "of the predictive law")
    return lines


def prediction_text(result: HeldOutPrediction) -> str:
    """The predictive check as a short table (and again with the labeller modelled)."""
    lines = [(f"{result.condition} predicted over the fit's grid ({len(result.cells)} cells, "
              f"{effective_cells(result.weights):.1f} effective; T from {result.threshold_from} at each cell), "
              "exact label:"), *_check_lines(result.check, result.counts[result.best])]
    if result.hand_check is not None:
        lab = result.labeller
        lines += [(f"with the paper's hand labels modelled (hazard.hand_label: miss rate per end "
                   f"{lab['miss_rate_per_end']:g}, contact {lab['min_contact_m']:g} m), counts rounded to frames:"),
                  *_check_lines(result.hand_check, result.hand_counts[result.best])]
    if result.neglected_weight > 0:
        lines.append(f"cells not simulated (log L more than {NEGLIGIBLE_LOG_L:g} below the best): "
                     f"weight {result.neglected_weight:.1e}")
    return "\n".join(lines)
