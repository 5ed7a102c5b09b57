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
    """Mitsuba's 32-bit seed for one render of a pass (frame: 0, refinement:
    1), hashed from the run's seed so that distinct seeds never alias."""
    return int(np.random.SeedSequence([seed, group_index, window_index]).generate_state(1, np.uint32)[0])


def window_centres(rs: RenderScene, dots: dict[str, DotTruth]) -> np.ndarray:
    """Pinhole pixel positions of every dot of every projector that meets
    the scene near or inside the image, (M, 2) (passes are rendered with a
    pinhole, then distorted)."""
    w = rs.window
    centres = [d.pinhole_uv[k] for d in dots.values() for k in np.flatnonzero(d.hit)
               if -w < d.pinhole_uv[k, 0] < rs.width + w and -w < d.pinhole_uv[k, 1] < rs.height + w]
    return np.array(centres).reshape(-1, 2)


def render_passes(rs: RenderScene, spp: int | None = None, seed: int | None = None,
                  quality: str | None = None, progress=None, distort: bool = True,
                  ground_plane: tuple[np.ndarray, np.ndarray] | None = None) -> Passes:
    """Every light group of ``rs`` at its current pose.

    Ambient groups (Sun, sky, LEDs) are rendered over the full frame and,
    refined, in the scene's fixed bands around the beams' epipolar rows
    (:mod:`slsim.render.bands`): where the dots land never changes how an
    ambient pixel is sampled. Laser groups are rendered in a window around
    each of their own ray-cast dots (their light is nowhere else), or over
    the full frame with ``render.laser_full_frame``. ``spp`` overrides
    every sample count of the scene's ``render`` section (a power of 4, for
    the low-discrepancy sampler). ``progress`` is an optional
    callable(name) called per pass. ``distort=False`` returns the pinhole
    passes (for image-space post-processing before the lens distortion).
    ``ground_plane`` (point, normal) is the local ground the dot truth's
    heights and expected positions refer to (default: the terrain plane).
    """
    seed = rs.cfg.render.seed if seed is None else seed
    out = Passes({}, cast_all_dots(rs, ground_plane))
    for gi, group in enumerate(rs.groups):
        if progress:
            progress(group)
        frame_seed, refine_seed = _pass_seed(seed, gi), _pass_seed(seed, gi, 1)
        if rs.sensor(group, "frame") is not None:
            img = rs.render_group(group, spp=spp, seed=frame_seed, quality=quality)
        else:
            img = np.zeros((rs.height, rs.width), np.float32)
        if group in rs.projectors:
            centres = window_centres(rs, {group: out.dots[group]}) if rs.dot_windows else np.zeros((0, 2))
            if len(centres):
                tiles = rs.render_windows(group, centres, spp=spp, seed=refine_seed, quality=quality)
                for centre, tile in zip(centres, tiles):
                    paste(img, tile, *rs.window_origin(centre))
        else:
            for x0, y0, tile in rs.render_bands(group, spp=spp, seed=refine_seed, quality=quality):
                paste(img, tile, x0, y0)
        out.images[group] = apply_distortion(img, rs.camera) if distort else img
    return out
