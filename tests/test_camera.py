"""Detector chain against EMVA 1288 statistics and seed 001's budget.

Flat fields of 256 x 256 pixels: a variance estimate has relative
standard error sqrt(2/N) = 0.55 %, which sets the tolerances below."""

from dataclasses import replace

import numpy as np
import pytest

from support import load, detector_model
from slsim.camera import DetectorModel, expose, fixed_pattern
from slsim.camera.chain import bloom_columns, dark_current_map
from slsim.config.models import Stages

SHAPE = (256, 256)
N = SHAPE[0] * SHAPE[1]
NOISE_FREE = Stages(photon_shot_noise=False, dark_current=False, prnu=False, full_well=False, read_noise=False)


_model = detector_model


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
    expected = 0.2**2 * 10.0**2 + 1 / 12
    # Each variance has standard error sqrt(2/N) x itself: weight the fit by it.
    sigma = np.array(variances) * np.sqrt(2 / N)
    (slope, intercept), cov = np.polyfit(means, variances, 1, w=1 / sigma, cov="unscaled")
    assert abs(slope - 0.2) < 4 * np.sqrt(cov[0, 0])
    assert abs(intercept - expected) < 4 * np.sqrt(cov[1, 1])
    # The dark frames pin the intercept directly.
    assert np.var(dark[0] - dark[1]) / 2 == pytest.approx(expected, rel=4 * np.sqrt(2 / N))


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
    # The noise estimate has relative error sqrt(1/(2N)) = 0.28 %; 297 is
    # rounded to 3 figures (0.17 %): 4 sigma + rounding ~ 1.3 %.
    assert signal_dn / noise_dn == pytest.approx(297, rel=0.013)


def test_seed_001_scene_detector_defaults():
    m = DetectorModel.from_scene(load("pixl_sparse"))
    assert m.gain_dn_per_e == pytest.approx(255 / 1e5)  # 1e5 e- onto 8-bit full scale
    assert m.max_dn == 255
    assert m.dark_current_e_per_s == pytest.approx(2.0)  # 2 e-/s at 10 C, sensor at 10 C


def test_adc_quantisation_noise_is_seed_001s_113_electrons():
    """EMVA 1288: a noise-free signal spread uniformly over many codes is
    rounded with an error uniform over one code, std 1/sqrt(12) DN = 1/(K
    sqrt 12) e-; for seed 001 (1e5 e- into 8 bits, K = 255/1e5) 113.2 e-,
    the paper's 113 e-."""
    m = DetectorModel.from_scene(load("pixl_sparse"))
    m = replace(m, stages=NOISE_FREE)
    q = np.random.default_rng(9).uniform(0.0, 1e5, (1000, 1000))
    dn = expose(q, 1.0, m, np.random.default_rng(0)).dn.astype(float)
    error_dn = dn - m.black_offset_dn - q * 255 / 1e5
    error_e = error_dn * 1e5 / 255
    n = q.size
    # A uniform variable's sample std has relative standard error
    # sqrt((kurtosis - 1) / 4n) = sqrt(0.2 / n) = 0.045 % for n = 1e6: 4 sigma
    # = 0.18 %, tight enough to tell the 1/K step from a 2^N / full-well one
    # (112.8 e-, 0.4 % lower).
    rel = 4 * np.sqrt(0.2 / n)
    assert np.std(error_dn) == pytest.approx(1 / np.sqrt(12), rel=rel)
    assert np.std(error_e) == pytest.approx(1e5 / (255 * np.sqrt(12)), rel=rel)
    # Seed 001 quotes 113 e- to 3 figures (+-0.5 e-).
    assert abs(np.std(error_e) - 113) < 0.5 + rel * 113
    # Rounding to the nearest code: no bias (std of the mean 0.29 / sqrt(n) DN).
    assert abs(np.mean(error_dn)) < 4 / np.sqrt(12 * n)


def test_dark_signal_scales_with_exposure_and_temperature():
    rng = np.random.default_rng(3)
    m = _model(dark_current_e_per_s=50.0, stages=Stages(read_noise=False, adc=False))
    one = expose(np.zeros(SHAPE), 1.0, m, rng).electrons
    two = expose(np.zeros(SHAPE), 2.0, m, rng).electrons
    # Poisson means: standard error sqrt(mu / N), 4 sigma.
    assert abs(one.mean() - 50.0) < 4 * np.sqrt(50.0 / N)
    assert abs(two.mean() - 100.0) < 4 * np.sqrt(100.0 / N)
    # Poisson dark charge: variance equals the mean; the sample variance of
    # a Poisson variable has relative standard error sqrt((1/mu + 2) / N).
    assert np.var(one) == pytest.approx(50.0, rel=4 * np.sqrt((1 / 50 + 2) / N))
    # One doubling temperature warmer, twice the dark current.
    from slsim.physics.sensor import dark_current_e_per_s

    assert dark_current_e_per_s(50.0, 26.3, 20.0, 6.3) == pytest.approx(100.0)


