"""Fit the laser power to the field's Fig. 13 counts, by re-exposure
(README, "Field validation"; statistics in :mod:`slsim.scoring.likelihood`).

The laser power is linear: a set made once with ``--exr`` is re-exposed
at every power of a grid (:mod:`slsim.pipeline.reexpose`, no render), each
under the scene's protocol -- the shutter that puts the clear-ground dots
at 230 DN at that power (:meth:`slsim.pipeline.protocol.Metering.shutter_s`
on the condition's metering, rendered once) and the F1-best threshold of
the Fig. 11 sweep -- and scored with slsim's detector against the set's
labels. The log-likelihood of the field's counts (their posterior
predictive law given the simulated counts), summed over the conditions
fitted jointly, is profiled over the grid.

What re-exposure keeps from the source set: its renders, so motion blur
keeps the length of the source's shutter. A night fit whose protocol
shutter moves with the power is approximate in that one respect.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass, field, replace
from pathlib import Path

from slsim.config.models import Scene
from slsim.perception import DetectorParams
from slsim.scoring.confusion import Confusion
from slsim.scoring.likelihood import ProfileFit, profile_fit, simulated_log_likelihood


@dataclass(frozen=True)
class PowerPoint:
    """One condition re-exposed at one power and scored."""

    condition: str
    power_w: float
    exposure_s: float | None
    threshold_dn: float
    confusion: Confusion
    #: The detector's verdict per frame index (not in :meth:`to_dict`).
    verdicts: dict | None = field(default=None, compare=False, repr=False)

    def to_dict(self) -> dict:
        return {"condition": self.condition, "power_w": self.power_w, "exposure_s": self.exposure_s,
                "threshold_dn": self.threshold_dn, **self.confusion.to_dict()}


def enabled_power_w(scene: Scene) -> float:
    """The power of the scene's enabled projectors (one value: they are re-exposed together)."""
    powers = {p.power_w for p in scene.projectors if p.enabled}
    if len(powers) != 1:
        raise ValueError(f"a power fit needs the enabled projectors at one power (got {sorted(powers)})")
    return powers.pop()


def protocol_exposure_s(scene: Scene, power_w: float, crop: str | None) -> float | None:
    """The protocol's shutter for the scene's lasers at ``power_w`` (None
    without a ``dots_at_target`` protocol): its clear-ground metering,
    rendered once, with the laser light scaled."""
    from slsim.pipeline.protocol import meter

    p = scene.protocol
    if p is None or p.shutter != "dots_at_target":
        return None
    raw = scene.model_dump()
    raw["camera"]["detector"]["exposure_s"] = None
    unresolved = Scene.model_validate(raw)
    return meter(unresolved, crop).shutter_s(unresolved, laser_scale=power_w / enabled_power_w(scene))


def score_at_power(folder: Path, power_w: float, work_dir: Path, seed: int | None = None,
                   params: DetectorParams = DetectorParams(), condition: str | None = None,
                   threshold_dn: float | None = None) -> PowerPoint:
    """Re-expose the finished set ``folder`` (made with ``--exr``) at
    ``power_w`` under its scene's protocol into ``work_dir`` and score it
    (module doc) at ``threshold_dn`` where given (else the protocol's fixed
    T, else the F1-best); the re-exposed set is removed afterwards."""
    from slsim.pipeline.protocol import protocol_threshold
    from slsim.pipeline.reexpose import ReexposeRequest, read_source, run_reexpose
    from slsim.scoring.harness import builtin_detector, score_set
    from slsim.scoring.sweeps import sweep_set

    source = read_source(folder)
    t = protocol_exposure_s(source.scene, power_w, source.request.crop)
    out = Path(work_dir) / f"{Path(folder).name}_{power_w:.6g}W"
    try:
        run_reexpose(folder, out, ReexposeRequest(laser_power_w=power_w, exposure_s=t, seed=seed, exr=False))
        fixed = protocol_threshold(source.scene) if threshold_dn is None else threshold_dn
        threshold = fixed if fixed is not None else sweep_set(out, params).best_threshold_dn()
        score = score_set(out, builtin_detector(replace(params, threshold_dn=threshold)))
    finally:
        shutil.rmtree(out, ignore_errors=True)
    return PowerPoint(condition or source.scene.name, power_w, t, threshold, score.confusion(),
                      {f.index: f.predicted for f in score.frames})


@dataclass(frozen=True)
class PowerFit:
    """The laser power fitted to field counts: the profile and every point."""

    fit: ProfileFit
    points: tuple[PowerPoint, ...]

    def to_dict(self) -> dict:
        return {"laser_power_w": self.fit.to_dict(), "points": [p.to_dict() for p in self.points]}


def fit_laser_power(sets: dict[str, Path], field: dict[str, Confusion], powers_w, work_dir: Path,
                    seed: int | None = None, params: DetectorParams = DetectorParams(),
                    progress=None) -> PowerFit:
    """Fit the laser power to ``field``'s counts (condition -> Confusion)
    jointly over the conditions' sets (condition -> folder with passes),
    on the grid ``powers_w`` (module doc). ``progress(done, total)``."""
    missing = sorted(set(field) - set(sets))
    if missing:
        raise ValueError(f"no set for condition(s) {', '.join(missing)}")
    powers = sorted(float(p) for p in powers_w)
    points, loglik, total = [], [], len(powers) * len(field)
    for p in powers:
        ll = 0.0
        for name, counts in field.items():
            point = score_at_power(sets[name], p, work_dir, seed, params, condition=name)
            points.append(point)
            ll += simulated_log_likelihood(counts, point.confusion)
            if progress:
                progress(len(points), total)
        loglik.append(ll)
    return PowerFit(profile_fit(powers, loglik), tuple(points))


def plot_power_fit(fit: PowerFit, path: Path) -> Path:
    """The profile log-likelihood over the power grid with the fit's
    interval, and each condition's obstacle accuracy and false-alarm rate
    against the power (PNG)."""
    from slsim.pipeline.figures import pyplot, save_png

    plt = pyplot()
    f = fit.fit
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.4, 6.4), sharex=True)
    ll = [v - max(f.log_likelihood) for v in f.log_likelihood]
    top.plot([1e3 * p for p in f.values], ll, "o-")
    top.axvline(1e3 * f.best, color="k", lw=0.8)
    for end in (f.low, f.high):
        if end is not None:
            top.axvline(1e3 * end, color="k", ls="--", lw=0.8)
    top.set_ylabel("log L - log L_max")
    top.set_title(f"laser power fitted to the field's counts: {1e3 * f.best:.3g} mW")
    for name in dict.fromkeys(p.condition for p in fit.points):
        pts = [p for p in fit.points if p.condition == name]
        x = [1e3 * p.power_w for p in pts]
        bottom.plot(x, [p.confusion.obstacle_accuracy for p in pts], "o-", label=f"{name}: obstacle accuracy")
        bottom.plot(x, [p.confusion.false_alarm_rate for p in pts], "s--", label=f"{name}: false alarms")
    bottom.set_xscale("log")
    bottom.set_xlabel("laser power [mW]")
    bottom.set_ylabel("rate")
    bottom.legend(fontsize=7)
    return save_png(fig, path)
