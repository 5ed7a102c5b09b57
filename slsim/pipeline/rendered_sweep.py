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
* **Under the scene's protocol** ([SEED000] Sec V, :mod:`slsim.pipeline.protocol`)
  each (line, power) gets the shutter that puts the clear-ground dots at
  the protocol's target: the clear world is swept once over the metering
  frames (:meth:`RenderedSweep.metering`), and each grid point exposes the
  detector's rows at its own shutter with the same keyed noise. A fixed
  protocol threshold replaces the detector's; the power at which the
  false-alarm rate falls to ``target_false_alarm_rate`` is reported.
* **Only the detector's rows are exposed** (:mod:`slsim.pipeline.sweep_frames`),
  and for each power only the columns the laser lights in them: the same
  numbers as exposing the whole frame.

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

from slsim.camera.chain import DetectorModel, fixed_pattern
from slsim.camera.exposure import auto_exposure_s
from slsim.camera.frames import frame_weights
from slsim.config.models import Scene
from slsim.design.sweep import SweepGrid, power_for_rate, rate_interval
from slsim.perception import DetectorParams, calibration_from_scene
from slsim.pipeline.refold import FrameAmbient
from slsim.pipeline.sweep_frames import FrameSweep, contrasts, detector_rows, dot_peaks
from slsim.products.dataset import keypoints
from slsim.products.passes import projector_pass_name

RENDERED_COLUMNS = ("frames", "dots_seen", "dots_detected", "detection_rate", "detection_rate_low",
                    "detection_rate_high", "false_alarms_per_frame", "false_hazard_rate", "missed_hazard_rate",
                    "measured_contrast_median", "measured_contrast_p10", "measured_meets_threshold_share")

@dataclass(frozen=True)
class RenderedSweepRequest:
    """What ``slsim sweep --rendered`` was asked for."""

    frames: int = 4
    seed: int = 0
    detector: DetectorParams = DetectorParams()
    target_rate: float = 0.9
    confidence: float = 0.95
    #: Render only the pixels this consumer reads (:mod:`slsim.pipeline.crop`; None: whole frames).
    crop: str | None = None
    #: The false-alarm rate whose power is reported at each line (None: none).
    target_false_alarm_rate: float | None = None

    def check(self) -> None:
        from slsim.pipeline.sets import check_frames_seed_crop

        check_frames_seed_crop(self.frames, self.seed, self.crop)
        if not 0 < self.target_rate < 1:
            raise ValueError(f"--target-rate: must be in (0, 1) (got {self.target_rate})")
        fa = self.target_false_alarm_rate
        if fa is not None and not 0 < fa < 1:
            raise ValueError(f"--target-false-alarm-rate: must be in (0, 1) (got {fa})")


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


def _ambient_weights(scene: Scene, passes: dict) -> dict[str, float]:
    """Weights of the laser-off frame's passes (Sun, sky, LEDs)."""
    w = frame_weights(scene, passes, lasers=False)
    return {k: v for k, v in w.items() if v}


