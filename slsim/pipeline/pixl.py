"""PIXL benches: rendered laser-on / laser-off frames of one grid at any
pose of the instrument ([SEED001] Sec III-VII).

A bench is the PIXL scene set up as the paper's laboratory: the target
faces the camera (``tilt_deg`` 0: its normal along the boresight, as the
calibration target of Sec VI and Fig. 16), no Sun unless asked, the LEDs
off, and exactly one grid's projector on (the dense and sparse lasers are
never on together). The Mitsuba scene is built once; every pose of the
instrument -- a stage step, a lateral scan position -- moves the rig in
place (:meth:`RenderScene.set_pose`), and only the lit passes are
rendered.

Poses are given in the camera frame of the home pose (x right in the
image, y down, z along the boresight towards the target): ``depth_m``
moves the instrument back along the boresight (the target gets further),
``lateral_m`` moves it across.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from slsim.camera.chain import DetectorModel
from slsim.camera.exposure import combine_passes
from slsim.camera.frames import expose_frames, frame_weights
from slsim.config.models import Scene
from slsim.perception.pixl_instrument import BeamLine, PixlCalibration
from slsim.perception.pixl_spots import difference_image
from slsim.products.passes import projector_pass_name
from slsim.products.truth import DotTruth
from slsim.rig import RigPose, beam_directions_projector, grating_orders, rig_pose
from slsim.config.adapters import beam_fan, lit_projector, rig_mount


def bench_scene(scene: Scene, target: dict | None = None, tilt_deg: float = 0.0, daylight: bool = False,
                baseline_m: float | None = None, laser_spp: int | None = None,
                window_px: int | None = None) -> Scene:
    """The scene as a bench (module doc): ``target`` replaces fields of
    ``world.target`` (``{"kind": "edge"}``), ``tilt_deg`` tilts the target
    away from facing the camera (about the image's vertical axis, as the
    shipped scenes' 37 deg), ``daylight`` keeps the scene's Sun,
    ``baseline_m`` moves the projector (a structure shrunk by the cold),
    ``laser_spp`` sets the laser windows' samples per pixel and
    ``window_px`` their size (a spot split by a step or an edge lands its
    pieces further from its central ray than a whole spot's tails)."""
    raw = scene.model_dump(mode="json")
    raw["terrain"]["slope_deg"] = float(tilt_deg)
    if not daylight:
        raw["environment"]["sun"] = None
    if raw.get("leds"):
        raw["leds"]["enabled"] = False
    if target:
        raw["world"]["target"] = {**(raw["world"].get("target") or {}), **target}
    if baseline_m is not None:
        raw["rig"]["baseline_m"] = float(baseline_m)
    if laser_spp is not None:
        raw["render"]["laser_spp"] = int(laser_spp)
    if window_px is not None:
        raw["render"]["window_px"] = int(window_px)
    return Scene.model_validate(raw)


def design_calibration(scene: Scene, camera, depth_range_m: tuple[float, float], spot_radius_px: float,
                       baseline_m: float | None = None) -> PixlCalibration:
    """The calibration the drawings give: each beam of the lit projector
    as Eq. 16's line from the rig's geometry (origin (b, 0, 0) in the
    camera frame, direction from the grating equation and the toe-in,
    :func:`slsim.rig.beam_directions_projector`), and the camera's own
    focal lengths and principal point. A rendered calibration starts from
    it and the location maps of the calibration frames use it."""
    projector = lit_projector(scene)
    b = scene.rig.baseline_m if baseline_m is None else baseline_m
    d = beam_directions_projector(beam_fan(projector))
    beams = tuple(BeamLine(b, 0.0, math.atan2(-v[0], v[2]), math.atan2(-v[1], v[2])) for v in d)
    return PixlCalibration(projector.name, beams, (camera.fx_px, camera.fy_px), tuple(camera.principal_point_px),
                           tuple(depth_range_m), float(spot_radius_px))


def check_calibration(calibration: PixlCalibration, scene: Scene, camera) -> None:
    """Refuse a calibration that cannot range ``scene``'s frames: another
    grid, another beam count, or another camera (focal lengths, principal
    point); ValueError naming what differs."""
    projector = lit_projector(scene)
    n = len(grating_orders(beam_fan(projector)))
    if calibration.projector != projector.name:
        raise ValueError(f"--calibration: it is of the {calibration.projector!r} grid; scene {scene.name!r} "
                         f"lights {projector.name!r}")
    if len(calibration.beams) != n:
        raise ValueError(f"--calibration: beams: {len(calibration.beams)} beams; the {projector.name!r} grid "
                         f"of scene {scene.name!r} has {n}")
    own = (camera.fx_px, camera.fy_px, *camera.principal_point_px)
    theirs = (*calibration.focal_px, *calibration.principal_point_px)
    if not np.allclose(own, theirs, rtol=1e-6, atol=1e-6):
        raise ValueError(f"--calibration: focal_px / principal_point_px {list(theirs)} are not scene "
                         f"{scene.name!r}'s camera {[round(v, 6) for v in own]}")


@dataclass(frozen=True)
class PixlFrame:
    """One laser-on / laser-off pair of the lit grid and what the bench knows
    of it: the frames and their difference [DN], the exposure [s], the
    ray-cast truth of the grid's beams, the noise-free laser electrons per
    pixel (on the raw, distorted image), each dot's own noise-free
    electrons as ``(beam, x0, y0, tile)`` (before the lens distortion:
    :attr:`Passes.dot_tiles`) and the mean background electrons of each
    frame (ambient light and dark charge)."""

    laser_on_dn: np.ndarray
    laser_off_dn: np.ndarray
    difference_dn: np.ndarray
    exposure_s: float
    truth: DotTruth
    laser_e: np.ndarray
    background_e: np.ndarray
    pose: RigPose
    dot_e: list = None


class PixlBench:
    """A PIXL scene's rendered bench (module doc)."""

    def __init__(self, scene: Scene):
        from slsim.render.scene import RenderScene
        from slsim.world import build_world

        self.scene = scene
        self.projector = lit_projector(scene)
        self.group = projector_pass_name(self.projector)
        self.rs = RenderScene(scene, build_world(scene))
        self.camera = self.rs.camera
        self.detector = DetectorModel.from_scene(scene)
        self.home = rig_pose(rig_mount(scene.rig))

    def pose(self, depth_m: float = 0.0, lateral_m: tuple[float, float] = (0.0, 0.0)) -> RigPose:
        """The instrument moved by (lateral x, lateral y, -depth) in the home
        camera frame (module doc)."""
        r = self.home.camera_to_rover
        shift = r @ np.array([lateral_m[0], lateral_m[1], -depth_m])
        return RigPose(self.home.camera_position_m + shift, r, self.home.projector_position_m + shift)

    def render(self, pose: RigPose, seed: int = 0):
        """The lit passes at ``pose`` (:func:`slsim.render.passes.render_passes`)."""
        from slsim.render.passes import render_passes

        self.rs.set_pose(pose)
        return render_passes(self.rs, seed=seed, only_lit=True)

    def expose(self, passes, seed: int = 0, exposure_s: float | None = None) -> PixlFrame:
        """Laser-on and laser-off frames of rendered ``passes`` at
        ``exposure_s``, else the detector's fixed shutter, else auto-exposed
        on the brightest spot; each frame with its own noise draw of ``seed``."""
        pair = expose_frames(self.scene, passes.images, seed=seed, exposure_s=exposure_s)
        t = pair.exposure_s
        laser = passes.images[self.group].astype(np.float64) * t
        ambient = combine_passes(passes.images, frame_weights(self.scene, passes.images, lasers=False))
        background = (ambient + self.detector.dark_current_e_per_s) * t
        dots = [(k, x0, y0, tile.astype(np.float64) * t) for k, x0, y0, tile in passes.dot_tiles.get(self.group, [])]
        return PixlFrame(pair.laser_on.dn, pair.laser_off.dn, difference_image(pair.laser_on.dn, pair.laser_off.dn),
                         t, passes.dots[self.group], laser, background, self.rs.pose, dots)

    def frame(self, pose: RigPose, seed: int = 0, exposure_s: float | None = None) -> PixlFrame:
        return self.expose(self.render(pose, seed), seed, exposure_s)
