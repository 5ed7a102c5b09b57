"""Score any hazard detector on labelled sets, and catch its regressions.

**The detector interface.** A detector is a Python callable

    detector(frame, reference, calibration) -> Detection | dict

``frame`` the laser-on frame (2-D array of DN), ``reference`` the laser-off
frame of the same pose or None, ``calibration`` a
:class:`~slsim.perception.BumperCalibration` (expected dots, dd, ROI). It
returns a :class:`~slsim.perception.Detection` or a dict ``{"hazard": bool,
"dots": [[x, y], ...]}`` (``dots`` optional).

**Coordinates.** A detector works in the pixel coordinates of the frame
it is given (x right, y down, origin at the frame's top-left corner,
pixel centres at +0.5), and its calibration is in the same ones. For a
set made with ``--crop`` that is the crop: the calibration is moved into
it, and the calibration JSON of a program carries ``crop_origin_px``.
slsim adds the crop's origin to the detector's dots before it matches
them with the labels, which are in sensor coordinates.

A program in any language plugs in as a command template with
``{frame}``, ``{reference}`` and ``{calibration}`` (paths of the PNG
frames and of the calibration JSON; ``{reference}`` is empty when the set
has no laser-off frames) that prints that dict as JSON.

**Scores** per set (one condition): the Fig. 13 confusion counts with and
without transition frames (:mod:`slsim.scoring.confusion`), the dot-level
scores (:mod:`slsim.scoring.dots`), and each frame's verdict, so that a
later run can name the frames that changed.
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
import json
import math
import os
import shlex
import signal
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from slsim.config.models import Scene
from slsim.perception import BumperCalibration, Detection, DetectorParams, calibration_from_scene, detect
from slsim.products.crop import Crop
from slsim.products.dataset import read_finished_set
from slsim.products.io import read_dn_frame
from slsim.scoring.confusion import Confusion, confusion
from slsim.scoring.dots import MATCH_RADIUS_PX, DotScore


class DetectorError(RuntimeError):
    """A detector failed or answered something that is not a verdict."""


# ---------------------------------------------------------------------- detectors
@dataclass(frozen=True)
class BuiltinDetector:
    """slsim's seed 000 detector as a harness detector."""

    params: DetectorParams = DetectorParams()

    @property
    def needs_reference(self) -> bool:
        return self.params.background == "reference"

    def __call__(self, frame, reference, calibration) -> Detection:
        return detect(frame, calibration, reference, self.params)


def builtin_detector(params: DetectorParams = DetectorParams()) -> BuiltinDetector:
    return BuiltinDetector(params)


def load_detector(spec: str) -> Callable:
    """The callable named ``package.module:function``, or ``path/file.py:function``."""
    module, sep, name = spec.rpartition(":")
    if not sep or not module or not name:
        raise ValueError(f"--detector: expected package.module:callable or file.py:callable (got {spec!r})")
    try:
        fn = getattr(_module_of(module), name)
    except (ImportError, AttributeError, OSError, SyntaxError) as exc:
        raise ValueError(f"--detector {spec}: cannot load it ({exc})") from None
    if not callable(fn):
        raise ValueError(f"--detector {spec}: not callable")
    return fn


def _module_of(module: str):
    """An importable module by name, or a Python file by path (its folder
    put on the path, so it may import its neighbours)."""
    if not module.endswith(".py"):
        return importlib.import_module(module)
    path = Path(module).resolve()
    if not path.is_file():
        raise ImportError(f"no file {module}")
    spec = importlib.util.spec_from_file_location(path.stem, path)
    loaded = importlib.util.module_from_spec(spec)
    if str(path.parent) not in sys.path:
        sys.path.insert(0, str(path.parent))
    spec.loader.exec_module(loaded)
    return loaded


@dataclass(frozen=True)
class CommandDetector:
    """An external program (module doc); ``timeout_s`` per frame."""

    template: str
    timeout_s: float = 60.0

    def __post_init__(self):
        if "{frame}" not in self.template:
            raise ValueError(f"--detector-cmd: the command needs a {{frame}} placeholder (got {self.template!r})")

    def run(self, frame: Path, reference: Path | None, calibration: Path) -> dict:
        args = {"frame": shlex.quote(str(frame)), "calibration": shlex.quote(str(calibration)),
                "reference": shlex.quote(str(reference)) if reference is not None else "''",
                "python": shlex.quote(sys.executable)}
        try:
            command = self.template.format(**args)
        except (KeyError, IndexError, ValueError) as exc:
            raise ValueError(f"--detector-cmd: bad placeholder in {self.template!r} ({exc})") from None
        # Its own session, so a timeout kills the whole group: a shell's
        # child that hangs would otherwise hold the pipes open past the kill.
        proc = subprocess.Popen(command, shell=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                start_new_session=True)
        try:
            stdout, stderr = proc.communicate(timeout=self.timeout_s)
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
            raise DetectorError(f"detector command timed out after {self.timeout_s:g} s on {frame} "
                                f"(--detector-timeout-s)") from None
        except BaseException:
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            raise
        if proc.returncode != 0:
            tail = stderr.strip().splitlines()[-1:] or [""]
            raise DetectorError(f"detector command exited {proc.returncode} on {frame}: {tail[0]}")
        try:
            return json.loads(stdout)
        except ValueError:
            raise DetectorError(f"detector command printed no JSON on {frame}: {stdout[:80]!r}") from None


