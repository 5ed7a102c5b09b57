"""Fit the influential unknowns jointly to the field's Fig. 13 counts
(README, "Field validation"; statistics in :mod:`slsim.scoring.likelihood`).

The fit is a grid. Unknowns that change rays (gravel albedo spread, lens
blur, ...) are *rendered*: at every point of their grid (the cartesian
product of each one's values) every condition gets a labelled set, made
under its protocol with its passes kept, in ``OUT/sets/<point>/<condition>``,
the point named by its values (:mod:`slsim.pipeline.cell_cache`, so a grid
can grow and keeps what was made). The laser power is linear and costs no
render: each set is re-exposed at every power of its grid
(:func:`slsim.pipeline.field_fit.score_at_power`, the protocol's shutter
and F1-best T at that power), and each scored cell is kept in
``OUT/scored/<point>`` with a digest of what it depends on: an interrupted
or extended fit scores only the cells it lacks, and makes a set only
where one is lacking. The log-likelihood of the field's
TP/FN and FP/TN (given the simulated counts: the posterior predictive law
of :mod:`slsim.scoring.likelihood`), summed over the conditions, fills a
table over (rendered point, power); each unknown's profile (the table
maximised over the others) gives its best value and chi-square 1-dof
interval. The fit ranges over the powers inside the laser power's prior;
grid powers beyond it are scored and shown, not fitted.

Every condition's set at a point shares its render seed, so a step along a
rendered unknown changes that unknown and nothing else (common random
numbers): the table is smooth where the physics is.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from slsim.config.models import Scene
from slsim.pipeline.cell_cache import (
    cell_key,
    own_values,
    point_name,
    read_cell,
    set_folder,
    write_cell,
)
from slsim.scoring.confusion import Confusion
from slsim.scoring.likelihood import ProfileFit, profile_fit, simulated_log_likelihood

#: The unknown fitted by re-exposure rather than by rendering.
POWER = "laser_power"
#: Cells whose log L differs by less than this from the maximum tie with it.
TIE_LOG_L = 1e-9


@dataclass(frozen=True)
class JointFit:
    """A grid fit: the rendered grid, the power grid, log L over both, each
    unknown's profile, and the scored points."""

    rendered: dict[str, tuple[float, ...]]
    powers_w: tuple[float, ...]
    points: tuple[tuple[float, ...], ...]   # rendered values of point k
    log_likelihood: np.ndarray              # (len(points), len(powers_w))
    profiles: dict[str, ProfileFit]
    scored: tuple[dict, ...]
    #: The powers the fit ranges over (those inside the prior).
    fitted_powers_w: tuple[float, ...] = ()

    def _fitted_columns(self) -> list[int]:
        return [self.powers_w.index(p) for p in self.fitted_powers_w] or list(range(len(self.powers_w)))

    def best(self) -> dict[str, float]:
        """The values at the maximum over the fitted powers (the first in
        grid order where cells tie: :meth:`tied_best` lists them)."""
        cols = self._fitted_columns()
        sub = self.log_likelihood[:, cols]
        k, j = np.unravel_index(int(np.nanargmax(sub)), sub.shape)
        return {**dict(zip(self.rendered, self.points[k])), POWER: self.powers_w[cols[j]]}

    def tied_best(self, tolerance: float = TIE_LOG_L) -> list[dict[str, float]]:
        """Every cell whose log L is within ``tolerance`` of the maximum, in
        grid order: more than one where the counts cannot choose (the same
        simulated counts at two powers give the same log L)."""
        cols = self._fitted_columns()
        sub = self.log_likelihood[:, cols]
        top = float(np.nanmax(sub))
        return [{**dict(zip(self.rendered, self.points[k])), POWER: self.powers_w[cols[j]]}
                for k, j in zip(*np.nonzero(sub >= top - tolerance))]

    def to_dict(self) -> dict:
        return {"rendered": {n: list(v) for n, v in self.rendered.items()}, "laser_power_w": list(self.powers_w),
                "fitted_laser_power_w": list(self.fitted_powers_w), "best": self.best(), "tied_best": self.tied_best(),
                "profiles": {n: p.to_dict() for n, p in self.profiles.items()},
                "log_likelihood": self.log_likelihood.tolist(), "points": list(self.scored)}


