"""The detector chain's stages and their composition (see package doc)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from slsim.camera import noise
from slsim.camera.noise import NoiseKey
from slsim.config.models import Scene, Stages
from slsim.physics.sensor import adc_max_code, quantisation_noise_e, scene_dark_current_e_per_s, system_gain_dn_per_e


@dataclass(frozen=True)
class DetectorModel:
    """Resolved detector numbers (SI, electrons, DN)."""

    full_well_e: float
    read_noise_e: float
    dark_current_e_per_s: float
    gain_dn_per_e: float
    black_offset_dn: float
    adc_bits: int
    prnu: float
    dsnu: float
    hot_pixel_fraction: float
    hot_pixel_dark_current_e_per_s: float
    fixed_pattern_seed: int
    stages: Stages

    @property
    def max_dn(self) -> int:
        """The ADC's top code, 2^N - 1."""
        return adc_max_code(self.adc_bits)

    @property
    def quantisation_noise_e(self) -> float:
        """Quantisation noise of one code step 1/K: 1 / (K sqrt 12) electrons [EMVA1288]."""
        return quantisation_noise_e(self.gain_dn_per_e)

    @classmethod
    def from_scene(cls, scene: Scene) -> "DetectorModel":
        s, det = scene.camera.sensor, scene.camera.detector
        return cls(s.full_well_e, s.read_noise_e, scene_dark_current_e_per_s(scene), system_gain_dn_per_e(scene),
                   det.black_offset_dn, s.adc_bits,
                   det.prnu, det.dsnu, det.hot_pixel_fraction, det.hot_pixel_dark_current_e_per_s,
                   det.fixed_pattern_seed, det.stages)


@dataclass(frozen=True)
class FixedPattern:
    """Per-pixel fixed patterns of one sensor: gain (PRNU), dark current
    (DSNU) and the hot-pixel mask."""

    gain: np.ndarray
    dark_e_per_s: np.ndarray
    hot: np.ndarray

    def rows(self, y0: int, y1: int) -> "FixedPattern":
        """The patterns of image rows ``y0 .. y1 - 1`` (a band exposed on
        its own, keyed with ``NoiseKey(first_pixel=y0 * width)``)."""
        return FixedPattern(self.gain[y0:y1], self.dark_e_per_s[y0:y1], self.hot[y0:y1])


#: Keys of the fixed patterns' random streams: each pattern draws from its
#: own stream, so switching one pattern on or off leaves the others alone.
PATTERN_STREAMS = {"prnu": 1, "dsnu": 2, "hot_pixels": 3}


def pattern_rng(fixed_pattern_seed: int, pattern: str) -> np.random.Generator:
    """The random stream of one fixed pattern (a key of ``PATTERN_STREAMS``)
    of the sensor with ``fixed_pattern_seed``."""
    return np.random.default_rng([fixed_pattern_seed, 0x5EED, PATTERN_STREAMS[pattern]])


def fixed_pattern(model: DetectorModel, shape: tuple[int, int]) -> FixedPattern:
    """The sensor's PRNU gain map (mean 1, std ``prnu``), dark-current map
    (mean D(T), std ``dsnu`` D(T)) and hot-pixel mask (each pixel hot with
    probability ``hot_pixel_fraction``) [EMVA1288].

    Every frame of a sensor shares them: each map is drawn from its own
    stream of ``fixed_pattern_seed`` (``pattern_rng``)."""
    seed = model.fixed_pattern_seed
    gain = np.ones(shape)
    if model.prnu:
        gain += model.prnu * pattern_rng(seed, "prnu").standard_normal(shape)
    dark = np.full(shape, float(model.dark_current_e_per_s))
    if model.dsnu:
        dark *= 1.0 + model.dsnu * pattern_rng(seed, "dsnu").standard_normal(shape)
    hot = np.zeros(shape, bool)
    if model.hot_pixel_fraction:
        hot = pattern_rng(seed, "hot_pixels").random(shape) < model.hot_pixel_fraction
    return FixedPattern(np.clip(gain, 0.0, None), np.clip(dark, 0.0, None), hot)


_PATTERNS: dict = {}


