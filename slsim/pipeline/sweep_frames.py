"""One rendered frame of a sweep at every laser power: the exposure of
the detector's rows, the detector, and Eq. 1 at the dots
(:mod:`slsim.pipeline.rendered_sweep` drives it).

Only the rows the detector reads are exposed, with the frame's keyed
noise and fixed patterns (:mod:`slsim.camera.noise`): the same numbers as
exposing the whole frame, unless charge could bloom in from outside the
rows -- a frame with a pixel near the full well there is exposed whole.
"""

from __future__ import annotations

import math

import numpy as np

from slsim.camera.chain import DetectorModel, dark_current_map, expose
from slsim.camera.frames import LASER_OFF, LASER_ON
from slsim.camera.noise import NoiseKey
from slsim.perception import DetectorParams, detect

#: Rows above and below the detector's rows that are exposed with them
#: (none are needed: a column blooming past the rows holds full wells in
#: them either way).
MARGIN_ROWS = 0


def detector_rows(calibration, params: DetectorParams, height: int) -> tuple[int, int]:
    """The image rows [y0, y1) the detector reads, with ``MARGIN_ROWS``;
    y0 even (the keyed read noise draws for pixel pairs)."""
    from slsim.perception.bumper import _shifted_rows

    _, y0, _, y1 = calibration.roi()
    lo, hi = y0, y1 + 1
    if params.background == "shifted":
        s = _shifted_rows(calibration, params, y0, y1)
        lo, hi = min(lo, s.start), max(hi, s.stop)
    lo = max(0, lo - MARGIN_ROWS)
    return lo - lo % 2, min(height, hi + MARGIN_ROWS)


def dot_peaks(laser: np.ndarray, truth_px: np.ndarray) -> np.ndarray:
    """Flat index of the brightest laser pixel in the 3 x 3 pixels around
    each truth dot (x, y) [px, pixel centres at +0.5]."""
    h, w = laser.shape
    out = []
    for x, y in np.asarray(truth_px, float).reshape(-1, 2):
        cx, cy = int(math.floor(x)), int(math.floor(y))
        x0, x1, y0, y1 = max(cx - 1, 0), min(cx + 2, w), max(cy - 1, 0), min(cy + 2, h)
        tile = laser[y0:y1, x0:x1]
        if not tile.size:
            continue
        j, i = np.unravel_index(int(np.argmax(tile)), tile.shape)
        out.append((y0 + j) * w + x0 + i)
    return np.asarray(out, int)


