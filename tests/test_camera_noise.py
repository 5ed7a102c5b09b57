"""Keyed shot and read noise (slsim.camera.noise) against numbers it did
not make: the Poisson and normal laws (moments, scipy.stats' pmf and cdf,
scipy's log-pmf), the EMVA 1288 photon-transfer curve through the chain,
and the properties a counter-based sampler promises -- the same bytes for
the same key on any thread count, every pixel's draw its own, frames and
streams independent.

Tolerances come from the sample size: a mean of N Poisson(lambda) counts
has standard error sqrt(lambda / N), their variance sqrt((lambda +
2 lambda^2) / N) (Poisson's fourth central moment is lambda + 3
lambda^2); a correlation of N independent pairs ~ N(0, 1/N). Bounds are 5
sigma (4 for correlations); each test draws with one fixed key, so it
passes or fails the same way every run.
"""

import math

import numpy as np
import pytest
from scipy import stats

from slsim.camera import expose, noise
from slsim.camera.noise import NoiseKey
from support import detector_model

N = 1 << 20  # samples per law: a few chunks, both the one- and several-thread chunking
KEY = NoiseKey(seed=20240611, frame=3)


def _moments_ok(x: np.ndarray, lam: float):
    n = x.size
    mean_se = math.sqrt(lam / n)
    var_se = math.sqrt((lam + 2 * lam**2) / n)
    assert abs(x.mean() - lam) < 5 * mean_se, (lam, x.mean(), mean_se)
    assert abs(x.var() - lam) < 5 * var_se, (lam, x.var(), var_se)


def _chi_square_p(counts: np.ndarray, lam: float) -> float:
    """Pearson's chi-square of the counts against scipy's Poisson pmf,
    on bins of >= 20 expected counts (tails pooled)."""
    n = counts.size
    lo, hi = int(stats.poisson.ppf(1e-6, lam)), int(stats.poisson.ppf(1 - 1e-6, lam))
    edges = [lo]
    while edges[-1] < hi:  # grow each bin until it expects >= 20 counts
        k = edges[-1] + 1
        while k <= hi and n * (stats.poisson.cdf(k - 1, lam) - stats.poisson.cdf(edges[-1] - 1, lam)) < 20:
            k += 1
        edges.append(k)
    expected = n * np.diff(stats.poisson.cdf(np.array(edges) - 1, lam))
    expected[0] += n * stats.poisson.cdf(lo - 1, lam)  # below lo into the first bin
    expected[-1] += n * stats.poisson.sf(edges[-1] - 1, lam)  # above into the last
    observed = np.histogram(np.clip(counts, lo, edges[-1] - 1), bins=np.array(edges) - 0.5)[0]
    assert observed.sum() == n
    chi2 = ((observed - expected) ** 2 / expected).sum()
    return stats.chi2.sf(chi2, df=len(expected) - 1)


# --------------------------------------------------------------------------- the Poisson law
@pytest.mark.parametrize("lam", [0.5, 5.0, 19.99, 20.0, 30.0, 1e3, 1e5])
def test_poisson_mean_and_variance_are_lambda(lam):
    """Inversion below 20, PTRS from 20 (both sides of the boundary)."""
    x = noise.poisson(np.full(N, lam), KEY)
    assert x.dtype == np.float64 and np.array_equal(x, np.floor(x)) and x.min() >= 0
    _moments_ok(x, lam)


@pytest.mark.parametrize("lam", [0.5, 12.0, 19.99, 20.0, 45.0, 2000.0])
def test_poisson_fits_scipys_pmf(lam):
    """Chi-square goodness of fit, p > 1e-3, inversion and PTRS."""
    x = noise.poisson(np.full(N, lam), KEY)
    assert _chi_square_p(x, lam) > 1e-3


def test_large_means_keep_their_moments():
    """Far above a sensor's full well: the acceptance test does not cancel."""
    for lam in (1e8, 1e12):
        x = noise.poisson(np.full(1 << 18, lam), KEY)
        _moments_ok(x, lam)


def test_a_frame_of_mixed_means_has_each_pixels_law():
    """Zeros, inversion and PTRS in the same chunks: every class keeps its
    moments, zero means give exactly 0."""
    lam = np.array([0.0, 0.5, 7.0, 25.0, 800.0])[np.arange(N) % 5]
    x = noise.poisson(lam, KEY)
    assert not x[lam == 0].any()
    for v in (0.5, 7.0, 25.0, 800.0):
        _moments_ok(x[lam == v], v)


