"""Where the rover is at each frame: a steady drive, or seed 000's hand
drive (Sec VI: driven by hand at 0-20 cm/s, mostly 10, frames at 0.5 Hz;
it met obstacles head-on and reversed away from them, weaving between
them).

A :class:`Drive` gives frame i's :class:`DriveState`: its distance along
the traverse's path, its offset to the right of it, and its velocity
along the path during the frame (negative: reversing).

* ``steady``: distance v t_i, no offset, velocity v -- exactly
  :func:`slsim.pipeline.traverse.rover_pose`.
* ``hand`` (a straight path): a driver simulated frame interval by frame
  interval, each interval's random numbers keyed by (world seed, frame),
  so frame i depends only on the scene and i. It cruises at a speed drawn
  from the triangular law on [0, ``max_speed_m_per_s``] whose mode is
  ``speed_m_per_s``. When the dot line would reach the next path obstacle
  (its along-track run of dot-line positions that land on it: half its
  extent before its centre, half its extent plus h tan(theta) after), the
  rover stops with the dot line 25-60 % into that run -- met head-on --
  and stays 1-2 frames (the bumper has fired); it reverses 1-2 frames at
  ``speed_m_per_s``, then weaves past: offset sideways (away from the
  side the obstacle is on) until the dots clear the obstacle by 0.1 m,
  and back onto the path. The driver reacts to the placed path obstacles
  (``world.obstacles``) only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from slsim.config.models import Scene
from slsim.pipeline.traverse import RoverPose, frame_time_s, rover_pose
from slsim.world.path import forward

#: Random stream of the hand drive.
STREAM_DRIVE = 31
#: How far into an obstacle's run of dot-line positions the dots are when
#: the rover stops (a share of the run, drawn uniformly).
CONTACT_SHARE = (0.25, 0.6)
#: Frames the rover stays, then reverses, at an obstacle (inclusive ranges).
DWELL_FRAMES, REVERSE_FRAMES = (1, 2), (1, 2)
#: Clearance of the dots beside an obstacle while weaving, and beyond it before returning [m].
WEAVE_CLEARANCE_M, PASS_MARGIN_M = 0.05, 0.10


@dataclass(frozen=True)
class DriveState:
    distance_m: float
    lateral_m: float
    velocity_m_per_s: float


@dataclass(frozen=True)
class _Target:
    """A path obstacle as the driver sees it: where the dot line (distance
    along the path plus the dots' lead) meets it and leaves it, and how
    far the rover must move aside to pass it."""

    name: str
    enter_m: float
    leave_m: float
    aside_m: float


def dots_lead_m(scene: Scene) -> tuple[float, float]:
    """(across, ahead): where the central beam meets flat ground in the
    rover frame [m]."""
    from slsim.rig import rig_pose
    from slsim.config.adapters import rig_mount

    pose = rig_pose(rig_mount(scene.rig))
    axis = pose.camera_to_rover[:, 2]
    t = -pose.projector_position_m[2] / axis[2]
    p = pose.projector_position_m + t * axis
    return float(p[0]), float(p[1])


class Drive:
    """The rover's state at each frame of ``scene``'s traverse (module doc)."""

    def __init__(self, scene: Scene):
        self.scene, self.traverse = scene, scene.traverse
        self._states: list[DriveState] = []
        if self.traverse.drive == "hand":
            self.across_m, self.lead_m = dots_lead_m(scene)
            self._targets = self._path_targets()
            self._mode = ("cruise", 0, None)

    # ------------------------------------------------------------------ public
    def state(self, index: int) -> DriveState:
        tr = self.traverse
        if tr.drive == "steady":
            return DriveState(tr.speed_m_per_s * frame_time_s(tr, index), 0.0, tr.speed_m_per_s)
        while len(self._states) <= index:
            self._states.append(self._next(len(self._states)))
        return self._states[index]

    def rover(self, index: int, ground=None) -> RoverPose:
        """The rover at frame ``index`` on ``ground`` (flat when None)."""
        tr = self.traverse
        if tr.drive == "steady":
            return rover_pose(tr, frame_time_s(tr, index), ground)
        s = self.state(index)
        return rover_pose(tr, frame_time_s(tr, index), ground, lateral_m=s.lateral_m, distance_m=s.distance_m)

    def speed_m_per_s(self, index: int) -> float:
        return abs(self.state(index).velocity_m_per_s)

    def heading_offset_deg(self, index: int) -> float:
        """0 driving forwards, 180 reversing (the motion's direction relative to the rover's heading)."""
        return 180.0 if self.state(index).velocity_m_per_s < 0 else 0.0

    # ------------------------------------------------------------------ the driver
    def _path_targets(self) -> list[_Target]:
        """The path obstacles along the first kilometre, in path order."""
        from slsim.world.obstacles import EXTENT_PER_HEIGHT, ObstacleField

        if self.scene.world.obstacles is None or self.scene.world.terrain_mesh is None or self.scene.hazard is None:
            return []
        field = ObstacleField(self.scene)
        h0 = self.traverse.heading_deg
        fwd, right = forward(h0), forward(h0 - 90.0)
        half = self.scene.hazard.swath_width_m
        tan_theta = math.tan(math.radians(self.scene.rig.pitch_deg))
        out, seen = [], set()
        for start in np.arange(0.0, 1000.0, 8.0):
            corners = np.array([a * fwd + b * right for a in (start, start + 8.0)
                                for b in (self.across_m - half, self.across_m + half)])
            (x0, y0), (x1, y1) = corners.min(axis=0), corners.max(axis=0)
            for o in field.near(x0, x1, y0, y1):
                if o.name in seen:
                    continue
                seen.add(o.name)
                xy = np.array([o.x_m, o.y_m])
                along, off = float(xy @ fwd), float(xy @ right) - self.across_m
                r = 0.5 * (EXTENT_PER_HEIGHT[o.kind] * o.height_m if o.is_rock else o.size_m)
                after = o.height_m * tan_theta if o.is_rock else 0.0
                aside = abs(off) + r + half / 2 + WEAVE_CLEARANCE_M
                out.append(_Target(o.name, along - r, along + r + after, -math.copysign(aside, off if off else 1.0)))
        return sorted(out, key=lambda t: t.enter_m)

    def _rng(self, index: int) -> np.random.Generator:
        return np.random.default_rng([self.scene.world.seed, STREAM_DRIVE, index])

    def _next(self, index: int) -> DriveState:
        """Frame ``index``'s state from the one before (module doc)."""
        tr, rng = self.traverse, self._rng(index)
        dt = 1.0 / tr.frame_rate_hz
        cruise = float(rng.triangular(0.0, tr.speed_m_per_s, tr.max_speed_m_per_s))
        if index == 0:
            return DriveState(0.0, 0.0, cruise)
        prev = self._states[index - 1]
        s, lateral = prev.distance_m, prev.lateral_m
        mode, left, target = self._mode
        if mode == "dwell":
            left -= 1
            self._mode = ("dwell", left, target) if left > 0 else \
                ("reverse", int(rng.integers(REVERSE_FRAMES[0], REVERSE_FRAMES[1] + 1)), target)
            return DriveState(s, lateral, 0.0 if left > 0 else -tr.speed_m_per_s)
        if mode == "reverse":
            s -= tr.speed_m_per_s * dt
            left -= 1
            if left > 0:
                self._mode = ("reverse", left, target)
                return DriveState(s, lateral, -tr.speed_m_per_s)
            self._mode = ("weave", 0, target)
            return DriveState(s, target.aside_m, cruise)
        nxt = s + cruise * dt
        if mode == "weave":
            if nxt + self.lead_m > target.leave_m + PASS_MARGIN_M:
                self._mode = ("cruise", 0, None)
                self._targets = [t for t in self._targets if t.enter_m > target.enter_m]
                return DriveState(nxt, 0.0, cruise)
            return DriveState(nxt, lateral, cruise)
        ahead = next((t for t in self._targets if t.leave_m > s + self.lead_m), None)
        if ahead is not None and nxt + self.lead_m >= ahead.enter_m:
            stop = ahead.enter_m - self.lead_m + float(rng.uniform(*CONTACT_SHARE)) * (ahead.leave_m - ahead.enter_m)
            self._mode = ("dwell", int(rng.integers(DWELL_FRAMES[0], DWELL_FRAMES[1] + 1)), ahead)
            return DriveState(max(stop, s), 0.0, 0.0)
        return DriveState(nxt, 0.0, cruise)
