"""Seed 001 Sec II radiometry and noise budget (Eq. 1-8, Table 4)."""

import math

import pytest

from conftest import load
from slsim.design import budget
from slsim.design import noise
from slsim.physics.sensor import dark_current_e_per_s
from slsim.physics import radiometry as rad


@pytest.fixture(scope="module")
def sparse():
    return budget(load("pixl_sparse"))


@pytest.fixture(scope="module")
def dense():
    return budget(load("pixl_dense"))


def _projector(b, name):
    return next(p for p in b.projectors if p.name == name)


def test_laser_irradiance_seed_001(sparse):
    """546 W/m^2 for 35 beams and 1273 W/m^2 for 15 (within 2 %)."""
    assert _projector(sparse, "sparse").peak_irradiance_w_per_m2 == pytest.approx(546, rel=0.02)
    assert _projector(sparse, "dense").peak_irradiance_w_per_m2 == pytest.approx(1273, rel=0.02)


@pytest.mark.parametrize("source, table4", [("sun", 6.17e5), ("laser", 8.09e6), ("led", 3.90e5)])
def test_table4_photo_electron_rates(sparse, source, table4):
    """Table 4 within 25 % with slsim's modelled QE, filter and lens curves."""
    assert sparse.electron_rate_e_per_s[source] == pytest.approx(table4, rel=0.25)


def test_noise_terms_and_snr(sparse):
    assert sparse.noise_e["quantisation"] == pytest.approx(113, rel=0.02)
    assert sparse.noise_e["read"] == 19
    assert sparse.noise_e["shot"] == pytest.approx(math.sqrt(1e5), rel=1e-3)
    assert sparse.snr == pytest.approx(297, rel=0.01)


def test_exposure_to_full_well(sparse):
    assert sparse.exposure_to_full_well_s == pytest.approx(11.5e-3, rel=0.15)
    rates = sparse.electron_rate_e_per_s
    assert sparse.exposure_to_full_well_s == pytest.approx(
        1e5 / (rates["sun"] + rates["laser"] + rates["dark"]))


def test_dense_grid_is_brighter_by_the_beam_ratio(sparse, dense):
    # Same optics, 35/15 fewer beams -> 35/15 more power per dot.
    assert dense.electron_rate_e_per_s["laser"] / sparse.electron_rate_e_per_s["laser"] == pytest.approx(35 / 15)
    assert dense.electron_rate_e_per_s["sun"] == pytest.approx(sparse.electron_rate_e_per_s["sun"])


def test_eq5_reduces_to_eq6():
    """Seed 001 Eq. 5 with A_s = pix^2 D^2 / f^2 and Omega = A_a / D^2 is
    Eq. 6, independent of the distance D (a conservation check)."""
    E, alpha, px, f, N = 583.0, 0.25, 8.6e-6, 12e-3, 16
    a_a = rad.aperture_area_m2(f, N)
    for d in (0.02, 0.053, 0.1):
        a_s = px * px * d**2 / f**2
        eq5 = E * alpha * a_s * (a_a / d**2) / math.pi
        assert rad.aperture_power_w(E, alpha, px, px, f, N) == pytest.approx(eq5)


def test_gaussian_spot_limits():
    p, w = 1e-3, 0.5e-3
    peak = rad.gaussian_peak_irradiance_w_per_m2(p, w, w)
    assert peak == pytest.approx(2 * p / (math.pi * w * w))
    # A box much smaller than the spot sees the peak ...
    assert rad.gaussian_box_average_irradiance_w_per_m2(p, w, w, 1e-6, 1e-6) == pytest.approx(peak, rel=1e-5)
    # ... a box much larger collects all the power.
    big = 20 * w
    assert rad.gaussian_box_average_irradiance_w_per_m2(p, w, w, big, big) * big**2 == pytest.approx(p)


def test_line_shape_is_normalised():
    wl = rad.line_grid_nm(832.0, 3.0)
    g = rad.gaussian_line_shape_per_nm(wl, 832.0, 3.0)
    assert rad.integrate(g, wl) == pytest.approx(1.0, rel=1e-6)
    # FWHM: half the peak at +/- 1.5 nm.
    assert rad.gaussian_line_shape_per_nm(833.5, 832.0, 3.0) == pytest.approx(g.max() / 2, rel=1e-3)


def test_photon_energy():
    assert rad.photon_energy_j(500.0) == pytest.approx(3.9728e-19, rel=1e-4)


def test_dark_current_doubling_and_noise():
    assert dark_current_e_per_s(2.0, 16.3, 10.0, 6.3) == pytest.approx(4.0)
    nb = noise.noise_budget(1e7, 1.0, 19, 1e5, 255 / 1e5, 4.0)
    assert nb.signal_e == 1e5  # clipped at full well
    assert nb.dark_e == pytest.approx(2.0)


def test_led_irradiance_from_intensity():
    # 40 LEDs x 1.8 mW/sr at 20 mm (seed 001 quotes 4.4 W/m^2 per LED).
    assert rad.led_irradiance_w_per_m2(1, 1.8e-3, 0.02) == pytest.approx(4.4, rel=0.03)


def test_night_budget_has_no_sun_and_fills_with_laser():
    b = budget(load("bumper_night_1p2m"))
    assert b.electron_rate_e_per_s["sun"] == 0.0 and b.sun_irradiance_w_per_m2 is None
    assert b.electron_rate_e_per_s["laser"] > 0
    # Photo-charge plus dark charge fill the scene's 1e4 e- well.
    dark_e = b.electron_rate_e_per_s["dark"] * b.exposure_to_full_well_s
    assert b.signal_e + dark_e == pytest.approx(1e4, rel=1e-9)


def test_lunar_lambert_terrain_budget():
    day = budget(load("lunar_polar_day"))
    assert day.electron_rate_e_per_s["sun"] > 0
    assert day.sun_irradiance_stefan_boltzmann_w_per_m2["at_scene_distance"] == pytest.approx(1361, rel=0.002)