def test_log_pmf_matches_scipy():
    k = np.array([0, 1, 5, 15, 16, 17, 20, 100, 1000, 999_000, 10**6, 1_001_000, 10**9 + 3 * 31623])
    for lam in (10.0, 37.5, 1e3, 1e6, 1e9):
        ref = stats.poisson.logpmf(k, lam)
        got = noise.log_poisson_pmf(k, lam)
        ok = ref > -700  # where the pmf is a float at all
        # scipy's logpmf itself loses digits as -lambda + k log lambda - log k! cancels:
        # allow 1e-13 relative plus its rounding, eps x lambda x 8
        tol = 1e-13 * np.abs(ref[ok]) + 8 * np.finfo(float).eps * lam
        assert np.all(np.abs(got[ok] - ref[ok]) <= tol), (lam, got[ok] - ref[ok])


def test_log_pmf_at_large_lambda_meets_stirling():
    """At k = lambda (a whole number) log p = -log(2 pi lambda) / 2 -
    1 / (12 lambda) + O(lambda^-3) (Stirling), and p(k + 1) / p(k) =
    lambda / (k + 1) -- where the naive sum of terms ~ k log k would leave
    no digit. The form's error is a few eps |k - lambda| (absolute)."""
    eps = np.finfo(float).eps
    for lam in (1e8, 1e12, 1e15):
        got = noise.log_poisson_pmf(lam, lam)
        assert got == pytest.approx(-0.5 * math.log(2 * math.pi * lam) - 1 / (12 * lam), abs=1e-12)
        k = lam + np.floor(np.array([-8.0, -1.0, 0.0, 1.0, 7.0, 20.0]) * math.sqrt(lam))
        step = noise.log_poisson_pmf(k + 1, lam) - noise.log_poisson_pmf(k, lam)
        tol = 16 * eps * (np.abs(k - lam) + 1) + 1e-13
        assert np.all(np.abs(step - np.log(lam / (k + 1))) <= tol), lam


def _ptrs_reference(lam: float, i: int, key: NoiseKey) -> int:
    """Hoermann's PTRS [HORMANN1993] as printed, scalar, with log k! from
    math.lgamma, on the sampler's uniforms: try r takes draws 2r and 2r + 1."""
    slam, loglam = math.sqrt(lam), math.log(lam)
    b = 0.931 + 2.53 * slam
    a = -0.059 + 0.02483 * b
    alpha = 1.1239 + 1.1328 / (b - 3.4)
    v_r = 0.9277 - 3.6224 / (b - 2)
    for r in range(1000):
        u = float(noise.uniform(key, noise.SHOT_STREAM, 2 * r, [i])[0]) - 0.5
        v = float(noise.uniform(key, noise.SHOT_STREAM, 2 * r + 1, [i])[0])
        us = 0.5 - abs(u)
        k = math.floor((2 * a / us + b) * u + lam + 0.43)
        if us >= 0.07 and v <= v_r:
            return k
        if k < 0 or (us < 0.013 and v > us):
            continue
        if math.log(v * alpha / (a / (us * us) + b)) <= -lam + k * loglam - math.lgamma(k + 1):
            return k
    raise AssertionError("no acceptance")


def test_the_samplers_are_the_published_algorithms_on_their_uniforms():
    """Inversion gives scipy's Poisson quantile of draw 0; PTRS gives what a
    scalar transcription of the paper gives on draws 2r, 2r + 1 -- pixel by
    pixel, across chunk boundaries and rejection rounds."""
    n = 3 * noise.CHUNK
    idx = np.arange(n)
    for lam in (0.5, 7.3, 19.9):
        x = noise.poisson(np.full(n, lam), KEY)
        u = noise.uniform(KEY, noise.SHOT_STREAM, 0, idx)
        assert np.array_equal(x, stats.poisson.ppf(u, lam))
    rng = np.random.default_rng(3)
    lam = rng.choice([20.0, 31.7, 1234.5, 1e5], size=n)
    x = noise.poisson(lam, KEY)
    for i in rng.choice(n, 1500, replace=False):
        assert x[i] == _ptrs_reference(lam[i], int(i), KEY), i


def test_refuses_means_that_are_not_finite_and_non_negative():
    for bad in (-1.0, np.nan, np.inf, 2 * noise.MAX_MEAN):
        lam = np.ones(1000)
        lam[500] = bad
        with pytest.raises(ValueError, match="Poisson mean"):
            noise.poisson(lam, KEY)
    with pytest.raises(TypeError):
        noise.poisson(np.ones(3), np.random.default_rng(0))
    for bad in (-1, 2**64, 1.5, True):
        with pytest.raises(ValueError):
            NoiseKey(bad, 0)


def test_zero_means_draw_nothing_and_empty_frames_work():
    assert not noise.poisson(np.zeros((300, 400)), KEY).any()
    assert noise.poisson(np.zeros((0, 5)), KEY).shape == (0, 5)
    assert noise.normal((0, 5), KEY).shape == (0, 5)