def sensor_pattern(model: DetectorModel, crop) -> FixedPattern:
    """The sensor's fixed patterns (:func:`fixed_pattern` of the whole
    sensor) over ``crop`` (a :class:`~slsim.products.crop.Crop`): each
    pixel's own gain, dark current and hot flag, whatever window is
    exposed. A uniform sensor's patterns are made at the crop's size; the
    whole sensor's are kept for the next frame."""
    shape = crop.shape
    if not (model.prnu or model.dsnu or model.hot_pixel_fraction):
        return fixed_pattern(model, shape)
    key = (model, crop.sensor_height_px, crop.sensor_width_px)
    whole = _PATTERNS.get(key)
    if whole is None:
        _PATTERNS.clear()
        whole = _PATTERNS[key] = fixed_pattern(model, (crop.sensor_height_px, crop.sensor_width_px))
    if crop.is_full:
        return whole
    return FixedPattern(crop.of(whole.gain), crop.of(whole.dark_e_per_s), crop.of(whole.hot))


def dark_current_map(model: DetectorModel, pattern: FixedPattern, hot_pixels: bool):
    """Dark current per pixel [e-/s]: DSNU map, hot pixels at their own
    rate when that stage is on; a scalar when the sensor is uniform."""
    with_hot = hot_pixels and pattern.hot.any()
    if not model.dsnu and not with_hot:
        return model.dark_current_e_per_s
    dark = pattern.dark_e_per_s
    return np.where(pattern.hot, model.hot_pixel_dark_current_e_per_s, dark) if with_hot else dark


# --------------------------------------------------------------------------- stages
def photo_electrons_mean(rate_e_per_s: np.ndarray, exposure_s: float, gain_map: np.ndarray | None) -> np.ndarray:
    """Exposure and PRNU: mean photo-electrons, rate x t x per-pixel gain
    (a new float64 array)."""
    mean = np.multiply(np.asarray(rate_e_per_s), exposure_s, dtype=np.float64, order="C")
    if gain_map is not None:
        mean *= gain_map
    return mean


def dark_charge_mean(dark_e_per_s: np.ndarray, exposure_s: float) -> np.ndarray:
    """Mean dark charge over the exposure, D(T) x t per pixel (DSNU, hot pixels)."""
    return dark_e_per_s * exposure_s


def shot_noise(mean_e: np.ndarray, rng: np.random.Generator | NoiseKey, out: np.ndarray | None = None) -> np.ndarray:
    """Shot noise: Poisson with the mean charge. Photo-electrons and dark
    electrons are drawn together -- a sum of independent Poisson variables
    is Poisson with the summed mean -- one draw per pixel.

    With a numpy Generator: ``rng.poisson`` (int64 counts). With a
    ``NoiseKey``: the keyed sampler ``slsim.camera.noise.poisson`` (float64
    counts), each pixel's count a function of the key, its index and its
    own mean only; ``out`` (float64, may be ``mean_e``) receives it."""
    if isinstance(rng, NoiseKey):
        return noise.poisson(mean_e, rng, noise.SHOT_STREAM, out=out)
    counts = rng.poisson(mean_e)
    if out is None:
        return counts
    out[...] = counts
    return out


def bloom_columns(charge_e: np.ndarray, full_well_e: float) -> tuple[np.ndarray, float]:
    """Full-well clipping with blooming along CCD columns [JANESICK2001].

    Charge above the full well spills half up and half down its column,
    over and over; this returns that process's limit exactly. In the limit
    the over-full pixels, and those the spill fills, form runs of full
    pixels along each column, and the excess of a run leaves through its
    two ends as a symmetric random walk would (gambler's ruin): a run of
    rows ``a..b`` holding e(x) = q(x) - full well at row x sends

        down = sum_x e(x) (x - a + 1) / (b - a + 2),   up = sum_x e(x) - down

    into the pixels just below (row b + 1) and above (row a - 1) it. A
    pixel that this pushes over the full well joins the run (runs that
    meet merge), until no pixel outside a run is over the full well. The limit
    of the spilling does not depend on the order in which pixels spill (it
    is a divisible sandpile [LEVINE2009]), so growing the runs
    this way reaches it.

    Charge is conserved except what spills off the top or bottom of the
    array, returned as the second value [e-]; no pixel ends above the full
    well. ``charge_e`` is (rows, columns) and finite; it is returned as is
    when no pixel is over the full well.
    """
    q = np.asarray(charge_e)
    if q.size == 0 or not q.max() > full_well_e:
        return charge_e, 0.0
    cols = np.flatnonzero((q > full_well_e).any(axis=0))
    spilled, lost = _spill_lines(np.ascontiguousarray(q[:, cols].T, np.float64), full_well_e)
    out = np.array(q, np.float64)
    out[:, cols] = spilled.T
    return out, lost


