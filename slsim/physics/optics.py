"""The camera model: intrinsics, pixel <-> ray, distortion, vignetting, etendue.

One value object, :class:`CameraModel`, built once from a scene's camera
(:func:`slsim.config.adapters.camera_model`) and used by design, render and
camera alike. It holds plain SI numbers and knows nothing of scene files.

Conventions
-----------
*Pixel coordinates* (u, v): origin at the **top-left corner** of the image,
u to the right, v down, in pixels; pixel centres sit at integer + 0.5, so
the first pixel's centre is (0.5, 0.5). The principal point is the image
centre (width/2, height/2).

*Camera frame*: x right in the image, y down, z along the optical axis
(see :mod:`slsim.rig`). A pinhole maps a camera-frame point (X, Y, Z) to
u = f_x X/Z + c_x, v = f_y Y/Z + c_y with f_x = f / p_x and f_y = f / p_y.

*Distortion*: Brown-Conrady radial-tangential (OpenCV convention) on the
normalised coordinates (x, y) = ((u - c_x) / f_x, (v - c_y) / f_y):
x' = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2),
y' = y (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y^2) + 2 p2 x y
[BROWN1966]. Passes are rendered through the pinhole; truth positions are
distorted with the forward model.

*Etendue*: the exact on-axis etendue of one pixel behind a circular pupil,
G = p_x p_y pi sin^2(theta) = p_x p_y pi / (1 + 4 N^2), with N = f / D.
The paraxial form p_x p_y pi / (4 N^2) = p_x p_y A_a / f^2 of [SEED001]
Eq. 6 is high by 1 / (4 N^2): +0.8 % at F/5.6, +13 % at F/1.4, +0.1 % at
F/16. Off axis, slsim applies the natural vignetting cos^4(phi) of each
pixel centre (phi the angle to the optical axis) [SLATER1980].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np



@dataclass(frozen=True)
class LensDistortion:
    """Brown-Conrady coefficients on normalised coordinates (OpenCV order;
    the forward model is in the module doc) [BROWN1966]."""

    k1: float = 0.0
    k2: float = 0.0
    k3: float = 0.0
    p1: float = 0.0
    p2: float = 0.0


@dataclass(frozen=True)
class CameraModel:
    """Pinhole camera with square or non-square pixels (SI units)."""

    width_px: int
    height_px: int
    focal_length_m: float
    pixel_pitch_x_m: float
    pixel_pitch_y_m: float
    f_number: float
    distortion: LensDistortion | None = None

    # ------------------------------------------------------------------ intrinsics
    @property
    def fx_px(self) -> float:
        """Focal length in pixels along u, f / p_x."""
        return self.focal_length_m / self.pixel_pitch_x_m

    @property
    def fy_px(self) -> float:
        """Focal length in pixels along v, f / p_y."""
        return self.focal_length_m / self.pixel_pitch_y_m

    @property
    def principal_point_px(self) -> tuple[float, float]:
        return self.width_px / 2, self.height_px / 2

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, columns) of an image."""
        return self.height_px, self.width_px

    @property
    def aperture_radius_m(self) -> float:
        """Entrance-pupil radius f / (2 N)."""
        return self.focal_length_m / (2.0 * self.f_number)

    @property
    def fov_x_deg(self) -> float:
        """Full horizontal field of view through the image's centre."""
        return math.degrees(2 * math.atan(self.width_px * self.pixel_pitch_x_m / (2 * self.focal_length_m)))

    def etendue_m2_sr(self) -> float:
        """Exact on-axis etendue of one pixel, p_x p_y pi / (1 + 4 N^2) [m^2 sr]
        (see the module doc for the paraxial form and its error)."""
        return self.pixel_pitch_x_m * self.pixel_pitch_y_m * math.pi / (1.0 + 4.0 * self.f_number**2)

    def footprint_m(self, range_m: float) -> tuple[float, float]:
        """Sides of one pixel's footprint on a plane normal to the line of
        sight at ``range_m`` ([SEED000] Eq. 5)."""
        return self.pixel_pitch_x_m * range_m / self.focal_length_m, self.pixel_pitch_y_m * range_m / self.focal_length_m

    # ------------------------------------------------------------------ pixel <-> ray
    def pixel_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """(u, v) grids of every pixel centre, each (H, W)."""
        v, u = np.mgrid[0:self.height_px, 0:self.width_px] + 0.5
        return u, v

    def normalised(self, u, v) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates -> normalised pinhole coordinates (X/Z, Y/Z)."""
        cx, cy = self.principal_point_px
        return (np.asarray(u) - cx) / self.fx_px, (np.asarray(v) - cy) / self.fy_px

    def pixels(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Normalised coordinates -> pixel coordinates."""
        cx, cy = self.principal_point_px
        return np.asarray(x) * self.fx_px + cx, np.asarray(y) * self.fy_px + cy

    def pixel_rays(self) -> np.ndarray:
        """Camera-frame directions (X/Z, Y/Z, 1) through every pixel centre,
        (H, W, 3), not normalised."""
        x, y = self.normalised(*self.pixel_centres())
        return np.stack([x, y, np.ones_like(x)], axis=-1)

    def project(self, points_camera_m: np.ndarray) -> np.ndarray:
        """Pinhole projection of camera-frame points (N, 3) -> pixels (N, 2)."""
        p = np.asarray(points_camera_m, float)
        with np.errstate(divide="ignore", invalid="ignore"):
            u, v = self.pixels(p[:, 0] / p[:, 2], p[:, 1] / p[:, 2])
        return np.column_stack([u, v])

    def cos4(self) -> np.ndarray:
        """Natural vignetting cos^4(phi) of every pixel centre, (H, W) float32."""
        x, y = self.normalised(*self.pixel_centres())
        return (1.0 / (1.0 + x * x + y * y) ** 2).astype(np.float32)

    # ------------------------------------------------------------------ distortion
    def _forward(self, x, y):
        d = self.distortion
        r2 = x * x + y * y
        radial = 1 + d.k1 * r2 + d.k2 * r2**2 + d.k3 * r2**3
        return (x * radial + 2 * d.p1 * x * y + d.p2 * (r2 + 2 * x * x),
                y * radial + d.p1 * (r2 + 2 * y * y) + 2 * d.p2 * x * y)

    def distort(self, uv: np.ndarray) -> np.ndarray:
        """Pinhole pixel positions -> distorted pixel positions (identity
        without distortion); ``uv`` has shape (..., 2)."""
        uv = np.asarray(uv, float)
        if self.distortion is None:
            return uv
        xd, yd = self._forward(*self.normalised(uv[..., 0], uv[..., 1]))
        return np.stack(self.pixels(xd, yd), axis=-1)

    def undistort(self, uv: np.ndarray, iterations: int = 60) -> np.ndarray:
        """Distorted pixel positions -> pinhole positions (fixed-point iteration)."""
        uv = np.asarray(uv, float)
        if self.distortion is None:
            return uv
        xd, yd = self.normalised(uv[..., 0], uv[..., 1])
        x, y = xd.copy(), yd.copy()
        for _ in range(iterations):
            fxv, fyv = self._forward(x, y)
            x, y = x + (xd - fxv), y + (yd - fyv)
        return np.stack(self.pixels(x, y), axis=-1)

    def distortion_matrix(self, uv: np.ndarray, step_px: float = 1e-3) -> np.ndarray:
        """d(distorted) / d(pinhole) at pinhole positions ``uv`` (..., 2), as
        (..., 2, 2) matrices (central differences; identity without)."""
        uv = np.asarray(uv, float)
        if self.distortion is None:
            return np.broadcast_to(np.eye(2), uv.shape[:-1] + (2, 2)).copy()
        e = np.array([step_px, 0.0]), np.array([0.0, step_px])
        du = (self.distort(uv + e[0]) - self.distort(uv - e[0])) / (2 * step_px)
        dv = (self.distort(uv + e[1]) - self.distort(uv - e[1])) / (2 * step_px)
        return np.stack([du, dv], axis=-1)

    def distortion_jacobian(self, uv: np.ndarray) -> np.ndarray:
        """|d(distorted) / d(pinhole)|: the local areal magnification of the
        lens distortion (1 without)."""
        return np.abs(np.linalg.det(self.distortion_matrix(uv)))

    def distortion_stretch(self, uv: np.ndarray) -> np.ndarray:
        """The largest linear magnification of the distortion (the largest
        singular value of its Jacobian; 1 without)."""
        return np.linalg.norm(self.distortion_matrix(uv), ord=2, axis=(-2, -1))
