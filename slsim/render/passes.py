"""Render all passes of a scene at the current pose.

Pass (channel) names and units -- every pass is a photo-electron rate per
pixel [e-/s], float32, after the pixel etendue:

* ``sun``            the Sun's direct beam;
* ``sky``            the diffuse sky (Earth scenes with SPECTRL2 / ASTM global);
* ``laser_<name>``   projector ``<name>`` at its configured power;
* ``leds``           the LED bank.

A frame for any power or on/off combination is the weighted sum of passes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from slsim.render.raycast import DotTruth, cast_all_dots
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
    w = rs.window
    tiles = rs.render_windows(group, centres, spp=spp, seed=_pass_seed(seed, group_index, 1), quality=quality)
    for (u, v), tile in zip(centres, tiles):
        x0, y0 = rs.window_origin((u, v))
        xa, ya = max(x0, 0), max(y0, 0)
        xb, yb = min(x0 + w, rs.width), min(y0 + w, rs.height)
        if xb > xa and yb > ya:
            frame[ya:yb, xa:xb] = tile[ya - y0:yb - y0, xa - x0:xb - x0]
    return frame


def render_passes(rs: RenderScene, spp: int | None = None, seed: int | None = None,
                  quality: str | None = None, progress=None) -> Passes:
    """Every light group of ``rs`` at its current pose.

    Each group is rendered over the full frame (ambient light; lasers only
    with ``render.laser_full_frame``) and in windows pasted over it: an
    ambient pass around every ray-cast dot of every projector, a laser pass
    around its own dots (its light is nowhere else). ``spp`` overrides
    every sample count of the scene's ``render`` section (a power of 4, for
    the windows' ldsampler). ``progress`` is an optional callable(name)
    called per pass.
    """
    from slsim.render.distortion import apply_distortion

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
        if rs.cfg.render.distortion is not None:
            img = apply_distortion(img, rs.cfg)
        out.images[group] = img
    return out
