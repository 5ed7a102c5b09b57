"""Rig geometry: camera pose, projector pose and beam directions.

Plain inputs: a :class:`RigMount` and a :class:`BeamFan` per projector
(:mod:`slsim.config.adapters` builds them from a scene's ``rig`` and
``projectors``).

Rover frame: x right, y forward, z up, flat ground at z = 0. Camera
frame: x right in the image, y down in the image, z along the optical
axis. ``RigMount.pitch_deg`` (theta of [SEED000] Eq. 6-9) is the angle between
the optical axis and the downward vertical, so the axis in the rover
frame is (0, sin theta, -cos theta). Yaw turns the rig about rover z
(positive to the left, counter-clockwise from above), roll turns it about
the optical axis.

Beams leave a diffraction grating in the projector frame (same
orientation as the camera, offset ``baseline_m`` along camera +x). Order
m of a grating of period Lambda leaves at sin(theta_m) = m lambda /
Lambda; the period is chosen so that order 1 leaves at the configured
inter-beam angle at the design wavelength.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np



def _rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@dataclass(frozen=True)
class RigMount:
    """The rig's mounting [m, deg]: ``pitch_deg`` (theta of [SEED000] Eq.
    6-9, from the downward vertical), ``slant_range_m`` (r, sensor to flat
    ground along the central beam), ``baseline_m`` (camera to projector
    along camera +x), ``yaw_deg`` (about rover +z, counter-clockwise seen
    from above) and ``roll_deg`` (about the optical axis, camera +x towards
    camera +y)."""

    pitch_deg: float
    slant_range_m: float
    baseline_m: float
    yaw_deg: float = 0.0
    roll_deg: float = 0.0

    @property
    def mount_height_m(self) -> float:
        """Camera height over flat ground, r cos(theta) ([SEED000] Fig. 7)."""
        return self.slant_range_m * math.cos(math.radians(self.pitch_deg))


@dataclass(frozen=True)
class BeamFan:
    """A projector's beams: ``columns`` x ``rows`` grating orders centred on
    order 0, neighbouring columns ``pitch_x_deg`` apart (about camera y) and
    rows ``pitch_y_deg`` apart (about camera x; a single row by default),
    at the design ``wavelength_nm``; ``toe_in_x_deg`` / ``toe_in_y_deg``
    turn the whole fan towards the camera axis (see
    :func:`beam_directions_projector`). [SEED000] Fig. 5 is one row of 11;
    [SEED001]'s grids are 5 x 3 and 7 x 5."""

    wavelength_nm: float
    columns: int
    pitch_x_deg: float
    rows: int = 1
    pitch_y_deg: float | None = None
    toe_in_x_deg: float = 0.0
    toe_in_y_deg: float = 0.0
    name: str = "projector"


@dataclass(frozen=True)
class RigPose:
    """Camera and projector placement in the rover frame [m]."""

    camera_position_m: np.ndarray
    #: Columns are the camera x, y, z axes expressed in the rover frame.
    camera_to_rover: np.ndarray
    projector_position_m: np.ndarray

    def to_camera(self, points_m: np.ndarray) -> np.ndarray:
        """Points (N, 3) of the pose's frame in the camera frame (what
        :meth:`slsim.physics.optics.CameraModel.project` takes)."""
        return (np.asarray(points_m, float) - self.camera_position_m) @ self.camera_to_rover


def rig_pose(rig: RigMount) -> RigPose:
    """Pose of a rig whose central ray meets flat ground at ``slant_range_m``."""
    theta = math.radians(rig.pitch_deg)
    z_axis = np.array([0.0, math.sin(theta), -math.cos(theta)])
    x_axis = np.array([1.0, 0.0, 0.0])
    y_axis = np.cross(z_axis, x_axis)
    base = np.column_stack([x_axis, y_axis, z_axis])
    rotation = _rot_z(math.radians(rig.yaw_deg)) @ base @ _rot_z(math.radians(rig.roll_deg))
    camera = np.array([0.0, 0.0, rig.mount_height_m])
    projector = camera + rotation @ np.array([rig.baseline_m, 0.0, 0.0])
    return RigPose(camera, rotation, projector)


def grating_orders(fan: BeamFan) -> np.ndarray:
    """Diffraction orders (m_x, m_y) of every beam, shape (N, 2), row-major
    from the top-left beam as seen by the camera (half-integers for an even
    count: the pattern is centred on the axis)."""
    my, mx = np.meshgrid(np.arange(fan.rows) - (fan.rows - 1) / 2,
                         np.arange(fan.columns) - (fan.columns - 1) / 2, indexing="ij")
    return np.column_stack([mx.ravel(), my.ravel()])


def grating_period_nm(fan: BeamFan) -> tuple[float, float]:
    """Grating periods (x, y) putting order 1 at the configured angles."""
    gx = fan.pitch_x_deg
    gy = gx if fan.pitch_y_deg is None else fan.pitch_y_deg
    lam = fan.wavelength_nm
    return lam / math.sin(math.radians(gx)), lam / math.sin(math.radians(gy))


def beam_directions_projector(fan: BeamFan, wavelength_nm: float | None = None) -> np.ndarray:
    """Unit beam directions in the projector frame, shape (N, 3).

    Grating equation: direction cosines (m_x lambda/Lambda_x,
    m_y lambda/Lambda_y), then the toe-in rotation (towards -x for
    positive ``toe_in_x_deg``, i.e. towards a camera on the projector's
    left; towards -y for positive ``toe_in_y_deg``).
    """
    lam = fan.wavelength_nm if wavelength_nm is None else wavelength_nm
    period_x, period_y = grating_period_nm(fan)
    orders = grating_orders(fan)
    u = orders[:, 0] * lam / period_x
    v = orders[:, 1] * lam / period_y
    w2 = 1.0 - u**2 - v**2
    if np.any(w2 <= 0):
        raise ValueError(f"projector {fan.name!r}: some orders are evanescent")
    d = np.column_stack([u, v, np.sqrt(w2)])
    toe = _rot_y(-math.radians(fan.toe_in_x_deg)) @ _rot_x(math.radians(fan.toe_in_y_deg))
    return d @ toe.T


def beam_directions_rover(fan: BeamFan, pose: RigPose) -> np.ndarray:
    """Unit beam directions (N, 3) of ``fan`` carried by the rig at ``pose``."""
    return beam_directions_projector(fan) @ pose.camera_to_rover.T


def central_ground_point(rig: RigMount) -> np.ndarray:
    """Where the optical axis meets flat ground: (0, r sin theta, 0) before yaw."""
    pose = rig_pose(rig)
    return pose.camera_position_m + rig.slant_range_m * pose.camera_to_rover[:, 2]


def intersect_plane(origin: np.ndarray, directions: np.ndarray, plane_point: np.ndarray,
                    plane_normal: np.ndarray) -> np.ndarray:
    """Points where rays from ``origin`` meet a plane, going forwards (NaN if never)."""
    denom = directions @ plane_normal
    with np.errstate(divide="ignore", invalid="ignore"):
        t = ((plane_point - origin) @ plane_normal) / denom
    t = np.where((denom < 0) & (t > 0), t, np.nan)
    return origin + t[:, None] * directions
