"""Rover traverses: where the rover is at each frame, and the rig pose that
follows from it over the terrain ([SEED000] Sec V-VI).

Frames: the *world* frame is the scene's rover frame at frame 0 (x right,
y forward, z up). A :class:`RoverPose` is the rover's reference point (the
ground point under the camera) in the world, its heading (counter-clockwise
from +y seen from above, like ``Rig.yaw_deg``), and its pitch and roll.
The rig, posed by :func:`slsim.rig.rig_pose` in the rover's own body frame,
is carried into the world by R = Rz(heading) Rx(pitch) Ry(roll) and the
reference point:

* pitch > 0 lifts the nose (a right-handed turn about body +x);
* roll > 0 banks the rover to its right (right wheels lower; a
  right-handed turn about body +y).

Pitch and roll follow the ground heights under four wheels at
(+-track/2, +-wheelbase/2) around the reference point, measured in the
horizontal plane: tan(pitch) = (z_front - z_rear) / wheelbase and
tan(roll) = cos(pitch) (z_left - z_right) / track, which puts the body's up
axis exactly on the normal of a plane the wheels stand on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from slsim.config.models import Traverse
from slsim.rig import RigPose
from slsim.world.path import forward, path_point

__all__ = ["RoverPose", "frame_time_s", "path_point", "posed_rig", "rover_pose"]

#: Ground height z(x, y) [m] of the world at world-frame points (arrays).
HeightFunction = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class RoverPose:
    """The rover in the world frame (conventions in the module doc)."""

    x_m: float
    y_m: float
    z_m: float
    heading_deg: float
    pitch_deg: float = 0.0
    roll_deg: float = 0.0

    def rotation(self) -> np.ndarray:
        """Body -> world rotation, Rz(heading) Rx(pitch) Ry(roll)."""
        h, p, r = (math.radians(a) for a in (self.heading_deg, self.pitch_deg, self.roll_deg))
        rz = np.array([[math.cos(h), -math.sin(h), 0], [math.sin(h), math.cos(h), 0], [0, 0, 1]])
        rx = np.array([[1, 0, 0], [0, math.cos(p), -math.sin(p)], [0, math.sin(p), math.cos(p)]])
        ry = np.array([[math.cos(r), 0, math.sin(r)], [0, 1, 0], [-math.sin(r), 0, math.cos(r)]])
        return rz @ rx @ ry

    @property
    def position_m(self) -> np.ndarray:
        return np.array([self.x_m, self.y_m, self.z_m])


def frame_time_s(traverse: Traverse, frame: int) -> float:
    """Time of frame ``frame`` (0-based) since the start [s]."""
    return frame / traverse.frame_rate_hz


def rover_pose(traverse: Traverse, time_s: float, ground: HeightFunction | None = None, lateral_m: float = 0.0,
               distance_m: float | None = None) -> RoverPose:
    """The rover at ``time_s`` (or ``distance_m`` along its path, when
    given): on its path, ``lateral_m`` to the right of it, standing on
    ``ground`` (flat at z = 0 when ``None``), pitched and rolled by its
    wheels' heights."""
    xy, heading = path_point(traverse, traverse.speed_m_per_s * time_s if distance_m is None else distance_m)
    if lateral_m:
        xy = xy + lateral_m * forward(heading - 90.0)
    if ground is None:
        return RoverPose(float(xy[0]), float(xy[1]), 0.0, heading)
    f, left = forward(heading), forward(heading + 90.0)
    half_l, half_t = traverse.wheelbase_m / 2, traverse.track_m / 2
    wheels = np.array([xy + half_l * f, xy - half_l * f, xy + half_t * left, xy - half_t * left])
    z_front, z_rear, z_left, z_right = np.asarray(ground(wheels[:, 0], wheels[:, 1]), float)
    pitch = math.atan((z_front - z_rear) / traverse.wheelbase_m)
    roll = math.atan(math.cos(pitch) * (z_left - z_right) / traverse.track_m)
    z = float(np.mean([z_front, z_rear, z_left, z_right]))
    return RoverPose(float(xy[0]), float(xy[1]), z, heading, math.degrees(pitch), math.degrees(roll))


def posed_rig(body_pose: RigPose, rover: RoverPose) -> RigPose:
    """The rig of ``body_pose`` (in the rover's body frame, origin at the
    reference point) carried into the world by ``rover``."""
    rot, origin = rover.rotation(), rover.position_m
    return RigPose(camera_position_m=origin + rot @ body_pose.camera_position_m,
                   camera_to_rover=rot @ body_pose.camera_to_rover,
                   projector_position_m=origin + rot @ body_pose.projector_position_m)
