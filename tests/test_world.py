"""The world over the whole plane: tiles that agree wherever they are built,
roughness of the configured RMS everywhere, features at their densities,
obstacles on the path at the spacing their share asks for, and the path's
own geometry."""

import math

import numpy as np
import pytest

from slsim.config.models import Traverse
from slsim.world import WorldBuilder
from slsim.world.field import TerrainField
from slsim.world.obstacles import ObstacleField, cell_size_m
from slsim.world.path import distance_to_path_m, path_point
from support import load, with_overrides


def _coarse(scene_kit=None, **overrides):
    """The shipped bumper scene, its own world on a 5 cm lattice (cheap
    tiles), with dotted overrides."""
    return with_overrides(load("bumper_night_1p2m").model_dump(),
                          {"world.terrain_mesh.grid_spacing_m": 0.05, **overrides})


def test_a_tile_is_the_same_whatever_region_builds_it(scene_kit):
    """Two builders, two overlapping regions built in opposite orders: every
    vertex they share has the same height and albedo bytes, and neighbouring
    tiles (across fBm patch lines too) share their edges exactly."""
    scene = _coarse(scene_kit, **{"world.terrain_mesh.grid_spacing_m": 0.02})
    a, b = WorldBuilder(scene), WorldBuilder(scene)
    wa = a.build([(0.0, 0.0, 0.0), (0.0, 1.0, 0.0)])
    b.build([(0.3, 5.0, 40.0)])  # something else first: other caches, other order
    wb = b.build([(0.0, 1.0, 0.0), (0.0, 2.0, 0.0)])
    va = {tuple(v[:2]): (v[2], s) for v, s in zip(wa.bodies[0].mesh.vertices, wa.bodies[0].albedo_scale)}
    shared = 0
    for v, s in zip(wb.bodies[0].mesh.vertices, wb.bodies[0].albedo_scale):
        if tuple(v[:2]) in va:
            assert va[tuple(v[:2])] == (v[2], s)
            shared += 1
    assert shared > 10_000
    field = a.terrain
    per_patch = field.patch_cells // field.tile_cells
    for i in (-1, per_patch - 1, 0):  # i = per_patch - 1 | per_patch crosses a patch line
        left, right, up = field.tile(i, 0), field.tile(i + 1, 0), field.tile(i, 1)
        assert np.array_equal(left.z_m[:, -1], right.z_m[:, 0])
        assert np.array_equal(left.z_m[-1, :], up.z_m[0, :])


