"""Seeded, deterministic scene geometry built as trimesh meshes.

:func:`build_world` turns a scene's ``world`` section into a
:class:`WorldModel`: a list of :class:`Body` (mesh + material) in the
world frame (the rover frame at frame 0: x right, y forward, z up;
metres) around a rover at given stations. Terrain and obstacles are
defined over the whole plane (:mod:`slsim.world.field`,
:mod:`slsim.world.obstacles`), so a :class:`WorldBuilder` can build any
region of a long traverse. Nothing here imports Mitsuba; the render stage
hands these meshes to it in memory.
"""

from slsim.world.build import Body, LitRegion, WorldBuilder, WorldModel, build_world, ground_height

__all__ = ["Body", "LitRegion", "WorldBuilder", "WorldModel", "build_world", "ground_height"]
