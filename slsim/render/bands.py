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
whatever the terrain** ([SEED000] Sec IV relies on this), and slides along
it from u(t -> inf) = f_x d_x / d_z + c_x towards the projector's side as
the range shrinks. So the band of beam k is :func:`band_rows` rows (half a
laser window) around row v_k, over the columns the dot reaches for ranges between
:data:`BAND_RANGE_FRACTIONS` of the slant range (a dot brought closer by a
taller obstacle, or sent further by a deeper pit, leaves the refined band;
its pixels are then sampled like the rest of the frame -- still
independently of where the dot is).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slsim.config.models import Scene
from slsim.physics.optics import CameraModel
from slsim.rig import beam_directions_projector
from slsim.config.adapters import beam_fan

#: Bands that would cover more than this share of the frame are dropped:
#: the ambient frame is then sampled uniformly (a dot grid whose epipolar
#: rows fill the image, like PIXL's, would make the "band" the frame).
MAX_BAND_FRACTION = 0.25

#: Ranges along the beam, as fractions of ``rig.slant_range_m``, whose dots
#: the bands cover: 0.7 r holds a dot on an obstacle about 0.3 r cos(theta)
#: high (0.32 m for the 1.2 m bumper: seed 000's rocks are 0.1-0.3 m);
#: 3 r a dot in a pit or down a slope twice as far.
BAND_RANGE_FRACTIONS = (0.7, 3.0)


@dataclass(frozen=True)
class Bands:
    """Equal-size strips of the output image, ``(x0, y0)`` top-left corners
    [px], each ``width`` x ``height`` pixels."""

    origins: tuple[tuple[int, int], ...]
    width: int
    height: int


def band_rows(window_px: int) -> int:
    """Height of the ambient bands: half a laser window (at least 4 rows) --
    the dot's core and its first ring, where the noise bar applies; the
    laser window itself is wider to hold the Gaussian tails."""
    return max(4, window_px // 2)


def beam_rows_and_columns(scene: Scene, camera: CameraModel, ranges_m: tuple[float, float]
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pinhole image row v_k of every beam's epipolar line, and the columns
    its dot takes at the two ranges ``ranges_m`` along the beam."""
    rows, ends = [], ([], [])
    b = scene.rig.baseline_m
    for proj in scene.projectors:
        d = beam_directions_projector(beam_fan(proj))  # projector frame = camera orientation
        with np.errstate(divide="ignore", invalid="ignore"):
            _, v = camera.pixels(0.0, d[:, 1] / d[:, 2])
            for t, out in zip(ranges_m, ends):
                out.append(camera.pixels((b + t * d[:, 0]) / (t * d[:, 2]), 0.0)[0])
        rows.append(v)
    return np.concatenate(rows), np.concatenate(ends[0]), np.concatenate(ends[1])


def clip_bands(bands: Bands, crop) -> Bands:
    """The bands of a cropped frame (:class:`~slsim.products.crop.Crop`):
    their columns inside the crop, and only the bands that reach its rows
    (a band keeps its height, so its pixels are sampled as in the whole
    frame; the rows outside the crop are cut when it is pasted)."""
    if not bands.origins:
        return bands
    x0 = max(bands.origins[0][0], crop.x0_px)
    x1 = min(bands.origins[0][0] + bands.width, crop.x0_px + crop.width_px)
    kept = tuple((x0, y0) for _, y0 in bands.origins
                 if y0 < crop.y0_px + crop.height_px and y0 + bands.height > crop.y0_px)
    if x1 <= x0 or not kept:
        return Bands((), 0, bands.height)
    return Bands(kept, x1 - x0, bands.height)


def ambient_bands(scene: Scene, camera: CameraModel, height_px: int) -> Bands:
    """Strips ``height_px`` rows high centred on every beam's row (rows that
    round to the same strip are rendered once), spanning the columns its dot
    reaches over :data:`BAND_RANGE_FRACTIONS`, plus half a strip; none when
    they would cover more than :data:`MAX_BAND_FRACTION` of the frame."""
    r = scene.rig.slant_range_m
    rows, near, far = beam_rows_and_columns(scene, camera, tuple(f * r for f in BAND_RANGE_FRACTIONS))
    half = height_px // 2
    keep = np.isfinite(rows) & (rows > -half) & (rows < camera.height_px + half)
    if not keep.any():
        return Bands((), 0, height_px)
    ends = np.concatenate([far[keep], near[keep]])
    ends = ends[np.isfinite(ends)]
    x0 = int(np.floor(ends.min())) - half if ends.size else 0
    x1 = int(np.ceil(ends.max())) + half if ends.size else camera.width_px
    x0, x1 = max(x0, 0), min(x1, camera.width_px)
    if x1 - x0 < height_px:
        x0, x1 = 0, camera.width_px
    y0s = sorted({int(np.floor(v)) - half for v in rows[keep]})
    covered = np.zeros(camera.height_px, bool)
    for y0 in y0s:
        covered[max(y0, 0):max(y0 + height_px, 0)] = True
    if covered.sum() * (x1 - x0) > MAX_BAND_FRACTION * camera.width_px * camera.height_px:
        return Bands((), 0, height_px)
    return Bands(tuple((x0, y0) for y0 in y0s), x1 - x0, height_px)