def verdict(result) -> tuple[bool, np.ndarray, str | None]:
    """(hazard, dots (K, 2), rule) of a detector's answer."""
    if isinstance(result, Detection):
        return bool(result.hazard), np.asarray(result.dots_px, float).reshape(-1, 2), result.rule
    if isinstance(result, dict) and isinstance(result.get("hazard"), bool):
        try:
            dots = np.asarray(result.get("dots") or [], float).reshape(-1, 2)
        except (TypeError, ValueError):
            raise DetectorError(f"detector answered dots that are not [[x, y], ...]: {result.get('dots')!r}") from None
        return result["hazard"], dots, result.get("rule")
    raise DetectorError(f"a detector must return a Detection or {{'hazard': bool, 'dots': [[x, y], ...]}} "
                        f"(got {type(result).__name__}: {str(result)[:80]})")


# ---------------------------------------------------------------------- scores
@dataclass(frozen=True)
class FrameVerdict:
    index: int
    truth: bool
    transition: bool
    predicted: bool
    rule: str | None


@dataclass
class ConditionScore:
    """One set's scores (module doc)."""

    name: str
    frames: list[FrameVerdict] = field(default_factory=list)
    dots: DotScore = field(default_factory=DotScore)

    def confusion(self, transitions: bool = True) -> Confusion:
        kept = [f for f in self.frames if transitions or not f.transition]
        return confusion([f.truth for f in kept], [f.predicted for f in kept])

    @property
    def f1(self) -> float:
        return self.confusion().f1

    @property
    def false_alarm_rate(self) -> float:
        return self.confusion().false_alarm_rate

    @property
    def obstacle_accuracy(self) -> float:
        return self.confusion().obstacle_accuracy

    def to_dict(self) -> dict:
        return {**self.confusion().to_dict(), "without_transitions": self.confusion(False).to_dict(),
                "transitions": sum(f.transition for f in self.frames), "dots": self.dots.to_dict(),
                "verdicts": {str(f.index): f.predicted for f in self.frames}}


def frame_paths(folder: Path, record: dict) -> tuple[Path, Path | None]:
    """A record's laser-on frame and its laser-off frame (None if the set has none)."""
    files = record["files"]
    return folder / files["frame"]["path"], folder / files["reference"]["path"] if "reference" in files else None


def set_crop(manifest: dict, scene: Scene) -> Crop:
    """The window of the sensor a set's frames are (the whole sensor unless cropped)."""
    sensor = scene.camera.sensor
    return Crop.from_record(manifest.get("crop"), sensor.width_px, sensor.height_px)


def set_calibration(manifest: dict) -> tuple[Scene, BumperCalibration]:
    """A set's scene and the detector's calibration **in the coordinates of
    its frames**: a cropped set's calibration is moved into the crop
    (:meth:`~slsim.perception.BumperCalibration.in_window`), so a detector
    runs on the frames as written; add :func:`set_crop`'s origin to its
    positions to compare them with the labels (sensor coordinates)."""
    scene = Scene.model_validate(manifest["identity"]["scene"])
    calibration = calibration_from_scene(scene)
    crop = set_crop(manifest, scene)
    if not crop.is_full:
        calibration = calibration.in_window(crop.x0_px, crop.y0_px, crop.width_px, crop.height_px)
    return scene, calibration


