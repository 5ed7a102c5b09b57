"""Which unknowns move seed 000's Fig. 13 cells: Morris screening over the
priors (README, "Field validation"), with SALib.

Each unknown's prior is mapped to [0, 1] (linearly, or in log where the
unknown says ``log_scale``). SALib draws ``trajectories`` Morris
trajectories on a grid of ``levels`` levels (r (k + 1) points for k
unknowns); at every point each condition's scene takes the values it has
unknowns for (a night scene has no Sun to move), is made under its
protocol as a small labelled set, and is scored with slsim's detector at
its F1-best threshold. The cells -- obstacle accuracy, false-alarm rate and
F1 per condition -- are analysed by SALib's Morris method: mu* (the mean
absolute elementary effect, in the cell's units per unit of the prior's
range) ranks influence, sigma flags interactions or non-linearity.

The sets live under ``OUT/points/<k>/<condition>`` and are finished sets
with their passes, so an interrupted screening run again resumes where it
stopped. A Morris step in the laser power alone renders nothing: the last
rendered set of the condition is re-exposed at the new power under the
protocol (:func:`slsim.pipeline.field_fit.score_at_power`): what a render
at that power gives, but for the motion blur, which keeps the length of
the rendered set's shutter (a night protocol's shutter follows the power).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from slsim.config.models import Scene, Unknown

#: The Fig. 13 figures screened for each condition.
CELLS = ("obstacle_accuracy", "false_alarm_rate", "f1")


def unit_to_value(unknown: Unknown, x: float) -> float:
    """The value at ``x`` in [0, 1] of ``unknown``'s prior (log-uniform
    with ``log_scale``)."""
    lo, hi = unknown.prior
    if unknown.log_scale:
        return float(math.exp(math.log(lo) + x * (math.log(hi) - math.log(lo))))
    return float(lo + x * (hi - lo))


def screened_unknowns(scenes: dict[str, Scene], names: list[str]) -> list[Unknown]:
    """The unknowns ``names`` as the scenes define them (the first scene
    that has each); a ValueError for a name no scene has."""
    out = []
    for name in names:
        found = next((u for s in scenes.values() for u in s.unknowns if u.name == name), None)
        if found is None:
            known = sorted({u.name for s in scenes.values() for u in s.unknowns})
            raise ValueError(f"--unknowns: no scene has {name!r} (known: {', '.join(known)})")
        out.append(found)
    return out


@dataclass
class Screening:
    """A screening's design, its cells and their Morris indices."""

    names: list[str]
    points: np.ndarray  # (n, k) on the unit scale
    cells: dict[str, np.ndarray] = field(default_factory=dict)  # "<condition>.<cell>" -> (n,)
    indices: dict[str, dict[str, dict]] = field(default_factory=dict)  # cell -> unknown -> {mu_star, ...}

    def to_dict(self) -> dict:
        return {"unknowns": self.names, "points": self.points.tolist(),
                "cells": {k: v.tolist() for k, v in self.cells.items()}, "morris": self.indices}

    def table(self) -> str:
        width = max([12] + [len(c) for c in self.indices]) + 2
        head = f"{'cell':<{width}}" + "".join(f"{n[:14]:>16}" for n in self.names)
        rows = [head, f"{'':<{width}}" + "".join(f"{'mu* (sigma)':>16}" for _ in self.names)]
        for cell, by in self.indices.items():
            rows.append(f"{cell:<{width}}" + "".join(
                f"{by[n]['mu_star']:>9.3f} ({by[n]['sigma']:.2f})".rjust(16) for n in self.names))
        return "\n".join(rows)


def morris_design(unknowns: list[Unknown], trajectories: int, levels: int, seed: int) -> tuple[dict, np.ndarray]:
    """SALib's problem and its Morris sample on the unit cube."""
    from SALib.sample import morris

    problem = {"num_vars": len(unknowns), "names": [u.name for u in unknowns], "bounds": [[0.0, 1.0]] * len(unknowns)}
    return problem, morris.sample(problem, N=trajectories, num_levels=levels, seed=seed)


def analyse(problem: dict, points: np.ndarray, cells: dict[str, np.ndarray], levels: int) -> dict:
    """Morris indices of every cell (SALib): cell -> unknown -> {mu, mu_star, sigma, mu_star_conf}."""
    from SALib.analyze import morris

    out = {}
    for cell, y in cells.items():
        si = morris.analyze(problem, points, np.asarray(y, float), num_levels=levels, seed=0)
        out[cell] = {n: {k: float(si[k][i]) for k in ("mu", "mu_star", "sigma", "mu_star_conf")}
                     for i, n in enumerate(problem["names"])}
    return out


