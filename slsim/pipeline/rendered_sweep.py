"""[SEED000] Eq. 1 swept on rendered frames, with the detector in the loop.

For every wavelength lambda, Sun elevation and each of K frames of the
scene's traverse, the frame is rendered once; every laser power then costs
only an exposure and a detection:

* **Power is linear.** The laser passes are rendered at the scene's own
  powers and scaled; every enabled projector is set to the swept power P.
* **Wavelength re-renders only the laser windows.** Each swept line has
  its own retuned laser sensors in the one Mitsuba scene
  (:class:`~slsim.render.builder.RetunedLaser`), rendered on the dots the
  frame's ray casts found (a dot's place does not depend on its colour)
  with the frame's own Monte Carlo seeds. Ambient passes are rendered once
  at the scene's line and *refolded* to the others
  (:mod:`slsim.pipeline.refold`); with ``--filter fixed`` they do not
  change at all.
* **Common random numbers.** The shutter is the same at every grid point
  of a frame (the scene's, or its auto-exposure on the frame at the
  scene's own line and laser power: the camera as configured), and the
  noise is keyed by (seed, frame, pixel)
  (:mod:`slsim.camera.noise`), so wherever the laser adds no light every
  power sees the very same noise, and the curves are smooth with few
  frames.
* **Only the detector's rows are exposed.** The detector reads its ROI
  (and, for the ``shifted`` background, the rows above it); those rows are
  exposed on their own with the frame's keyed noise and fixed patterns,
  which gives the same numbers as exposing the frame (unless charge could
  bloom in from outside: a frame with a pixel near the full well outside
  those rows is exposed whole).

Scores per grid point, over the K frames: the detector's dot detection
rate (truth dots seen, matched within ``MATCH_RADIUS_PX``,
:mod:`slsim.scoring.dots`) with its Wilson interval, spurious dots per
frame, the frame-level hazard verdicts against the labels, and the
measured contrast at each seen dot: (ambient + laser) / ambient at the
brightest pixel of its 3 x 3 neighbourhood in the noise-free rates --
Eq. 1 as the camera sees it, PSF, pixel sampling, phase angle and terrain
included.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from slsim.camera.chain import DetectorModel, dark_current_map, expose, fixed_pattern
from slsim.camera.exposure import auto_exposure_s
from slsim.camera.frames import LASER_OFF, LASER_ON, frame_weights
from slsim.camera.noise import NoiseKey
from slsim.config.models import Scene
from slsim.design.sweep import SweepGrid, power_for_rate, rate_interval
from slsim.perception import DetectorParams, calibration_from_scene, detect
from slsim.products.dataset import keypoints
from slsim.products.passes import projector_pass_name

RENDERED_COLUMNS = ("frames", "dots_seen", "dots_detected", "detection_rate", "detection_rate_low",
                    "detection_rate_high", "false_alarms_per_frame", "false_hazard_rate", "missed_hazard_rate",
                    "measured_contrast_median", "measured_contrast_p10", "measured_meets_threshold_share")

#: Rows above and below the detector's rows that are exposed with them
#: (none are needed: a column blooming past the rows holds full wells in
#: them either way).
MARGIN_ROWS = 0
#: A pixel outside the exposed rows whose mean charge reaches this share of
#: the full well could bloom into them: the frame is then exposed whole.
BLOOM_GUARD = 0.8


@dataclass(frozen=True)
class RenderedSweepRequest:
    """What ``slsim sweep --rendered`` was asked for."""

    frames: int = 4
    seed: int = 0
    detector: DetectorParams = DetectorParams()
    target_rate: float = 0.9
    confidence: float = 0.95

    def check(self) -> None:
        if self.frames < 1:
            raise ValueError(f"--frames: must be >= 1 (got {self.frames})")
        if not 0 <= self.seed < 2**63:
            raise ValueError(f"--seed: must be in [0, 2^63) (got {self.seed})")
        if not 0 < self.target_rate < 1:
            raise ValueError(f"--target-rate: must be in (0, 1) (got {self.target_rate})")


def frame_record(detection, truth_px: np.ndarray, hazard: bool, contrasts: np.ndarray) -> dict:
    """What one frame contributes to a grid point's scores (plain data:
    a checkpoint of an interrupted sweep)."""
    from slsim.scoring.dots import match_dots

    rows, cols = match_dots(detection.dots_px, truth_px)
    return {"truth": int(len(truth_px)), "detected": int(len(detection.dots_px)), "matched": int(len(rows)),
            "hazard": bool(hazard), "flagged": bool(detection.hazard),
            "contrasts": [float(c) for c in np.asarray(contrasts, float)]}


@dataclass
class PointScore:
    """Scores of one grid point, accumulated over frames."""

    truth: int = 0
    detected: int = 0
    matched: int = 0
    frames: int = 0
    clear: int = 0
    false_hazards: int = 0
    hazards: int = 0
    missed_hazards: int = 0
    contrasts: list[float] = field(default_factory=list)

    def add(self, record: dict) -> None:
        """Add one frame's :func:`frame_record`."""
        self.truth += record["truth"]
        self.detected += record["detected"]
        self.matched += record["matched"]
        self.frames += 1
        if record["hazard"]:
            self.hazards += 1
            self.missed_hazards += not record["flagged"]
        else:
            self.clear += 1
            self.false_hazards += record["flagged"]
        # A dot in shadow has infinite contrast (JSON checkpoints hold it as null).
        self.contrasts += [math.inf if c is None else c for c in record["contrasts"]]

    def row(self, threshold: float, confidence: float) -> dict:
        low, high = rate_interval(self.matched, self.truth, confidence)
        c = np.asarray(self.contrasts, float)
        nan = float("nan")
        with np.errstate(invalid="ignore"):
            return {"frames": self.frames, "dots_seen": self.truth, "dots_detected": self.matched,
                    "detection_rate": self.matched / self.truth if self.truth else nan,
                    "detection_rate_low": low, "detection_rate_high": high,
                    "false_alarms_per_frame": (self.detected - self.matched) / self.frames if self.frames else nan,
                    "false_hazard_rate": self.false_hazards / self.clear if self.clear else nan,
                    "missed_hazard_rate": self.missed_hazards / self.hazards if self.hazards else nan,
                    "measured_contrast_median": float(np.median(c)) if c.size else nan,
                    "measured_contrast_p10": float(np.percentile(c, 10)) if c.size else nan,
                    "measured_meets_threshold_share": float(np.mean(c > threshold))
                    if c.size and math.isfinite(threshold) else nan}