@pytest.mark.parametrize("delta_c, factor", [(6.3, 2.0), (-6.3, 0.5), (12.6, 4.0)])
def test_a_sensor_off_its_dark_reference_temperature(delta_c, factor):
    """The shipped scenes run their sensors at the dark-current reference
    temperature, where a swapped (T, T_ref) is invisible. PIXL's sensor
    (2 e-/s at 10 C, doubling every 6.3 C) run 6.3 C warmer must give
    4 e-/s, 6.3 C colder 1 e-/s, 12.6 C warmer 8 e-/s, in the detector chain
    built from the scene and in the dark frames it exposes; moving the
    reference instead of the sensor must go the other way."""
    from support import with_overrides

    base = load("pixl_sparse")
    sensor = base.camera.sensor
    assert (sensor.dark_current_e_per_s, sensor.dark_reference_temperature_c, sensor.temperature_c,
            sensor.dark_doubling_temperature_c) == (2.0, 10.0, 10.0, 6.3)
    warm = with_overrides(base.model_dump(), {"camera.sensor.temperature_c": 10.0 + delta_c})
    m = DetectorModel.from_scene(warm)
    assert m.dark_current_e_per_s == pytest.approx(2.0 * factor, rel=1e-12)
    # The reference moved up by the same amount: the sensor is colder than it.
    ref_up = with_overrides(base.model_dump(), {"camera.sensor.dark_reference_temperature_c": 10.0 + delta_c})
    assert DetectorModel.from_scene(ref_up).dark_current_e_per_s == pytest.approx(2.0 / factor, rel=1e-12)
    # The dark frame's mean charge over 10 s: Poisson, 4 standard errors.
    m = replace(m, stages=Stages(read_noise=False, adc=False, prnu=False, hot_pixels=False))
    mu = 2.0 * factor * 10.0
    dark = expose(np.zeros(SHAPE), 10.0, m, np.random.default_rng(4)).electrons
    assert abs(dark.mean() - mu) < 4 * np.sqrt(mu / N)


# --------------------------------------------------------------------------- blooming
# Exact spill: the limit of spilling half up, half down, over and over. A
# run of full pixels a..b passes a unit of excess at x out of its bottom end
# with probability (x - a + 1) / (b - a + 2) (gambler's ruin), the rest out
# of its top. Expected columns below are worked by hand from that; float
# sums of a few hundred terms agree to ~1e-12 of the full well.
FW = 1000.0


@pytest.mark.parametrize("times_full", [10, 100])
def test_one_bright_pixel_fills_a_symmetric_run(times_full):
    """A pixel holding m full wells in an empty column fills a run of L full
    pixels centred on it, which sends (m - L)/2 full wells to each end; that
    must not exceed one well, so L is the least odd number >= m - 2
    (m = 10: 9, m = 100: 99), leaving half a well at each end."""
    q = np.zeros((200, 3))
    q[100, 1] = times_full * FW
    bloomed, lost = bloom_columns(q, FW)
    half = (times_full - 1) // 2  # L = 2 half + 1
    expected = np.zeros(200)
    expected[100 - half:100 + half + 1] = FW
    expected[[100 - half - 1, 100 + half + 1]] = FW / 2
    np.testing.assert_allclose(bloomed[:, 1], expected, rtol=0, atol=1e-9 * FW)
    assert np.all(bloomed[:, [0, 2]] == 0)  # along the column only
    assert lost == 0.0


def test_ten_thousand_full_wells_fill_the_column_and_the_rest_leaves_it():
    q = np.zeros((50, 2))
    q[25, 0] = 1e4 * FW
    bloomed, lost = bloom_columns(q, FW)
    assert np.all(bloomed[:, 0] == FW) and np.all(bloomed[:, 1] == 0)
    assert lost == pytest.approx((1e4 - 50) * FW, rel=1e-12)


def test_a_saturated_column_stays_full_and_loses_all_its_excess():
    q = np.empty((30, 2))
    q[:, 0] = 5 * FW
    q[:, 1] = FW * np.linspace(1.5, 40, 30)
    bloomed, lost = bloom_columns(q, FW)
    assert np.all(bloomed == FW)
    assert lost == pytest.approx(q.sum() - 60 * FW, rel=1e-12)


