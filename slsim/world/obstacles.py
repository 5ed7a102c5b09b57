"""Hazards on the rover's path, placed so that a share of frames sees one.

[SEED000] Sec VI drove the rover over a course where 30-40 % of the frames
saw an obstacle. slsim places them on the world's plane, keyed by space
(so a frame's world depends on nothing but where it is): the plane is cut
into square cells of side C; cell (p, q) draws, from its own random stream,
one candidate at a uniform position, and keeps it when it lies within
w / 2 of the line the dots sweep (w = ``hazard.swath_width_m``): the
traverse's path moved to its right by the central dot's offset, the
projector's baseline (:func:`dots_offset_m`; distance from
:func:`~slsim.world.path.distance_to_path_m`, exact on a straight path),
and at least ``clearance_m`` from the start. Kept obstacles thus line the path with
w / C^2 per metre of it.

A frame sees an obstacle (the paper's label, :mod:`slsim.pipeline.hazard`)
while its beams land on it: over a run L of dot-line positions along the
track -- a rock's extent l plus h tan(theta), the beams' lead over its top
(theta the rig's pitch from the vertical), or a pit's whole diameter. With
obstacles spread as a Poisson process along the line, the share of frames
that see one is 1 - exp(-w L / C^2), so

    C = sqrt(w L / -ln(1 - share)),

with L the mean run of the configured kinds at the mean height
(:data:`EXTENT_PER_HEIGHT`, :data:`PIT_WINDOW_PER_DEPTH`). Measured on the
bumper's rocks over 400 m of labels, 35 % asked gives 36.6 %. Stratified
cells space the obstacles more evenly than a Poisson process, so short
runs see fewer gaps without any.

Kinds: the four rock classes of [SEED000] Fig. 10, scaled so they stand
``height`` out of the ground after 20 % burial; ``hole``: a steep pit of
that depth, 2-4 times as wide; ``crater``: a fresh bowl with a raised rim
whose floor lies ``height`` below the surrounding ground (d/D = 0.2 and
rim height 0.04 D for fresh small craters, [PIKE1977]).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from slsim.config.models import Scene
from slsim.world.field import Pit, keyed_rng

#: Random stream of the obstacle cells.
STREAM_OBSTACLES = 15
#: Burial of obstacle rocks (fraction of their height below the ground).
ROCK_BURIAL = 0.2
#: Fresh-crater shape [PIKE1977]: depth / diameter and rim height / diameter.
CRATER_DEPTH_TO_DIAMETER, CRATER_RIM_TO_DIAMETER = 0.2, 0.04
#: Hole diameter / depth, drawn uniformly in this range.
HOLE_WIDTH_PER_DEPTH = (2.0, 4.0)
#: Mean horizontal extent / height of each kind, used only to size the cells.
#: Rocks: measured on 64 generator samples of each class (extent averaged
#: over x and y, height after 20 % burial). Holes: the mean of
#: HOLE_WIDTH_PER_DEPTH. Craters: the half of the diameter deeper than the
#: floor's half depth, 0.5 / (0.2 - 0.04).
EXTENT_PER_HEIGHT = {"large_angular": 1.95, "ejecta_block": 1.98, "small_angular": 1.85, "aggregate": 2.36,
                     "hole": 3.0, "crater": 3.1}
#: Along-track run of dot-line positions whose beams land in a pit, per
#: unit depth: its whole diameter (a hole's mean width per depth; a
#: crater's rim-to-rim diameter, 1 / (0.2 - 0.04)).
PIT_WINDOW_PER_DEPTH = {"hole": 3.0, "crater": 1.0 / (0.2 - 0.04)}
ROCK_KINDS = ("large_angular", "ejecta_block", "small_angular", "aggregate")


@dataclass(frozen=True)
class Obstacle:
    """One placed obstacle (world frame). ``size_m`` is a rock's horizontal
    extent at unit scale (see :meth:`rock_scale`) or a pit's diameter."""

    name: str
    kind: str
    x_m: float
    y_m: float
    height_m: float
    size_m: float
    yaw_deg: float
    albedo: float
    #: The seed of the rock's shape (rocks only).
    shape_seed: tuple[int, ...] = ()

    @property
    def is_rock(self) -> bool:
        return self.kind in ROCK_KINDS

    def pit(self) -> Pit | None:
        if self.kind == "hole":
            return Pit(self.name, "hole", self.x_m, self.y_m, self.size_m, self.height_m)
        if self.kind == "crater":
            return Pit(self.name, "crater", self.x_m, self.y_m, self.size_m, self.height_m,
                       CRATER_RIM_TO_DIAMETER * self.size_m)
        return None

    @property
    def reach_m(self) -> float:
        """How far from its centre it can touch the ground or the view."""
        p = self.pit()
        return p.reach_m if p is not None else self.size_m


