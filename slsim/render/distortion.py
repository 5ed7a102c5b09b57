"""Brown-Conrady (OpenCV) radial-tangential lens distortion.

Normalised coordinates (x, y) = ((u - c_x) p_x / f, (v - c_y) p_y / f);
distorted: x' = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2),
y' = y (1 + ...) + p1 (r^2 + 2 y^2) + 2 p2 x y. Passes are rendered with a
pinhole and resampled (bilinear) onto the distorted grid; truth positions
are distorted with the forward model.
"""

from __future__ import annotations

import numpy as np

from slsim.config.models import Scene


def _norm(scene: Scene):
    s, f = scene.camera.sensor, scene.camera.lens.focal_length_mm * 1e-3
    return f / (s.pixel_pitch_x_um * 1e-6), f / (s.pixel_pitch_y_um * 1e-6), s.width_px / 2, s.height_px / 2


def _forward(x, y, d):
    r2 = x * x + y * y
    radial = 1 + d.k1 * r2 + d.k2 * r2**2 + d.k3 * r2**3
    return (x * radial + 2 * d.p1 * x * y + d.p2 * (r2 + 2 * x * x),
            y * radial + d.p1 * (r2 + 2 * y * y) + 2 * d.p2 * x * y)


def distort_pixels(uv: np.ndarray, scene: Scene) -> np.ndarray:
    """Pinhole pixel positions -> distorted pixel positions."""
    fx, fy, cx, cy = _norm(scene)
    xd, yd = _forward((uv[:, 0] - cx) / fx, (uv[:, 1] - cy) / fy, scene.render.distortion)
    return np.column_stack([xd * fx + cx, yd * fy + cy])


def undistort_pixels(uv: np.ndarray, scene: Scene, iterations: int = 60) -> np.ndarray:
    """Distorted pixel positions -> pinhole positions (fixed-point iteration)."""
    fx, fy, cx, cy = _norm(scene)
    xd, yd = (uv[..., 0] - cx) / fx, (uv[..., 1] - cy) / fy
    x, y = xd.copy(), yd.copy()
    for _ in range(iterations):
        fxv, fyv = _forward(x, y, scene.render.distortion)
        x, y = x + (xd - fxv), y + (yd - fyv)
    return np.stack([x * fx + cx, y * fy + cy], axis=-1)


def apply_distortion(image: np.ndarray, scene: Scene) -> np.ndarray:
    """Resample a pinhole image onto the distorted pixel grid (bilinear)."""
    from scipy.ndimage import map_coordinates

    h, w = image.shape
    v, u = np.mgrid[0:h, 0:w] + 0.5
    src = undistort_pixels(np.stack([u, v], axis=-1), scene)
    return map_coordinates(image, [src[..., 1] - 0.5, src[..., 0] - 0.5], order=1, mode="constant",
                           cval=0.0).astype(np.float32)