def test_blended_roughness_has_the_configured_rms_at_every_point(scene_kit):
    """Across 600 world seeds, the roughness at a patch centre, a quarter
    and half way to the next has variance rms^2: the blend's weights square
    to one (linear weights would give half the variance midway). Standard
    error of a variance from n samples: sqrt(2 / n) = 5.8 %."""
    scene = _coarse(scene_kit, **{"world.terrain_mesh.craters.density_per_m2": 0,
                                  "world.terrain_mesh.gravel.pebbles_per_m2": 0, "world.rock_field.density_per_m2": 0})
    rms = scene.world.terrain_mesh.rms_height_m
    samples = []
    for seed in range(600):
        cfg = scene.model_copy(update={"world": scene.world.model_copy(update={"seed": seed})})
        field = TerrainField(cfg)
        m = field.patch_cells
        gx = [0, m // 4, m // 2]  # lattice columns 0 .. m/2 of tile row 0, all in patch cell 0
        tiles = [field.tile(g // field.tile_cells, 0) for g in gx]
        samples.append([tile.z_m[0, g - tile.i * field.tile_cells] - field.plane_height(g * field.dx, 0.0)
                        for tile, g in zip(tiles, gx)])
    var = np.var(np.asarray(samples), axis=0) / rms**2
    assert np.all(np.abs(var - 1) < 4 * math.sqrt(2 / 600)), var


def test_craters_and_pebbles_come_at_their_densities(scene_kit):
    """Counts over 400 tiles against the Poisson means n A (1 - (Dmax/Dmin)^-b)
    and pebbles_per_m2 A, within 4 sigma."""
    scene = _coarse(scene_kit)
    field = TerrainField(scene)
    c, g = scene.world.terrain_mesh.craters, scene.world.terrain_mesh.gravel
    area = 400 * field.tile_m**2
    craters = sum(len(field._tile_features(i, j)[0][1]) for i in range(20) for j in range(20))
    pebbles = sum(len(field._tile_features(i, j)[1][0]) for i in range(20) for j in range(20))
    want_c = c.density_per_m2 * area * (1 - (c.max_diameter_m / c.min_diameter_m) ** -c.sfd_exponent)
    want_p = g.pebbles_per_m2 * area
    assert abs(craters - want_c) < 4 * math.sqrt(want_c) + 1
    assert abs(pebbles - want_p) < 4 * math.sqrt(want_p)


def test_height_at_is_the_meshed_surface(scene_kit):
    """Heights between lattice vertices are those of the mesh's own
    triangles: for each point, the triangle of the tile mesh whose 2-D
    barycentric coordinates hold it (found among all of them, independent
    of the lookup's cell arithmetic) gives height_at."""
    import trimesh

    from slsim.world.heightfield import grid_mesh

    scene = _coarse(scene_kit)
    field = TerrainField(scene)
    tile = field.tile(1, 2)
    mesh = grid_mesh(*np.meshgrid(tile.x_m, tile.y_m), tile.z_m)
    tri = mesh.vertices[mesh.faces]
    flat = tri.copy()
    flat[..., 2] = 0.0
    rng = np.random.default_rng(0)
    x0, x1, y0, y1 = field.tile_bounds(1, 2)
    pts = np.column_stack([rng.uniform(x0, x1, 100), rng.uniform(y0, y1, 100), np.zeros(100)])
    want = []
    for p in pts:
        bary = trimesh.triangles.points_to_barycentric(flat, np.repeat(p[None], len(flat), 0))
        k = int(np.argmax(bary.min(axis=1)))
        assert bary[k].min() > -1e-9
        want.append(bary[k] @ tri[k][:, 2])
    np.testing.assert_allclose(field.height_at(pts[:, 0], pts[:, 1]), want, atol=1e-9)


@pytest.mark.parametrize("traverse", [
    Traverse(speed_m_per_s=0.1, heading_deg=30.0),
    Traverse(speed_m_per_s=0.1, turn_rate_deg_per_s=2.0),
    Traverse(speed_m_per_s=0.1, waypoints_m=[(0.0, 3.0), (2.0, 5.0), (2.0, 8.0)]),
], ids=["straight", "circle", "waypoints"])
def test_distance_to_the_path_is_exact(traverse):
    """Against the minimum over a dense sampling of the path itself."""
    rng = np.random.default_rng(1)
    pts = rng.uniform([-6, -4], [6, 12], (300, 2))
    path = np.array([path_point(traverse, d)[0] for d in np.arange(0, 40, 0.002)])
    brute = np.min(np.linalg.norm(pts[:, None] - path[None], axis=2), axis=1)
    exact = distance_to_path_m(traverse, pts)
    # The dense sampling overestimates by at most half its 2 mm step.
    assert np.all(exact <= brute + 1e-9) and np.all(brute - exact < 1.5e-3)


def test_obstacles_line_the_dots_path_and_not_the_rovers(scene_kit):
    """Over 400 m of straight path every obstacle lies within half the swath
    of the line the dots sweep -- 0.26 m right of the rover's path, where
    the projector is -- and clear of the start; all kinds and heights occur."""
    scene = _coarse(**{"world.obstacles": {"share": 0.35}})
    field = ObstacleField(scene)
    w, c = scene.hazard.swath_width_m, field.cell_m
    found = [field.in_cell(p, q) for q in range(int(400 / c) + 1) for p in range(-2, 3)]
    found = [o for o in found if o is not None]
    assert len(found) > 200
    assert all(abs(o.x_m - 0.26) <= w / 2 and math.hypot(o.x_m, o.y_m) >= 1.0 for o in found)
    assert min(o.x_m for o in found) > 0.26 - w / 2 and max(o.x_m for o in found) > 0.26 + 0.4 * w / 2
    assert {o.kind for o in found} == set(scene.world.obstacles.kinds)
    lo, hi = scene.world.obstacles.height_range_m
    assert all(lo <= o.height_m <= hi for o in found)


@pytest.mark.render
@pytest.mark.slow
def test_the_share_of_obstacle_frames_is_the_share_asked_for(renderer):
    """1,000 frames (200 m) of labels alone, no render: the share of frames
    whose beams land on an obstacle (the paper's label) is the requested
    35 %, within 3 sigma (the spread of batch means: frames come in runs,
    so they are not independent tosses). Doubling the cells' area fails it."""
    from slsim.pipeline.dataset import DatasetRequest, FrameMaker

    scene = _coarse(**{"traverse.drive": "steady", "world.rocks": [], "world.rock_field.density_per_m2": 0.0,
                       "world.obstacles": {"share": 0.35}})
    n = 1000
    maker = FrameMaker(scene, DatasetRequest(frames=n))
    flags = []
    for i in range(n):
        maker.enter(maker.segment_of(i))
        flags.append(maker.paper_label(maker.rover(i))[0].hazard)
    f = np.array(flags[8:992], float)  # the first 1 m is kept clear
    # Frames come in runs, so the share's spread is that of 24 batch means
    # of 41 frames (each far longer than a run), not of 984 coin tosses.
    batches = f.reshape(24, 41).mean(axis=1)
    sigma = float(np.std(batches, ddof=1)) / math.sqrt(len(batches))
    assert sigma < 0.03
    assert abs(f.mean() - 0.35) < 3 * sigma, (f.mean(), sigma)


def test_the_flat_world_stays_the_exact_plane():
    """A flat-world variant of a scene with obstacles places none: the
    ground is one plane and the only rocks are the placed ones."""
    scene = _coarse(**{"world.terrain_mesh": None})
    world = WorldBuilder(scene).build([(0.0, 0.0, 0.0), (0.0, 3.0, 0.0)])
    names = [b.name for b in world.bodies]
    assert names[:2] == ["terrain", "rocks"] and world.bodies[1].parts == []
    assert len(world.bodies[0].mesh.faces) == 2
    assert all(n.startswith("rock_") for n in names[2:])


def test_a_hole_just_beyond_a_tile_digs_both_tiles_of_the_edge():
    """A hole's wall reaches half a cell past its rim: centred a quarter
    cell beyond the neighbour's reach, it still lowers the shared edge, and
    both tiles must agree on it."""
    scene = _coarse()
    dx = scene.world.terrain_mesh.grid_spacing_m
    field = TerrainField(scene)
    x1 = field.tile_bounds(0, 0)[1]
    hole = {"position_m": [x1 + 0.1 + dx / 4, 0.25], "diameter_m": 0.2, "depth_m": 0.15}
    field = TerrainField(_coarse(**{"world.holes": [hole]}))
    left, right = field.tile(0, 0), field.tile(1, 0)
    assert np.array_equal(left.z_m[:, -1], right.z_m[:, 0])
    assert left.z_m[:, -1].min() < field.plane_height(x1, 0.25) - 0.01  # the wall really reaches the edge


def test_repeated_waypoints_are_refused():
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match="repeats the point before it"):
        Traverse(speed_m_per_s=0.1, waypoints_m=[(0.0, 0.0), (1.0, 2.0)])
    with pytest.raises(ValidationError, match="waypoints_m\\[2\\]"):
        Traverse(speed_m_per_s=0.1, waypoints_m=[(0.0, 1.0), (1.0, 2.0), (1.0, 2.0)])
