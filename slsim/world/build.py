"""Assemble a scene's world: terrain or target, rocks and holes."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import trimesh

from slsim.config.models import Scene, SpectrumRef
from slsim.rig import central_ground_point
from slsim.config.adapters import rig_mount
from slsim.world import targets
from slsim.world.field import Pit, TerrainField
from slsim.world.heightfield import grid_mesh
from slsim.world.obstacles import ROCK_BURIAL, Obstacle, ObstacleField
from slsim.world.rocks import make_rock

#: Half-size of the flat ground used when a scene has no terrain mesh, and
#: of the backstop plane under a terrain mesh [m].
FLAT_GROUND_HALF_SIZE_M = 50.0
#: The backstop lies this far below the terrain's lowest point [m]. It
#: catches the rare camera ray that slips between two triangles of a large
#: mesh, and shows flat ground beyond the terrain patch.
BACKSTOP_DEPTH_M = 0.05
#: On the flat-world route, obstacle rocks within this of the rover's
#: stations are built [m].
FLAT_VIEW_REACH_M = 6.0


@dataclass(frozen=True)
class Part:
    """One object inside a merged body: its faces start at ``first_face``."""

    name: str
    category: str
    rock_class: str | None
    first_face: int
    #: A rock's top above the ground under its centre [m] (None: not a rock).
    height_m: float | None = None


@dataclass
class Body:
    """A closed or open mesh with one material, in world coordinates."""

    name: str
    mesh: trimesh.Trimesh
    material: str
    albedo: SpectrumRef
    #: Optional per-vertex albedo factor (variegation), len == vertices.
    albedo_scale: np.ndarray | None = None
    #: What the body is, for truth labels: ``terrain``, ``backstop``,
    #: ``rock`` or ``target``; rocks also carry their seed 000 Fig. 10 class.
    category: str = "terrain"
    rock_class: str | None = None
    #: A rock's top above the ground under its centre [m] (None: not a rock).
    height_m: float | None = None
    #: Objects merged into this body (the rock field and obstacle rocks of a
    #: region share one mesh), by face range; None: the body is one object.
    parts: list[Part] | None = None


@dataclass(frozen=True)
class ObjectInfo:
    category: str
    rock_class: str | None = None
    #: A rock's top above the ground under its centre [m] (None: not a rock).
    height_m: float | None = None


@dataclass
class WorldModel:
    """The bodies of one region of the world and what labels need to know
    about them."""

    bodies: list[Body] = field(default_factory=list)
    #: z(x, y) [m] of the ground (None for PIXL targets).
    ground: Callable | None = None
    #: Negative obstacles reaching the region (scene holes, obstacle pits).
    pits: list[Pit] = field(default_factory=list)
    terrain: TerrainField | None = None

    def objects(self) -> dict[str, ObjectInfo]:
        """Every object a ray can hit, by name (merged parts included)."""
        out = {}
        for b in self.bodies:
            for part in (b.parts or []):
                out[part.name] = ObjectInfo(part.category, part.rock_class, part.height_m)
            if not b.parts:
                out[b.name] = ObjectInfo(b.category, b.rock_class, b.height_m)
        return out

    def classify(self, points_m: np.ndarray, names: np.ndarray, reach: bool = False
                 ) -> tuple[list[str], list[str | None]]:
        """(object, class) of surface points hit on the named objects: a
        rock's class; ``hole`` or ``crater`` (object: the pit) for terrain
        on a negative obstacle's floor (with ``reach``: anywhere it shapes
        the ground, a crater's rim apron included); ``gravel`` for terrain
        on a pebble; ``terrain``, ``backstop`` or ``target`` otherwise;
        (``""``, None) where nothing was hit."""
        info = self.objects()
        objects, classes = [], []
        for p, name in zip(np.asarray(points_m, float), names):
            name = str(name)
            o = info.get(name)
            if o is None:
                objects.append("")
                classes.append(None)
                continue
            if o.category == "rock":
                objects.append(name)
                classes.append(o.rock_class)
                continue
            pit = self.pit_at(p, reach) if o.category == "terrain" else None
            if pit is not None:
                objects.append(pit.name)
                classes.append(pit.kind)
            elif o.category == "terrain" and self.terrain is not None and bool(self.terrain.gravel_at(p[0], p[1])[0]):
                objects.append(name)
                classes.append("gravel")
            else:
                objects.append(name)
                classes.append(o.category)
        return objects, classes

    def pit_at(self, point_m, reach: bool = False) -> Pit | None:
        """The negative obstacle whose floor holds the point (within a
        hole's diameter, a crater's rim-to-rim diameter), or with ``reach``
        whose reach does (:attr:`Pit.reach_m`), if any."""
        for pit in self.pits:
            radius = pit.reach_m if reach else pit.diameter_m / 2
            if math.hypot(point_m[0] - pit.x_m, point_m[1] - pit.y_m) < radius:
                return pit
        return None


def _rng(scene: Scene, stream: int) -> np.random.Generator:
    """Independent, reproducible streams per generator."""
    return np.random.default_rng([scene.world.seed, stream])


def _plane_height(scene: Scene):
    p0, n = central_ground_point(rig_mount(scene.rig)), scene.terrain.normal
    return lambda x, y: p0[2] - (n[0] * (x - p0[0]) + n[1] * (y - p0[1])) / n[2]


#: Where the rover stands when a world is built for a single pose: the
#: origin of the world frame, heading 0 (x, y [m], heading [deg]).
ORIGIN_STATION = (0.0, 0.0, 0.0)


def carried_rectangle(scene: Scene, station: tuple[float, float, float]) -> np.ndarray:
    """Corners (4, 2) of the ``terrain_mesh`` rectangle (rover frame) carried
    to a rover at ``station`` = (x, y, heading_deg)."""
    tm = scene.world.terrain_mesh
    hx, y0, y1 = tm.size_x_m / 2, tm.centre_y_m - tm.size_y_m / 2, tm.centre_y_m + tm.size_y_m / 2
    local = np.array([[-hx, y0], [hx, y0], [hx, y1], [-hx, y1]])
    h = math.radians(station[2])
    rot = np.array([[math.cos(h), -math.sin(h)], [math.sin(h), math.cos(h)]])
    return local @ rot.T + np.asarray(station[:2])


def region_tiles(terrain: TerrainField, scene: Scene, stations) -> list[tuple[int, int]]:
    """Tiles that touch the carried rectangle at any of ``stations``, sorted."""
    return polygon_tiles(terrain, [carried_rectangle(scene, st) for st in stations])


def polygon_tiles(terrain: TerrainField, polygons) -> list[tuple[int, int]]:
    """Tiles that touch any of the convex plan-view ``polygons`` ((K, 2)
    world-frame vertices in order, either sense), sorted (separating-axis
    test of each tile square against each polygon)."""
    t = terrain.tile_m
    found = set()
    for corners in polygons:
        corners = np.asarray(corners, float)
        i0, j0 = np.floor(corners.min(axis=0) / t).astype(int)
        i1, j1 = np.floor(corners.max(axis=0) / t).astype(int)
        I, J = np.meshgrid(np.arange(i0, i1 + 1), np.arange(j0, j1 + 1))
        I, J = I.ravel(), J.ravel()
        squares = np.stack([np.column_stack([I + a, J + b]) * t for a, b in ((0, 0), (1, 0), (1, 1), (0, 1))], 1)
        keep = _polygon_overlaps(corners, squares)
        found.update(zip(I[keep].tolist(), J[keep].tolist()))
    return sorted(found, key=lambda ij: (ij[1], ij[0]))


def _polygon_overlaps(polygon: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Which axis-aligned ``boxes`` ((M, 4, 2) corners) overlap the convex
    ``polygon`` ((K, 2)): no separating axis among the x, y axes and the
    polygon's edge normals."""
    edges = np.roll(polygon, -1, axis=0) - polygon
    axes = [np.array([1.0, 0.0]), np.array([0.0, 1.0])]
    axes += [np.array([-e[1], e[0]]) / np.hypot(*e) for e in edges if np.hypot(*e) > 0]
    keep = np.ones(len(boxes), bool)
    for axis in axes:
        shape, proj = polygon @ axis, boxes @ axis
        keep &= (proj.max(axis=1) >= shape.min()) & (proj.min(axis=1) <= shape.max())
    return keep