class RenderedSweep:
    """One sweep scene (a Sun variant at one elevation): its frame maker
    with the retuned lines, the detector and the scores per grid point."""

    def __init__(self, scene: Scene, grid: SweepGrid, request: RenderedSweepRequest):
        from slsim.pipeline.dataset import DatasetRequest, FrameMaker

        self.scene, self.grid, self.request = scene, grid, request
        self.lambda0, retuned = sweep_lines(scene, grid)
        self.maker = FrameMaker(scene, DatasetRequest(frames=request.frames, seed=request.seed, crop=request.crop),
                                retuned)
        #: A cropped frame's passes are set in whole-sensor images (zero
        #: outside the crop, which nothing reads): the rows, columns and
        #: noise keys below are the sensor's.
        crop = self.maker.crop
        self.whole = (lambda img: img) if crop is None else (lambda img: crop.embed(img))
        self.metered = (lambda img: img) if crop is None else crop.of
        self.calibration = calibration_from_scene(scene)
        self.model = DetectorModel.from_scene(scene)
        self.lit = {projector_pass_name(p): p for p in scene.projectors if p.enabled}
        sensor = scene.camera.sensor
        self.pattern = fixed_pattern(self.model, (sensor.height_px, sensor.width_px))
        self.scores = {(lam, p): PointScore() for lam in grid.wavelengths_nm for p in grid.powers_w}
        #: The protocol's metering per line (None: the frame's one shutter, :meth:`exposure_s`).
        self.meterings = None

    def use_protocol(self, meterings: dict) -> None:
        """Shutter every (line, power) by the protocol's rule on ``meterings``
        (line -> Metering, from :func:`sweep_meterings`)."""
        self.meterings = meterings

    def add(self, records: list[dict]) -> None:
        """Add one frame's records (:meth:`score_frame`), grid order."""
        for key, record in zip(self.scores, records):
            self.scores[key].add(record)

    def score_frame(self, index: int) -> list[dict]:
        """Render frame ``index`` and score every (wavelength, power) on it:
        one :func:`frame_record` per grid point, wavelength-major."""
        from slsim.pipeline.dataset import frame_seeds

        render_seed, noise_seed = frame_seeds(self.request.seed, index)
        passes, rover = self.render(index, render_seed)
        m, rs = self.maker, self.maker.rs
        hazard = m.paper_label(rover)[0].hazard  # the label Fig. 13 is scored on
        truth = np.array([[x, y] for g in self.lit for x, y, v in keypoints(passes.dots[g]) if v == 2]).reshape(-1, 2)
        rows = detector_rows(self.calibration, self.request.detector, rs.height)
        y0, y1 = rows
        ambient = FrameAmbient(rs, passes.images, _ambient_weights(self.scene, passes.images), rows, self.lambda0,
                               self.grid.filter_mode == "track" and any(lam != self.lambda0
                                                                        for lam in self.grid.wavelengths_nm))
        records, exposure_s = [], None
        for k, lam in enumerate(self.grid.wavelengths_nm):
            laser_per_w = self.laser_per_w(passes, lam, render_seed)
            if k == 0:  # each dot's pixel, found at the first line and kept at every line
                ambient.locate(dot_peaks(laser_per_w, truth))
            peaks = ambient.peaks
            amb_rows, amb_peaks, amb_outside = ambient.at(lam)
            if exposure_s is None and self.meterings is None:
                exposure_s = self.exposure_s(ambient.base, self.laser_per_w(passes, self.lambda0, render_seed)
                                             if lam != self.lambda0 else laser_per_w)
            outside = float(max(laser_per_w[:y0].max(initial=0.0), laser_per_w[y1:].max(initial=0.0)))

            def sweep_at(t: float, lam=lam, lp=laser_per_w) -> FrameSweep:
                return FrameSweep(self.model, self.pattern, self.calibration, self.request.detector, rows,
                                  amb_rows, lp[y0:y1], t, (outside, amb_outside), lambda: (ambient.full(lam), lp),
                                  noise_seed)

            if self.meterings is None:  # one shutter for the frame: every power costs only its lit columns
                found = sweep_at(exposure_s).detect_all(self.grid.powers_w)
            else:  # the protocol's shutter at each (line, power), the same keyed noise
                found = [sweep_at(self.protocol_shutter_s(lam, p)).detect_all([p])[0] for p in self.grid.powers_w]
            laser_peaks = laser_per_w.ravel()[peaks]
            for p, verdict in zip(self.grid.powers_w, found):
                records.append(frame_record(verdict, truth, hazard, contrasts(amb_peaks, p * laser_peaks)))
        return records

    def render(self, index: int, render_seed: int):
        """Frame ``index``'s passes (whole-sensor images) and rover pose."""
        from slsim.pipeline.traverse import posed_rig
        from slsim.render.passes import render_passes

        m = self.maker
        m.enter(m.segment_of(index))
        rover = m.rover(index)
        m.rs.set_pose(posed_rig(m.body_pose, rover))
        plane = (rover.position_m, rover.rotation()[:, 2])
        passes = render_passes(m.rs, seed=render_seed, ground_plane=plane, only_lit=True)
        passes.images = {k: self.whole(v) for k, v in passes.images.items()}
        return passes, rover

    @property
    def nominal_power_w(self) -> float:
        return next(iter(self.lit.values())).power_w

    def protocol_shutter_s(self, lam: float, power_w: float) -> float:
        """The protocol's shutter at line ``lam`` and ``power_w``: the dots
        on clear ground at its target (:meth:`Metering.shutter_s`)."""
        return self.meterings[lam].shutter_s(self.scene, laser_scale=power_w / self.nominal_power_w)

    def metering(self) -> dict:
        """This (clear) scene's protocol metering at every swept line: its
        first ``protocol.metering_frames`` poses rendered with the metering
        seeds of :func:`slsim.pipeline.protocol.meter`; at every pixel
        around each seen dot, the laser rate at each line's retuned window
        and the ambient rate refolded to it. line -> :class:`~slsim.pipeline.protocol.Metering`.

        Each dot's box (:func:`~slsim.pipeline.protocol.dot_boxes`) is kept
        whole, so the brightest pixel is found anew at every line and power."""
        from slsim.pipeline.protocol import METERING_SEED, Metering, at_boxes, dot_boxes

        lasers = {lam: [] for lam in self.grid.wavelengths_nm}
        ambients = {lam: [] for lam in self.grid.wavelengths_nm}
        p0 = self.nominal_power_w
        for i in range(self.request.frames):
            render_seed = METERING_SEED * 1000 + i
            passes, _ = self.render(i, render_seed)
            rows = detector_rows(self.calibration, self.request.detector, self.maker.rs.height)
            ambient = FrameAmbient(self.maker.rs, passes.images, _ambient_weights(self.scene, passes.images), rows,
                                   self.lambda0, self.grid.filter_mode == "track")
            base = self.laser_per_w(passes, self.lambda0, render_seed)
            boxes = dot_boxes(passes.dots, base.shape)
            inside = boxes[boxes >= 0]
            ambient.locate(inside)
            for lam in self.grid.wavelengths_nm:
                laser = base if lam == self.lambda0 else self.laser_per_w(passes, lam, render_seed)
                lasers[lam].append(p0 * at_boxes(laser, boxes))
                amb = np.full(boxes.shape, np.nan)
                amb[boxes >= 0] = ambient.at(lam)[1]
                ambients[lam].append(amb)
        return {lam: Metering(np.concatenate(lasers[lam]), np.concatenate(ambients[lam]))
                for lam in self.grid.wavelengths_nm}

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
                img = self.whole(laser_pass(rs, rg, passes.dots[g], None, pass_seeds(rs, rg, render_seed))[0])
            out += img / proj.power_w
        return out

    def exposure_s(self, ambient: np.ndarray, laser_per_w: np.ndarray) -> float:
        """The shutter of every grid point of a frame: the scene's, or its
        auto-exposure on the frame as the scene has it (its own line and
        laser power; a cropped sweep meters its crop, as a cropped set
        does). One camera setting for the whole sweep, so the grid points
        differ only by the laser."""
        det = self.scene.camera.detector
        if det.exposure_s is not None:
            return det.exposure_s
        ae = det.auto_exposure
        nominal = next(iter(self.lit.values())).power_w
        return auto_exposure_s(self.metered(ambient + nominal * laser_per_w), self.model, ae.target_dn,
                               ae.percentile, ae.min_exposure_s, ae.max_exposure_s)

    def rows(self) -> list[dict]:
        """One row per (wavelength, power), power fastest."""
        threshold = self.scene.hazard.contrast_threshold if self.scene.hazard is not None else float("nan")
        return [self.scores[(lam, p)].row(threshold, self.request.confidence)
                for lam in self.grid.wavelengths_nm for p in self.grid.powers_w]

    def design_answer(self) -> dict[float, dict]:
        """The power for the target detection rate at each wavelength, and
        (with ``target_false_alarm_rate``) the power whose frame-level
        false-alarm rate first falls to that rate."""
        out = {}
        for lam in self.grid.wavelengths_nm:
            s = [self.scores[(lam, p)] for p in self.grid.powers_w]
            out[lam] = power_for_rate(self.grid.powers_w, [d.matched for d in s], [d.truth for d in s],
                                      self.request.target_rate, self.request.confidence)
            if self.request.target_false_alarm_rate is not None:
                rates = [d.row(float("nan"), self.request.confidence)["false_hazard_rate"] for d in s]
                out[lam]["target_false_alarm_rate"] = self.request.target_false_alarm_rate
                out[lam]["power_for_false_alarm_rate_w"] = power_for_false_alarm_rate(
                    self.grid.powers_w, rates, self.request.target_false_alarm_rate)
            if self.meterings is not None:
                out[lam]["protocol_shutter_s"] = {f"{p:.6g}": self.protocol_shutter_s(lam, p)
                                                  for p in self.grid.powers_w}
        return out


