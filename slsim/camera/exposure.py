"""Pass recombination and exposure control."""

from __future__ import annotations

import numpy as np

from slsim.camera.chain import DetectorModel


class PassError(ValueError):
    """The passes do not hold what the scene needs."""


def combine_passes(passes: dict[str, np.ndarray], weights: dict[str, float]) -> np.ndarray:
    """Weighted sum of passes [e-/s] (``slsim.products.passes``).

    Every pass needs a weight -- a light left out must be weighted 0, not
    added by default -- and a light with a non-zero weight needs its pass;
    either is a ``PassError``."""
    if not passes:
        raise PassError("no passes to combine")
    unweighted = sorted(set(passes) - set(weights))
    if unweighted:
        raise PassError(f"no weight for pass(es) {', '.join(unweighted)}; weights given for "
                        f"{', '.join(sorted(weights)) or 'none'}")
    absent = sorted(name for name, w in weights.items() if w and name not in passes)
    if absent:
        raise PassError(f"weighted pass(es) {', '.join(absent)} not among {', '.join(sorted(passes))}")
    out = np.zeros(np.shape(next(iter(passes.values()))), np.float64)
    for name, img in passes.items():
        if weights[name]:
            out += weights[name] * img
    return out


def auto_exposure_s(rate_e_per_s: np.ndarray, model: DetectorModel, target_dn: float, percentile: float = 100.0,
                    min_s: float = 1e-6, max_s: float = 10.0) -> float:
    """Exposure putting the mean (noise-free) signal of the given percentile
    pixel at ``target_dn``: t = (target - offset) / (K (rate + dark)),
    clamped to [min_s, max_s] ([SEED000] Sec V: dots at 230 of 255)."""
    level = float(np.percentile(rate_e_per_s, percentile)) + model.dark_current_e_per_s
    if level <= 0:
        return max_s
    t = (target_dn - model.black_offset_dn) / (model.gain_dn_per_e * level)
    return float(np.clip(t, min_s, max_s))