def grid_points(rendered: dict[str, list[float]]) -> list[tuple[float, ...]]:
    """Every combination of the rendered unknowns' values (the first varies slowest)."""
    return list(itertools.product(*(sorted(float(v) for v in values) for values in rendered.values())))


def profile(values: list[float], axis_of_point, table: np.ndarray) -> ProfileFit:
    """One unknown's profile: for each of its ``values``, the table's
    maximum over every cell where ``axis_of_point(cell) == value``."""
    ll = [max(table[cell] for cell in np.ndindex(table.shape) if axis_of_point(cell) == v) for v in values]
    return profile_fit(values, ll)


def condition_set(scene: Scene, values: dict[str, float], frames: int, folder: Path, seed: int,
                  crop: str | None) -> Path:
    """The condition's set at the rendered ``values`` (its own unknowns
    only), under its protocol, with passes: made, or finished if begun."""
    from slsim.config.unknowns import with_values
    from slsim.pipeline.dataset import run_dataset
    from slsim.pipeline.protocol import apply_protocol
    from slsim.pipeline.sets import DatasetRequest

    varied, request = apply_protocol(with_values(scene, own_values(scene, values)),
                                     DatasetRequest(frames=frames, seed=seed, reference_frames=True, exr=True,
                                                    crop=crop))
    run_dataset(varied, folder, request)
    return folder


def _scored_cells(scene: Scene, name: str, values: dict[str, float], powers: list[float], frames: int, out: Path,
                  seed: int, crop: str | None, tick=lambda: None) -> list[dict]:
    """The condition ``name`` at the rendered ``values``, scored at every
    power: each cell from ``OUT/scored/<point>`` where kept, else its set
    (made only when a cell is missing) re-exposed, scored and kept;
    ``tick()`` after each cell."""
    from slsim.pipeline.field_fit import score_at_power

    point = point_name(values)
    paths = [out / "scored" / point / f"{name}_{p:.6g}W.json" for p in powers]
    keys = [cell_key(scene, values, frames, seed, crop, power_w=p) for p in powers]
    cells = [read_cell(path, key) for path, key in zip(paths, keys)]
    folder = None
    for i, (p, path, key) in enumerate(zip(powers, paths, keys)):
        if cells[i] is None:
            if folder is None:
                folder = condition_set(scene, values, frames, set_folder(out, values, name), seed, crop)
            cells[i] = score_at_power(folder, p, out / "reexposed", condition=name).to_dict()
            write_cell(path, cells[i], key)
        tick()
    return cells


def fit_unknowns(scenes: dict[str, Scene], field: dict[str, Confusion], rendered: dict[str, list[float]],
                 powers_w, frames: int, out: Path, seed: int = 0, crop: str | None = "detector",
                 progress=None) -> JointFit:
    """Fit the laser power (re-exposed on ``powers_w``) and the
    ``rendered`` unknowns (name -> values) to ``field``'s counts over the
    conditions' ``scenes`` (module doc). ``progress(done, total)`` counts
    scored (point, power, condition) cells."""
    missing = sorted(set(field) - set(scenes))
    if missing:
        raise ValueError(f"no scene for condition(s) {', '.join(missing)}")
    for name in rendered:
        if name == POWER:
            raise ValueError(f"{POWER}: is fitted by re-exposure on the power grid, not rendered")
        if not any(u.name == name for s in scenes.values() for u in s.unknowns):
            raise ValueError(f"no condition has the unknown {name!r}")
    points = grid_points(rendered)
    powers = sorted(float(p) for p in powers_w)
    scored, done, total, out = [], [0], len(points) * len(powers) * len(field), Path(out)

    def tick():
        done[0] += 1
        if progress:
            progress(done[0], total)

    for k, point in enumerate(points):
        values = dict(zip(rendered, point))
        cells = {name: _scored_cells(scenes[name], name, values, powers, frames, out, seed, crop, tick)
                 for name in field}
        for j in range(len(powers)):
            for name in field:
                scored.append({"point": k, **values, **cells[name][j]})
    work = out / "reexposed"
    if work.is_dir() and not any(work.iterdir()):
        work.rmdir()
    return from_scored(scored, field, rendered, powers, power_prior(scenes))