@dataclass(frozen=True)
class LitRegion:
    """Where light can reach the world in the frames a region serves, when
    nothing but the rig's own beams lights it (night, direct light only):
    convex plan-view polygons (world frame) that hold the camera, the
    projectors, every beam's lit core until the beam lies ``floor_depth_m``
    below the terrain plane, and the hazard swaths.

    Every ray that decides a pixel of such a frame lies inside one of the
    polygons: a camera ray up to a lit point, the shadow ray from it back
    to its projector, the truth and label casts. A camera ray whose first
    hit is outside them sees unlit ground, black whatever lies there; a ray
    that leaves a convex polygon never re-enters it. So the terrain under
    the polygons gives the very frames of the whole region, as long as
    nothing there lies deeper than ``floor_depth_m`` (then each beam meets
    the ground inside its polygon) and the polygons stay over the region's
    terrain (never over the backstop). :meth:`WorldBuilder.build` checks
    both and builds the whole region where either fails.
    """

    polygons: tuple[np.ndarray, ...]
    floor_depth_m: float


def _tiles_body(scene: Scene, terrain: TerrainField, tiles) -> Body:
    surf = scene.terrain.surface
    n = terrain.tile_cells
    per_tile = (n + 1) ** 2
    template = grid_mesh(*np.meshgrid(np.arange(n + 1.0), np.arange(n + 1.0)), np.zeros((n + 1, n + 1))).faces
    verts, scales = [], []
    for i, j in tiles:
        tile = terrain.tile(i, j)
        X, Y = np.meshgrid(tile.x_m, tile.y_m)
        verts.append(np.column_stack([X.ravel(), Y.ravel(), tile.z_m.ravel()]))
        scales.append(tile.albedo_scale.ravel())
    faces = (template[None] + per_tile * np.arange(len(tiles))[:, None, None]).reshape(-1, 3)
    mesh = trimesh.Trimesh(np.vstack(verts), faces, process=False)
    return Body("terrain", mesh, surf.material, surf.albedo, np.concatenate(scales))


