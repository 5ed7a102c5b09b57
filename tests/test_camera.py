"""Detector chain against EMVA 1288 statistics and seed 001's budget.

Flat fields of 256 x 256 pixels: a variance estimate has relative
standard error sqrt(2/N) = 0.55 %, which sets the tolerances below."""

import numpy as np
import pytest

from conftest import load
from slsim.camera import DetectorModel, expose, fixed_pattern
from slsim.camera.chain import bloom_columns
from slsim.config.models import Stages

SHAPE = (256, 256)


def _model(**kw) -> DetectorModel:
    base = dict(full_well_e=2e4, read_noise_e=10.0, dark_current_e_per_s=0.0, gain_dn_per_e=0.2,
                black_offset_dn=20.0, adc_bits=12, prnu=0.0, dsnu=0.0, hot_pixel_fraction=0.0,
                hot_pixel_dark_current_e_per_s=0.0, fixed_pattern_seed=0, stages=Stages())
    base.update(kw)
    return DetectorModel(**base)


def test_photon_transfer_curve():
    """EMVA 1288: sigma_y^2 = K^2 sigma_d^2 + sigma_q^2 + K (mu_y - mu_y,dark),
    slope K, intercept K^2 sigma_d^2 + 1/12 DN^2."""
    m = _model()
    rng = np.random.default_rng(1)
    dark = [expose(np.zeros(SHAPE), 1.0, m, rng).dn.astype(float) for _ in range(2)]
    mu_dark = np.mean(dark)
    means, variances = [], []
    for level in np.linspace(500, 14000, 10):
        a, b = (expose(np.full(SHAPE, level), 1.0, m, rng).dn.astype(float) for _ in range(2))
        means.append((a.mean() + b.mean()) / 2 - mu_dark)
        variances.append(np.var(a - b) / 2)  # temporal variance, fixed patterns cancel
    expected = m.gain_dn_per_e**2 * m.read_noise_e**2 + 1 / 12
    # Each variance has standard error sqrt(2/N) x itself: weight the fit by it.
    n = SHAPE[0] * SHAPE[1]
    sigma = np.array(variances) * np.sqrt(2 / n)
    (slope, intercept), cov = np.polyfit(means, variances, 1, w=1 / sigma, cov="unscaled")
    assert slope == pytest.approx(m.gain_dn_per_e, rel=0.02)
    assert abs(intercept - expected) < 4 * np.sqrt(cov[1, 1])
    # The dark frames pin the intercept directly.
    assert np.var(dark[0] - dark[1]) / 2 == pytest.approx(expected, rel=4 * np.sqrt(2 / n))


def test_seed_001_snr_from_simulated_frames():
    """Full well 1e5 e-, read 19 e-, 8-bit quantisation of the full well ->
    SNR = 1e5 / sqrt(1e5 + 19^2 + 113^2) = 297. The ADC gets a 9th bit so the
    mean signal (at full scale) is not clipped; the code step is 8-bit's."""
    m = _model(full_well_e=1e5, read_noise_e=19.0, gain_dn_per_e=255 / 1e5, black_offset_dn=10.0, adc_bits=9,
               stages=Stages(full_well=False))
    rng = np.random.default_rng(2)
    frames = [expose(np.full(SHAPE, 1e5), 1.0, m, rng).dn.astype(float) for _ in range(2)]
    signal_dn = frames[0].mean() - m.black_offset_dn
    noise_dn = np.sqrt(np.var(frames[0] - frames[1]) / 2)
    assert signal_dn / noise_dn == pytest.approx(297, rel=0.02)


def test_seed_001_scene_detector_defaults():
    m = DetectorModel.from_scene(load("pixl_sparse"))
    assert m.gain_dn_per_e == pytest.approx(255 / 1e5)
    assert m.dark_current_e_per_s == pytest.approx(2.0)  # 2 e-/s at 10 C, sensor at 10 C


def test_dark_signal_scales_with_exposure_and_temperature():
    rng = np.random.default_rng(3)
    m = _model(dark_current_e_per_s=50.0, stages=Stages(read_noise=False, adc=False))
    one = expose(np.zeros(SHAPE), 1.0, m, rng).electrons.mean()
    two = expose(np.zeros(SHAPE), 2.0, m, rng).electrons.mean()
    assert one == pytest.approx(50.0, rel=0.01) and two == pytest.approx(100.0, rel=0.01)
    # Poisson dark charge: variance equals the mean.
    assert np.var(expose(np.zeros(SHAPE), 1.0, m, rng).electrons) == pytest.approx(50.0, rel=0.03)
    # One doubling temperature warmer, twice the dark current.
    from slsim.physics.sensor import dark_current_e_per_s

    assert dark_current_e_per_s(50.0, 26.3, 20.0, 6.3) == pytest.approx(100.0)


