"""Paths and loaders the test modules share (conftest.py builds its
fixtures on these; import this module, never conftest)."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "scenes"


def load(name: str):
    """A shipped scene by name, loaded and validated."""
    from slsim.config import load_scene

    return load_scene(SCENES / f"{name}.yaml")


def with_overrides(raw: dict, overrides: dict):
    """A scene from its dumped dict ``raw`` with dotted-path ``overrides``
    (``{"world.terrain_mesh.grid_spacing_m": 0.05}``; digits index lists)."""
    from slsim.config.models import Scene

    for path, value in overrides.items():
        node, keys = raw, path.split(".")
        for k in keys[:-1]:
            node = node[int(k)] if k.isdigit() else node[k]
        node[int(keys[-1]) if keys[-1].isdigit() else keys[-1]] = value
    return Scene.model_validate(raw)


def detector_model(**overrides):
    """A plain test detector: 2e4 e- well, 10 e- read noise, K = 0.2 DN/e-,
    20 DN offset, 12 bits, no fixed patterns; ``overrides`` replace fields."""
    from slsim.camera import DetectorModel
    from slsim.config.models import Stages

    base = dict(full_well_e=2e4, read_noise_e=10.0, dark_current_e_per_s=0.0, gain_dn_per_e=0.2,
                black_offset_dn=20.0, adc_bits=12, prnu=0.0, dsnu=0.0, hot_pixel_fraction=0.0,
                hot_pixel_dark_current_e_per_s=0.0, fixed_pattern_seed=0, stages=Stages())
    base.update(overrides)
    return DetectorModel(**base)
