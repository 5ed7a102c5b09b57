"""Assemble a scene's world: terrain or target, rocks and holes."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import trimesh

from slsim.config.models import Scene, SpectrumRef
from slsim.rig import central_ground_point
from slsim.world import targets
from slsim.world.heightfield import (Heightfield, add_craters, add_gravel, add_pit, fbm_surface,
                                     power_law_sizes)
from slsim.world.rocks import make_rock

#: Half-size of the flat ground used when a scene has no terrain mesh, and
#: of the backstop plane under a terrain mesh [m].
FLAT_GROUND_HALF_SIZE_M = 50.0
#: The backstop lies this far below the terrain's lowest point [m]. It
#: catches the rare camera ray that slips between two triangles of a large
#: mesh, and shows flat ground beyond the terrain patch.
BACKSTOP_DEPTH_M = 0.05


@dataclass
class Body:
    """A closed or open mesh with one material, in rover coordinates."""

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


@dataclass
class WorldModel:
    bodies: list[Body] = field(default_factory=list)
    heightfield: Heightfield | None = None


def _rng(scene: Scene, stream: int) -> np.random.Generator:
    """Independent, reproducible streams per generator (terrain, rocks ...)."""
    return np.random.default_rng([scene.world.seed, stream])


def _plane_height(scene: Scene):
    p0, n = central_ground_point(scene.rig), scene.terrain.normal
    return lambda x, y: p0[2] - (n[0] * (x - p0[0]) + n[1] * (y - p0[1])) / n[2]


def _terrain(scene: Scene) -> tuple[Body, Heightfield | None]:
    surf = scene.terrain.surface
    tm = scene.world.terrain_mesh
    height = _plane_height(scene)
    if tm is None:
        p0, h = central_ground_point(scene.rig), FLAT_GROUND_HALF_SIZE_M
        xs, ys = np.array([p0[0] - h, p0[0] + h]), np.array([p0[1] - h, p0[1] + h])
        X, Y = np.meshgrid(xs, ys)
        hf = Heightfield(xs, ys, height(X, Y), np.ones((2, 2)))
        return Body("terrain", hf.to_mesh(), surf.material, surf.albedo), None
    nx = int(round(tm.size_x_m / tm.grid_spacing_m)) + 1
    ny = int(round(tm.size_y_m / tm.grid_spacing_m)) + 1
    x = np.linspace(-tm.size_x_m / 2, tm.size_x_m / 2, nx)
    y = np.linspace(tm.centre_y_m - tm.size_y_m / 2, tm.centre_y_m + tm.size_y_m / 2, ny)
    X, Y = np.meshgrid(x, y)
    rng = _rng(scene, 1)
    z = height(X, Y) + fbm_surface((ny, nx), tm.grid_spacing_m, tm.rms_height_m, tm.hurst, rng)
    hf = Heightfield(x, y, z, np.ones_like(z))
    c = tm.craters
    if c.density_per_m2 > 0:
        d = power_law_sizes(rng, c.density_per_m2, tm.size_x_m * tm.size_y_m, c.min_diameter_m,
                            c.max_diameter_m, c.sfd_exponent)
        centres = np.column_stack([rng.uniform(x[0], x[-1], len(d)), rng.uniform(y[0], y[-1], len(d))])
        add_craters(hf, centres, d, c.depth_to_diameter, c.rim_height_to_diameter)
    for hole in scene.world.holes:
        add_pit(hf, *hole.position_m, hole.diameter_m, hole.depth_m)
    g = tm.gravel
    if g.pebbles_per_m2 > 0:
        add_gravel(hf, _rng(scene, 2), g.pebbles_per_m2, g.diameter_m, g.height_m, g.albedo_log_sigma)
    return Body("terrain", hf.to_mesh(), surf.material, surf.albedo, hf.albedo_scale.ravel()), hf


def _backstop(scene: Scene, hf: Heightfield) -> Body:
    surf = scene.terrain.surface
    p0, h = central_ground_point(scene.rig), FLAT_GROUND_HALF_SIZE_M
    xs, ys = np.array([p0[0] - h, p0[0] + h]), np.array([p0[1] - h, p0[1] + h])
    X, Y = np.meshgrid(xs, ys)
    plane = _plane_height(scene)
    # Lowest point of the terrain relative to its mean plane (not the lowest
    # height minus the plane's lowest height, which differ on a slope).
    drop = np.min(hf.z_m - plane(*np.meshgrid(hf.x_m, hf.y_m)))
    plane = Heightfield(xs, ys, plane(X, Y) + drop - BACKSTOP_DEPTH_M, np.ones((2, 2)))
    return Body("backstop", plane.to_mesh(), surf.material, surf.albedo, category="backstop")


def _place(meshes: list[trimesh.Trimesh], x: float, y: float, ground_z: float, yaw_deg: float,
           burial: float) -> trimesh.Trimesh:
    rock = trimesh.util.concatenate(meshes)
    height = rock.bounds[1][2]
    t = trimesh.transformations.rotation_matrix(math.radians(yaw_deg), [0, 0, 1])
    t[:3, 3] = [x, y, ground_z - burial * height]
    rock.apply_transform(t)
    return rock


def _rocks(scene: Scene, hf: Heightfield | None) -> list[Body]:
    height = hf.height_at if hf is not None else _plane_height(scene)
    surf_material = scene.terrain.surface.material
    bodies = []
    rng = _rng(scene, 3)
    for i, r in enumerate(scene.world.rocks):
        meshes = make_rock(r.rock_class, np.random.default_rng([scene.world.seed, 100 + i]), r.size_m)
        x, y = r.position_m
        bodies.append(Body(f"rock_{i}", _place(meshes, x, y, float(height(x, y)), r.yaw_deg, r.burial),
                           surf_material, r.albedo, category="rock", rock_class=r.rock_class))
    field_cfg = scene.world.rock_field
    tm = scene.world.terrain_mesh
    if field_cfg.density_per_m2 > 0 and tm is not None:
        sizes = power_law_sizes(rng, field_cfg.density_per_m2, tm.size_x_m * tm.size_y_m,
                                field_cfg.min_size_m, field_cfg.max_size_m, field_cfg.sfd_exponent)
        for j, size in enumerate(sizes):
            x = rng.uniform(-tm.size_x_m / 2, tm.size_x_m / 2)
            y = rng.uniform(tm.centre_y_m - tm.size_y_m / 2, tm.centre_y_m + tm.size_y_m / 2)
            cls = field_cfg.classes[int(rng.integers(len(field_cfg.classes)))]
            albedo = float(rng.uniform(*field_cfg.albedo_range))
            meshes = make_rock(cls, rng, float(size))
            rock = _place(meshes, x, y, float(height(x, y)), float(rng.uniform(0, 360)), 0.2)
            bodies.append(Body(f"field_rock_{j}", rock, surf_material, albedo, category="rock", rock_class=cls))
    return bodies


def _pixl_target(scene: Scene) -> list[Body]:
    t = scene.world.target
    frame = targets.target_frame(central_ground_point(scene.rig), scene.terrain.normal)
    surf = scene.terrain.surface
    if t.kind == "edge":
        parts = targets.edge_target(t, surf.albedo)
    elif t.kind == "step":
        parts = [(m, surf.albedo) for m in targets.step_target(t)]
    elif t.kind == "abraded_basalt":
        parts = [(m, surf.albedo) for m in targets.abraded_basalt(t, _rng(scene, 4))]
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
    """z(x, y) [m] of the ground the rover stands on: the terrain heightfield
    (gravel included; extrapolated linearly outside it) or, on the flat-world
    route, the terrain plane. PIXL targets have no ground to drive on."""
    if world.heightfield is not None:
        return world.heightfield.height_at
    return _plane_height(scene)


def build_world(scene: Scene) -> WorldModel:
    """Build every body of the scene's world, deterministically from its seed."""
    if scene.world.target is not None:
        return WorldModel(_pixl_target(scene))
    terrain, hf = _terrain(scene)
    backstop = [] if hf is None else [_backstop(scene, hf)]
    return WorldModel([terrain] + backstop + _rocks(scene, hf), hf)
