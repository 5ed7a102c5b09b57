"""Grid runs kept on disk by value (``slsim fit``, ``slsim predict``).

A rendered point of a grid is named by its values
(:func:`point_name`, ``beam_waist=0.75,gravel_albedo_spread=0.1``), never
by its position, so a grid can grow (a value added at its edge or between
two) and every set and scored cell already made is found again. Each
scored cell is kept as one JSON file with a digest of what it depends on
(:func:`cell_key`): a rerun resumes from the cells it finds, and a cell made
for another scene, frame count, seed, crop, power or threshold is refused
(:class:`StaleCell`), never reused.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from slsim.config.models import Scene


class StaleCell(ValueError):
    """A kept cell made for another scene, frame count, seed, crop, power or threshold."""


def point_name(values: dict[str, float]) -> str:
    """A rendered point's folder name: each unknown and its value, by name
    (``beam_waist=0.75,gravel_albedo_spread=0.1``)."""
    return ",".join(f"{name}={float(v):.6g}" for name, v in sorted(values.items()))


def set_folder(out: Path, values: dict[str, float], condition: str) -> Path:
    """Where a grid run keeps ``condition``'s set at the rendered ``values``: ``OUT/sets/<point>/<condition>``."""
    return Path(out) / "sets" / point_name(values) / condition


def own_values(scene: Scene, values: dict[str, float]) -> dict[str, float]:
    """The ``values`` of the unknowns ``scene`` has (a condition is made at its own unknowns only)."""
    return {n: v for n, v in values.items() if any(u.name == n for u in scene.unknowns)}


def cell_key(scene: Scene, values: dict[str, float], frames: int, seed: int, crop: str | None, **extra) -> str:
    """What a scored cell depends on, as a SHA-256 digest: the scene at its
    own ``values`` (as its frames depend on it), the set's frames, seed and
    crop, and ``extra`` (the power, a threshold)."""
    from slsim.config.unknowns import with_values
    from slsim.pipeline.sets import rendered_scene
    from slsim.products.io import to_json

    what = {"scene": rendered_scene(with_values(scene, own_values(scene, values))), "frames": frames, "seed": seed,
            "crop": crop, **extra}
    return hashlib.sha256(to_json(what).encode()).hexdigest()


def read_cell(path: Path, key: str, needs: tuple[str, ...] = ()) -> dict | None:
    """The cell kept at ``path``, less its key (None: none yet);
    :class:`StaleCell` when it was made for another ``key`` or lacks a field
    of ``needs``."""
    path = Path(path)
    if not path.is_file():
        return None
    cell = json.loads(path.read_text())
    if cell.get("key") != key or any(n not in cell for n in needs):
        raise StaleCell(f"{path}: scored for another scene, fit point, frame count, seed or crop; "
                        "give a new -o (or remove its cells and sets)")
    return {k: v for k, v in cell.items() if k != "key"}


def write_cell(path: Path, cell: dict, key: str) -> None:
    """Keep ``cell`` at ``path`` with its ``key`` (written whole or not at all)."""
    from slsim.products.atomic import committed_files

    with committed_files(Path(path)) as (tmp,):
        tmp.write_text(json.dumps({**cell, "key": key}) + "\n")
