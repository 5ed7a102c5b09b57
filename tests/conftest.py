from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "scenes"


@pytest.fixture(scope="session")
def scene_dir() -> Path:
    return SCENES


def load(name: str):
    from slsim.config import load_scene

    return load_scene(SCENES / f"{name}.yaml")