class _Runs(NamedTuple):
    """Runs of full pixels, one entry per run, sorted by line then row:
    rows ``a..b`` of line ``line``."""

    line: np.ndarray
    a: np.ndarray
    b: np.ndarray


class _Ends(NamedTuple):
    """What the runs send out of their ends: ``up`` into row a - 1 and
    ``down`` into row b + 1 [e-]; the charge those pixels then hold
    (``above``, ``below``; from both sides where two runs share it); and
    whether those pixels exist (``has_above``, ``has_below``) or the
    charge leaves the array."""

    up: np.ndarray
    down: np.ndarray
    above: np.ndarray
    below: np.ndarray
    has_above: np.ndarray
    has_below: np.ndarray


def _spill_lines(q: np.ndarray, full_well_e: float) -> tuple[np.ndarray, float]:
    """``bloom_columns`` along the lines (here: rows) of a float (lines, n)
    array: grow the runs until their ends stay at or below the full well."""
    excess = q - full_well_e
    sums = np.zeros((2, q.shape[0], q.shape[1] + 1))
    np.cumsum(excess, axis=1, out=sums[0, :, 1:])
    np.cumsum(excess * np.arange(q.shape[1]), axis=1, out=sums[1, :, 1:])
    runs = _runs(excess > 0)
    while True:
        ends = _run_ends(q, sums, runs)
        grow_up = ends.has_above & (ends.above > full_well_e)
        grow_down = ends.has_below & (ends.below > full_well_e)
        if not (grow_up.any() or grow_down.any()):
            break
        runs = _merge_runs(_Runs(runs.line, runs.a - grow_up, runs.b + grow_down))
    out = q.copy()
    out[_run_mask(runs, q.shape)] = full_well_e
    out[runs.line[ends.has_below], runs.b[ends.has_below] + 1] = ends.below[ends.has_below]
    out[runs.line[ends.has_above], runs.a[ends.has_above] - 1] = ends.above[ends.has_above]
    return out, float(ends.down[~ends.has_below].sum() + ends.up[~ends.has_above].sum())


def _runs(mask: np.ndarray) -> _Runs:
    """Maximal runs of True along each line of a (lines, n) mask."""
    padded = np.zeros((mask.shape[0], mask.shape[1] + 2), np.int8)
    padded[:, 1:-1] = mask
    step = np.diff(padded, axis=1)
    line, first = np.nonzero(step == 1)
    _, after = np.nonzero(step == -1)
    return _Runs(line, first, after - 1)


def _run_ends(q: np.ndarray, sums: np.ndarray, runs: _Runs) -> _Ends:
    """Gambler's ruin of each run's excess to its two ends, from the prefix
    sums (a leading zero per line) of the excess e and of x e."""
    line, a, b = runs
    n = q.shape[1]
    s0 = sums[0, line, b + 1] - sums[0, line, a]
    s1 = sums[1, line, b + 1] - sums[1, line, a]
    down = (s1 - (a - 1) * s0) / (b - a + 2)
    up = s0 - down
    # A pixel between two runs is filled from both.
    shared = (line[1:] == line[:-1]) & (a[1:] - b[:-1] == 2)
    into_above, into_below = up.copy(), down.copy()
    into_above[1:] += np.where(shared, down[:-1], 0.0)
    into_below[:-1] += np.where(shared, up[1:], 0.0)
    above = q[line, np.maximum(a - 1, 0)] + into_above
    below = q[line, np.minimum(b + 1, n - 1)] + into_below
    return _Ends(up, down, above, below, a > 0, b + 1 < n)


def _merge_runs(runs: _Runs) -> _Runs:
    """Merge sorted runs of one line that overlap or touch."""
    line, a, b = runs
    new = np.ones(line.size, bool)
    new[1:] = (line[1:] != line[:-1]) | (a[1:] > b[:-1] + 1)
    if new.all():
        return runs
    starts = np.flatnonzero(new)
    return _Runs(line[starts], a[starts], np.maximum.reduceat(b, starts))


def _run_mask(runs: _Runs, shape: tuple[int, int]) -> np.ndarray:
    """Boolean (lines, n) mask of the runs."""
    edges = np.zeros((shape[0], shape[1] + 1), np.int32)
    np.add.at(edges, (runs.line, runs.a), 1)
    np.add.at(edges, (runs.line, runs.b + 1), -1)
    return np.cumsum(edges, axis=1)[:, :-1] > 0