def test_blooming_conserves_charge_and_clipping_clips():
    fw = 1000.0
    q = np.zeros((50, 5))
    q[25, 2] = 10 * fw
    bloomed, lost = bloom_columns(q, fw)
    assert bloomed.max() <= fw + 1e-9 and lost == 0.0
    assert bloomed.sum() == pytest.approx(q.sum())
    assert np.all(bloomed[:, [0, 1, 3, 4]] == 0)  # along the column only
    assert np.count_nonzero(bloomed[:, 2]) >= 10
    # Near the top edge charge spills off the array and is accounted for.
    q2 = np.zeros((6, 1))
    q2[0, 0] = 10 * fw
    b2, lost2 = bloom_columns(q2, fw)
    assert b2.sum() + lost2 == pytest.approx(q2.sum()) and lost2 > 0
    # Without blooming the excess is clipped.
    m = _model(full_well_e=fw, stages=Stages(photon_shot_noise=False, blooming=False, read_noise=False,
                                             adc=False))
    frame = expose(q, 1.0, m, np.random.default_rng(0))
    assert frame.electrons.max() == fw and frame.charge_lost_e == pytest.approx(9 * fw)


def test_prnu_and_dsnu_are_fixed_patterns():
    m = _model(prnu=0.02, dsnu=0.3, dark_current_e_per_s=10.0)
    p1, p2 = fixed_pattern(m, SHAPE), fixed_pattern(m, SHAPE)
    assert np.array_equal(p1.gain, p2.gain)
    assert np.std(p1.gain) == pytest.approx(0.02, rel=0.02)
    assert np.std(p1.dark_e_per_s) / 10.0 == pytest.approx(0.3, rel=0.03)
    # Hot pixels: the configured fraction, at their own dark current.
    from slsim.camera.chain import dark_current_map

    m3 = _model(dark_current_e_per_s=10.0, hot_pixel_fraction=0.01, hot_pixel_dark_current_e_per_s=500.0)
    p3 = fixed_pattern(m3, SHAPE)
    dark = dark_current_map(m3, p3, hot_pixels=True)
    assert p3.hot.mean() == pytest.approx(0.01, rel=0.1) and np.all(dark[p3.hot] == 500.0)
    assert dark_current_map(m3, p3, hot_pixels=False) == 10.0
    # Spatial variance of a flat field grows as (prnu * mu)^2 on top of shot noise.
    m2 = _model(prnu=0.02, stages=Stages(read_noise=False, adc=False))
    f = expose(np.full(SHAPE, 1e4), 1.0, m2, np.random.default_rng(4)).electrons
    assert np.var(f) == pytest.approx(1e4 + (0.02 * 1e4) ** 2, rel=0.03)


def test_same_seed_same_frame_other_seed_independent_noise():
    m = _model()
    rate = np.full(SHAPE, 5000.0)
    a = expose(rate, 1.0, m, np.random.default_rng([7, 0])).dn
    b = expose(rate, 1.0, m, np.random.default_rng([7, 0])).dn
    c = expose(rate, 1.0, m, np.random.default_rng([8, 0])).dn
    assert np.array_equal(a, b)
    r = np.corrcoef((a - a.mean()).ravel(), (c - c.mean()).ravel())[0, 1]
    assert abs(r) < 4 / np.sqrt(a.size)


def test_adc_saturates_and_rejects_negative_exposure():
    m = _model(adc_bits=8, gain_dn_per_e=1.0)
    assert expose(np.full((4, 4), 1e6), 1.0, m, np.random.default_rng(0)).dn.max() == 255
    with pytest.raises(ValueError):
        expose(np.zeros((2, 2)), -1.0, m, np.random.default_rng(0))


def test_auto_exposure_hits_the_target():
    from slsim.camera import auto_exposure_s

    m = _model(adc_bits=8, gain_dn_per_e=255 / 2e4, black_offset_dn=0.0, read_noise_e=0.0)
    rate = np.zeros(SHAPE)
    rate[100:103, 100:103] = 1e6
    t = auto_exposure_s(rate, m, 230.0)
    frame = expose(rate, t, m, np.random.default_rng(0))
    assert abs(int(frame.dn.max()) - 230) <= 3