def test_run_splits_its_excess_by_gamblers_ruin():
    """Rows 1-5 full, 1.2 wells extra at row 2 (second of the run of 5):
    out of the bottom with probability 2/6 (0.4 wells to row 6), out of the
    top 4/6 (0.8 wells to row 0); both ends stay below the well."""
    q = FW * np.array([[0.0, 1, 2.2, 1, 1, 1, 0]]).T
    bloomed, lost = bloom_columns(q, FW)
    np.testing.assert_allclose(bloomed[:, 0], FW * np.array([0.8, 1, 1, 1, 1, 1, 0.4]), rtol=0, atol=1e-12 * FW)
    assert lost == 0.0


def test_neighbouring_spots_merge_into_one_run():
    """10 wells at row 20 and 4 at row 23 each overflow into the other: one
    run. With rows 15-27 full (13 pixels, excess 9 + 3 - 11 = 1 well),
    gambler's ruin sends (9 x 6 + 3 x 9 - (91 - 15)) / 14 = 5/14 well to row
    28 and 9/14 to row 14, both below the well: the (unique) limit."""
    q = np.zeros((60, 1))
    q[20, 0], q[23, 0] = 10 * FW, 4 * FW
    bloomed, lost = bloom_columns(q, FW)
    expected = np.zeros(60)
    expected[15:28] = FW
    expected[14], expected[28] = 9 / 14 * FW, 5 / 14 * FW
    np.testing.assert_allclose(bloomed[:, 0], expected, rtol=0, atol=1e-12 * FW)
    assert lost == 0.0


def test_blooming_is_the_limit_of_repeated_half_spills():
    """Against the physical process itself, run to convergence: charge above
    the well spills half up, half down, until under 1e-13 wells is over.
    What is still to spill then bounds the difference (~1e-11 wells)."""
    rng = np.random.default_rng(5)
    q = FW * rng.random((20, 6))
    q[rng.random(q.shape) < 0.2] *= 3.0
    q[0, 3], q[-1, 4] = 6 * FW, 6 * FW  # spills off the top and bottom
    ref, ref_lost = q.copy(), 0.0
    while (excess := np.clip(ref - FW, 0.0, None)).sum() > 1e-13 * FW:
        ref -= excess
        ref_lost += (excess[0].sum() + excess[-1].sum()) / 2
        ref[1:] += excess[:-1] / 2
        ref[:-1] += excess[1:] / 2
    bloomed, lost = bloom_columns(q, FW)
    np.testing.assert_allclose(bloomed, ref, rtol=0, atol=1e-9 * FW)
    assert lost == pytest.approx(ref_lost, abs=1e-9 * FW)
    assert bloomed.max() <= FW
    assert bloomed.sum() + lost == pytest.approx(q.sum(), rel=1e-12)


def test_expose_blooms_and_clips_with_conserved_charge():
    q = np.zeros((50, 5))
    q[25, 2] = 100 * FW
    exact = _model(full_well_e=FW, stages=Stages(photon_shot_noise=False, read_noise=False, adc=False))
    frame = expose(q, 1.0, exact, np.random.default_rng(0))
    # 100 wells in a 50-row column: all full, the other 50 wells leave it.
    assert np.all(frame.electrons[:, 2] == FW) and frame.charge_lost_e == pytest.approx(50 * FW)
    # Without blooming the excess is clipped.
    m = replace(exact, stages=Stages(photon_shot_noise=False, blooming=False, read_noise=False, adc=False))
    frame = expose(q, 1.0, m, np.random.default_rng(0))
    assert frame.electrons.max() == FW and np.count_nonzero(frame.electrons) == 1
    assert frame.charge_lost_e == pytest.approx(99 * FW)


# --------------------------------------------------------------------------- fixed patterns
def test_prnu_and_dsnu_are_fixed_patterns():
    m = _model(prnu=0.02, dsnu=0.3, dark_current_e_per_s=10.0)
    p1, p2 = fixed_pattern(m, SHAPE), fixed_pattern(m, SHAPE)
    assert np.array_equal(p1.gain, p2.gain) and np.array_equal(p1.dark_e_per_s, p2.dark_e_per_s)
    # A normal sample's std has relative standard error 1/sqrt(2N) = 0.28 %;
    # 4 sigma. DSNU clips at zero 3.3 sigma below the mean: 0.04 % of the
    # pixels, a negligible change of the std.
    assert np.std(p1.gain) == pytest.approx(0.02, rel=4 / np.sqrt(2 * N))
    assert np.mean(p1.gain) == pytest.approx(1.0, abs=4 * 0.02 / np.sqrt(N))
    assert np.std(p1.dark_e_per_s) / 10.0 == pytest.approx(0.3, rel=4 / np.sqrt(2 * N))
    # Spatial variance of a flat field: (prnu mu)^2 on top of shot noise
    # (sample variance of this sum: relative standard error ~ sqrt(2/N)).
    m2 = _model(prnu=0.02, stages=Stages(read_noise=False, adc=False))
    f = expose(np.full(SHAPE, 1e4), 1.0, m2, np.random.default_rng(4)).electrons
    assert np.var(f) == pytest.approx(1e4 + (0.02 * 1e4) ** 2, rel=4 * np.sqrt(2 / N))