def read_noise(charge_e: np.ndarray, sigma_e: float, rng: np.random.Generator | NoiseKey) -> np.ndarray:
    """Gaussian read noise of ``sigma_e`` electrons (EMVA sigma_d), a new
    array. With a ``NoiseKey`` the keyed ``slsim.camera.noise.normal``, in
    its own stream (independent of the shot noise's)."""
    if isinstance(rng, NoiseKey):
        y = noise.normal(np.shape(charge_e), rng, sigma_e, noise.READ_STREAM)
        y += charge_e
        return y
    return charge_e + rng.normal(0.0, sigma_e, charge_e.shape)


def to_dn(charge_e: np.ndarray, gain_dn_per_e: float, offset_dn: float) -> np.ndarray:
    """System gain K and black offset: y = K q + offset [DN, continuous]."""
    return gain_dn_per_e * charge_e + offset_dn


def adc(signal_dn: np.ndarray, bits: int) -> np.ndarray:
    """N-bit ADC: round to the nearest code, saturate to [0, 2^N - 1].

    One code is one DN, 1/K electrons at system gain K; at the full-scale
    gain K = (2^N - 1) / full well the top code is the full well
    (``slsim.physics.sensor``; [SEED001] Sec II, [EMVA1288])."""
    return np.clip(np.floor(signal_dn + 0.5), 0, adc_max_code(bits)).astype(np.uint16)


# --------------------------------------------------------------------------- chain
@dataclass(frozen=True)
class Frame:
    """One exposed frame: DN codes and the charge read out [e-]."""

    dn: np.ndarray
    electrons: np.ndarray
    exposure_s: float
    charge_lost_e: float


def check_exposure_s(exposure_s: float) -> float:
    """``exposure_s`` as a float, refused unless finite and >= 0 [s]."""
    t = float(exposure_s)
    if not (math.isfinite(t) and t >= 0):
        raise ValueError(f"exposure_s must be a finite number of seconds >= 0 (got {exposure_s!r})")
    return t


def expose(rate_e_per_s: np.ndarray, exposure_s: float, model: DetectorModel, rng: np.random.Generator | NoiseKey,
           pattern: FixedPattern | None = None) -> Frame:
    """Run the detector chain on a photo-electron-rate image.

    ``rng`` draws the temporal noise: a numpy Generator (shot then read
    noise from its stream, so one pixel's light shifts every later pixel's
    noise), or a ``NoiseKey(seed, frame)`` for keyed, counter-based draws
    (``slsim.camera.noise``): each pixel's shot and read noise depend only
    on the key, the pixel and its own charge, the same on any thread count.
    """
    exposure_s = check_exposure_s(exposure_s)
    st = model.stages
    if pattern is None:
        pattern = fixed_pattern(model, np.shape(rate_e_per_s))
    elif pattern.gain.shape != np.shape(rate_e_per_s):
        raise ValueError(f"fixed pattern of shape {pattern.gain.shape} for an image of shape "
                         f"{np.shape(rate_e_per_s)}")
    q = photo_electrons_mean(rate_e_per_s, exposure_s, pattern.gain if (st.prnu and model.prnu) else None)
    if st.dark_current:
        q += dark_charge_mean(dark_current_map(model, pattern, st.hot_pixels), exposure_s)
    if st.photon_shot_noise:
        q = shot_noise(q, rng, out=q if isinstance(rng, NoiseKey) else None)  # ``q`` is this call's own array
    lost = 0.0
    if st.full_well:
        if st.blooming:
            q, lost = bloom_columns(q, model.full_well_e)
        else:
            lost = float(np.clip(q - model.full_well_e, 0, None).sum())
            q = np.minimum(q, model.full_well_e)
    electrons = q
    if st.read_noise:
        q = read_noise(q, model.read_noise_e, rng)  # a new array: ``electrons`` keeps the charge
    if q is electrons or q.dtype != np.float64:
        y = to_dn(q, model.gain_dn_per_e, model.black_offset_dn)
        dn = adc(y, model.adc_bits) if st.adc else y
    else:  # ``to_dn`` and ``adc`` in place on the read-out array: the same numbers, no temporaries
        y = q
        y *= model.gain_dn_per_e
        y += model.black_offset_dn
        dn = _adc_in_place(y, model.adc_bits) if st.adc else y
    return Frame(dn, electrons, exposure_s, lost)


def _adc_in_place(signal_dn: np.ndarray, bits: int) -> np.ndarray:
    """``adc`` overwriting its float64 input on the way."""
    signal_dn += 0.5
    np.floor(signal_dn, out=signal_dn)
    np.clip(signal_dn, 0, adc_max_code(bits), out=signal_dn)
    return signal_dn.astype(np.uint16)
