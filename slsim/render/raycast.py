"""Exact dot positions by ray casting in the rendered scene itself.

Each beam's axis is traced with Mitsuba's ``ray_intersect`` into the same
geometry the passes are rendered from; the hit is projected through the
camera model (pinhole plus the scene's optional distortion), and a second
ray from the camera tells whether the dot is seen or hidden.
"""

from __future__ import annotations

import numpy as np

from slsim.config.models import Projector
from slsim.products.truth import DotTruth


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
    from slsim.render.builder import beam_state

    rs = render_scene
    st = beam_state(projector, rs.pose)
    hit, t = _intersect(rs.scene, st.origins_m, st.directions)
    # Refine in double precision: one step along the float32 hit distance is
    # already exact to ~1e-7 m; the hit point is taken in float64.
    points = st.origins_m + t[:, None] * st.directions
    camera = rs.camera
    pinhole = camera.project((points - rs.pose.camera_position_m) @ rs.pose.camera_to_rover)
    uv = camera.distort(pinhole)
    cam = rs.pose.camera_position_m
    to_pt = points - cam
    dist = np.linalg.norm(to_pt, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        dirs = to_pt / dist[:, None]
    seen_ok, seen_t = _intersect(rs.scene, np.repeat(cam[None], len(points), 0), np.nan_to_num(dirs))
    unoccluded = seen_ok & (np.abs(seen_t - dist) < 1e-4 * np.maximum(dist, 1.0) + 2e-5)
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < camera.width_px) & (uv[:, 1] >= 0) & (uv[:, 1] < camera.height_px)
    in_front = (to_pt @ rs.pose.camera_to_rover[:, 2]) > 0
    visible = hit & inside & unoccluded & in_front
    return DotTruth(points, hit, t, uv, pinhole, visible)


def cast_all_dots(render_scene) -> dict[str, DotTruth]:
    """:func:`cast_dots` for every projector of the scene, by pass name."""
    return {name: cast_dots(render_scene, proj) for name, proj in render_scene.projectors.items()}
