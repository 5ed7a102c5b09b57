"""The hazard labels of a frame, from the scene's geometry alone.

**The paper's label** (what Fig. 13 is scored on). Seed 000 hand-labelled
the obstacles seen in its images: a frame is an *obstacle frame* when at
least one of its beams lands on an obstacle -- a rock whose top stands at
least ``hazard.min_obstacle_height_m`` above the ground under its centre,
or a hole or crater at least that deep. The beam's own landing point may
be low on the rock's flank; what counts is the obstacle it hits
(:func:`dots_on_obstacles`); ``obstacle_contact_m`` records how high
on it the highest of them lands, so a label that asks the dots to climb
the rock (:mod:`slsim.scoring.labelling`) can be drawn from the record.
A frame is a *transition* when moving the
rover :data:`TRANSITION_M` ahead or back along its heading would change
that label: the dot line lies within that distance of an obstacle's edge,
where a hand label and a detector can both go either way.

**The swath label** (a second field, ``hazard.swath``). The *swath* of a frame is the patch of the wheels' plane its dots cover:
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
#: Along-track shift of the rover that decides a transition frame [m]: a
#: quarter of the 20 cm between seed 000's frames (10 cm/s at 0.5 Hz).
TRANSITION_M = 0.05


@dataclass(frozen=True)
class PaperLabel:
    """The paper's label of a frame (module doc)."""

    hazard: bool
    #: The obstacle the beams land on (the tallest or deepest), None when clear.
    obstacle: str | None
    #: Its class: a rock class, ``hole`` or ``crater``.
    obstacle_class: str | None
    #: Its height above the ground (a rock) or depth below it (a pit) [m].
    obstacle_height_m: float | None
    #: Beams landing on an obstacle.
    beams_on_obstacles: int
    #: The farthest any of those beams lands from the wheels' plane: above
    #: it on a rock, below it in a pit [m]; None when clear, or when no
    #: plane was given.
    obstacle_contact_m: float | None = None

    def to_record(self, transition: bool, swath: dict) -> dict:
        return {"hazard": self.hazard, "obstacle": self.obstacle, "obstacle_class": self.obstacle_class,
                "obstacle_height_m": self.obstacle_height_m, "beams_on_obstacles": self.beams_on_obstacles,
                "obstacle_contact_m": self.obstacle_contact_m, "transition": transition, "swath": swath}


def dots_on_obstacles(hits_m: np.ndarray, surfaces: np.ndarray, world, threshold_m: float,
                      plane: tuple[np.ndarray, np.ndarray] | None = None) -> PaperLabel:
    """The paper's label from the beams' hit points (world frame, (N, 3);
    NaN rows: no hit) and the bodies they hit, in ``world``
    (:class:`slsim.world.WorldModel`): rocks by their standing height, pits
    by their depth, against ``threshold_m``. ``plane``: (a point, the unit
    up) of the wheels' plane, for ``obstacle_contact_m``."""
    hits_m = np.asarray(hits_m, float)
    ok = np.flatnonzero(np.all(np.isfinite(hits_m), axis=1))
    info = world.objects()
    pits = {p.name: p for p in world.pits}
    found: dict[str, tuple[str, float]] = {}
    beams, contacts = 0, []
    if ok.size:
        objects, classes = world.classify(hits_m[ok], np.asarray(surfaces)[ok])
        for i, obj, cls in zip(ok, objects, classes):
            o = info.get(obj)
            rock = o is not None and o.category == "rock"
            size = o.height_m if rock else pits[obj].depth_m if obj in pits else None
            if size is not None and size >= threshold_m:
                beams += 1
                found[obj] = (cls, size)
                if plane is not None:
                    above = float(np.dot(hits_m[i] - np.asarray(plane[0], float), np.asarray(plane[1], float)))
                    contacts.append(above if rock else -above)
    if not found:
        return PaperLabel(False, None, None, None, 0)
    name = max(found, key=lambda k: found[k][1])
    return PaperLabel(True, name, found[name][0], float(found[name][1]), beams, max(contacts) if contacts else None)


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
        """The swath label's record (``hazard.swath`` of a frame record)."""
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
