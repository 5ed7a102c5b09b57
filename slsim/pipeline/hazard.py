"""The hazard label of a frame, from the scene's geometry alone.

The *swath* of a frame is the patch of the wheels' plane its dots cover:
across the rover, from the outermost dots' flat-ground positions plus half
the spacing of neighbouring dots; along it, the distance driven in one frame
interval (at least :data:`HAZARD_MIN_DEPTH_M`), centred on the dots. The
scene is sampled over the swath by vertical ray casts on a
:data:`HAZARD_GRID_M` grid; the frame is a hazard when a sample stands at
least ``hazard.min_obstacle_height_m`` above the plane or lies that far
below it ([SEED000] Sec III: dh is the smallest obstacle to detect).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slsim.pipeline.traverse import RoverPose, posed_rig

#: Sampling step of the swath [m].
HAZARD_GRID_M = 0.01
#: Along-track depth of the swath when the rover does not move [m].
HAZARD_MIN_DEPTH_M = 0.05


@dataclass(frozen=True)
class HazardLabel:
    hazard: bool
    max_height_m: float
    min_height_m: float
    #: The object at the sample of largest |height| beyond the threshold: a
    #: rock, a pit (hole or crater), or ``terrain``; None when the frame is clear.
    obstacle: str | None
    #: Its class: a rock class, ``hole``, ``crater``, ``depression`` (terrain
    #: below the plane outside any pit) or ``terrain`` (terrain above it).
    obstacle_class: str | None

    def to_record(self, transition: bool) -> dict:
        return {"hazard": self.hazard, "max_height_m": self.max_height_m, "min_height_m": self.min_height_m,
                "obstacle": self.obstacle, "obstacle_class": self.obstacle_class, "transition": transition}


def frame_swath(scene, body_pose, rover: RoverPose, depth_m: float) -> np.ndarray:
    """The swath grid (:func:`swath_points`) of the rig ``body_pose`` (body
    frame) on a rover at ``rover``: from where its beams meet the wheels'
    plane."""
    from slsim.render.builder import beam_state
    from slsim.rig import intersect_plane

    pose, up = posed_rig(body_pose, rover), rover.rotation()[:, 2]
    flat = np.vstack([intersect_plane(st.origins_m[0], st.directions, rover.position_m, up)
                      for st in (beam_state(p, pose) for p in scene.projectors)])
    return swath_points(flat, rover, depth_m)


def swath_points(flat_hits_m: np.ndarray, rover: RoverPose, depth_m: float,
                 grid_m: float = HAZARD_GRID_M) -> np.ndarray:
    """World points of the swath grid (see module doc) on the wheels' plane,
    from the dots' flat-ground hit points (world frame, (N, 3))."""
    rot = rover.rotation()
    local = (np.asarray(flat_hits_m, float) - rover.position_m) @ rot  # body frame
    local = local[np.all(np.isfinite(local), axis=1)]
    across = np.sort(local[:, 0])
    half_gap = float(np.median(np.diff(across))) / 2 if len(across) > 1 else grid_m
    x = np.arange(across[0] - half_gap, across[-1] + half_gap + grid_m / 2, grid_m)
    centre = float(local[:, 1].mean())
    depth = max(depth_m, HAZARD_MIN_DEPTH_M)
    y = np.arange(centre - depth / 2, centre + depth / 2 + grid_m / 2, grid_m)
    X, Y = np.meshgrid(x, y)
    body = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])
    return rover.position_m + body @ rot.T


def hazard_label(heights_m: np.ndarray, surfaces: np.ndarray, points_m: np.ndarray, threshold_m: float,
                 classify) -> HazardLabel:
    """Label from the sampled heights (NaN: nothing there), the objects hit
    and the sample points; ``classify(points, names)`` -> (objects, classes)
    names what stands there (:meth:`slsim.world.WorldModel.classify` with
    ``reach``: terrain a pit shapes is that pit's)."""
    h = np.asarray(heights_m, float)
    ok = np.isfinite(h)
    if not ok.any():
        return HazardLabel(False, float("nan"), float("nan"), None, None)
    hmax, hmin = float(np.max(h[ok])), float(np.min(h[ok]))
    if max(hmax, -hmin) < threshold_m:
        return HazardLabel(False, hmax, hmin, None, None)
    k = int(np.nanargmax(np.abs(np.where(ok, h, 0.0))))
    (obj,), (cls,) = classify(np.asarray(points_m, float)[k:k + 1], np.asarray(surfaces)[k:k + 1])
    if cls in ("terrain", "gravel", "backstop"):
        cls = "depression" if h[k] < 0 else "terrain"
    return HazardLabel(True, hmax, hmin, obj, cls)
