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


def _intersect(render_scene, origins: np.ndarray, directions: np.ndarray):
    """First hits of rays: (valid, distance, name of the object hit or "")."""
    import drjit as dr
    import mitsuba as mi

    scene = render_scene.scene
    if not dr.is_jit_v(mi.Float):  # scalar variants trace one ray at a time
        hits = [scene.ray_intersect(mi.Ray3f(mi.Point3f(*map(float, o)), mi.Vector3f(*map(float, d))))
                for o, d in zip(origins, directions)]
        valid = np.array([bool(h.is_valid()) for h in hits])
        ids = np.array([h.shape.id() if ok else "" for h, ok in zip(hits, valid)], dtype=object)
        prims = np.array([int(h.prim_index) if ok else 0 for h, ok in zip(hits, valid)])
        t = np.where(valid, [float(h.t) for h in hits], np.nan)
    else:
        ray = mi.Ray3f(mi.Point3f(*[mi.Float(origins[:, i].astype(np.float32)) for i in range(3)]),
                       mi.Vector3f(*[mi.Float(directions[:, i].astype(np.float32)) for i in range(3)]))
        si = scene.ray_intersect(ray)
        valid = np.array(si.is_valid(), dtype=bool)
        t = np.where(valid, np.array(si.t, dtype=np.float64), np.nan)
        prims = np.array(si.prim_index, dtype=np.int64)
        ids = np.full(len(origins), "", dtype=object)
        for shape in scene.shapes():
            ids[np.array(si.shape == mi.ShapePtr(shape), dtype=bool) & valid] = shape.id()
    return valid, t, render_scene.surface_names(ids, prims)


def visibility_class(hit: np.ndarray, in_image: np.ndarray, unoccluded: np.ndarray) -> np.ndarray:
    """Each beam's class (see :data:`slsim.products.truth.VISIBILITY`):
    ``no_hit`` -- the beam meets nothing; ``off_image`` -- it lands outside
    the image or behind the camera; ``hidden`` -- in the image but occluded
    from the camera; ``seen`` -- the camera sees the dot."""
    out = np.full(len(hit), "seen", dtype=object)
    out[hit & in_image & ~unoccluded] = "hidden"
    out[hit & ~in_image] = "off_image"
    out[~hit] = "no_hit"
    return out


def cast_dots(render_scene, projector: Projector, ground_plane: tuple[np.ndarray, np.ndarray] | None = None
              ) -> DotTruth:
    """Truth of every beam of ``projector`` at the scene's current pose.

    ``ground_plane`` (point, unit normal) is the local flat ground that
    heights and the expected (flat-ground) positions refer to: the rover's
    wheel plane on a traverse; by default the scene's terrain plane.
    """
    from slsim.render.builder import beam_state
    from slsim.rig import intersect_plane
    from slsim.config.adapters import terrain_plane

    rs = render_scene
    p0, normal = terrain_plane(rs.cfg) if ground_plane is None else ground_plane
    st = beam_state(projector, rs.pose)
    hit, t, surface = _intersect(rs, st.origins_m, st.directions)
    # Refine in double precision: one step along the float32 hit distance is
    # already exact to ~1e-7 m; the hit point is taken in float64.
    points = st.origins_m + t[:, None] * st.directions
    camera = rs.camera
    pinhole = camera.project(rs.pose.to_camera(points))
    uv = camera.distort(pinhole)
    flat = intersect_plane(st.origins_m[0], st.directions, p0, normal)
    expected = camera.distort(camera.project(rs.pose.to_camera(flat)))
    cam = rs.pose.camera_position_m
    to_pt = points - cam
    dist = np.linalg.norm(to_pt, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        dirs = to_pt / dist[:, None]
    seen_ok, seen_t, _ = _intersect(rs, np.repeat(cam[None], len(points), 0), np.nan_to_num(dirs))
    unoccluded = seen_ok & (np.abs(seen_t - dist) < 1e-4 * np.maximum(dist, 1.0) + 2e-5)
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < camera.width_px) & (uv[:, 1] >= 0) & (uv[:, 1] < camera.height_px)
    in_front = (to_pt @ rs.pose.camera_to_rover[:, 2]) > 0
    visibility = visibility_class(hit, inside & in_front, unoccluded)
    return DotTruth(points, hit, t, uv, pinhole, visibility == "seen", expected_uv=expected, visibility=visibility,
                    camera_range_m=np.where(hit, dist, np.nan), height_m=(points - p0) @ normal, surface=surface)


