"""Where ambient light is refined: fixed bands of image rows, never the dots.

Dot pixels need more samples than the rest of an ambient frame (the noise
bar: Monte Carlo noise well below shot noise). Refining windows placed on
the ray-cast dots would leave a seam in the noise texture exactly where
the labels are, which a learned detector can find. slsim refines instead
a fixed region that depends only on the rig, never on where the dots land.

The region follows from epipolar geometry. The projector sits at
``baseline_m`` along camera +x and every beam is a ray o + t d from it. In
the camera frame its image is u = f_x (b + t d_x) / (t d_z) + c_x,
v = f_y d_y / d_z + c_y: **each beam's dot stays on one image row,
whatever the terrain** (seed 000 Sec IV relies on this), and slides along
it from u(t -> inf) = f_x d_x / d_z + c_x towards the projector's side as
the range shrinks. So the band of beam k is the ``window_px`` rows around
row v_k, over the columns the dot can reach.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slsim.config.models import Scene
from slsim.physics.optics import CameraModel
from slsim.rig import beam_directions_projector


@dataclass(frozen=True)
class Bands:
    """Equal-size strips of the output image, ``(x0, y0)`` top-left corners
    [px], each ``width`` x ``height`` pixels."""

    origins: tuple[tuple[int, int], ...]
    width: int
    height: int


def beam_rows_and_limits(scene: Scene, camera: CameraModel) -> tuple[np.ndarray, np.ndarray]:
    """Pinhole image row v_k of every beam's epipolar line, and the column
    u_k(t -> inf) its dot approaches at infinite range (camera frame)."""
    rows, limits = [], []
    for proj in scene.projectors:
        d = beam_directions_projector(proj)  # projector frame = camera orientation
        with np.errstate(divide="ignore", invalid="ignore"):
            u, v = camera.pixels(d[:, 0] / d[:, 2], d[:, 1] / d[:, 2])
        rows.append(v)
        limits.append(u)
    return np.concatenate(rows), np.concatenate(limits)


def ambient_bands(scene: Scene, camera: CameraModel, height_px: int) -> Bands:
    """Strips ``height_px`` rows high centred on every beam's row (rows that
    round to the same strip are rendered once), spanning the columns a dot
    can reach: from the leftmost infinite-range column (less half a strip)
    to the image edge on the projector's side."""
    rows, limits = beam_rows_and_limits(scene, camera)
    half = height_px // 2
    keep = np.isfinite(rows) & (rows > -half) & (rows < camera.height_px + half)
    if not keep.any():
        return Bands((), 0, height_px)
    if scene.rig.baseline_m >= 0:
        x0, x1 = int(np.floor(np.nanmin(limits[keep]))) - half, camera.width_px
    else:
        x0, x1 = 0, int(np.ceil(np.nanmax(limits[keep]))) + half
    x0, x1 = max(x0, 0), min(x1, camera.width_px)
    if x1 - x0 < height_px:
        x0, x1 = 0, camera.width_px
    y0s = sorted({int(np.floor(v)) - half for v in rows[keep]})
    return Bands(tuple((x0, y0) for y0 in y0s), x1 - x0, height_px)
