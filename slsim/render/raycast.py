"""Exact dot positions by ray casting in the rendered scene itself.

Each beam's axis is traced with Mitsuba's ``ray_intersect`` into the same
geometry the passes are rendered from; the hit is projected through the
camera model (pinhole plus the scene's optional distortion), and a second
ray from the camera tells whether the dot is seen or hidden.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slsim.config.models import Projector
from slsim.render.distortion import distort_pixels
from slsim.rig import project_to_pixels


@dataclass(frozen=True)
class DotTruth:
    """Ray-cast truth of one projector's beams at the current pose."""

    hit_m: np.ndarray        # (N, 3) rover-frame hit points (NaN if no hit)
    hit: np.ndarray          # (N,) bool: the beam meets the scene
    range_m: np.ndarray      # (N,) projector-to-hit distance
    pixel_uv: np.ndarray     # (N, 2) image position, pixel units (centres at +0.5), distorted
    pinhole_uv: np.ndarray   # (N, 2) the same before lens distortion (where passes are rendered)
    visible: np.ndarray      # (N,) bool: hit, in the image and not occluded from the camera


def _intersect(scene, origins: np.ndarray, directions: np.ndarray):
    import drjit as dr
    import mitsuba as mi

    if not dr.is_jit_v(mi.Float):  # scalar variants trace one ray at a time
        hits = [scene.ray_intersect(mi.Ray3f(mi.Point3f(*map(float, o)), mi.Vector3f(*map(float, d))))
                for o, d in zip(origins, directions)]
        valid = np.array([bool(h.is_valid()) for h in hits])
        return valid, np.where(valid, [float(h.t) for h in hits], np.nan)
    ray = mi.Ray3f(mi.Point3f(*[mi.Float(origins[:, i].astype(np.float32)) for i in range(3)]),
                   mi.Vector3f(*[mi.Float(directions[:, i].astype(np.float32)) for i in range(3)]))
    si = scene.ray_intersect(ray)
    t = np.array(si.t, dtype=np.float64)
    valid = np.array(si.is_valid(), dtype=bool)
    return valid, np.where(valid, t, np.nan)


def cast_dots(render_scene, projector: Projector) -> DotTruth:
    from slsim.render.scene import beam_state

    rs = render_scene
    st = beam_state(projector, rs.pose, rs.cfg.world.seed)
    hit, t = _intersect(rs.scene, st.origins_m, st.directions)
    # Refine in double precision: one step along the float32 hit distance is
    # already exact to ~1e-7 m; the hit point is taken in float64.
    points = st.origins_m + t[:, None] * st.directions
    sensor, lens = rs.cfg.camera.sensor, rs.cfg.camera.lens
    uv = project_to_pixels(points, rs.pose, lens.focal_length_mm * 1e-3, sensor.pixel_pitch_x_um * 1e-6,
                           sensor.pixel_pitch_y_um * 1e-6, sensor.width_px, sensor.height_px)
    pinhole = uv
    if rs.cfg.render.distortion is not None:
        uv = distort_pixels(uv, rs.cfg)
    cam = rs.pose.camera_position_m
    to_pt = points - cam
    dist = np.linalg.norm(to_pt, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        dirs = to_pt / dist[:, None]
    seen_ok, seen_t = _intersect(rs.scene, np.repeat(cam[None], len(points), 0), np.nan_to_num(dirs))
    unoccluded = seen_ok & (np.abs(seen_t - dist) < 1e-4 * np.maximum(dist, 1.0) + 2e-5)
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < sensor.width_px) & (uv[:, 1] >= 0) & (uv[:, 1] < sensor.height_px)
    in_front = (to_pt @ rs.pose.camera_to_rover[:, 2]) > 0
    visible = hit & inside & unoccluded & in_front
    return DotTruth(points, hit, t, uv, pinhole, visible)


def cast_all_dots(render_scene) -> dict[str, DotTruth]:
    """:func:`cast_dots` for every projector of the scene, by pass name."""
    return {name: cast_dots(render_scene, proj) for name, proj in render_scene.projectors.items()}
