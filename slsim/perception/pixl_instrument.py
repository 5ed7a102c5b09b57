"""A calibrated PIXL structured-light instrument, and ranging with it
([SEED001] Sec V-VI).

The calibration holds, per laser beam, the line of Eq. 16 in the camera
frame -- origin (B_x, B_y, 0), direction ``laser_direction(beta_x,
beta_y)`` -- and the camera's focal lengths and principal point, which
turn an undistorted centroid into its line of sight
v_C = ((u - c_x) / f_x, (v - c_y) / f_y, 1). Triangulation is Eq. 11-12's
closest point on the laser to that line of sight.

Camera frame: x right in the image, y down, z along the optical axis;
distances are Z along the boresight from the pinhole [m]. The stand-off
the paper quotes is measured from the X-ray optics' tip, ``tip_offset_m``
in front of the pinhole (23 mm: 30 mm stand-off = 53 mm, seed 001 Sec I
and Fig. 2).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from slsim.physics.triangulation import closest_point_on_laser, laser_direction

FORMAT = "slsim.pixl_calibration/1"
#: The X-ray optics' tip lies this far in front of the camera's pinhole
#: along the boresight ([SEED001]: nominal stand-off 30 mm = 53 mm from the pinhole).
TIP_OFFSET_M = 0.023
#: Table 1 of [SEED001]: 3-sigma distance requirements by stand-off band
#: (from the tip) [m]: ((low, high), 3 sigma).
DISTANCE_REQUIREMENTS_M = (((0.010, 0.020), 2.0e-3), ((0.020, 0.040), 0.7e-3), ((0.040, 0.100), 2.0e-3))
#: Table 1: 3-sigma lateral-position requirements by stand-off band [m].
LATERAL_REQUIREMENTS_M = (((0.020, 0.025), 1.0e-3), ((0.025, 0.035), 0.5e-3), ((0.035, 0.040), 0.5e-3))


class CalibrationFileError(ValueError):
    """A calibration file that cannot be used; the message names the file and field."""


@dataclass(frozen=True)
class BeamLine:
    """One beam's calibrated laser line (Eq. 16) and how well it fitted."""

    baseline_x_m: float
    baseline_y_m: float
    beta_x_rad: float
    beta_y_rad: float
    residual_px: float = float("nan")

    @property
    def origin_m(self) -> np.ndarray:
        return np.array([self.baseline_x_m, self.baseline_y_m, 0.0])

    @property
    def direction(self) -> np.ndarray:
        return laser_direction(self.beta_x_rad, self.beta_y_rad)


