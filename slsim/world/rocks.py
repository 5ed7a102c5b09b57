"""Closed rock meshes of the four obstacle classes of [SEED000] Fig. 10.

* ``large_angular``: a faceted convex hull of 14-22 points on a flattened
  ellipsoid (polar-region boulders);
* ``ejecta_block``: a blocky box with chipped corners;
* ``small_angular``: a hull of 8-12 points, sharper and smaller;
* ``aggregate``: 3-6 small angular rocks clustered together.

Each generator returns closed (watertight) meshes in a local frame whose
base is at z = 0 and whose largest horizontal extent is ``size_m``.
"""

from __future__ import annotations

import numpy as np
import trimesh


def _hull(points: np.ndarray) -> trimesh.Trimesh:
    return trimesh.convex.convex_hull(points)


def _normalise(mesh: trimesh.Trimesh, size_m: float) -> trimesh.Trimesh:
    lo, hi = mesh.bounds
    extent = max(hi[0] - lo[0], hi[1] - lo[1])
    mesh = mesh.copy()
    mesh.apply_translation([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])
    mesh.apply_scale(size_m / extent)
    return mesh


def _ellipsoid_points(rng: np.random.Generator, n: int, aspect: tuple[float, float, float]) -> np.ndarray:
    v = rng.standard_normal((n, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return v * np.asarray(aspect) * rng.uniform(0.8, 1.0, (n, 1))


def large_angular(rng: np.random.Generator, size_m: float) -> list[trimesh.Trimesh]:
    pts = _ellipsoid_points(rng, int(rng.integers(14, 23)), (1.0, rng.uniform(0.7, 1.0), rng.uniform(0.5, 0.75)))
    return [_normalise(_hull(pts), size_m)]


def small_angular(rng: np.random.Generator, size_m: float) -> list[trimesh.Trimesh]:
    pts = _ellipsoid_points(rng, int(rng.integers(8, 13)), (1.0, rng.uniform(0.6, 1.0), rng.uniform(0.5, 0.9)))
    return [_normalise(_hull(pts), size_m)]


def ejecta_block(rng: np.random.Generator, size_m: float) -> list[trimesh.Trimesh]:
    half = np.array([1.0, rng.uniform(0.6, 0.9), rng.uniform(0.4, 0.7)])
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float) * half
    # Chip each corner: replace it by three points pulled along its edges.
    chips = []
    for c in corners:
        for axis in range(3):
            p = c.copy()
            p[axis] -= np.sign(c[axis]) * half[axis] * rng.uniform(0.1, 0.35)
            chips.append(p)
    pts = np.asarray(chips) + rng.normal(0, 0.02, (len(chips), 3))
    return [_normalise(_hull(pts), size_m)]


def aggregate(rng: np.random.Generator, size_m: float) -> list[trimesh.Trimesh]:
    n = int(rng.integers(3, 7))
    parts = []
    for _ in range(n):
        part = small_angular(rng, size_m * rng.uniform(0.35, 0.55))[0]
        offset = rng.uniform(-0.3, 0.3, 2) * size_m
        part.apply_translation([offset[0], offset[1], 0.0])
        parts.append(part)
    lo = np.min([p.bounds[0] for p in parts], axis=0)
    hi = np.max([p.bounds[1] for p in parts], axis=0)
    scale = size_m / max(hi[0] - lo[0], hi[1] - lo[1])
    centre = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, 0.0])
    out = []
    for p in parts:
        p.apply_translation(-centre)
        p.apply_scale(scale)
        out.append(p)
    return out


ROCK_GENERATORS = {
    "large_angular": large_angular,
    "ejecta_block": ejecta_block,
    "small_angular": small_angular,
    "aggregate": aggregate,
}


def make_rock(rock_class: str, rng: np.random.Generator, size_m: float) -> list[trimesh.Trimesh]:
    """Closed meshes of one rock of ``rock_class`` (local frame, base at z = 0)."""
    return ROCK_GENERATORS[rock_class](rng, size_m)
