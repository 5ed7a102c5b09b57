"""Seed 001 held to its figures the field-validation way: one unknown, the
speckle contrast, inferred from the paper's 0.29 px centroid figure alone
(Sec IV), then the calibration residuals (Sec VI) and the edge and step
figures (Fig. 14-15) predicted with it, with no further fitting (README,
"Field validation").

**The inference.** Speckle-free centroids are 0.013 px off the truth and
fully developed speckle's 0.58 px, so the paper's 0.2901 px lies between:
partially developed speckle (``camera.speckle.contrast`` c < 1, a mix of
the coherent and the incoherent image). For each contrast of a grid, the
flat plane is rendered ``renders`` times, each with its own speckle seed
(a new patch of surface), and exposed ``frames`` times; the rms of every
centroid's error against the ray-cast truth is the figure. The seeds are
the same at every contrast, so the curve rms(c) is smooth and rises with c;
c* is where it crosses 0.2901 px (linear interpolation). Its interval is
the percentile bootstrap over spots (render x beam, redrawn with
replacement, the same draw at every contrast): the spread of the
simulated figure. The paper does not say over how many spots its figure
was taken, so its own sampling error is not in the interval.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slsim.config.models import Scene

#: [SEED001] Sec IV: the centroid accuracy on a flat plane, 1 sigma [px].
PAPER_CENTROID_PX = 0.2901
DEFAULT_CONTRASTS = (0.2, 0.35, 0.5, 0.65, 0.8, 1.0)
BOOTSTRAP_DRAWS = 1000


@dataclass(frozen=True)
class SpeckleFit:
    """The speckle contrast inferred from the centroid figure."""

    contrasts: tuple[float, ...]
    rms_px: tuple[float, ...]
    contrast: float | None
    low: float | None
    high: float | None
    spots: int
    target_px: float

    def to_dict(self) -> dict:
        return {"contrast": self.contrast, "interval": [self.low, self.high], "level": 0.95, "spots": self.spots,
                "target_px": self.target_px,
                "curve": [{"contrast": c, "centroid_error_px": r} for c, r in zip(self.contrasts, self.rms_px)]}


def with_speckle(scene: Scene, contrast: float, seed: int = 0) -> Scene:
    """``scene`` with laser speckle of point contrast ``contrast``."""
    raw = scene.model_dump(mode="json")
    raw["camera"]["speckle"] = {"contrast": float(contrast), "seed": int(seed)}
    return Scene.model_validate(raw)


def spot_errors(scene: Scene, contrast: float, renders: int = 3, frames: int = 8, seed: int = 0,
                progress=None) -> np.ndarray:
    """Squared centroid errors per spot and draw at ``contrast``:
    (renders x beams, frames) [px^2] (NaN where a spot was not ranged)."""
    from slsim.pipeline import pixl_experiments as ex

    rows = []
    for r in range(renders):
        ranging = ex.Ranging(scene, ex.TARGETS["plane"], speckle=contrast, speckle_seed=seed + r)
        acc = ex.centroid_accuracy(ranging, frames, seed)
        rows.append(np.sum(acc.errors_px**2, axis=2).T)  # (beams, frames)
        if progress:
            progress(r + 1, renders)
    return np.vstack(rows)


def _crossing(contrasts: np.ndarray, rms: np.ndarray, target: float) -> float | None:
    """The contrast where the (rising) curve first reaches ``target``."""
    for i in range(1, len(contrasts)):
        if rms[i - 1] <= target <= rms[i] and rms[i] > rms[i - 1]:
            t = (target - rms[i - 1]) / (rms[i] - rms[i - 1])
            return float(contrasts[i - 1] + t * (contrasts[i] - contrasts[i - 1]))
    return None


def infer_speckle_contrast(scene: Scene, contrasts=DEFAULT_CONTRASTS, renders: int = 3, frames: int = 8,
                           seed: int = 0, target_px: float = PAPER_CENTROID_PX, progress=None) -> SpeckleFit:
    """The contrast whose flat-plane centroid error is ``target_px``, with
    its bootstrap interval (module doc)."""
    c = np.asarray(sorted(float(x) for x in contrasts))
    errors = []
    for k, contrast in enumerate(c):
        errors.append(spot_errors(scene, contrast, renders, frames, seed))
        if progress:
            progress(k + 1, len(c))
    sq = np.stack(errors)  # (contrasts, spots, frames)
    spot_mean = np.nanmean(sq, axis=2)  # per spot's mean squared error
    ok = np.all(np.isfinite(spot_mean), axis=0)
    spot_mean = spot_mean[:, ok]
    rms = np.sqrt(np.mean(spot_mean, axis=1))
    best = _crossing(c, rms, target_px)
    rng = np.random.default_rng(seed + 20131)
    draws = []
    n = spot_mean.shape[1]
    for _ in range(BOOTSTRAP_DRAWS):
        pick = rng.integers(0, n, n)
        x = _crossing(c, np.sqrt(np.mean(spot_mean[:, pick], axis=1)), target_px)
        draws.append(np.nan if x is None else x)
    d = np.asarray(draws)
    d = d[np.isfinite(d)]
    lo, hi = (float(np.quantile(d, 0.025)), float(np.quantile(d, 0.975))) if d.size > 0.9 * BOOTSTRAP_DRAWS \
        else (None, None)
    return SpeckleFit(tuple(c.tolist()), tuple(rms.tolist()), best, lo, hi, int(n), target_px)


def predict_with_speckle(scene: Scene, contrast: float, seed: int = 0, progress=None) -> dict:
    """Seed 001's other figures at the inferred contrast, fitted to nothing:
    the rendered calibration's residuals (Sec VI) and the edge and step
    scans (Fig. 14-15), beside the paper's."""
    from slsim.pipeline import pixl_experiments as ex
    from slsim.pipeline.pixl_calibrate import StageSweep, run_calibration

    speckled = with_speckle(scene, contrast, seed)
    cal = run_calibration(speckled, StageSweep(seed=seed)).report()
    out = {"calibration_residuals": {"centroid_residual_px": cal["centroid_residual_px"],
                           "distance_residual_um": cal["distance_residual_um"],
                           "paper": {"centroid_residual_px": 0.2241, "distance_residual_um": 15.85}}}
    if progress:
        progress(1, 3)
    for k, (target, summary) in enumerate((("edge", ex.edge_summary), ("step", ex.step_summary)), start=2):
        window, wide_spp = ex.WIDE_WINDOWS.get(target, (None, None))
        ranging = ex.Ranging(scene, ex.TARGETS[target], laser_spp=wide_spp, speckle=contrast, window_px=window,
                             speckle_seed=seed)
        lo, hi, step = ex.SCANS_M[target]
        out[target] = summary(ex.lateral_scan(ranging, np.arange(lo, hi + step / 2, step), seed))
        if progress:
            progress(k, 3)
    out["edge"]["paper"] = {"centroid_bias_px": 4.0, "distance_change_mm": 0.72}
    out["step"]["paper"] = {"distance_change_mm": 0.93}
    return out