def sweep_lines(scene: Scene, grid: SweepGrid):
    """The retuned laser groups the sweep needs: one per enabled projector
    and swept wavelength other than the scene's line (every enabled
    projector must share that line: they move together)."""
    from slsim.render.builder import RetunedLaser, retuned_group

    lit = [p for p in scene.projectors if p.enabled]
    if not lit:
        raise ValueError(f"{scene.name}: no enabled projector to sweep")
    lines = {p.wavelength_nm for p in lit}
    if len(lines) > 1:
        raise ValueError(f"{scene.name}: the enabled projectors have different lines "
                         f"({', '.join(f'{w:g}' for w in sorted(lines))} nm); a sweep moves them together")
    lambda0 = lit[0].wavelength_nm
    out = []
    for lam in grid.wavelengths_nm:
        if lam == lambda0:
            continue
        shift = lam - lambda0 if grid.filter_mode == "track" else 0.0
        for p in lit:
            g = projector_pass_name(p)
            out.append(RetunedLaser(retuned_group(g, lam), g, p.model_copy(update={"wavelength_nm": float(lam)}),
                                    shift))
    return lambda0, tuple(out)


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
        self.outside_peak, self.full = outside_peak, full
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
            ambient, laser = self.full()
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


def _ambient_weights(scene: Scene, passes: dict) -> dict[str, float]:
    """Weights of the laser-off frame's passes (Sun, sky, LEDs)."""
    w = frame_weights(scene, passes, lasers=False)
    return {k: v for k, v in w.items() if v}