def _flat_body(scene: Scene, name: str, centre_xy, height, drop: float = 0.0, category: str = "terrain") -> Body:
    surf, h = scene.terrain.surface, FLAT_GROUND_HALF_SIZE_M
    xs, ys = np.array([centre_xy[0] - h, centre_xy[0] + h]), np.array([centre_xy[1] - h, centre_xy[1] + h])
    X, Y = np.meshgrid(xs, ys)
    return Body(name, grid_mesh(X, Y, height(X, Y) + drop), surf.material, surf.albedo, category=category)


def _place(meshes: list[trimesh.Trimesh], x: float, y: float, ground_z: float, yaw_deg: float,
           burial: float) -> trimesh.Trimesh:
    rock = trimesh.util.concatenate(meshes)
    height = rock.bounds[1][2]
    t = trimesh.transformations.rotation_matrix(math.radians(yaw_deg), [0, 0, 1])
    t[:3, 3] = [x, y, ground_z - burial * height]
    rock.apply_transform(t)
    return rock


def rock_material(scene: Scene) -> str:
    """Rocks share the terrain's photometric law, except on a Hapke terrain:
    Hapke's parameters are fits to soils, and rock albedos are reflectances,
    so rocks there keep Lunar-Lambert with their own albedo."""
    material = scene.terrain.surface.material
    return "lunar_lambert" if material == "hapke" else material


def _placed_rocks(scene: Scene, height) -> list[Body]:
    surf_material = rock_material(scene)
    bodies = []
    for i, r in enumerate(scene.world.rocks):
        meshes = make_rock(r.rock_class, np.random.default_rng([scene.world.seed, 100 + i]), r.size_m)
        x, y = r.position_m
        mesh = _place(meshes, x, y, float(height(x, y)), r.yaw_deg, r.burial)
        bodies.append(Body(f"rock_{i}", mesh, surf_material, r.albedo, category="rock", rock_class=r.rock_class,
                           height_m=standing_height_m(mesh, height)))
    return bodies


def _obstacle_rock(o: Obstacle, height) -> trimesh.Trimesh:
    meshes = make_rock(o.kind, np.random.default_rng(list(o.shape_seed)), 1.0)
    unit = trimesh.util.concatenate(meshes)
    scale = o.height_m / (unit.bounds[1][2] * (1 - ROCK_BURIAL))
    for m in meshes:
        m.apply_scale(scale)
    return _place(meshes, o.x_m, o.y_m, float(height(o.x_m, o.y_m)), o.yaw_deg, ROCK_BURIAL)


def standing_height_m(mesh: trimesh.Trimesh, height) -> float:
    """How far a placed rock's top stands above the ground ``height(x, y)``
    under the centre of its footprint [m]."""
    (x0, y0, _), (x1, y1, top) = mesh.bounds
    return float(top - float(height((x0 + x1) / 2, (y0 + y1) / 2)))


