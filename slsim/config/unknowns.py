"""The scene's unknowns (:class:`slsim.config.models.Unknown`): reading and
setting the fields they name, for provenance, sensitivity screening and
the field fit.

A field path is dotted; a list item is chosen by its ``name``
(``projectors.laser.power_w``), or by its index (``world.rocks.0.albedo``).
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel


class UnknownError(ValueError):
    """A path that names no number of the scene."""


def _step(node: Any, key: str, path: str) -> Any:
    if isinstance(node, list):
        for item in node:
            if getattr(item, "name", None) == key:
                return item
        if key.isdigit() and int(key) < len(node):
            return node[int(key)]
        names = [getattr(i, "name", None) for i in node]
        raise UnknownError(f"{path}: no item {key!r} (items: {', '.join(map(str, names))})")
    if not isinstance(node, BaseModel) or key not in type(node).model_fields:
        raise UnknownError(f"{path}: {key!r} is not a field here")
    return getattr(node, key)


def get_field(scene, path: str) -> float | None:
    """The number at ``path`` in ``scene``; None when a section on the way
    is switched off (``camera.speckle: null``: the input is not modelled)."""
    node = scene
    for key in path.split("."):
        node = _step(node, key, path)
        if node is None:
            return None
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        raise UnknownError(f"{path}: not a number ({node!r})")
    return float(node)


def _set(data: Any, keys: list[str], value: float, path: str) -> None:
    key, rest = keys[0], keys[1:]
    if isinstance(data, list):
        hits = [i for i, item in enumerate(data) if isinstance(item, dict) and item.get("name") == key]
        index = hits[0] if hits else int(key) if key.isdigit() and int(key) < len(data) else None
        if index is None:
            raise UnknownError(f"{path}: no item {key!r}")
        key = index
    elif not isinstance(data, dict) or key not in data:
        raise UnknownError(f"{path}: {key!r} is not set here")
    if rest:
        _set(data[key], rest, value, path)
    else:
        data[key] = value


def with_values(scene, values: dict[str, float]):
    """A copy of ``scene`` with each unknown (by name) set to its value in
    every field it names; validated again."""
    data = scene.model_dump()
    known = {u.name: u for u in scene.unknowns}
    for name, value in values.items():
        if name not in known:
            raise UnknownError(f"unknowns: no unknown {name!r} (known: {', '.join(known) or 'none'})")
        for path in known[name].fields:
            current = get_field(scene, path)
            if current is None:
                raise UnknownError(f"{path}: switched off in this scene (a section on the way is null)")
            _set(data, path.split("."), int(round(value)) if isinstance(current, int) and
                 float(current).is_integer() and float(value).is_integer() else float(value), path)
    return type(scene).model_validate(data)


def unknown_value(scene, name: str) -> float:
    """The value the scene holds for unknown ``name`` (its first field)."""
    for u in scene.unknowns:
        if u.name == name:
            return get_field(scene, u.fields[0])
    raise UnknownError(f"unknowns: no unknown {name!r}")


def check_unknowns(scene) -> None:
    """Every unknown's fields name numbers of the scene (raises ValueError
    naming the unknown). Fields set together may hold different values in
    a scene (an elliptical beam); the unknown's value is its first field's."""
    names = [u.name for u in scene.unknowns]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise ValueError(f"unknowns: names must be unique, repeated: {', '.join(dupes)}")
    for u in scene.unknowns:
        try:
            for p in u.fields:
                get_field(scene, p)
        except UnknownError as exc:
            raise ValueError(f"unknowns {u.name}: {exc}") from None


def fitted_to(scene, condition: str) -> bool:
    """Whether any of the scene's values was inferred from ``condition``'s field data."""
    return any(u.status == "inferred" and condition in u.fitted_to for u in scene.unknowns)


def provenance(scene) -> list[dict]:
    """The unknowns as records: name, fields, value, unit, prior, source,
    status, fitted_to, interval (what ``scene.json`` and the README show)."""
    return [{"name": u.name, "value": get_field(scene, u.fields[0]), "unit": u.unit, "prior": list(u.prior),
             "source": u.source, "status": u.status, "fitted_to": list(u.fitted_to),
             "interval": None if u.interval is None else list(u.interval), "fields": list(u.fields)}
            for u in scene.unknowns]