def power_for_false_alarm_rate(powers_w, rates, target: float) -> float | None:
    """The power at which the false-alarm rate first falls to ``target``,
    interpolated in log power between the grid points that bracket it
    (None when no power reaches it; the lowest power when all do)."""
    pw = [float(p) for p in powers_w]
    r = [float(x) for x in rates]
    if not r or not any(math.isfinite(x) and x <= target for x in r):
        return None
    if math.isfinite(r[0]) and r[0] <= target:
        return pw[0]
    for k in range(1, len(pw)):
        if math.isfinite(r[k]) and r[k] <= target:
            a, b = r[k - 1], r[k]
            f = (a - target) / (a - b) if math.isfinite(a) and a != b else 1.0
            return float(math.exp(math.log(pw[k - 1]) + f * (math.log(pw[k]) - math.log(pw[k - 1]))))
    return None


# ---------------------------------------------------------------------- runs
def protocol_shutters(scene: Scene) -> bool:
    """Whether a sweep of ``scene`` shutters by its protocol's rule (a
    ``dots_at_target`` protocol and no fixed shutter in the scene)."""
    p = scene.protocol
    return p is not None and p.shutter == "dots_at_target" and scene.camera.detector.exposure_s is None


def sweep_meterings(scene: Scene, grid: SweepGrid, request: RenderedSweepRequest) -> dict:
    """The protocol's metering of ``scene`` at every line of ``grid``: its
    clear world (:func:`~slsim.pipeline.protocol.clear_scene`) swept over
    the metering frames (:meth:`RenderedSweep.metering`)."""
    from slsim.pipeline.protocol import METERING_SEED, clear_scene

    clear = clear_scene(scene)
    frames = scene.protocol.metering_frames
    return RenderedSweep(clear, grid, replace(request, frames=frames, seed=METERING_SEED)).metering()


def sweep_protocol(scene: Scene, request: RenderedSweepRequest) -> RenderedSweepRequest:
    """``request`` with the protocol's fixed binary threshold, where the
    scene's protocol fixes one (an ``f1_best`` protocol keeps the
    detector's threshold: the sweep runs no Fig. 11 sweep per grid point)."""
    from slsim.pipeline.protocol import protocol_threshold

    t = protocol_threshold(scene)
    return request if t is None else replace(request, detector=replace(request.detector, threshold_dn=t))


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
    request = sweep_protocol(scene, request)
    for t, (model, variant) in enumerate(tasks):
        sweep = RenderedSweep(variant, flat, request)
        if protocol_shutters(variant):
            sweep.use_protocol(sweep_meterings(variant, flat, request))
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
