"""Film post-processing: from Mitsuba's radiance films to e-/s per pixel.

Pure numpy on the images a render returns (no Mitsuba here):

* :func:`resample_rows` -- non-square pixels: a sensor with p_y != p_x is
  rendered on a square grid of pitch p_x with enough rows to cover it, then
  box-resampled in y, each output row the exact integral of the
  piecewise-constant render rows it covers;
* :func:`apply_distortion` -- resample a pinhole pass onto the distorted
  pixel grid, conserving energy (each output pixel takes the pinhole
  density at its source point times the pixel's pinhole-plane area,
  1 / |J| of the distortion's Jacobian);
* :func:`window_of` -- a zero-padded window of an image.
"""

from __future__ import annotations

import numpy as np

from slsim.physics.optics import CameraModel


def window_of(image: np.ndarray, x0: int, y0: int, width: int, height: int | None = None) -> np.ndarray:
    """``image[y0:y0+height, x0:x0+width]``, zero-padded where it leaves the image."""
    height = width if height is None else height
    out = np.zeros((height, width), image.dtype)
    h, w = image.shape
    xa, ya, xb, yb = max(x0, 0), max(y0, 0), min(x0 + width, w), min(y0 + height, h)
    if xb > xa and yb > ya:
        out[ya - y0:yb - y0, xa - x0:xb - x0] = image[ya:yb, xa:xb]
    return out


def paste(frame: np.ndarray, tile: np.ndarray, x0: int, y0: int) -> None:
    """Write ``tile`` over ``frame`` at (x0, y0), clipped to the frame."""
    th, tw = tile.shape
    h, w = frame.shape
    xa, ya, xb, yb = max(x0, 0), max(y0, 0), min(x0 + tw, w), min(y0 + th, h)
    if xb > xa and yb > ya:
        frame[ya:yb, xa:xb] = tile[ya - y0:yb - y0, xa - x0:xb - x0]


def resample_rows(tile: np.ndarray, edges_render_rows: np.ndarray, row_scale: float) -> np.ndarray:
    """Box-resample render rows onto output rows.

    ``edges_render_rows`` are the output rows' boundaries in the tile's
    render-row coordinates (len = output rows + 1); ``row_scale`` = p_y / p_x
    turns the integral back into a per-output-pixel rate."""
    cum = np.concatenate([np.zeros((1, tile.shape[1])), np.cumsum(tile, axis=0, dtype=np.float64)])
    knots = np.arange(cum.shape[0])
    c = np.stack([np.interp(edges_render_rows, knots, cum[:, j]) for j in range(tile.shape[1])], axis=1)
    return (np.diff(c, axis=0) / row_scale).astype(np.float32)


def apply_distortion(image: np.ndarray, camera: CameraModel) -> np.ndarray:
    """Resample a pinhole image onto the distorted pixel grid (bilinear),
    dividing by the distortion's areal magnification so a dot's summed
    rate is the same with and without distortion."""
    from scipy.ndimage import map_coordinates

    if camera.distortion is None:
        return image
    u, v = camera.pixel_centres()
    src = camera.undistort(np.stack([u, v], axis=-1))
    values = map_coordinates(image, [src[..., 1] - 0.5, src[..., 0] - 0.5], order=1, mode="constant", cval=0.0)
    return (values / camera.distortion_jacobian(src)).astype(np.float32)