def test_hot_pixels_have_the_configured_rate():
    m = _model(dark_current_e_per_s=10.0, hot_pixel_fraction=0.01, hot_pixel_dark_current_e_per_s=500.0)
    p = fixed_pattern(m, SHAPE)
    dark = dark_current_map(m, p, hot_pixels=True)
    # Binomial fraction: standard error sqrt(f (1 - f) / N), 4 sigma.
    assert abs(p.hot.mean() - 0.01) < 4 * np.sqrt(0.01 * 0.99 / N)
    assert np.all(dark[p.hot] == 500.0) and np.all(dark[~p.hot] == 10.0)
    assert dark_current_map(m, p, hot_pixels=False) == 10.0


def test_each_fixed_pattern_has_its_own_stream():
    """Switching PRNU (or DSNU) on must not move the hot pixels or change
    the other maps."""
    base = _model(dark_current_e_per_s=10.0, dsnu=0.3, hot_pixel_fraction=0.01, hot_pixel_dark_current_e_per_s=1e3)
    without = fixed_pattern(base, SHAPE)
    with_prnu = fixed_pattern(replace(base, prnu=0.02), SHAPE)
    assert without.hot.any() and np.array_equal(with_prnu.hot, without.hot)
    assert np.array_equal(with_prnu.dark_e_per_s, without.dark_e_per_s)
    no_dsnu = fixed_pattern(replace(base, prnu=0.02, dsnu=0.0), SHAPE)
    assert np.array_equal(no_dsnu.hot, without.hot) and np.array_equal(no_dsnu.gain, with_prnu.gain)
    # Another sensor seed: other hot pixels (same by chance: P ~ 0).
    other = fixed_pattern(replace(base, fixed_pattern_seed=1), SHAPE)
    assert not np.array_equal(other.hot, without.hot)


# --------------------------------------------------------------------------- noise and exposure
def test_same_seed_same_frame_other_seed_independent_noise():
    m = _model()
    rate = np.full(SHAPE, 5000.0)
    a = expose(rate, 1.0, m, np.random.default_rng([7, 0])).dn
    b = expose(rate, 1.0, m, np.random.default_rng([7, 0])).dn
    c = expose(rate, 1.0, m, np.random.default_rng([8, 0])).dn
    assert np.array_equal(a, b)
    # Independent frames: correlation ~ N(0, 1/N), 4 sigma.
    r = np.corrcoef((a - a.mean()).ravel(), (c - c.mean()).ravel())[0, 1]
    assert abs(r) < 4 / np.sqrt(a.size)


def test_adc_rounds_to_the_nearest_code_and_saturates():
    m = _model(adc_bits=8, gain_dn_per_e=1.0, black_offset_dn=0.0, stages=NOISE_FREE)
    dn = expose(np.array([[-1e3, 0.49, 0.51, 254.49, 254.51, 1e6]]), 1.0, m, np.random.default_rng(0)).dn
    assert dn.tolist() == [[0, 0, 1, 254, 255, 255]]


def test_auto_exposure_hits_the_target():
    from slsim.camera import auto_exposure_s

    m = _model(adc_bits=8, gain_dn_per_e=255 / 2e4, black_offset_dn=0.0, read_noise_e=0.0)
    rate = np.zeros(SHAPE)
    rate[100:103, 100:103] = 1e6
    t = auto_exposure_s(rate, m, 230.0)
    frame = expose(rate, t, m, np.random.default_rng(0))
    # Every dot pixel is at the target on average: 230 DN is 1.8e4 e-, shot
    # noise 134 e- = 1.7 DN a pixel, 0.57 DN for the mean of 9; 4 sigma plus
    # half a code of rounding.
    assert abs(frame.dn[100:103, 100:103].mean() - 230) < 4 * 1.7 / 3 + 0.5
