"""PIXL targets of [SEED001], built in the target's own plane frame.

Target frame: u, v in the plane (u along the projection of camera x), w
along the plane normal towards the camera. :func:`to_world` maps it into
the rover frame at the plane point where the rig's axis meets it.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh

from slsim.config.models import PixlTarget, SpectrumRef
from slsim.world.heightfield import fbm_surface, grid_mesh


def _quad(corners: np.ndarray) -> trimesh.Trimesh:
    return trimesh.Trimesh(corners, np.array([[0, 1, 2], [0, 2, 3]]), process=False)


def _rect(u0, u1, v0, v1, w=0.0) -> trimesh.Trimesh:
    return _quad(np.array([[u0, v0, w], [u1, v0, w], [u1, v1, w], [u0, v1, w]], float))


def _clip_half_plane(size: float, angle_rad: float, offset: tuple[float, float], keep_positive: bool):
    """Polygon of the square [-s/2, s/2]^2 on one side of a line through
    ``offset`` at ``angle_rad`` to u, triangulated as a fan."""
    h = size / 2
    square = [(-h, -h), (h, -h), (h, h), (-h, h)]
    n = np.array([-math.sin(angle_rad), math.cos(angle_rad)])
    o = np.asarray(offset)
    side = lambda p: float(np.dot(np.asarray(p) - o, n)) * (1 if keep_positive else -1)  # noqa: E731
    poly = []
    for a, b in zip(square, square[1:] + square[:1]):
        sa, sb = side(a), side(b)
        if sa >= 0:
            poly.append(a)
        if sa * sb < 0:
            t = sa / (sa - sb)
            poly.append(tuple(np.asarray(a) + t * (np.asarray(b) - np.asarray(a))))
    if len(poly) < 3:
        return None
    verts = np.array([[p[0], p[1], 0.0] for p in poly])
    faces = np.array([[0, i, i + 1] for i in range(1, len(poly) - 1)])
    return trimesh.Trimesh(verts, faces, process=False)


def edge_target(t: PixlTarget, bright_albedo: SpectrumRef) -> list[tuple[trimesh.Trimesh, SpectrumRef]]:
    """Black/white halves with an exactly sharp boundary ([SEED001] Fig. 14):
    the bright half has the surface's albedo (a number or a curve name), the
    dark half ``t.dark_albedo``."""
    a = math.radians(t.edge_angle_deg)
    out = []
    for keep, albedo in ((True, bright_albedo), (False, t.dark_albedo)):
        m = _clip_half_plane(t.size_m, a, t.offset_m, keep)
        if m is not None:
            out.append((m, albedo))
    return out


def step_target(t: PixlTarget) -> list[trimesh.Trimesh]:
    """A plane with a ``step_height_m`` step along v at u = offset_u: the
    u > offset half is raised towards the camera ([SEED001] Fig. 15)."""
    h, u0 = t.size_m / 2, t.offset_m[0]
    low = _rect(-h, u0, -h, h, 0.0)
    high = _rect(u0, h, -h, h, t.step_height_m)
    wall = _quad(np.array([[u0, -h, 0.0], [u0, h, 0.0], [u0, h, t.step_height_m], [u0, -h, t.step_height_m]]))
    return [trimesh.util.concatenate([low, high, wall])]


def abraded_basalt(t: PixlTarget, rng: np.random.Generator) -> list[trimesh.Trimesh]:
    """Rough basalt with a flat abraded disc cut ``abrasion_depth_m`` below
    the surrounding rock, and a dimple inside it ([SEED001] Fig. 20-21)."""
    n = int(round(t.size_m / t.grid_spacing_m)) + 1
    c = np.linspace(-t.size_m / 2, t.size_m / 2, n)
    U, V = np.meshgrid(c, c)
    W = fbm_surface((n, n), t.grid_spacing_m, t.rock_rms_height_m, 0.7, rng) + t.abrasion_depth_m
    uo, vo = t.offset_m
    r = np.hypot(U - uo, V - vo)
    W = np.where(r < t.abrasion_diameter_m / 2, 0.0, W)
    du, dv = t.dimple_offset_m
    rd = np.hypot(U - uo - du, V - vo - dv) / (t.dimple_diameter_m / 2)
    W = W - t.dimple_depth_m * np.where(rd < 1, 0.5 * (1 + np.cos(np.pi * rd)), 0.0)
    return [grid_mesh(U, V, W)]


def pebble_target(t: PixlTarget) -> list[trimesh.Trimesh]:
    """A plane with a sphere half sunk into it: the pebble stands
    ``pebble_radius_m`` proud of the plane at ``pebble_offset_m`` (plus the
    target's ``offset_m``)."""
    h, (uo, vo) = t.size_m / 2, t.offset_m
    plane = _rect(-h + uo, h + uo, -h + vo, h + vo)
    pebble = trimesh.creation.icosphere(subdivisions=4, radius=t.pebble_radius_m)
    pebble.apply_translation([uo + t.pebble_offset_m[0], vo + t.pebble_offset_m[1], 0.0])
    return [plane, pebble]


def target_frame(point_m: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """4x4 transform from target (u, v, w) to rover coordinates."""
    w = normal / np.linalg.norm(normal)
    u = np.cross([0.0, 1.0, 0.0], w)
    if np.linalg.norm(u) < 1e-9:
        u = np.array([1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(w, u)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = u, v, w, point_m
    return m