def _merged_rocks(scene: Scene, rocks: list[tuple[str, str, trimesh.Trimesh, float]], speck_m, height) -> Body:
    """The region's random rocks as one body, albedo per vertex (so a new
    region only rewrites buffers); a millimetre speck at ``speck_m``, out of
    sight under the ground, when there are none."""
    parts, meshes, scales, faces = [], [], [], 0
    for name, rock_class, mesh, albedo in rocks:
        parts.append(Part(name, "rock", rock_class, faces, standing_height_m(mesh, height)))
        meshes.append(mesh)
        scales.append(np.full(len(mesh.vertices), albedo))
        faces += len(mesh.faces)
    if not meshes:
        speck = np.array([[0, 0, 0], [1e-3, 0, 0], [0, 1e-3, 0]]) + np.asarray(speck_m, float)
        meshes, scales = [trimesh.Trimesh(speck, [[0, 1, 2]], process=False)], [np.ones(3)]
    mesh = trimesh.util.concatenate(meshes) if len(meshes) > 1 else meshes[0]
    return Body("rocks", mesh, rock_material(scene), 1.0, np.concatenate(scales), category="rock",
                parts=parts)


def _pixl_target(scene: Scene) -> list[Body]:
    t = scene.world.target
    frame = targets.target_frame(central_ground_point(rig_mount(scene.rig)), scene.terrain.normal)
    surf = scene.terrain.surface
    if t.kind == "edge":
        parts = targets.edge_target(t, surf.albedo)
    elif t.kind == "step":
        parts = [(m, surf.albedo) for m in targets.step_target(t)]
    elif t.kind == "abraded_basalt":
        parts = [(m, surf.albedo) for m in targets.abraded_basalt(t, _rng(scene, 4))]
    elif t.kind == "pebble":
        parts = [(m, surf.albedo) for m in targets.pebble_target(t)]
    else:
        h, (uo, vo) = t.size_m / 2, t.offset_m
        parts = [(targets._rect(-h + uo, h + uo, -h + vo, h + vo), surf.albedo)]
    bodies = []
    for i, (mesh, albedo) in enumerate(parts):
        mesh = mesh.copy()
        mesh.apply_transform(frame)
        bodies.append(Body(f"target_{i}", mesh, surf.material, albedo, category="target"))
    return bodies


def ground_height(scene: Scene, world: WorldModel):
    """z(x, y) [m] of the ground the rover stands on (see :class:`WorldModel`)."""
    return world.ground if world.ground is not None else _plane_height(scene)


class WorldBuilder:
    """Builds the world of any region of a scene, keeping the terrain and
    obstacle fields (and their caches) between regions."""

    def __init__(self, scene: Scene):
        self.scene = scene
        w = scene.world
        # The flat-world route stays the exact plane: no obstacles on it.
        self.obstacles = ObstacleField(scene) if w.obstacles is not None and w.terrain_mesh is not None else None
        pits = self.obstacles.pits if self.obstacles is not None else None
        self.terrain = TerrainField(scene, pits) if w.terrain_mesh is not None else None

    def ground(self):
        return self.terrain.height_at if self.terrain is not None else _plane_height(self.scene)

    def build(self, stations=(ORIGIN_STATION,), lit: LitRegion | None = None) -> WorldModel:
        """The world around a rover at ``stations`` ((x, y, heading_deg)
        each): the terrain tiles under their carried rectangles (or a flat
        plane), the rocks standing on them, and a backstop. With ``lit``,
        only the part of that region the light of :class:`LitRegion` can
        reach, where its conditions hold (else the whole region)."""
        scene = self.scene
        if scene.world.target is not None:
            return WorldModel(_pixl_target(scene))
        stations = [tuple(map(float, s)) for s in stations]
        centre = np.mean([s[:2] for s in stations], axis=0)
        height, plane = self.ground(), _plane_height(scene)
        bodies, rocks, drop = [], [], 0.0
        if self.terrain is not None:
            tiles = region_tiles(self.terrain, scene, stations)
            terrain = self._lit_terrain(tiles, lit, plane) if lit is not None else None
            if terrain is None:
                lit, terrain = None, _tiles_body(scene, self.terrain, tiles)
            v = terrain.mesh.vertices
            # Lowest point of the terrain relative to its mean plane (not the
            # lowest height minus the plane's lowest, which differ on a slope).
            drop = float(np.min(v[:, 2] - plane(v[:, 0], v[:, 1])))
            bodies += [terrain, _flat_body(scene, "backstop", centre, plane, drop - BACKSTOP_DEPTH_M, "backstop")]
            field = [r for i, j in tiles for r in self.terrain.field_rocks(i, j)]
            if lit is not None:
                field = [r for r, k in zip(field, _near(lit, [(r.x_m, r.y_m, r.size_m) for r in field])) if k]
            for r in field:
                meshes = make_rock(r.rock_class, np.random.default_rng(list(r.shape_seed)), r.size_m)
                rocks.append((r.name, r.rock_class, _place(meshes, r.x_m, r.y_m, float(height(r.x_m, r.y_m)),
                                                            r.yaw_deg, r.burial), r.albedo))
            lo = np.array([self.terrain.tile_bounds(i, j)[::2] for i, j in tiles]).min(axis=0)
            hi = np.array([self.terrain.tile_bounds(i, j)[1::2] for i, j in tiles]).max(axis=0)
        else:
            bodies.append(_flat_body(scene, "terrain", centre, plane))
            corners = np.vstack([_station_extent(scene, s) for s in stations])
            lo, hi = corners.min(axis=0), corners.max(axis=0)
        pits = self.terrain.pits_near(lo[0], hi[0], lo[1], hi[1]) if self.terrain is not None else []
        if self.obstacles is not None:
            placed = [o for o in self.obstacles.near(lo[0], hi[0], lo[1], hi[1])
                      if o.is_rock and lo[0] <= o.x_m <= hi[0] and lo[1] <= o.y_m <= hi[1]]
            if lit is not None:
                placed = [o for o, k in zip(placed, _near(lit, [(o.x_m, o.y_m, o.reach_m) for o in placed])) if k]
            rocks += [(o.name, o.kind, _obstacle_rock(o, height), o.albedo) for o in placed]
        if lit is not None and rocks:
            bounds = np.array([r[2].bounds[:, :2] for r in rocks])
            keep = _boxes_touch(lit, bounds[:, 0, 0], bounds[:, 1, 0], bounds[:, 0, 1], bounds[:, 1, 1])
            rocks = [r for r, k in zip(rocks, keep) if k]
        # Half a metre under the backstop (or the flat ground) at the centre.
        under = float(plane(centre[0], centre[1])) + (drop - BACKSTOP_DEPTH_M if self.terrain is not None else 0.0)
        bodies.append(_merged_rocks(scene, rocks, (centre[0], centre[1], under - 0.5), height))
        bodies += _placed_rocks(scene, height)
        return WorldModel(bodies, height, pits, self.terrain)

    def _lit_terrain(self, tiles, lit: LitRegion, plane) -> Body | None:
        """The terrain of the region's ``tiles`` under ``lit``'s polygons, or
        None where :class:`LitRegion`'s conditions fail (a polygon reaches
        beyond the region, or the ground there lies deeper than its floor)."""
        touched = polygon_tiles(self.terrain, lit.polygons)
        if not set(touched) <= set(tiles):
            return None
        body = _tiles_body(self.scene, self.terrain, touched)
        v = body.mesh.vertices
        if float(np.min(v[:, 2] - plane(v[:, 0], v[:, 1]))) < -lit.floor_depth_m:
            return None
        return body


