"""Dot-level scores: detected dots against the truth's seen dots.

Each frame's detected dots are paired one-to-one with its seen truth dots
(keypoints with v = 2) by the assignment of least total distance
(Hungarian method), and a pair counts only within ``radius_px``. Matched
pairs give the centroid error; unmatched truth dots are *missed*,
unmatched detections *spurious*.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

#: Default match radius [px]: half the bumper's 20 px neutral dot spacing.
MATCH_RADIUS_PX = 10.0


def match_dots(detected_px: np.ndarray, truth_px: np.ndarray, radius_px: float = MATCH_RADIUS_PX
               ) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (detected, truth) of the matched dots."""
    d, t = np.asarray(detected_px, float).reshape(-1, 2), np.asarray(truth_px, float).reshape(-1, 2)
    if not len(d) or not len(t):
        return np.zeros(0, int), np.zeros(0, int)
    dist = np.linalg.norm(d[:, None] - t[None], axis=2)
    rows, cols = linear_sum_assignment(np.where(dist <= radius_px, dist, 1e9))
    keep = dist[rows, cols] <= radius_px
    return rows[keep], cols[keep]


@dataclass
class DotScore:
    """Dot-level counts and centroid errors accumulated over frames."""

    radius_px: float = MATCH_RADIUS_PX
    errors_px: list[float] = field(default_factory=list)
    truth: int = 0
    detected: int = 0

    def add(self, detected_px, truth_px) -> None:
        rows, cols = match_dots(detected_px, truth_px, self.radius_px)
        d, t = np.asarray(detected_px, float).reshape(-1, 2), np.asarray(truth_px, float).reshape(-1, 2)
        self.errors_px += np.linalg.norm(d[rows] - t[cols], axis=1).tolist()
        self.truth += len(t)
        self.detected += len(d)

    @property
    def matched(self) -> int:
        return len(self.errors_px)

    def to_dict(self) -> dict:
        e = np.asarray(self.errors_px)
        return {"truth": self.truth, "detected": self.detected, "matched": self.matched,
                "missed": self.truth - self.matched, "spurious": self.detected - self.matched,
                "median_error_px": float(np.median(e)) if len(e) else None,
                "rms_error_px": float(np.sqrt(np.mean(e ** 2))) if len(e) else None,
                "radius_px": self.radius_px}