@dataclass(frozen=True)
class PixlCalibration:
    """Everything ranging needs (module doc): the beams in grating order
    (row-major from the top-left beam), f_x, f_y and the principal point
    [px], the depth range the beams were calibrated over [m] and the spot
    radius the location maps dilate [px]."""

    projector: str
    beams: tuple[BeamLine, ...]
    focal_px: tuple[float, float]
    principal_point_px: tuple[float, float]
    depth_range_m: tuple[float, float]
    spot_radius_px: float
    extra: dict = field(default_factory=dict)

    # ------------------------------------------------------------------ geometry
    def sight(self, undistorted_px: np.ndarray) -> np.ndarray:
        """Lines of sight (N, 3) of undistorted centroids (N, 2) [px]."""
        uv = np.atleast_2d(np.asarray(undistorted_px, float))
        (fx, fy), (cx, cy) = self.focal_px, self.principal_point_px
        return np.column_stack([(uv[:, 0] - cx) / fx, (uv[:, 1] - cy) / fy, np.ones(len(uv))])

    def triangulate(self, beam: int, undistorted_px: np.ndarray) -> np.ndarray:
        """[SEED001] Eq. 11-12: the points (N, 3) [m, camera frame] on beam
        ``beam`` closest to the lines of sight of ``undistorted_px``."""
        b = self.beams[beam]
        return closest_point_on_laser(b.origin_m, b.direction, self.sight(undistorted_px))

    def project(self, beam: int, depth_m: np.ndarray) -> np.ndarray:
        """Undistorted pixel positions (N, 2) of beam ``beam``'s spot at
        depths ``depth_m`` (Eq. 15-16 on the calibrated line)."""
        b = self.beams[beam]
        z = np.atleast_1d(np.asarray(depth_m, float))
        x = b.baseline_x_m - z * math.tan(b.beta_x_rad)
        y = b.baseline_y_m - z * math.tan(b.beta_y_rad)
        (fx, fy), (cx, cy) = self.focal_px, self.principal_point_px
        return np.column_stack([cx + fx * x / z, cy + fy * y / z])

    # ------------------------------------------------------------------ files
    def to_dict(self) -> dict:
        return {"format": FORMAT, "projector": self.projector, "focal_px": list(self.focal_px),
                "principal_point_px": list(self.principal_point_px), "depth_range_m": list(self.depth_range_m),
                "spot_radius_px": self.spot_radius_px,
                "beams": [{"baseline_x_m": b.baseline_x_m, "baseline_y_m": b.baseline_y_m,
                           "beta_x_rad": b.beta_x_rad, "beta_y_rad": b.beta_y_rad, "residual_px": b.residual_px}
                          for b in self.beams], **self.extra}

    @classmethod
    def from_dict(cls, data, source: str = "calibration") -> "PixlCalibration":
        """Read :meth:`to_dict`'s record; anything missing, of the wrong kind
        or impossible is a :class:`CalibrationFileError` naming ``source``
        and the field."""
        def fail(where: str, problem: str):
            raise CalibrationFileError(f"{source}: {where}: {problem}")

        if not isinstance(data, dict):
            fail("(top level)", "must be a mapping")
        if data.get("format") != FORMAT:
            fail("format", f"must be {FORMAT!r} (got {data.get('format')!r})")

        def number(value, where: str, positive: bool = False) -> float:
            try:
                finite = (not isinstance(value, bool) and isinstance(value, (int, float))
                          and math.isfinite(float(value)))
            except OverflowError:
                finite = False
            if not finite:
                fail(where, f"must be a finite number (got {str(value)[:40]})")
            if positive and value <= 0:
                fail(where, f"must be > 0 (got {value!r})")
            return float(value)

        def pair(key: str, positive: bool = False) -> tuple[float, float]:
            v = data.get(key)
            if not isinstance(v, list) or len(v) != 2:
                fail(key, f"must be a list of two numbers (got {v!r})")
            return number(v[0], f"{key}[0]", positive), number(v[1], f"{key}[1]", positive)

        beams = data.get("beams")
        if not isinstance(beams, list) or not beams:
            fail("beams", "must be a non-empty list of beams")
        lines = []
        for i, b in enumerate(beams):
            if not isinstance(b, dict):
                fail(f"beams[{i}]", "must be a mapping")
            vals = {}
            for key in ("baseline_x_m", "baseline_y_m", "beta_x_rad", "beta_y_rad"):
                if key not in b:
                    fail(f"beams[{i}].{key}", "missing")
                vals[key] = number(b[key], f"beams[{i}].{key}")
            for key in ("beta_x_rad", "beta_y_rad"):
                if abs(vals[key]) >= math.pi / 2:
                    fail(f"beams[{i}].{key}", f"must be within (-pi/2, pi/2) (got {vals[key]!r})")
            res = b.get("residual_px")
            lines.append(BeamLine(**vals, residual_px=float(res) if isinstance(res, float) else float("nan")))
        depth = pair("depth_range_m", positive=True)
        if depth[0] >= depth[1]:
            fail("depth_range_m", f"must rise (got {list(depth)})")
        if not isinstance(data.get("projector"), str):
            fail("projector", "must be the projector's name")
        known = {"format", "projector", "focal_px", "principal_point_px", "depth_range_m", "spot_radius_px", "beams"}
        return cls(data["projector"], tuple(lines), pair("focal_px", positive=True), pair("principal_point_px"),
                   depth, number(data.get("spot_radius_px"), "spot_radius_px", positive=True),
                   {k: v for k, v in data.items() if k not in known})

    @classmethod
    def load(cls, path: Path) -> "PixlCalibration":
        path = Path(path)
        try:
            data = json.loads(path.read_text())
        except FileNotFoundError:
            raise CalibrationFileError(f"{path}: no such file") from None
        except OSError as exc:
            raise CalibrationFileError(f"{path}: cannot be read ({exc.strerror or exc})") from None
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise CalibrationFileError(f"{path}: not a JSON file ({exc})") from None
        return cls.from_dict(data, str(path))


@dataclass(frozen=True)
class PlaneFit:
    """A least-squares plane n . x = n . centroid [m], the rms and largest
    distance of its points from it [m]."""

    centroid_m: np.ndarray
    normal: np.ndarray
    rms_m: float
    max_m: float

    def signed_distance_m(self, points_m: np.ndarray) -> np.ndarray:
        """Distance of points from the plane, positive towards the camera
        (the normal is turned to face the origin)."""
        return (np.atleast_2d(points_m) - self.centroid_m) @ self.normal


def fit_plane(points_m: np.ndarray) -> PlaneFit:
    """Total-least-squares plane through points (N >= 3, not collinear):
    the normal is the smallest right singular vector of the centred points
    ([SEED001] Sec V: the plane of the abraded area)."""
    p = np.asarray(points_m, float)
    p = p[np.all(np.isfinite(p), axis=1)]
    if len(p) < 3:
        raise ValueError(f"a plane needs at least 3 points (got {len(p)})")
    c = p.mean(axis=0)
    s, vt = np.linalg.svd(p - c, full_matrices=False)[1:]
    if s[1] <= 1e-9 * max(s[0], 1e-300):
        raise ValueError("the points are collinear: no plane")
    n = vt[2]
    if n @ (-c) < 0:
        n = -n
    d = (p - c) @ n
    return PlaneFit(c, n, float(np.sqrt(np.mean(d**2))), float(np.max(np.abs(d))))