#: A rock is placed (and its ground height looked up) for a lit region
#: only if a polygon comes within this many times its nominal size of its
#: centre; placed, it is kept if its bounding box touches one.
PREFILTER_REACH = 1.5


def _near(lit: LitRegion, rocks: list[tuple[float, float, float]]) -> np.ndarray:
    """Which rocks ((x, y, nominal size) each) may reach a polygon of ``lit``."""
    if not rocks:
        return np.zeros(0, bool)
    x, y, size = np.array(rocks, float).T
    r = PREFILTER_REACH * size
    return _boxes_touch(lit, x - r, x + r, y - r, y + r)


def _boxes_touch(lit: LitRegion, x0, x1, y0, y1) -> np.ndarray:
    """Which boxes [x0, x1] x [y0, y1] (arrays) overlap a polygon of ``lit``."""
    boxes = np.stack([np.column_stack([x0, y0]), np.column_stack([x1, y0]),
                      np.column_stack([x1, y1]), np.column_stack([x0, y1])], axis=1)
    hit = np.zeros(len(boxes), bool)
    lo, hi = boxes.min(axis=1), boxes.max(axis=1)
    for polygon in lit.polygons:
        polygon = np.asarray(polygon, float)
        maybe = ~hit & np.all(lo <= polygon.max(axis=0), axis=1) & np.all(hi >= polygon.min(axis=0), axis=1)
        if maybe.any():
            hit[maybe] = _polygon_overlaps(polygon, boxes[maybe])
    return hit


def _station_extent(scene: Scene, station) -> np.ndarray:
    """The carried rectangle, or on the flat-world route (no rectangle) the
    view's reach around the station."""
    if scene.world.terrain_mesh is not None:
        return carried_rectangle(scene, station)
    reach = FLAT_VIEW_REACH_M
    return np.asarray(station[:2]) + np.array([[-reach, -reach], [reach, reach]])


def build_world(scene: Scene, stations=(ORIGIN_STATION,)) -> WorldModel:
    """Build the scene's world around a rover at ``stations`` (by default
    the origin of frame 0), deterministically from its seed."""
    return WorldBuilder(scene).build(stations)