def cell_size_m(scene: Scene) -> float:
    """Side C of the obstacle cells (module doc)."""
    cfg = scene.world.obstacles
    w = scene.hazard.swath_width_m
    mean_h = 0.5 * sum(cfg.height_range_m)
    lead = math.tan(math.radians(scene.rig.pitch_deg))
    window = mean_h * float(np.mean([EXTENT_PER_HEIGHT[k] + lead if k in ROCK_KINDS else PIT_WINDOW_PER_DEPTH[k]
                                     for k in cfg.kinds]))
    return math.sqrt(w * window / -math.log(1.0 - cfg.share))


def dots_offset_m(scene: Scene) -> float:
    """Rover-frame x (to the right) of the central beam's flat-ground hit:
    the projector's offset from the rover's reference point plus the
    beam's own run across (a yawed rig) [m]."""
    from slsim.rig import rig_pose
    from slsim.config.adapters import rig_mount

    pose = rig_pose(rig_mount(scene.rig))
    axis = pose.camera_to_rover[:, 2]  # the central beam runs along the optical axis
    t = -pose.projector_position_m[2] / axis[2]
    return float(pose.projector_position_m[0] + t * axis[0])


class ObstacleField:
    """The scene's obstacles (module doc), cell by cell, cached."""

    def __init__(self, scene: Scene):
        self.scene, self.cfg = scene, scene.world.obstacles
        self.cell_m = cell_size_m(scene)
        self._cells: dict[tuple[int, int], Obstacle | None] = {}
        h_max = self.cfg.height_range_m[1]
        widest = max(HOLE_WIDTH_PER_DEPTH[1] * h_max * 0.5,
                     1.5 * h_max / (CRATER_DEPTH_TO_DIAMETER - CRATER_RIM_TO_DIAMETER),
                     h_max / (1 - ROCK_BURIAL) * 1.5)
        #: The farthest any obstacle reaches from its cell [m].
        self.max_reach_m = widest
        #: How far right of the path the central dot lands on flat ground [m].
        self.dots_offset_m = dots_offset_m(scene)

    def in_cell(self, p: int, q: int) -> Obstacle | None:
        key = (p, q)
        if key not in self._cells:
            self._cells[key] = self._draw(p, q)
        return self._cells[key]

    def _draw(self, p: int, q: int) -> Obstacle | None:
        from slsim.world.path import distance_to_path_m, path_right

        cfg, c = self.cfg, self.cell_m
        rng = keyed_rng(self.scene.world.seed, STREAM_OBSTACLES, p, q)
        x, y = (p + rng.random()) * c, (q + rng.random()) * c
        kind = cfg.kinds[int(rng.integers(len(cfg.kinds)))]
        height = float(rng.uniform(*cfg.height_range_m))
        yaw = float(rng.uniform(0.0, 360.0))
        albedo = float(rng.uniform(*cfg.albedo_range))
        widen = float(rng.uniform(*HOLE_WIDTH_PER_DEPTH))
        # Distance to the line the dots sweep: the path moved across by the
        # central dot's offset (the projector sits a baseline to the side).
        xy = np.array([[x, y]])
        on_line = xy - self.dots_offset_m * path_right(self.scene.traverse, xy)
        lateral = float(distance_to_path_m(self.scene.traverse, on_line)[0])
        if lateral > self.scene.hazard.swath_width_m / 2 or math.hypot(x, y) < cfg.clearance_m:
            return None
        name = f"obstacle_{p}_{q}"
        if kind == "hole":
            return Obstacle(name, kind, x, y, height, widen * height, yaw, albedo)
        if kind == "crater":
            return Obstacle(name, kind, x, y, height,
                            height / (CRATER_DEPTH_TO_DIAMETER - CRATER_RIM_TO_DIAMETER), yaw, albedo)
        return Obstacle(name, kind, x, y, height, 1.0, yaw, albedo,
                        shape_seed=(self.scene.world.seed, STREAM_OBSTACLES, 1, *rng.integers(0, 2**31, 2)))

    def near(self, x0: float, x1: float, y0: float, y1: float) -> list[Obstacle]:
        """Obstacles that may reach the box, in cell order (q, then p)."""
        c, r = self.cell_m, self.max_reach_m
        ps = range(math.floor((x0 - r) / c), math.floor((x1 + r) / c) + 1)
        qs = range(math.floor((y0 - r) / c), math.floor((y1 + r) / c) + 1)
        out = []
        for q in qs:
            for p in ps:
                o = self.in_cell(p, q)
                if o is not None and (x0 - o.reach_m <= o.x_m <= x1 + o.reach_m
                                      and y0 - o.reach_m <= o.y_m <= y1 + o.reach_m):
                    out.append(o)
        return out

    def pits(self, x0: float, x1: float, y0: float, y1: float) -> list[Pit]:
        """The holes and craters reaching the box (what :class:`TerrainField` digs)."""
        return [o.pit() for o in self.near(x0, x1, y0, y1) if not o.is_rock]
