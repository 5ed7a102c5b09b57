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

from slsim.render.raycast import DotTruth, cast_dots
from slsim.render.scene import RenderScene


@dataclass
class Passes:
    images: dict[str, np.ndarray]
    dots: dict[str, DotTruth] = field(default_factory=dict)
    spp: dict[str, int] = field(default_factory=dict)


def _pass_seed(seed: int, group_index: int, window_index: int = 0) -> int:
    # Distinct, reproducible seeds per pass and per laser window.
    return (seed * 1_000_003 + group_index * 10_007 + window_index) % (2**31 - 1)


def render_laser_windows(rs: RenderScene, group: str, dots: DotTruth, spp: int | None, seed: int,
                         group_index: int, quality: str | None = None) -> np.ndarray:
    """Laser pass assembled from windows centred on the ray-cast dots."""
    frame = np.zeros((rs.height, rs.width), np.float32)
    w = rs.window
    for k in np.flatnonzero(dots.hit):
        u, v = dots.pixel_uv[k]
        if not (-w < u < rs.width + w and -w < v < rs.height + w):
            continue
        x0, y0 = rs.window_origin((u, v))
        tile = rs.render_group(group, spp=spp, seed=_pass_seed(seed, group_index, int(k) + 1), quality=quality,
                               window_centre_px=(u, v))
        xa, ya = max(x0, 0), max(y0, 0)
        xb, yb = min(x0 + w, rs.width), min(y0 + w, rs.height)
        if xb > xa and yb > ya:
            frame[ya:yb, xa:xb] = tile[ya - y0:yb - y0, xa - x0:xb - x0]
    return frame


def render_passes(rs: RenderScene, spp: int | None = None, seed: int | None = None,
                  quality: str | None = None, progress=None) -> Passes:
    """Every light group of ``rs`` at its current pose.

    ``spp`` overrides the per-pass sample counts of the scene's ``render``
    section (for the laser passes it must suit the ``ldsampler``: a power
    of 4). ``progress`` is an optional callable(name) called per pass.
    """
    from slsim.render.distortion import apply_distortion

    seed = rs.cfg.render.seed if seed is None else seed
    out = Passes({})
    for gi, group in enumerate(rs.groups):
        if progress:
            progress(group)
        if group in rs.projectors:
            dots = cast_dots(rs, rs.projectors[group])
            out.dots[group] = dots
            if not rs.laser_windows:
                img = rs.render_group(group, spp=spp, seed=_pass_seed(seed, gi), quality=quality)
            else:
                img = render_laser_windows(rs, group, dots, spp, seed, gi, quality)
        else:
            img = rs.render_group(group, spp=spp, seed=_pass_seed(seed, gi), quality=quality)
        if rs.cfg.render.distortion is not None:
            img = apply_distortion(img, rs.cfg)
        out.images[group] = img
    return out