def cast_beams(render_scene, pose) -> tuple[np.ndarray, np.ndarray]:
    """Where every beam of every projector lands with the rig at ``pose``
    (the scene's own pose is not changed): (hit points (N, 3), NaN where a
    beam meets nothing; names of the bodies hit, "" for none)."""
    from slsim.render.builder import beam_state

    points, names = [], []
    for proj in render_scene.projectors.values():
        st = beam_state(proj, pose)
        hit, t, surface = _intersect(render_scene, st.origins_m, st.directions)
        p = st.origins_m + t[:, None] * st.directions
        points.append(np.where(hit[:, None], p, np.nan))
        names.append(np.where(hit, surface, ""))
    return np.vstack(points), np.concatenate(names)


def cast_all_dots(render_scene, ground_plane: tuple[np.ndarray, np.ndarray] | None = None) -> dict[str, DotTruth]:
    """:func:`cast_dots` for every projector of the scene, by pass name."""
    return {name: cast_dots(render_scene, proj, ground_plane) for name, proj in render_scene.projectors.items()}


def cast_down(render_scene, points_m: np.ndarray, up: np.ndarray, above_m: float = 2.0
              ) -> tuple[np.ndarray, np.ndarray]:
    """Heights of the scene's surface at ``points_m`` (N, 3) of a plane of
    normal ``up``: rays start ``above_m`` above each point and go down
    ``-up``; returns (height above the plane [m], NaN where nothing is hit;
    name of the body hit, "" for none)."""
    up = np.asarray(up, float) / np.linalg.norm(up)
    origins = np.asarray(points_m, float) + above_m * up
    hit, t, surface = _intersect(render_scene, origins, np.repeat(-up[None], len(origins), 0))
    return np.where(hit, above_m - t, np.nan), surface


def cast_pixels(render_scene, rows=None, cols=None) -> tuple[np.ndarray, np.ndarray]:
    """Per-pixel truth at the scene's current pose, by one ray through each
    pixel centre of the (distorted) image: (depth [m], (H, W) float32 --
    the camera-frame z of the first surface seen, NaN where the ray meets
    nothing; names of the objects seen, (H, W), "" for none). ``rows`` and
    ``cols`` (integer index arrays, broadcast together) cast only those
    pixels and return arrays of their shape."""
    rs = render_scene
    camera = rs.camera
    u, v = camera.pixel_centres()
    shape = (camera.height_px, camera.width_px)
    if rows is not None or cols is not None:
        r, c = np.broadcast_arrays(np.asarray(rows if rows is not None else np.arange(shape[0])[:, None]),
                                   np.asarray(cols if cols is not None else np.arange(shape[1])[None, :]))
        u, v, shape = u[r, c], v[r, c], r.shape
    pinhole = camera.undistort(np.stack([u, v], axis=-1).reshape(-1, 2))
    x, y = camera.normalised(pinhole[:, 0], pinhole[:, 1])
    along = np.column_stack([x, y, np.ones_like(x)])
    norm = np.linalg.norm(along, axis=1)
    directions = (along / norm[:, None]) @ rs.pose.camera_to_rover.T
    origins = np.broadcast_to(rs.pose.camera_position_m, directions.shape)
    hit, t, names = _intersect(rs, np.ascontiguousarray(origins), directions)
    depth = np.where(hit, t / norm, np.nan).astype(np.float32)
    return depth.reshape(shape), names.reshape(shape)


def window_surface_points(render_scene, windows: list[tuple[int, int]], shape: tuple[int, int], k: int) -> np.ndarray:
    """Where the rays through the centres of each window's fine render
    pixels meet the scene: ``windows`` holds each one's first column and
    first render row (pinhole grid), ``shape`` = (rows, columns) of fine
    pixels, ``k`` per render pixel. (windows, rows, columns, 3) rover-frame
    points, NaN where a ray meets nothing; one Mitsuba call for them all."""
    rs = render_scene
    rows, cols = shape
    us, vs = [], []
    for x0, render_y0 in windows:
        uu, vv = np.meshgrid(x0 + (np.arange(cols) + 0.5) / k,
                             rs.grid.output_row(render_y0 + (np.arange(rows) + 0.5) / k))
        us.append(uu.ravel())
        vs.append(vv.ravel())
    x, y = rs.camera.normalised(np.concatenate(us), np.concatenate(vs))
    along = np.column_stack([x, y, np.ones_like(x)])
    directions = (along / np.linalg.norm(along, axis=1)[:, None]) @ rs.pose.camera_to_rover.T
    origins = np.ascontiguousarray(np.broadcast_to(rs.pose.camera_position_m, directions.shape))
    hit, t, _ = _intersect(rs, origins, np.ascontiguousarray(directions))
    points = np.where(hit[:, None], origins + t[:, None] * directions, np.nan)
    return points.reshape(len(windows), rows, cols, 3)
