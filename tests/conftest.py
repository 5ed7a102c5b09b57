"""Shared fixtures: the shipped scenes, scene variants, built render scenes.

Markers (registered in pyproject.toml): ``render`` for tests that render
with Mitsuba, ``slow`` for the few that take more than a few seconds.
``pytest -m "not slow"`` runs the quick set.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from support import ROOT, SCENES, load, with_overrides


class SceneKit:
    """Factories for test scenes (a fixture, so tests need no imports)."""

    root = ROOT
    scenes_dir = SCENES

    @staticmethod
    def load(name: str):
        return load(name)

    @staticmethod
    def variant(name: str, **overrides):
        """A shipped scene on flat ground (``world: {seed: 0}``) with
        incoherent dots (``camera.speckle: null``: the physics checks built
        on it compare with incoherent optics; ``test_speckle.py`` turns it
        on) and dotted overrides, e.g.
        ``variant("pixl_dense", **{"leds.enabled": True})``."""
        raw = load(name).model_dump()
        raw["world"] = {"seed": 0}
        raw["camera"]["speckle"] = None
        return with_overrides(raw, overrides)

    @staticmethod
    def small(scene, width: int, height: int, keep_fov: bool = True):
        """The same scene on a smaller sensor; ``keep_fov`` scales the focal
        length so the field of view (and so cos^4 and every off-axis term)
        stays the real one."""
        from slsim.config.models import Scene

        raw = scene.model_dump()
        s = raw["camera"]["sensor"]
        if keep_fov:
            raw["camera"]["lens"]["focal_length_mm"] *= width / s["width_px"]
        s["width_px"], s["height_px"] = width, height
        return Scene.model_validate(raw)

    @staticmethod
    def build(scene):
        from slsim.render.scene import RenderScene
        from slsim.world import build_world

        return RenderScene(scene, build_world(scene))


@pytest.fixture(scope="session")
def scene_kit() -> SceneKit:
    return SceneKit()


@pytest.fixture(scope="session")
def scene_dir() -> Path:
    return SCENES


@pytest.fixture(scope="session")
def renderer():
    """The Mitsuba variant, chosen once (skips the test without Mitsuba)."""
    pytest.importorskip("mitsuba")
    from slsim.render.variant import ensure_variant

    return ensure_variant()
