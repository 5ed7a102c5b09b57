"""Seeded, deterministic scene geometry built as trimesh meshes.

:func:`build_world` turns a scene's ``world`` section into a
:class:`WorldModel`: a list of :class:`Body` (mesh + material) in the
rover frame (x right, y forward, z up; metres). Nothing here imports
Mitsuba; the render stage hands these meshes to it in memory.
"""

from slsim.world.build import Body, WorldModel, build_world, ground_height

__all__ = ["Body", "WorldModel", "build_world", "ground_height"]