def power_prior(scenes: dict[str, Scene]) -> tuple[float, float] | None:
    """The laser power's prior as the scenes give it (None: no scene has it)."""
    return next((tuple(u.prior) for s in scenes.values() for u in s.unknowns if u.name == POWER), None)


def from_scored(scored: list[dict], field: dict[str, Confusion], rendered: dict[str, list[float]], powers_w,
                prior_w: tuple[float, float] | None = None) -> JointFit:
    """The fit from its scored cells (``fit.json``'s ``points``: point k,
    power, condition and counts): log L over (point, power), and each
    unknown's profile over the powers inside ``prior_w`` (a grid may run
    past the prior to show the trend; what lies beyond is scored, not
    fitted)."""
    points = grid_points(rendered)
    powers = sorted(float(p) for p in powers_w)
    table = np.zeros((len(points), len(powers)))
    for cell in scored:
        j = powers.index(float(cell["power_w"]))
        c = Confusion(cell["tp"], cell["tn"], cell["fp"], cell["fn"])
        table[cell["point"], j] += simulated_log_likelihood(field[cell["condition"]], c)
    lo, hi = (0.0, math.inf) if prior_w is None else (prior_w[0] * (1 - 1e-9), prior_w[1] * (1 + 1e-9))
    inside = [j for j, p in enumerate(powers) if lo <= p <= hi]  # (a grid's float rounding at the prior's ends)
    if len(inside) < 2:
        raise ValueError(f"{POWER}: fewer than two grid powers inside the prior {prior_w}")
    fitted = table[:, inside]
    names = list(rendered)
    profiles = {n: profile(sorted(float(v) for v in rendered[n]), lambda c, i=i: points[c[0]][i], fitted)
                for i, n in enumerate(names)}
    profiles[POWER] = profile([powers[j] for j in inside], lambda c: powers[inside[c[1]]], fitted)
    return JointFit({n: tuple(sorted(float(v) for v in rendered[n])) for n in names}, tuple(powers),
                    tuple(points), table, profiles, tuple(scored), tuple(powers[j] for j in inside))


def plot_joint_fit(fit: JointFit, path: Path) -> Path:
    """Each unknown's profile log-likelihood with its interval (PNG)."""
    from slsim.pipeline.figures import pyplot, save_png

    plt = pyplot()
    names = list(fit.profiles)
    fig, axes = plt.subplots(1, len(names), figsize=(3.4 * len(names), 3.2), squeeze=False)
    top = float(np.nanmax(fit.log_likelihood))
    for ax, name in zip(axes[0], names):
        p = fit.profiles[name]
        scale = 1e3 if name == POWER else 1.0
        ax.plot([scale * v for v in p.values], [v - top for v in p.log_likelihood], "o-")
        ax.axvline(scale * p.best, color="k", lw=0.8)
        for end in (p.low, p.high):
            if end is not None:
                ax.axvline(scale * end, color="k", ls="--", lw=0.8)
        if name == POWER:
            ax.set_xscale("log")
        ax.set_xlabel(f"{name}{' [mW]' if name == POWER else ''}")
        ax.set_title(f"best {scale * p.best:.3g}", fontsize=9)
    axes[0][0].set_ylabel("profile log L - log L_max")
    fig.suptitle("unknowns fitted jointly to seed 000 Fig. 13 (night and day 1.2 m)", fontsize=9)
    return save_png(fig, path)