# --------------------------------------------------------------------------- the normal law
def test_read_noise_is_normal():
    sigma = 12.0
    z = noise.normal(N, KEY, sigma)
    assert abs(z.mean()) < 5 * sigma / math.sqrt(N)
    assert abs(z.var() / sigma**2 - 1) < 5 * math.sqrt(2 / N)
    assert stats.kstest(z / sigma, "norm").pvalue > 1e-3
    # Tails: the share beyond 4 sigma, Binomial(N, 2 Phi(-4)).
    p4 = 2 * stats.norm.sf(4)
    assert abs(np.count_nonzero(np.abs(z) > 4 * sigma) - N * p4) < 5 * math.sqrt(N * p4)


def test_read_noise_is_the_polar_method_on_its_uniforms():
    """Marsaglia and Bray's polar method, scalar, on try r's draw r of the
    pair: x from its low, y from its high 32 bits, (w + 1/2) 2^-31 as
    signed integers; pixel 2m gets x, pixel 2m + 1 gets y."""
    n = 2 * noise.CHUNK + 10
    z = noise.normal(n, KEY, 3.0)
    for m in np.random.default_rng(4).choice(n // 2, 800, replace=False):
        for r in range(1000):
            b = int(noise.bits(KEY, noise.READ_STREAM, r, [m])[0])
            lo, hi = b & 0xFFFFFFFF, b >> 32
            x, y = ((w - (w >> 31 << 32) + 0.5) * 2.0**-31 for w in (lo, hi))  # as int32
            s = x * x + y * y
            if 0 < s < 1:
                break
        f = 3.0 * math.sqrt(-2 * math.log(s) / s)
        assert z[2 * m] == pytest.approx(x * f, rel=1e-13) and z[2 * m + 1] == pytest.approx(y * f, rel=1e-13)


def test_odd_sizes_and_shapes():
    z = noise.normal((3, 7), KEY, 2.0)
    assert z.shape == (3, 7)
    # A pixel's number does not depend on the frame's size or shape.
    assert np.array_equal(z.ravel(), noise.normal(22, KEY, 2.0)[:21])
    assert np.array_equal(noise.normal(N + 1, KEY)[:N], noise.normal(N, KEY))


def test_uniforms_are_uniform_on_the_open_interval():
    u = noise.uniform(KEY, noise.SHOT_STREAM, 0, np.arange(N))
    # The 32-bit halves of the raw bits (the read noise's uniforms) too.
    b = noise.bits(KEY, noise.READ_STREAM, 0, np.arange(N))
    for half in (b & np.uint64(0xFFFFFFFF), b >> np.uint64(32)):
        assert stats.kstest((half + 0.5) / 2.0**32, "uniform").pvalue > 1e-3
    assert 0 < u.min() and u.max() < 1
    assert stats.kstest(u, "uniform").pvalue > 1e-3
    # Lag-1 correlation of neighbouring pixels ~ N(0, 1/N).
    assert abs(np.corrcoef(u[1:], u[:-1])[0, 1]) < 4 / math.sqrt(N)


# --------------------------------------------------------------------------- keyed: determinism and locality
def _mixed_frame(shape=(480, 640)) -> np.ndarray:
    """Zeros, faint, mid and bright pixels mixed across chunk boundaries."""
    rng = np.random.default_rng(11)
    lam = rng.choice([0.0, 0.3, 4.0, 19.5, 21.0, 3e3], size=shape)
    lam *= rng.uniform(0.9, 1.1, size=shape)
    return lam


def test_same_key_same_bytes_on_any_thread_count():
    lam = _mixed_frame()
    a = noise.poisson(lam, KEY, threads=1)
    z = noise.normal(lam.shape, KEY, 7.0, threads=1)
    for threads in (2, 3):
        assert noise.poisson(lam, KEY, threads=threads).tobytes() == a.tobytes()
        assert noise.normal(lam.shape, KEY, 7.0, threads=threads).tobytes() == z.tobytes()
    assert noise.poisson(lam, NoiseKey(KEY.seed, KEY.frame)).tobytes() == a.tobytes()
    # In place (``out`` the mean itself) gives the same.
    b = lam.copy()
    noise.poisson(b, KEY, out=b)
    assert b.tobytes() == a.tobytes()


def test_changing_one_pixel_leaves_every_other_pixel_as_it_was():
    """The property numpy's Generator.poisson lacks: a pixel's draw is a
    function of the key, its index and its own mean."""
    lam = _mixed_frame()
    a = noise.poisson(lam, KEY)
    for i, v in ((1000, 1e4), (1000, 0.0), (77_777, 2.5), (200_001, 40.0)):  # other methods, zero
        changed = lam.copy()
        changed.flat[i] = v
        b = noise.poisson(changed, KEY)
        others = np.arange(lam.size) != i
        assert np.array_equal(a.ravel()[others], b.ravel()[others]), (i, v)
    # A whole region brightened: outside it nothing changes.
    changed = lam.copy()
    changed[100:200, 300:400] *= 50
    b = noise.poisson(changed, KEY)
    outside = np.ones(lam.shape, bool)
    outside[100:200, 300:400] = False
    assert np.array_equal(a[outside], b[outside])
    assert not np.array_equal(a[~outside], b[~outside])
    # numpy's sampler, for contrast: one pixel reshuffles the rest.
    g1 = np.random.default_rng(5).poisson(lam)
    changed = lam.copy()
    changed.flat[1000] = 1e4
    g2 = np.random.default_rng(5).poisson(changed)
    assert not np.array_equal(g1.ravel()[1001:], g2.ravel()[1001:])


def test_frames_and_streams_are_uncorrelated():
    lam = np.full(N, 50.0)
    bound = 4 / math.sqrt(N)
    f0 = noise.poisson(lam, NoiseKey(1, 0))
    f1 = noise.poisson(lam, NoiseKey(1, 1))
    s1 = noise.poisson(lam, NoiseKey(2, 0))
    other_stream = noise.poisson(lam, NoiseKey(1, 0), stream=noise.READ_STREAM)
    read = noise.normal(N, NoiseKey(1, 0))
    read1 = noise.normal(N, NoiseKey(1, 1))
    for a, b in ((f0, f1), (f0, s1), (f0, other_stream), (f0, read), (read, read1)):
        assert abs(np.corrcoef(a, b)[0, 1]) < bound
    # Different frames differ (equal by chance: P ~ 0).
    assert not np.array_equal(f0, f1)


# --------------------------------------------------------------------------- through the chain
SHAPE = (256, 256)
PIX = SHAPE[0] * SHAPE[1]


_model = detector_model


def test_photon_transfer_curve_with_keyed_noise():
    """EMVA 1288 through the whole chain, keyed noise, a new frame number
    per exposure: sigma_y^2 = K^2 sigma_d^2 + 1/12 + K (mu_y - mu_y,dark),
    slope K = 0.2, intercept 0.2^2 10^2 + 1/12 DN^2."""
    m = _model()
    frames = iter(range(1000))

    def shot(level):
        return expose(np.full(SHAPE, float(level)), 1.0, m, NoiseKey(7, next(frames))).dn.astype(float)

    dark = [shot(0) for _ in range(2)]
    mu_dark = np.mean(dark)
    means, variances = [], []
    for level in np.linspace(500, 14000, 10):
        a, b = shot(level), shot(level)
        means.append((a.mean() + b.mean()) / 2 - mu_dark)
        variances.append(np.var(a - b) / 2)
    expected = 0.2**2 * 10.0**2 + 1 / 12
    sigma = np.array(variances) * np.sqrt(2 / PIX)
    (slope, intercept), cov = np.polyfit(means, variances, 1, w=1 / sigma, cov="unscaled")
    assert abs(slope - 0.2) < 4 * np.sqrt(cov[0, 0])
    assert abs(intercept - expected) < 4 * np.sqrt(cov[1, 1])
    assert np.var(dark[0] - dark[1]) / 2 == pytest.approx(expected, rel=4 * np.sqrt(2 / PIX))


def test_expose_with_a_key_is_reproducible_and_local():
    m = _model(dark_current_e_per_s=50.0, prnu=0.01, dsnu=0.1, hot_pixel_fraction=0.001,
               hot_pixel_dark_current_e_per_s=1e4)
    rate = np.full(SHAPE, 3000.0)
    a = expose(rate, 1.0, m, NoiseKey(3, 0))
    b = expose(rate, 1.0, m, NoiseKey(3, 0))
    assert np.array_equal(a.dn, b.dn) and np.array_equal(a.electrons, b.electrons)
    # Other frames: independent temporal noise (a uniform sensor, so no
    # fixed pattern is common to both).
    flat = _model(dark_current_e_per_s=50.0)
    a0, a1 = (expose(rate, 1.0, flat, NoiseKey(3, f)).dn.astype(float) for f in (0, 1))
    assert abs(np.corrcoef(a0.ravel(), a1.ravel())[0, 1]) < 4 / math.sqrt(PIX)
    # Light on one pixel (below the full well: no blooming) leaves the rest alone.
    lit = rate.copy()
    lit[100, 100] = 15000.0
    d = expose(lit, 1.0, m, NoiseKey(3, 0))
    others = np.ones(SHAPE, bool)
    others[100, 100] = False
    assert np.array_equal(a.dn[others], d.dn[others])
    assert np.array_equal(a.electrons[others], d.electrons[others])