def screen_with(evaluate: Callable[[int, dict[str, float]], dict[str, float]], unknowns: list[Unknown],
                trajectories: int = 4, levels: int = 4, seed: int = 0, progress=None) -> Screening:
    """Screen ``evaluate(point index, {unknown: value}) -> {cell: figure}``
    over the unknowns' priors (module doc)."""
    problem, x = morris_design(unknowns, trajectories, levels, seed)
    cells: dict[str, list[float]] = {}
    for k, row in enumerate(x):
        values = {u.name: unit_to_value(u, float(v)) for u, v in zip(unknowns, row)}
        for cell, y in evaluate(k, values).items():
            cells.setdefault(cell, []).append(float(y))
        if progress:
            progress(k + 1, len(x))
    arrays = {c: np.asarray(v, float) for c, v in cells.items()}
    finite = {c: v for c, v in arrays.items() if np.all(np.isfinite(v))}
    return Screening([u.name for u in unknowns], x, arrays, analyse(problem, x, finite, levels))


def fig13_evaluator(scenes: dict[str, Scene], frames: int, out: Path, seed: int = 0, crop: str | None = "detector"):
    """The evaluator of :func:`screen_with` for Fig. 13: each condition's
    scene at the point's values, a set of ``frames`` under its protocol in
    ``out/points/<k>/<condition>``, scored at its F1-best T."""
    from dataclasses import replace

    from slsim.config.unknowns import with_values
    from slsim.perception import DetectorParams
    from slsim.pipeline.dataset import run_dataset
    from slsim.pipeline.protocol import apply_protocol, protocol_threshold
    from slsim.pipeline.sets import DatasetRequest
    from slsim.scoring.harness import builtin_detector, score_set
    from slsim.scoring.sweeps import sweep_set

    from slsim.pipeline.field_fit import score_at_power

    rendered: dict[str, tuple[dict[str, float], Path]] = {}  # condition -> (its values, its set) last rendered

    def evaluate(k: int, values: dict[str, float]) -> dict[str, float]:
        figures = {}
        for name, scene in scenes.items():
            own = {n: v for n, v in values.items() if any(u.name == n for u in scene.unknowns)}
            last = rendered.get(name)
            if last is not None and relinear(last[0], own):  # a step in the laser power: no render
                c = score_at_power(last[1], own[LINEAR], Path(out) / "reexposed", condition=name).confusion
            else:
                varied = with_values(scene, own)
                request = DatasetRequest(frames=frames, seed=seed, reference_frames=True, exr=True, crop=crop)
                varied, request = apply_protocol(varied, request)
                folder = Path(out) / "points" / f"{k:04d}" / name
                run_dataset(varied, folder, request)
                rendered[name] = (own, folder)
                fixed = protocol_threshold(varied)
                params = DetectorParams()
                t = fixed if fixed is not None else sweep_set(folder, params).best_threshold_dn()
                c = score_set(folder, builtin_detector(replace(params, threshold_dn=t))).confusion()
            figures.update({f"{name}.{cell}": getattr(c, cell) for cell in CELLS})
        return figures

    return evaluate


#: The unknown a screening step re-exposes instead of rendering.
LINEAR = "laser_power"


def relinear(rendered: dict[str, float], values: dict[str, float]) -> bool:
    """Whether ``values`` differ from a rendered point's only in the laser
    power (which re-exposure sets exactly: :mod:`slsim.pipeline.reexpose`)."""
    if LINEAR not in values or rendered.keys() != values.keys():
        return False
    return all(rendered[n] == v for n, v in values.items() if n != LINEAR)


def plot_screening(s: Screening, path: Path) -> Path:
    """mu* of every unknown for every cell, as grouped bars (PNG)."""
    from slsim.pipeline.figures import pyplot, save_png

    plt = pyplot()
    cells = list(s.indices)
    fig, ax = plt.subplots(figsize=(max(6.4, 0.9 * len(cells) + 2), 3.8))
    width = 0.8 / max(len(s.names), 1)
    for j, name in enumerate(s.names):
        ax.bar(np.arange(len(cells)) + j * width, [s.indices[c][name]["mu_star"] for c in cells], width, label=name)
    ax.set_xticks(np.arange(len(cells)) + 0.4 - width / 2, cells, rotation=30, ha="right", fontsize=7)
    ax.set_ylabel("Morris mu* (per prior range)")
    ax.set_title("which unknowns move the Fig. 13 cells")
    ax.legend(fontsize=7)
    return save_png(fig, path)
