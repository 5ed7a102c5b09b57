"""Render all passes of a scene at the current pose (pass names and units:
:mod:`slsim.products.passes`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from slsim.products.truth import DotTruth
from slsim.render.film import apply_distortion, paste
from slsim.render.raycast import cast_all_dots
from slsim.render.scene import RenderScene


@dataclass
class Passes:
    images: dict[str, np.ndarray]
    dots: dict[str, DotTruth] = field(default_factory=dict)


def _pass_seed(seed: int, group_index: int, window_index: int = 0) -> int:
    # Distinct, reproducible seeds per pass (frame: 0, its windows: 1).
    return (seed * 1_000_003 + group_index * 10_007 + window_index) % (2**31 - 1)


def window_centres(rs: RenderScene, dots: dict[str, DotTruth]) -> np.ndarray:
    """Pinhole pixel positions of every dot of every projector that meets
    the scene near or inside the image, (M, 2) (passes are rendered with a
    pinhole, then distorted)."""
    w = rs.window
    centres = [d.pinhole_uv[k] for d in dots.values() for k in np.flatnonzero(d.hit)
               if -w < d.pinhole_uv[k, 0] < rs.width + w and -w < d.pinhole_uv[k, 1] < rs.height + w]
    return np.array(centres).reshape(-1, 2)


def paste_windows(rs: RenderScene, frame: np.ndarray, group: str, centres: np.ndarray, spp: int | None,
                  seed: int, group_index: int, quality: str | None = None) -> np.ndarray:
    """Render ``group`` in a window at each centre and paste it over ``frame``."""
    if len(centres) == 0:
        return frame
    tiles = rs.render_windows(group, centres, spp=spp, seed=_pass_seed(seed, group_index, 1), quality=quality)
    for (u, v), tile in zip(centres, tiles):
        paste(frame, tile, *rs.window_origin((u, v)))
    return frame


def render_passes(rs: RenderScene, spp: int | None = None, seed: int | None = None,
                  quality: str | None = None, progress=None, distort: bool = True) -> Passes:
    """Every light group of ``rs`` at its current pose.

    Each group is rendered over the full frame (ambient light; lasers only
    with ``render.laser_full_frame``) and in windows pasted over it: an
    ambient pass around every ray-cast dot of every projector, a laser pass
    around its own dots (its light is nowhere else). ``spp`` overrides
    every sample count of the scene's ``render`` section (a power of 4, for
    the windows' ldsampler). ``progress`` is an optional callable(name)
    called per pass. ``distort=False`` returns the pinhole passes (for
    image-space post-processing before the lens distortion).
    """
    seed = rs.cfg.render.seed if seed is None else seed
    out = Passes({}, cast_all_dots(rs))
    centres = window_centres(rs, out.dots) if rs.dot_windows else np.zeros((0, 2))
    for gi, group in enumerate(rs.groups):
        if progress:
            progress(group)
        if rs.frame_sensor[group] is not None:
            img = rs.render_group(group, spp=spp, seed=_pass_seed(seed, gi), quality=quality)
        else:
            img = np.zeros((rs.height, rs.width), np.float32)
        own = window_centres(rs, {group: out.dots[group]}) if group in out.dots and rs.dot_windows else None
        img = paste_windows(rs, img, group, centres if own is None else own, spp, seed, gi, quality)
        out.images[group] = apply_distortion(img, rs.camera) if distort else img
    return out
