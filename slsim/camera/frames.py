"""Laser-on and laser-off frames from a scene's passes (seed 000 Sec IV,
seed 001 Sec IV use both), each with its own noise draw."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slsim.camera.chain import DetectorModel, Frame, expose, fixed_pattern
from slsim.camera.exposure import auto_exposure_s, combine_passes
from slsim.config.models import Scene
from slsim.products.passes import LEDS, SKY, SUN, projector_pass_name

LASER_ON, LASER_OFF = 0, 1


class PassError(ValueError):
    """The passes do not hold what the scene needs."""


def frame_weights(scene: Scene, passes: dict[str, np.ndarray], laser_scale: float = 1.0, sun: bool = True,
                  lasers: bool = True) -> dict[str, float]:
    """Pass weights of a frame: enabled projectors at ``laser_scale`` (0 in
    the reference frame), the Sun and sky on or off, LEDs as configured."""
    needed = {projector_pass_name(p) for p in scene.projectors}
    if scene.environment.sun is not None:
        needed.add(SUN)
    missing = sorted(needed - set(passes))
    if missing:
        raise PassError(f"missing pass(es) {', '.join(missing)}; the file has {', '.join(sorted(passes))}")
    w = {projector_pass_name(p): (laser_scale if (lasers and p.enabled) else 0.0) for p in scene.projectors}
    w[SUN] = w[SKY] = 1.0 if sun else 0.0
    w[LEDS] = 1.0 if (scene.leds is not None and scene.leds.enabled) else 0.0
    return w


@dataclass(frozen=True)
class FramePair:
    laser_on: Frame
    laser_off: Frame
    exposure_s: float


def expose_frames(scene: Scene, passes: dict[str, np.ndarray], seed: int = 0, exposure_s: float | None = None,
                  auto_exposure: bool | None = None, laser_scale: float = 1.0, sun: bool = True) -> FramePair:
    """Laser-on and laser-off frames at one exposure.

    The exposure is ``exposure_s``, else the detector's fixed shutter, else
    auto-exposure on the laser-on frame (``auto_exposure`` forces it).
    """
    model = DetectorModel.from_scene(scene)
    det = scene.camera.detector
    on = combine_passes(passes, frame_weights(scene, passes, laser_scale, sun, lasers=True))
    off = combine_passes(passes, frame_weights(scene, passes, laser_scale, sun, lasers=False))
    if auto_exposure or (exposure_s is None and det.exposure_s is None):
        ae = det.auto_exposure
        t = auto_exposure_s(on, model, ae.target_dn, ae.percentile, ae.min_exposure_s, ae.max_exposure_s)
    else:
        t = exposure_s if exposure_s is not None else det.exposure_s
    if t < 0:
        raise ValueError(f"exposure must be >= 0 s (got {t})")
    pattern = fixed_pattern(model, on.shape)
    return FramePair(expose(on, t, model, np.random.default_rng([seed, LASER_ON]), pattern),
                     expose(off, t, model, np.random.default_rng([seed, LASER_OFF]), pattern), t)
