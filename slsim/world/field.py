"""The terrain over the whole plane, made tile by tile from the world seed.

A traverse may run for hundreds of metres, so the terrain is a function of
position rather than one patch: heights and albedo factors on the global
lattice x = i dx, y = j dx (dx = ``terrain_mesh.grid_spacing_m``, world
frame), cut into square tiles of :attr:`TerrainField.tile_cells` cells
(about :data:`TILE_M`). Every random feature comes from a stream keyed by
the indices of the cell that owns it, and acts on every lattice vertex it
reaches, whichever tile holds the vertex, in one global order. So a tile is
the same bytes whatever region it is built for, neighbouring tiles share
their edge vertices exactly (no cracks), and a frame's world does not
depend on how a run was split.

Heights: z = plane(x, y) + roughness + craters + pits + gravel, where

* *plane* is the scene's terrain plane (through the point the rig's axis
  meets at frame 0, tilted by ``terrain.slope_deg``);
* *roughness* blends fBm patches (:func:`~slsim.world.heightfield.fbm_surface`)
  of side 2 x :data:`FBM_HALF_M`, centred on a lattice of spacing
  :data:`FBM_HALF_M`, each weighted by w = cos(pi s_x / 2) cos(pi s_y / 2)
  (s: distance to the patch centre over its half-side, per axis). The
  squares of the weights sum to 1 everywhere, so independent patches blend
  into a seamless field whose pointwise variance is exactly the patches'
  ``rms_height_m``^2; wavelengths beyond the patch side are absent;
* *craters* ([SEED000]'s bowls with rims) and the rock field are drawn per
  tile: Poisson counts of the configured densities, uniform positions in
  the tile, power-law sizes;
* *pits*: the scene's ``holes`` and the holes and craters of the obstacle
  field (:mod:`slsim.world.obstacles`);
* *gravel*: pebbles drawn per tile, each a hemispheroidal bump with its own
  albedo factor; where bumps overlap the higher one wins (and gives the
  vertex its albedo).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from slsim.config.models import Scene
from slsim.world.craters import crater_reach_radii
from slsim.world.heightfield import Heightfield, add_craters, fbm_surface, power_law_sizes

#: Target side of a mesh tile [m] (rounded to whole grid cells).
TILE_M = 0.5
#: Half-side of an fBm roughness patch, and the spacing of their centres [m]
#: (rounded to whole tiles).
FBM_HALF_M = 2.0
#: Random streams of the world seed (one per kind of feature).
STREAM_FBM, STREAM_CRATERS, STREAM_GRAVEL, STREAM_ROCKS = 11, 12, 13, 14
#: Tiles, fBm patches and tiles' feature lists kept per process.
#: A segment of path needs about 12 patches; twice that keeps a night
#: region's walk (rover poses first, then tiles) from recomputing any.
TILE_CACHE, PATCH_CACHE, FEATURE_CACHE = 256, 24, 2048


def zigzag(k: int) -> int:
    """A non-negative key for a signed cell index (0, -1, 1, -2 ... -> 0, 1, 2, 3 ...)."""
    return 2 * k if k >= 0 else -2 * k - 1


def keyed_rng(seed: int, stream: int, i: int, j: int) -> np.random.Generator:
    """The random stream of feature kind ``stream`` in cell (i, j)."""
    return np.random.default_rng([seed, stream, zigzag(i), zigzag(j)])


@dataclass(frozen=True)
class Tile:
    """Lattice vertices of one tile: ``z_m[iy, ix]`` at (x_m[ix], y_m[iy])."""

    i: int
    j: int
    x_m: np.ndarray
    y_m: np.ndarray
    z_m: np.ndarray
    #: Per-vertex albedo factor (the pebble that owns the vertex; 1 elsewhere).
    albedo_scale: np.ndarray
    #: Per-vertex: a pebble stands here.
    gravel: np.ndarray


@dataclass(frozen=True)
class Pit:
    """A negative obstacle dug into the field: a steep-walled ``hole`` or a
    bowl ``crater`` with a rim (depth below the surrounding ground)."""

    name: str
    kind: str
    x_m: float
    y_m: float
    diameter_m: float
    depth_m: float
    rim_height_m: float = 0.0

    @property
    def reach_m(self) -> float:
        """How far from its centre it changes the ground."""
        return 1.5 * self.diameter_m if self.kind == "crater" else 0.5 * self.diameter_m + 1e-9


@dataclass(frozen=True)
class FieldRock:
    """A rock of the random rock field, owned by tile (i, j)."""

    name: str
    rock_class: str
    x_m: float
    y_m: float
    size_m: float
    yaw_deg: float
    albedo: float
    #: Seed of the rock's shape.
    shape_seed: tuple[int, ...]
    #: Fraction of its height below the ground.
    burial: float = 0.2


class TerrainField:
    """The scene's terrain over the whole plane (see module doc).

    ``pits(x0, x1, y0, y1)`` -> list of :class:`Pit` reaching that box (in
    one fixed order) supplies the negative obstacles; tiles and fBm patches
    are cached.
    """

    def __init__(self, scene: Scene, pits=None):
        from slsim.rig import central_ground_point
        from slsim.config.adapters import rig_mount

        tm = scene.world.terrain_mesh
        if tm is None:
            raise ValueError("a terrain field needs world.terrain_mesh")
        self.scene, self.mesh = scene, tm
        self.seed = scene.world.seed
        self.dx = tm.grid_spacing_m
        self.tile_cells = max(1, int(round(TILE_M / self.dx)))
        self.tile_m = self.tile_cells * self.dx
        self.patch_cells = self.tile_cells * max(1, int(round(FBM_HALF_M / self.tile_m)))
        self._p0, self._n = central_ground_point(rig_mount(scene.rig)), np.asarray(scene.terrain.normal, float)
        self._extra_pits = pits
        self._tiles: OrderedDict = OrderedDict()
        self._patches: OrderedDict = OrderedDict()
        self._features: OrderedDict = OrderedDict()
        self._scene_pits = [Pit(f"hole_{k}", "hole", *h.position_m, h.diameter_m, h.depth_m)
                            for k, h in enumerate(scene.world.holes)]
        c = tm.craters
        reach_m = crater_reach_radii(c.profile, c.degradation_max) * c.max_diameter_m / 2
        self._crater_ring = math.ceil(reach_m / self.tile_m) if c.density > 0 else 0
        g = tm.gravel
        self._pebble_reach_m = 0.65 * g.diameter_m
        if self._pebble_reach_m >= self.tile_m:
            raise ValueError(f"gravel.diameter_m {g.diameter_m} m: pebbles wider than a {self.tile_m:g} m tile")

    # ------------------------------------------------------------ geometry
    def plane_height(self, x, y):
        """z [m] of the terrain plane at (x, y)."""
        p0, n = self._p0, self._n
        return p0[2] - (n[0] * (np.asarray(x) - p0[0]) + n[1] * (np.asarray(y) - p0[1])) / n[2]

    def tile_of(self, x_m, y_m) -> tuple[np.ndarray, np.ndarray]:
        """Indices of the tiles holding points (x, y)."""
        return (np.floor(np.asarray(x_m) / self.tile_m).astype(int),
                np.floor(np.asarray(y_m) / self.tile_m).astype(int))

    def tile_bounds(self, i: int, j: int) -> tuple[float, float, float, float]:
        n, dx = self.tile_cells, self.dx
        return i * n * dx, (i + 1) * n * dx, j * n * dx, (j + 1) * n * dx

    # ------------------------------------------------------------ features
    def _patch(self, p: int, q: int) -> np.ndarray:
        key = (p, q)
        if key not in self._patches:
            m, tm = self.patch_cells, self.mesh
            self._patches[key] = fbm_surface((2 * m + 1, 2 * m + 1), self.dx, tm.rms_height_m, tm.hurst,
                                             keyed_rng(self.seed, STREAM_FBM, p, q))
            if len(self._patches) > PATCH_CACHE:
                self._patches.popitem(last=False)
        return self._patches[key]

    def _tile_features(self, i: int, j: int):
        """(craters (centres, diameters), pebbles (x, y, size, factor), rocks) owned by tile (i, j)."""
        key = (i, j)
        if key in self._features:
            self._features.move_to_end(key)
            return self._features[key]
        x0, x1, y0, y1 = self.tile_bounds(i, j)
        area = self.tile_m ** 2
        tm = self.mesh
        c = tm.craters
        rng = keyed_rng(self.seed, STREAM_CRATERS, i, j)
        if c.density > 0:
            d = power_law_sizes(rng, c.density, area, c.min_diameter_m, c.max_diameter_m, c.exponent)
            centres = np.column_stack([rng.uniform(x0, x1, len(d)), rng.uniform(y0, y1, len(d))])
            taus = rng.uniform(0.0, c.degradation_max, len(d)) if c.degradation_max > 0 else np.zeros(len(d))
        else:
            d, centres, taus = np.zeros(0), np.zeros((0, 2)), np.zeros(0)
        g = tm.gravel
        rng = keyed_rng(self.seed, STREAM_GRAVEL, i, j)
        count = rng.poisson(g.pebbles_per_m2 * area) if g.pebbles_per_m2 > 0 else 0
        pebbles = np.column_stack([rng.uniform(x0, x1, count), rng.uniform(y0, y1, count),
                                   g.diameter_m * rng.uniform(0.7, 1.3, count),
                                   np.exp(g.albedo_log_sigma * rng.standard_normal(count)
                                          - g.albedo_log_sigma ** 2 / 2)])
        pebble_keys = (zigzag(i) << 40) + (zigzag(j) << 20) + np.arange(count, dtype=np.int64)
        rocks = []
        rf = self.scene.world.rock_field
        if rf.density > 0:
            rng = keyed_rng(self.seed, STREAM_ROCKS, i, j)
            sizes = power_law_sizes(rng, rf.density, area, rf.min_size_m, rf.max_size_m, rf.exponent)
            for k, size in enumerate(sizes):
                lo, hi = rf.burial_range
                burial = lo if lo == hi else float(np.random.default_rng([self.seed, STREAM_ROCKS, zigzag(i), zigzag(j), k,
                                                                          1]).uniform(lo, hi))
                rocks.append(FieldRock(f"field_rock_{i}_{j}_{k}", rf.classes[int(rng.integers(len(rf.classes)))],
                                       float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)), float(size),
                                       float(rng.uniform(0, 360)), float(rng.uniform(*rf.albedo_range)),
                                       (self.seed, STREAM_ROCKS, zigzag(i), zigzag(j), k), burial))
        self._features[key] = out = ((centres, d, taus), (pebbles, pebble_keys), rocks)
        if len(self._features) > FEATURE_CACHE:
            self._features.popitem(last=False)
        return out

    def field_rocks(self, i: int, j: int) -> list[FieldRock]:
        """The rock field's rocks whose centres lie in tile (i, j)."""
        return self._tile_features(i, j)[2]

    def pits_near(self, x0: float, x1: float, y0: float, y1: float) -> list[Pit]:
        """Scene holes and obstacle pits that reach the box, in one fixed order."""
        found = [p for p in self._scene_pits
                 if x0 - p.reach_m <= p.x_m <= x1 + p.reach_m and y0 - p.reach_m <= p.y_m <= y1 + p.reach_m]
        if self._extra_pits is not None:
            found += self._extra_pits(x0, x1, y0, y1)
        return found

    # ------------------------------------------------------------ tiles
    def tile(self, i: int, j: int) -> Tile:
        """Tile (i, j), computed once per process."""
        key = (i, j)
        if key in self._tiles:
            self._tiles.move_to_end(key)
            return self._tiles[key]
        n, dx = self.tile_cells, self.dx
        gx = i * n + np.arange(n + 1)
        gy = j * n + np.arange(n + 1)
        x, y = gx * dx, gy * dx
        X, Y = np.meshgrid(x, y)
        z = self.plane_height(X, Y) + self._roughness(gx, gy)
        hf = Heightfield(x, y, z, np.ones_like(z))
        self._add_craters(hf, i, j)
        x0, x1, y0, y1 = self.tile_bounds(i, j)
        # A hole's wall spreads half a cell beyond its rim: widen the box by a
        # cell so both tiles of a shared edge dig every pit that reaches it.
        for pit in self.pits_near(x0 - dx, x1 + dx, y0 - dx, y1 + dx):
            _dig(hf, pit, dx)
        bump, scale = self._gravel(i, j, gx, gy)
        tile = Tile(i, j, x, y, hf.z_m + bump, scale, bump > 0)
        self._tiles[key] = tile
        if len(self._tiles) > TILE_CACHE:
            self._tiles.popitem(last=False)
        return tile

    def _roughness(self, gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
        """Blended fBm on lattice columns ``gx`` and rows ``gy`` of one tile."""
        if self.mesh.rms_height_m == 0:
            return np.zeros((len(gy), len(gx)))
        m = self.patch_cells
        p0, q0 = int(gx[0] // m), int(gy[0] // m)
        out = np.zeros((len(gy), len(gx)))
        for q in (q0, q0 + 1):
            wy = _window(np.abs(gy - q * m) / m)
            for p in (p0, p0 + 1):
                wx = _window(np.abs(gx - p * m) / m)
                patch = self._patch(p, q)
                out += np.outer(wy, wx) * patch[np.ix_(gy - (q * m - m), gx - (p * m - m))]
        return out

    def _add_craters(self, hf: Heightfield, i: int, j: int) -> None:
        c, r = self.mesh.craters, self._crater_ring
        if c.density <= 0:
            return
        centres, diameters, taus = [], [], []
        for tj in range(j - r, j + r + 1):
            for ti in range(i - r, i + r + 1):
                (cs, ds, ts) = self._tile_features(ti, tj)[0]
                centres.append(cs)
                diameters.append(ds)
                taus.append(ts)
        add_craters(hf, np.vstack(centres), np.concatenate(diameters), c.depth_to_diameter, c.rim_height_to_diameter,
                    c.profile, np.concatenate(taus), c.degradation_max)

    def _gravel(self, i: int, j: int, gx: np.ndarray, gy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pebble bumps and albedo factors on one tile (highest bump wins)."""
        g, dx = self.mesh.gravel, self.dx
        shape = (len(gy), len(gx))
        bump, scale = np.zeros(shape), np.ones(shape)
        if g.pebbles_per_m2 <= 0 or g.height_m == 0:
            return bump, scale
        x0, x1, y0, y1 = self.tile_bounds(i, j)
        reach = self._pebble_reach_m
        near = [self._tile_features(ti, tj)[1] for tj in (j - 1, j, j + 1) for ti in (i - 1, i, i + 1)]
        peb, keys = np.vstack([p for p, _ in near]), np.concatenate([k for _, k in near])
        ok = ((peb[:, 0] > x0 - reach) & (peb[:, 0] < x1 + reach) & (peb[:, 1] > y0 - reach)
              & (peb[:, 1] < y1 + reach))
        peb, keys = peb[ok], keys[ok]
        if len(peb) == 0:
            return bump, scale
        cx, cy, size, factor = peb.T
        half = int(np.ceil(reach / dx)) + 1
        ix0, iy0 = np.rint(cx / dx).astype(int), np.rint(cy / dx).astype(int)
        cells, heights, owners = [], [], []
        order = np.arange(len(peb))
        for oy in range(-half, half + 1):
            for ox in range(-half, half + 1):
                ix, iy = ix0 + ox, iy0 + oy
                ok = (ix >= gx[0]) & (ix <= gx[-1]) & (iy >= gy[0]) & (iy <= gy[-1])
                r = np.hypot(ix[ok] * dx - cx[ok], iy[ok] * dx - cy[ok]) / (size[ok] / 2)
                h = g.height_m * (size[ok] / g.diameter_m) * np.sqrt(np.clip(1.0 - r ** 2, 0.0, None))
                keep = h > 0
                cells.append(((iy[ok] - gy[0]) * len(gx) + (ix[ok] - gx[0]))[keep])
                heights.append(h[keep])
                owners.append(order[ok][keep])
        cells, heights, owners = map(np.concatenate, (cells, heights, owners))
        # Per vertex, the highest bump; on an exact tie, the pebble first in
        # global order (the smallest key).
        top = np.zeros(bump.size)
        np.maximum.at(top, cells, heights)
        tied = heights == top[cells]
        first = np.full(bump.size, np.iinfo(np.int64).max)
        np.minimum.at(first, cells[tied], keys[owners[tied]])
        win = tied & (keys[owners] == first[cells])
        bump.ravel()[cells[win]] = heights[win]
        scale.ravel()[cells[win]] = factor[owners[win]]
        return bump, scale

    # ------------------------------------------------------------ queries
    def height_at(self, x_m, y_m) -> np.ndarray:
        """z [m] of the meshed surface at (x, y): the plane of the lattice
        triangle holding the point (the mesh's own interpolation)."""
        x, y = np.asarray(x_m, float), np.asarray(y_m, float)
        flat_x, flat_y = x.ravel(), y.ravel()
        out = np.empty(flat_x.shape)
        ti, tj = self.tile_of(flat_x, flat_y)
        for key in set(zip(ti.tolist(), tj.tolist())):
            sel = (ti == key[0]) & (tj == key[1])
            out[sel] = _triangle_height(self.tile(*key), flat_x[sel], flat_y[sel], self.dx)
        return out.reshape(x.shape)

    def gravel_at(self, x_m, y_m) -> np.ndarray:
        """Whether a pebble stands at the lattice vertex nearest each point."""
        x, y = np.asarray(x_m, float).ravel(), np.asarray(y_m, float).ravel()
        gx, gy = np.rint(x / self.dx).astype(int), np.rint(y / self.dx).astype(int)
        n = self.tile_cells
        out = np.zeros(len(x), bool)
        for k in range(len(x)):
            t = self.tile(gx[k] // n, gy[k] // n)
            out[k] = t.gravel[gy[k] - (gy[k] // n) * n, gx[k] - (gx[k] // n) * n]
        return out


def _window(s: np.ndarray) -> np.ndarray:
    """cos(pi s / 2) on [0, 1], exactly 0 from s = 1 on (so a patch's weight
    vanishes exactly on the lines its neighbours' tiles share)."""
    return np.where(s >= 1.0, 0.0, np.cos(0.5 * np.pi * np.minimum(s, 1.0)))


def _dig(hf: Heightfield, pit: Pit, dx: float) -> None:
    """Apply one pit: a hole's steep wall (one cell wide) or a crater bowl."""
    X, Y = np.meshgrid(hf.x_m, hf.y_m)
    r = np.hypot(X - pit.x_m, Y - pit.y_m)
    if pit.kind == "crater":
        add_craters(hf, np.array([[pit.x_m, pit.y_m]]), np.array([pit.diameter_m]),
                    (pit.depth_m + pit.rim_height_m) / pit.diameter_m, pit.rim_height_m / pit.diameter_m)
        return
    hf.z_m -= pit.depth_m * np.clip((pit.diameter_m / 2 - r) / dx + 0.5, 0.0, 1.0)


def _triangle_height(tile: Tile, x: np.ndarray, y: np.ndarray, dx: float) -> np.ndarray:
    """Heights on the two triangles (a, b, d) and (a, d, c) of each lattice
    cell, as :func:`~slsim.world.heightfield.grid_mesh` cuts them."""
    n = len(tile.x_m) - 1
    u = (x - tile.x_m[0]) / dx
    v = (y - tile.y_m[0]) / dx
    ix = np.clip(np.floor(u).astype(int), 0, n - 1)
    iy = np.clip(np.floor(v).astype(int), 0, n - 1)
    fu, fv = u - ix, v - iy
    z = tile.z_m
    za, zb, zc, zd = z[iy, ix], z[iy, ix + 1], z[iy + 1, ix], z[iy + 1, ix + 1]
    lower = fu >= fv
    return np.where(lower, za + fu * (zb - za) + fv * (zd - zb), za + fv * (zc - za) + fu * (zd - zc))
