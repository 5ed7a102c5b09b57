"""Camera-projector triangulation of [SEED000] Sec III (Eq. 7-8), shared
by the design report and the hazard detector's calibration.

Symbols: r slant range [m], b baseline [m], f focal length in pixels
(focal length / pixel pitch), dd a disparity along the epipolar row [px],
theta the rig pitch from the downward vertical (see
:class:`slsim.config.models.Rig`).
"""

from __future__ import annotations

import math


def range_change_m(disparity_px: float, slant_range_m: float, baseline_m: float, focal_px: float) -> float:
    """[SEED000] Eq. 7: dr = r^2 / (b f) * dd, with f and dd in pixels."""
    return slant_range_m**2 / (baseline_m * focal_px) * disparity_px


def height_change_m(disparity_px: float, slant_range_m: float, baseline_m: float,
                    focal_px: float, pitch_deg: float) -> float:
    """[SEED000] Eq. 8: dh = dr cos(theta) = r^2 / (b f) * dd * cos(theta)."""
    return range_change_m(disparity_px, slant_range_m, baseline_m, focal_px) * math.cos(math.radians(pitch_deg))


def min_disparity_px(obstacle_height_m: float, slant_range_m: float, baseline_m: float,
                     focal_px: float, pitch_deg: float) -> float:
    """[SEED000] Eq. 8 solved for dd: the disparity an obstacle of height dh
    produces, dd = dh b f / (r^2 cos(theta))."""
    return obstacle_height_m * baseline_m * focal_px / (slant_range_m**2 * math.cos(math.radians(pitch_deg)))
