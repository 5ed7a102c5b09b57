"""Lunar-Lambert (seed 000 Eq. 4, McEwen L(alpha)) and Lambert factors."""

import numpy as np
import pytest

from slsim.physics.photometry import (lambert_factor, lunar_lambert_factor, mcewen_limb_darkening,
                              radiance_factor)


def test_mcewen_polynomial_values():
    assert mcewen_limb_darkening(0.0) == 1.0
    # 1 - 0.019*30 + 2.42e-4*900 - 1.46e-6*27000
    assert mcewen_limb_darkening(30.0) == pytest.approx(0.60838, abs=1e-5)
    # Monotone decrease over the lunar phase range the fit covers.
    a = np.linspace(0, 100, 101)
    assert np.all(np.diff(mcewen_limb_darkening(a)) < 0)
    # The cubic, up to its root near 110 deg; clamped to 0 (Lambert) beyond.
    root = min(r.real for r in np.roots([-1.46e-6, 2.42e-4, -0.019, 1.0]) if abs(r.imag) < 1e-9 and r.real > 0)
    assert 100 < root < 120
    a = np.linspace(0, 180, 181)
    cubic = 1 - 0.019 * a + 2.42e-4 * a**2 - 1.46e-6 * a**3
    np.testing.assert_allclose(mcewen_limb_darkening(a), np.where(a < root, cubic, 0.0), rtol=1e-12, atol=1e-15)
    # L = 0 at 150 deg: the Lunar-Lambert factor is Lambert's cos(i).
    assert lunar_lambert_factor(60.0, 60.0, 150.0) == pytest.approx(0.5, rel=1e-12)


def test_lunar_lambert_limits():
    i, e = 30.0, 50.0
    mu0, mu = np.cos(np.radians(i)), np.cos(np.radians(e))
    # alpha = 0 -> L = 1 -> twice Lommel-Seeliger.
    assert lunar_lambert_factor(i, e, 0.0) == pytest.approx(2 * mu0 / (mu0 + mu))
    # At normal viewing and lighting the factor is 1 for any L.
    assert lunar_lambert_factor(0.0, 0.0, 40.0) == pytest.approx(1.0)
    assert lunar_lambert_factor(95.0, 10.0, 60.0) == 0.0


def test_lunar_lambert_brdf_is_reciprocal():
    """Helmholtz reciprocity: R / cos(i) is symmetric in i and e."""
    for i, e, a in [(10, 70, 60), (40, 20, 25), (65, 5, 60)]:
        f_ie = lunar_lambert_factor(i, e, a) / np.cos(np.radians(i))
        f_ei = lunar_lambert_factor(e, i, a) / np.cos(np.radians(e))
        assert f_ie == pytest.approx(f_ei)


def test_lambert_factor_is_cosine():
    assert lambert_factor(60.0) == pytest.approx(0.5)
    assert radiance_factor("lambertian", 60.0, 30.0, 90.0) == pytest.approx(0.5)
    assert radiance_factor("lambertian", 100.0, 30.0, 90.0) == 0.0
    with pytest.raises(ValueError):
        radiance_factor("hapke?", 0, 0, 0)
