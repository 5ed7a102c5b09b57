"""Pass recombination and exposure control."""

from __future__ import annotations

import numpy as np

from slsim.camera.chain import DetectorModel


def combine_passes(passes: dict[str, np.ndarray], weights: dict[str, float]) -> np.ndarray:
    """Weighted sum of passes [e-/s]; a pass missing from ``weights`` has weight 1."""
    shape = next(iter(passes.values())).shape
    out = np.zeros(shape, np.float64)
    for name, img in passes.items():
        w = weights.get(name, 1.0)
        if w:
            out += w * img
    return out


def auto_exposure_s(rate_e_per_s: np.ndarray, model: DetectorModel, target_dn: float, percentile: float = 100.0,
                    min_s: float = 1e-6, max_s: float = 10.0) -> float:
    """Exposure putting the mean (noise-free) signal of the given percentile
    pixel at ``target_dn``: t = (target - offset) / (K (rate + dark)),
    clamped to [min_s, max_s] (seed 000 Sec V: dots at 230 of 255)."""
    level = float(np.percentile(rate_e_per_s, percentile)) + model.dark_current_e_per_s
    if level <= 0:
        return max_s
    t = (target_dn - model.black_offset_dn) / (model.gain_dn_per_e * level)
    return float(np.clip(t, min_s, max_s))