class FrameSweep:
    """Every power of one rendered frame at one line: the shutter and the
    noise are set once, each power adds only its laser light. ``ambient``
    and ``laser_per_w`` are the laser-off rate and the laser rate per watt
    [e-/s] of the exposed ``rows`` (y0, y1); ``outside_peak`` the highest
    rates outside them (laser per watt, ambient) for the bloom guard;
    ``full`` a callable giving the whole frame's (ambient, laser_per_w),
    used only when the guard fails.

    The laser-on rows are exposed once without the laser; for each power
    only the columns the laser lights are exposed again, every power in
    one call, keyed by their frame pixels
    (:class:`~slsim.camera.noise.PixelNoiseKey`; blooming runs along each
    column as in the frame): the same numbers as exposing each power's
    whole frame."""

    def __init__(self, model: DetectorModel, pattern, calibration, params: DetectorParams,
                 rows: tuple[int, int], ambient: np.ndarray, laser_per_w: np.ndarray, exposure_s: float,
                 outside_peak: tuple[float, float], full, noise_seed: int):
        self.model, self.calibration, self.params, self.pattern = model, calibration, params, pattern
        self.rows, self.exposure_s, self.noise_seed = rows, exposure_s, noise_seed
        self.ambient, self.laser_per_w = ambient, laser_per_w
        self.outside_peak, self._full, self._whole = outside_peak, full, None
        self.dark_max = float(np.max(dark_current_map(model, pattern, model.stages.hot_pixels)))
        h, w = calibration.height_px, calibration.width_px
        self.frame = np.zeros((h, w), np.uint16)
        self.reference = np.zeros((h, w), np.uint16)
        self._expose(0.0, LASER_OFF, self.reference)
        lit = np.flatnonzero((laser_per_w > 0).any(axis=0))
        evens = np.unique(lit - lit % 2)
        #: Image columns the laser lights in the rows, in whole pairs (2m,
        #: 2m + 1): the read noise draws for pixel pairs, and charge blooms
        #: along columns, so each power re-exposes whole columns of the rows.
        self.lit_columns = np.column_stack([evens, evens + 1]).ravel()

    def _safe(self, charge_e: float) -> bool:
        """A mean charge that stays under the full well (seven standard
        deviations of its shot noise): nothing can bloom from it."""
        return charge_e + 7 * math.sqrt(max(charge_e, 0.0)) < self.model.full_well_e

    def _charge(self, rate: float) -> float:
        """The most charge a pixel with this rate can hold on average."""
        return (rate * float(np.max(self.pattern.gain)) + self.dark_max) * self.exposure_s

    def _bloom_safe(self, power_w: float) -> bool:
        laser_peak, ambient_peak = self.outside_peak
        return self._safe(self._charge(ambient_peak + power_w * laser_peak))

    def _expose(self, power_w: float, which: int, into: np.ndarray) -> None:
        """The frame ``which`` at ``power_w``: its rows alone when nothing
        outside them can bloom into them, else whole."""
        y0, y1 = self.rows
        if self._bloom_safe(power_w):
            rate = self.ambient + power_w * self.laser_per_w if power_w else self.ambient
            key = NoiseKey(self.noise_seed, which, y0 * into.shape[1])
            into[y0:y1] = expose(rate, self.exposure_s, self.model, key, self.pattern.rows(y0, y1)).dn
        else:
            if self._whole is None:  # the whole frame's rates, made once for every power
                self._whole = self._full()
            ambient, laser = self._whole
            rate = ambient + power_w * laser if power_w else ambient
            into[:] = expose(rate, self.exposure_s, self.model, NoiseKey(self.noise_seed, which), self.pattern).dn

    def frames(self, powers_w):
        """(power, laser-on frame) for each power (the frame array is reused)."""
        y0, y1 = self.rows
        w = self.frame.shape[1]
        quick = [p for p in powers_w if self._bloom_safe(p)]
        base, lit_dn, cols = None, {}, self.lit_columns
        if quick:
            base = np.zeros_like(self.frame)
            self._expose(0.0, LASER_ON, base)
            n, p = len(quick), np.asarray(quick, float)
            rates = (self.ambient[:, cols][:, None, :] + p[None, :, None] * self.laser_per_w[:, cols][:, None, :])
            pixels = (np.arange(y0, y1)[:, None] * w + cols[None, :])[:, None, :]
            shape = (y1 - y0, n * len(cols))
            tiled = type(self.pattern)(*(np.broadcast_to(a[y0:y1][:, cols][:, None, :], rates.shape).reshape(shape)
                                         for a in (self.pattern.gain, self.pattern.dark_e_per_s, self.pattern.hot)))
            key = NoiseKey(self.noise_seed, LASER_ON).at(np.broadcast_to(pixels, rates.shape).reshape(-1))
            dn = expose(np.ascontiguousarray(rates.reshape(shape)), self.exposure_s, self.model, key, tiled).dn
            lit_dn = dict(zip(quick, dn.reshape(y1 - y0, n, len(cols)).transpose(1, 0, 2)))
        for power in powers_w:
            if power in lit_dn:
                self.frame[y0:y1] = base[y0:y1]
                self.frame[y0:y1, cols] = lit_dn[power]
            else:
                self._expose(power, LASER_ON, self.frame)
            yield power, self.frame

    def detect_all(self, powers_w) -> list:
        """The detector's verdict on the laser-on frame at each power."""
        return [detect(frame, self.calibration, self.reference, self.params) for _, frame in self.frames(powers_w)]


def contrasts(ambient: np.ndarray, laser: np.ndarray) -> np.ndarray:
    """Eq. 1 at dot pixels, (ambient + laser) / ambient (inf in shadow)."""
    a = np.asarray(ambient, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(a > 0, (a + laser) / np.where(a > 0, a, 1.0), np.inf)
