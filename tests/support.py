"""Paths and loaders the test modules share (conftest.py builds its
fixtures on these; import this module, never conftest)."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "scenes"


def load(name: str):
    """A shipped scene by name, loaded and validated."""
    from slsim.config import load_scene

    return load_scene(SCENES / f"{name}.yaml")
