"""Seed 001 thermal and wavelength-drift error terms."""

import math

import pytest

from slsim.constants import ALUMINIUM_CTE_PER_K
from slsim.design import thermal


def test_aluminium_baseline_shrinks_as_seed_001_says():
    b = thermal.length_at_temperature_m(0.040, ALUMINIUM_CTE_PER_K, 20.0, -60.0)
    assert b == pytest.approx(39.91e-3, abs=0.02e-3)  # seed 001: 39.91 mm
    shift = math.degrees(thermal.dot_angle_shift_rad(0.040 - b, 0.053))
    assert shift == pytest.approx(0.08, abs=0.005)  # seed 001: 0.08 deg


def test_perceived_distance_is_exact_triangulation():
    # Re-triangulate with the calibrated baseline from the image coordinate
    # the real (shrunk) baseline produces: x/f = b / Z.
    z, b_cal, b = 0.053, 0.040, 0.03992
    x_over_f = b / z
    assert thermal.perceived_distance_m(z, b_cal, b) == pytest.approx(b_cal / x_over_f)
    assert thermal.perceived_distance_m(z, b_cal, b) > z


def test_grating_equation_and_drift():
    period = 832.0 / math.sin(math.radians(4.0))
    assert math.degrees(thermal.grating_angle_rad(1, 832.0, period)) == pytest.approx(4.0)
    assert thermal.grating_angle_rad(0, 832.0, period) == 0.0
    # Order 0 does not move; longer wavelength bends order +1 outwards.
    assert thermal.wavelength_drift_range_error_m(0.053, 0.04, 0, 832.0, period, 3.0) == 0.0
    dz = thermal.wavelength_drift_range_error_m(0.053, 0.04, 3, 832.0, period, 3.0)
    # First order: dZ = -Z^2/b d(tan theta), d(theta) = tan(theta) d(lambda)/lambda.
    theta = thermal.grating_angle_rad(3, 832.0, period)
    approx = -0.053**2 / 0.04 * (math.tan(theta) * 3.0 / 832.0) / math.cos(theta) ** 2
    assert dz == pytest.approx(approx, rel=0.02)