def score_set(folder: Path, detector: Callable | CommandDetector | None = None,
              radius_px: float = MATCH_RADIUS_PX, progress: Callable[[int, int], None] | None = None
              ) -> ConditionScore:
    """Score ``detector`` (default: slsim's, default settings) on the finished set in ``folder``."""
    folder = Path(folder)
    manifest, records = read_finished_set(folder)
    scene, calibration = set_calibration(manifest)
    origin = set_crop(manifest, scene).origin_px
    detector = builtin_detector() if detector is None else detector
    score = ConditionScore(scene.name, dots=DotScore(radius_px))
    with tempfile.TemporaryDirectory(prefix="slsim-score-") as tmp:
        cal_path = Path(tmp) / "calibration.json"
        calibration.write(cal_path, crop_origin_px=origin)
        for k, record in enumerate(records):
            frame, reference = frame_paths(folder, record)
            if reference is None and getattr(detector, "needs_reference", False):
                raise ValueError(f"{folder}: --background reference needs laser-off frames, and the set has "
                                 f"none (make it with --reference-frames)")
            hazard, dots, rule = verdict(_run(detector, frame, reference, calibration, cal_path))
            truth = [(x, y) for d in record["dots"].values() for x, y, v in d["keypoints"] if v == 2]
            score.dots.add(dots + origin, np.array(truth).reshape(-1, 2))  # into the labels' coordinates
            h = record["hazard"]
            score.frames.append(FrameVerdict(record["frame"], bool(h["hazard"]), bool(h["transition"]), hazard, rule))
            if progress:
                progress(k + 1, len(records))
    return score


def _run(detector, frame: Path, reference: Path | None, calibration: BumperCalibration, cal_path: Path):
    """One frame through ``detector``; whatever it raises is a DetectorError."""
    if isinstance(detector, CommandDetector):
        return detector.run(frame, reference, cal_path)
    image, ref = read_dn_frame(frame), None if reference is None else read_dn_frame(reference)
    try:
        return detector(image, ref, calibration)
    except Exception as exc:  # a user's detector: report it, whatever it is
        raise DetectorError(f"the detector failed on {frame}: {type(exc).__name__}: {exc}") from exc


# ---------------------------------------------------------------------- regressions
def regressions(current: dict, baseline: dict, max_drop: float = 0.01) -> list[str]:
    """What got worse from ``baseline`` to ``current`` (both as
    :func:`scores_to_dict` writes them): per condition, F1 down or the
    false-alarm rate up by more than ``max_drop``, with the frames whose
    verdict changed; a condition of the baseline that is missing."""
    problems = []
    for name, base in baseline.get("conditions", {}).items():
        now = current.get("conditions", {}).get(name)
        if now is None:
            problems.append(f"{name}: in the baseline but not scored now")
            continue
        worse = []
        f1 = (figure_value(base.get("f1")), figure_value(now.get("f1")))
        far = (figure_value(base.get("false_alarm_rate")), figure_value(now.get("false_alarm_rate")))
        if _drop(*f1) > max_drop:
            worse.append(f"F1 {f1[0]:.3f} -> {f1[1]:.3f}")
        if _drop(far[1], far[0]) > max_drop:
            worse.append(f"false-alarm rate {far[0]:.3f} -> {far[1]:.3f}")
        if worse:
            changed = sorted((int(i) for i, v in now.get("verdicts", {}).items()
                              if str(i) in base.get("verdicts", {}) and base["verdicts"][str(i)] != v))
            frames = ", ".join(map(str, changed[:20])) + (" ..." if len(changed) > 20 else "")
            problems.append(f"{name}: {'; '.join(worse)} (frames that changed verdict: {frames or 'none'})")
    return problems


def check_scores(data) -> None:
    """Refuse a scores document :func:`regressions` cannot read, naming the field."""
    conditions = data.get("conditions") if isinstance(data, dict) else None
    if not isinstance(conditions, dict):
        raise ValueError("conditions: missing, or not a mapping of condition names to scores")
    for name, c in conditions.items():
        if not isinstance(c, dict):
            raise ValueError(f"conditions.{name}: not a mapping of scores")
        for key in ("f1", "false_alarm_rate"):
            try:
                figure_value(c.get(key))
            except (TypeError, KeyError):
                raise ValueError(f"conditions.{name}.{key}: not a number ({c.get(key)!r})") from None
        if not isinstance(c.get("verdicts", {}), dict):
            raise ValueError(f"conditions.{name}.verdicts: not a mapping of frame to verdict")


def figure_value(v) -> float | None:
    """A figure of a scores document: a number (``slsim score``), or
    slsim's side of an agreement entry (``slsim fig13``:
    ``{"slsim": {"rate": ...} | {"value": ...}, ...}``)."""
    if isinstance(v, dict):
        mine = v["slsim"]
        v = mine["rate"] if "rate" in mine else mine["value"]
    if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))):
        raise TypeError(v)
    return v


def _drop(before: float | None, after: float | None) -> float:
    """How much ``after`` is below ``before`` (NaN/None compare as equal)."""
    if before is None or after is None or math.isnan(before) or math.isnan(after):
        return 0.0
    return before - after


def scores_to_dict(scores: dict[str, ConditionScore], detector: str) -> dict:
    return {"detector": detector, "conditions": {name: s.to_dict() for name, s in scores.items()}}