class AmbientAtLines:
    """The laser-off rate of one frame at any swept line: its passes as
    rendered, refolded by material (:mod:`slsim.pipeline.refold`) in the
    detector's rows and at the dot peaks (a ray per pixel), and bounded
    above elsewhere (the brightest pixel there times the largest factor:
    the bloom guard's). Unchanged when the filter is fixed."""

    def __init__(self, sweep: "RenderedSweep", images: dict, rows: tuple[int, int]):
        self.sweep, self.images, self.rows = sweep, images, rows
        self.weights = _ambient_weights(sweep.scene, images)
        shape = (sweep.maker.rs.height, sweep.maker.rs.width)
        self.base = sum((w * images[a] for a, w in self.weights.items()), np.zeros(shape))
        self.refolds = (sweep.grid.filter_mode == "track" and bool(self.weights)
                        and any(lam != sweep.lambda0 for lam in sweep.grid.wavelengths_nm))
        y0, y1 = rows
        #: Each pass's brightest pixel outside the rows.
        self.outside = {a: float(max(images[a][:y0].max(initial=0.0), images[a][y1:].max(initial=0.0)))
                        for a in self.weights}
        self.peaks = np.zeros(0, int)

    def locate(self, peaks: np.ndarray) -> None:
        """Cast the rays for the detector's rows and the dot ``peaks``
        (flat pixel indices, the same at every line)."""
        from slsim.pipeline.refold import surface_spectra
        from slsim.render.raycast import cast_pixels

        self.peaks = peaks
        if not self.refolds:
            return
        rs = self.sweep.maker.rs
        self.spectra = surface_spectra(self.sweep.scene, rs.world.bodies)
        y0, y1 = self.rows
        self.index_rows = self.spectra.index_map(cast_pixels(rs, np.arange(y0, y1)[:, None])[1])
        w = rs.width
        self.index_peaks = self.spectra.index_map(cast_pixels(rs, peaks // w, peaks % w)[1])

    def _factors(self, lam: float) -> dict[str, np.ndarray]:
        from slsim.pipeline.refold import refold_factors

        rs, shift = self.sweep.maker.rs, lam - self.sweep.lambda0
        return {a: refold_factors(self.sweep.scene, rs.layout.light_spectrum[a], self.spectra, shift)
                for a in self.weights}

    def at(self, lam: float) -> tuple[np.ndarray, np.ndarray, float]:
        """(rate in the rows, at the peaks, a bound on it outside the rows) at ``lam``."""
        y0, y1 = self.rows
        if not self.refolds or lam == self.sweep.lambda0:
            return self.base[y0:y1], self.base.ravel()[self.peaks], sum(w * self.outside[a]
                                                                         for a, w in self.weights.items())
        k = self._factors(lam)
        rows = sum(w * self.images[a][y0:y1] * k[a][self.index_rows] for a, w in self.weights.items())
        peaks = sum(w * self.images[a].ravel()[self.peaks] * k[a][self.index_peaks] for a, w in self.weights.items())
        bound = sum(w * self.outside[a] * float(k[a].max()) for a, w in self.weights.items())
        return rows, peaks, bound

    def full(self, lam: float) -> np.ndarray:
        """The whole frame at ``lam``, a ray per pixel (the bloom guard's
        slow path)."""
        from slsim.render.raycast import cast_pixels

        if not self.refolds or lam == self.sweep.lambda0:
            return self.base
        index = self.spectra.index_map(cast_pixels(self.sweep.maker.rs)[1])
        k = self._factors(lam)
        return sum(w * self.images[a] * k[a][index] for a, w in self.weights.items())


class RenderedSweep:
    """One sweep scene (a Sun variant at one elevation): its frame maker
    with the retuned lines, the detector and the scores per grid point."""

    def __init__(self, scene: Scene, grid: SweepGrid, request: RenderedSweepRequest):
        from slsim.pipeline.dataset import DatasetRequest, FrameMaker

        self.scene, self.grid, self.request = scene, grid, request
        self.lambda0, retuned = sweep_lines(scene, grid)
        self.maker = FrameMaker(scene, DatasetRequest(frames=request.frames, seed=request.seed), retuned)
        self.calibration = calibration_from_scene(scene)
        self.model = DetectorModel.from_scene(scene)
        self.lit = {projector_pass_name(p): p for p in scene.projectors if p.enabled}
        sensor = scene.camera.sensor
        self.pattern = fixed_pattern(self.model, (sensor.height_px, sensor.width_px))
        self.scores = {(lam, p): PointScore() for lam in grid.wavelengths_nm for p in grid.powers_w}

    def add(self, records: list[dict]) -> None:
        """Add one frame's records (:meth:`score_frame`), grid order."""
        for key, record in zip(self.scores, records):
            self.scores[key].add(record)

    def score_frame(self, index: int) -> list[dict]:
        """Render frame ``index`` and score every (wavelength, power) on it:
        one :func:`frame_record` per grid point, wavelength-major."""
        from slsim.pipeline.dataset import frame_seeds, segment_of
        from slsim.pipeline.traverse import posed_rig
        from slsim.render.passes import render_passes

        m = self.maker
        m.enter(segment_of(self.scene.traverse, index))
        rs = m.rs
        rover = m.rover(index)
        rs.set_pose(posed_rig(m.body_pose, rover))
        render_seed, noise_seed = frame_seeds(self.request.seed, index)
        plane = (rover.position_m, rover.rotation()[:, 2])
        passes = render_passes(rs, seed=render_seed, ground_plane=plane, only_lit=True)
        hazard = m.label(index).hazard
        truth = np.array([[x, y] for g in self.lit for x, y, v in keypoints(passes.dots[g]) if v == 2]).reshape(-1, 2)
        rows = detector_rows(self.calibration, self.request.detector, rs.height)
        y0, y1 = rows
        ambient = AmbientAtLines(self, passes.images, rows)
        records, exposure_s = [], None
        for k, lam in enumerate(self.grid.wavelengths_nm):
            laser_per_w = self.laser_per_w(passes, lam, render_seed)
            if k == 0:  # each dot's pixel, found at the first line and kept at every line
                ambient.locate(dot_peaks(laser_per_w, truth))
            peaks = ambient.peaks
            amb_rows, amb_peaks, amb_outside = ambient.at(lam)
            if exposure_s is None:
                exposure_s = self.exposure_s(ambient.base, self.laser_per_w(passes, self.lambda0, render_seed)
                                             if lam != self.lambda0 else laser_per_w)
            outside = float(max(laser_per_w[:y0].max(initial=0.0), laser_per_w[y1:].max(initial=0.0)))
            fs = FrameSweep(self.model, self.pattern, self.calibration, self.request.detector, rows,
                            amb_rows, laser_per_w[y0:y1], exposure_s, (outside, amb_outside),
                            lambda lam=lam, lp=laser_per_w: (ambient.full(lam), lp), noise_seed)
            laser_peaks = laser_per_w.ravel()[peaks]
            for p, found in zip(self.grid.powers_w, fs.detect_all(self.grid.powers_w)):
                records.append(frame_record(found, truth, hazard, contrasts(amb_peaks, p * laser_peaks)))
        return records

    def laser_per_w(self, passes, lam: float, render_seed: int) -> np.ndarray:
        """The enabled projectors' light per watt at ``lam`` [e-/s/W]: the
        scene's own passes at its line, the retuned windows elsewhere."""
        from slsim.render.builder import retuned_group
        from slsim.render.passes import laser_pass, pass_seeds

        rs = self.maker.rs
        out = np.zeros((rs.height, rs.width))
        for g, proj in self.lit.items():
            if lam == self.lambda0:
                img = passes.images[g]
            else:
                rg = retuned_group(g, lam)
                img = laser_pass(rs, rg, passes.dots[g], None, pass_seeds(rs, rg, render_seed))[0]
            out += img / proj.power_w
        return out

    def exposure_s(self, ambient: np.ndarray, laser_per_w: np.ndarray) -> float:
        """The shutter of every grid point of a frame: the scene's, or its
        auto-exposure on the frame as the scene has it (its own line and
        laser power). One camera setting for the whole sweep, so the grid
        points differ only by the laser."""
        det = self.scene.camera.detector
        if det.exposure_s is not None:
            return det.exposure_s
        ae = det.auto_exposure
        nominal = next(iter(self.lit.values())).power_w
        return auto_exposure_s(ambient + nominal * laser_per_w, self.model, ae.target_dn, ae.percentile,
                               ae.min_exposure_s, ae.max_exposure_s)

    def rows(self) -> list[dict]:
        """One row per (wavelength, power), power fastest."""
        threshold = self.scene.hazard.contrast_threshold if self.scene.hazard is not None else float("nan")
        return [self.scores[(lam, p)].row(threshold, self.request.confidence)
                for lam in self.grid.wavelengths_nm for p in self.grid.powers_w]

    def design_answer(self) -> dict[float, dict]:
        """The power for the target detection rate at each wavelength."""
        out = {}
        for lam in self.grid.wavelengths_nm:
            s = [self.scores[(lam, p)] for p in self.grid.powers_w]
            out[lam] = power_for_rate(self.grid.powers_w, [d.matched for d in s], [d.truth for d in s],
                                      self.request.target_rate, self.request.confidence)
        return out


# ---------------------------------------------------------------------- runs
def sweep_tasks(scene: Scene, grid: SweepGrid, suns: tuple[str, ...]) -> list[tuple[str, Scene]]:
    """(Sun model, scene) per rendered task: each Sun model at each swept
    elevation (a new Mitsuba scene each: a SPECTRL2 Sun's colour, and the
    sky, change with it)."""
    from slsim.design.sweep import sun_variant

    if grid.ranges_m is not None:
        raise ValueError("--range-m: not with --rendered (the range is the rig's geometry: sweep it "
                         "analytically, or render one scene per range)")
    out = []
    for model in suns:
        for e in grid.sun_elevations_deg or (None,):
            if e is not None and scene.environment.sun is None and model == "scene":
                raise ValueError(f"--sun-elevation-deg: {scene.name} has no Sun (night); add --suns lunar "
                                 f"or terrestrial")
            out.append((model, scene if (model == "scene" and e is None) else sun_variant(scene, model, e)))
    return out


def sweep_identity(scene: Scene, grid: SweepGrid, request: RenderedSweepRequest, suns) -> dict:
    """What makes two rendered sweeps the same (a checkpoint is reused
    only for the same)."""
    from dataclasses import asdict

    from slsim import __version__

    return {"slsim": __version__, "scene": scene.model_dump(mode="json"), "grid": asdict(grid),
            "request": {**asdict(request), "detector": asdict(request.detector)}, "suns": list(suns)}


def run_rendered_sweep(scene: Scene, grid: SweepGrid, request: RenderedSweepRequest, suns: tuple[str, ...],
                       checkpoint: Path, progress=None) -> tuple[list[dict], list[dict]]:
    """The rendered sweep: (rows, one per Sun model x elevation x
    wavelength x power; design answers, one per Sun model x elevation x
    wavelength). Each finished frame's records are kept in ``checkpoint``
    (a directory), so an interrupted sweep re-run picks up where it
    stopped; ``progress(done, total)`` after each frame."""
    import json

    from slsim.products.atomic import committed_files
    from slsim.products.io import to_json

    grid.check()
    request.check()
    tasks = sweep_tasks(scene, grid, suns)
    flat = replace(grid, sun_elevations_deg=None)
    checkpoint = Path(checkpoint)
    checkpoint.mkdir(parents=True, exist_ok=True)
    total, done = len(tasks) * request.frames, 0
    rows, answers = [], []
    threshold = scene.hazard.contrast_threshold if scene.hazard is not None else float("nan")
    for t, (model, variant) in enumerate(tasks):
        sweep = RenderedSweep(variant, flat, request)
        sun = variant.environment.sun
        elevation = sun.elevation_deg if sun is not None else float("nan")
        for i in range(request.frames):
            path = checkpoint / f"task{t:02d}_frame{i:04d}.json"
            if path.is_file():
                records = json.loads(path.read_text(encoding="utf-8"))
            else:
                records = sweep.score_frame(i)
                with committed_files(path) as (tmp,):
                    tmp.write_text(to_json(records) + "\n")
            sweep.add(records)
            done += 1
            if progress:
                progress(done, total)
        for (lam, p), score in sweep.scores.items():
            rows.append({"sun": model, "sun_elevation_deg": elevation, "wavelength_nm": lam, "laser_power_w": p,
                         **score.row(threshold, request.confidence)})
        for lam, answer in sweep.design_answer().items():
            answers.append({"sun": model, "sun_elevation_deg": elevation, "wavelength_nm": lam, **answer})
    return rows, answers
