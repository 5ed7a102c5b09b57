"""Night regions: the part of a segment's world its beams can light.

A frame lit only by the rig's own beams (no Sun, no sky, no LEDs, direct
light only) depends on the world only along the rays that reach a lit
point: see :class:`slsim.world.LitRegion`, which also says why the terrain
under these polygons gives the very frames the whole region gives. Per
frame of a segment (and the frames either side of it, whose labels mark
transitions), at the start and the end of its exposure, the polygon is the
plan-view convex hull of

* the camera and every projector;
* every beam out to where it lies :data:`FLOOR_DEPTH_M` below the terrain
  plane (its lit core widened by :data:`BEAM_RADII` 1/e^2 radii there:
  beyond that the Gaussian irradiance exp(-2 r^2 / w^2) is below the
  smallest float32 number the renderer holds, so exactly zero);
* the hazard swath, which the labels sample;

grown all round by :data:`MARGIN_M` plus the widest beam core. A night segment's world then holds a
few tiles in ten of the whole region, and swaps in that much faster.
"""

from __future__ import annotations

import math

import numpy as np

from slsim.config.models import Scene
from slsim.pipeline.hazard import frame_swath
from slsim.pipeline.traverse import RoverPose, posed_rig
from slsim.world import LitRegion

#: How deep under the terrain plane the beams are followed [m]: deeper
#: ground anywhere under the polygons (a deep hole) makes the builder
#: fall back to the whole region.
FLOOR_DEPTH_M = 0.5
#: Beam radii (1/e^2) kept either side of a beam's axis: exp(-2 * 10^2)
#: underflows float32.
BEAM_RADII = 10.0
#: Extra width all round each polygon [m].
MARGIN_M = 0.01
#: Directions used to grow a hull by a margin (the polygon through them
#: is drawn around the circle of the margin, never inside it).
_GROW_DIRECTIONS = 16


def beams_only(scene: Scene, truth_images: bool) -> bool:
    """Whether a set's frames are lit by the rig's beams alone, on a
    terrain, and need no per-pixel truth (which sees the whole view)."""
    return (scene.environment.sun is None and scene.leds is None and scene.render.quality == "fast"
            and scene.world.terrain_mesh is not None and scene.world.target is None and not truth_images)


def lit_region(scene: Scene, body_pose, frames: list[tuple[RoverPose, float]],
               blur_s: float | None) -> LitRegion | None:
    """The :class:`~slsim.world.LitRegion` of ``frames`` -- (the rover, its
    velocity along its heading [m/s], negative reversing) of each;
    exposures of ``blur_s`` while driving, or still -- or None if a beam
    never goes :data:`FLOOR_DEPTH_M` under the terrain plane."""
    tr = scene.traverse
    polygons = []
    for rover, velocity in frames:
        step_m = abs(velocity) / tr.frame_rate_hz
        drive_m = velocity * blur_s if blur_s else 0.0
        points = frame_polygon(scene, body_pose, rover, drive_m, step_m)
        if points is None:
            return None
        polygons.append(points)
    return LitRegion(tuple(polygons), FLOOR_DEPTH_M)


def frame_polygon(scene: Scene, body_pose, rover: RoverPose, drive_m: float, step_m: float) -> np.ndarray | None:
    """One frame's polygon (module doc), or None where a beam does not
    reach the floor."""
    from slsim.render.builder import beam_state
    from slsim.render.motion import translated_pose
    from slsim.rig import intersect_plane
    from slsim.config.adapters import terrain_plane

    pose = posed_rig(body_pose, rover)
    poses = [pose] + ([translated_pose(pose, drive_m, rover.heading_deg, rover.pitch_deg)] if drive_m else [])
    point, normal = terrain_plane(scene)
    floor = point - np.array([0.0, 0.0, FLOOR_DEPTH_M])
    points, margin = [frame_swath(scene, body_pose, rover, step_m)[:, :2]], MARGIN_M
    for p in poses:
        points += [p.camera_position_m[None, :2], p.projector_position_m[None, :2]]
        for proj in scene.projectors:
            st = beam_state(proj, p)
            far = intersect_plane(st.origins_m[0], st.directions, floor, normal)
            if not np.all(np.isfinite(far)):
                return None
            reach = np.linalg.norm(far - st.origins_m, axis=1).max()
            theta = proj.divergence_mrad * 1e-3
            w = math.hypot(max(proj.waist_radius_x_mm, proj.waist_radius_y_mm) * 1e-3, theta * reach)
            points.append(far[:, :2])
            margin = max(margin, BEAM_RADII * w + MARGIN_M)
    # One margin all round, the widest any part needs.
    return _hull(_grown(_hull(np.vstack(points)), margin))


def _grown(points, margin_m: float) -> np.ndarray:
    """``points`` with copies pushed out by ``margin_m`` in every direction:
    their hull holds every point within ``margin_m`` of the points' hull."""
    a = np.arange(_GROW_DIRECTIONS) * 2 * math.pi / _GROW_DIRECTIONS
    ring = np.column_stack([np.cos(a), np.sin(a)]) * margin_m / math.cos(math.pi / _GROW_DIRECTIONS)
    points = np.asarray(points, float).reshape(-1, 2)
    return (points[:, None, :] + ring[None]).reshape(-1, 2)


def _hull(points: np.ndarray) -> np.ndarray:
    from scipy.spatial import ConvexHull

    return points[ConvexHull(points).vertices]
