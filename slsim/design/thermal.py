"""Thermal and wavelength error terms of [SEED001] (Sec I, Table 2, Fig. 3).

Triangulation with a camera at the origin and a laser at baseline b on
camera x: a dot at depth Z is seen at x/f = X/Z. If the calibration
assumes baseline b_cal while the structure really measures b, the dot
moves by (b - b_cal) on the target and the perceived depth becomes
Z b_cal / b, whatever the beam's tilt.
"""

from __future__ import annotations

import math


def length_at_temperature_m(length_m: float, cte_per_k: float, from_temperature_c: float,
                            to_temperature_c: float) -> float:
    """Linear thermal expansion, L (1 + alpha dT) ([SEED001]: 40 mm of
    aluminium from 20 C to -60 C shrinks to about 39.93 mm)."""
    return length_m * (1.0 + cte_per_k * (to_temperature_c - from_temperature_c))


def dot_angle_shift_rad(baseline_change_m: float, distance_m: float) -> float:
    """Angular shift of a dot seen from the camera when the baseline
    changes by db: db / Z ([SEED001]: 0.08 deg)."""
    return baseline_change_m / distance_m


def perceived_distance_m(true_distance_m: float, calibrated_baseline_m: float, actual_baseline_m: float) -> float:
    """Depth reported by a triangulation calibrated with ``calibrated_baseline_m``
    when the baseline is really ``actual_baseline_m``: Z b_cal / b."""
    return true_distance_m * calibrated_baseline_m / actual_baseline_m


def grating_angle_rad(order: float, wavelength_nm: float, period_nm: float) -> float:
    """Grating equation at normal incidence: sin(theta_m) = m lambda / Lambda."""
    return math.asin(order * wavelength_nm / period_nm)


def wavelength_drift_range_error_m(distance_m: float, baseline_m: float, order: float,
                                   wavelength_nm: float, period_nm: float, delta_wavelength_nm: float,
                                   toe_in_rad: float = 0.0) -> float:
    """Depth error from a laser wavelength shift ``delta_wavelength_nm``.

    The beam of order m turns by d(theta) = m d(lambda) / (Lambda cos theta_m)
    (grating equation). The beam's angle from the camera axis, in the
    baseline plane, is phi = theta_m - toe_in; the dot's image coordinate
    x/f = b/Z + tan(phi) moves by d(tan phi), which the calibrated
    triangulation reads as Z' = b / (b/Z + d(tan phi)); returns Z' - Z
    (about -Z^2/b d(tan phi)).
    """
    theta0 = grating_angle_rad(order, wavelength_nm, period_nm)
    theta1 = grating_angle_rad(order, wavelength_nm + delta_wavelength_nm, period_nm)
    d_tan = math.tan(theta1 - toe_in_rad) - math.tan(theta0 - toe_in_rad)
    return baseline_m / (baseline_m / distance_m + d_tan) - distance_m
