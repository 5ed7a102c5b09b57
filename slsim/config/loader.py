"""Read scene YAML files: ``extends:`` inheritance, validation, clear errors.

A scene file may start with ``extends: <path>`` (relative to the file).
The parent is loaded first and the child's mappings are merged into it
key by key. Lists of named mappings (``projectors``) merge item by item on
``name`` (a new name is appended); other lists and scalars replace the
parent's. So a day and a night variant differ only in what differs.

Every problem is reported as a :class:`ConfigError` naming the file that
set the offending value, the dotted field path and the problem.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable

import yaml
from pydantic import BaseModel, ValidationError

from slsim.config.models import Scene

EXTENDS_KEY = "extends"
#: Scene fields that name a spectral curve (checked against ``spectra/``).
SPECTRUM_FIELDS = (
    ("camera", "sensor", "quantum_efficiency"),
    ("camera", "lens", "transmission"),
    ("camera", "filter"),
    ("terrain", "surface", "albedo"),
    ("leds", "spectrum"),
)


class ConfigError(ValueError):
    """An invalid scene file. ``str()`` is the message shown to users."""

    def __init__(self, problems: Iterable[tuple[str, str, str]]):
        self.problems = list(problems)
        super().__init__("\n".join(f"{f}: {field}: {msg}" for f, field, msg in self.problems))


def _read_yaml(path: Path) -> dict:
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError([(str(path), "(file)", exc.strerror or str(exc))]) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "(yaml)"
        problem = getattr(exc, "problem", None) or str(exc)
        raise ConfigError([(str(path), where, f"invalid YAML: {problem}")]) from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError([(str(path), "(top level)", "a scene file must be a mapping of keys")])
    return data


def _merge(base: dict, override: dict, origin: dict, source: str, prefix: tuple = ()) -> dict:
    """Recursively merge ``override`` into a copy of ``base``, recording in
    ``origin`` which file set each path."""
    out = dict(base)
    for key, value in override.items():
        path = prefix + (key,)
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value, origin, source, path)
        elif _named_items(value) and _named_items(out.get(key)):
            out[key] = _merge_named(out[key], value, origin, source, path)
        else:
            out[key] = value
            for p in [p for p in origin if p[: len(path)] == path]:
                del origin[p]
            origin[path] = source
    return out


def _named_items(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(
        isinstance(v, dict) and isinstance(v.get("name"), str) for v in value)


def _merge_named(base: list, override: list, origin: dict, source: str, prefix: tuple) -> list:
    out = list(base)
    index = {item["name"]: i for i, item in enumerate(out)}
    for item in override:
        i = index.setdefault(item["name"], len(out))
        if i == len(out):
            out.append({})
        out[i] = _merge(out[i], item, origin, source, prefix + (i,))
    return out


def _load_raw(path: Path, origin: dict, chain: tuple[Path, ...] = ()) -> dict:
    path = path.resolve()
    if path in chain:
        cycle = " -> ".join(str(p) for p in chain + (path,))
        raise ConfigError([(str(path), EXTENDS_KEY, f"circular extends: {cycle}")])
    data = _read_yaml(path)
    parent_ref = data.pop(EXTENDS_KEY, None)
    merged: dict = {}
    if parent_ref is not None:
        if not isinstance(parent_ref, str):
            raise ConfigError([(str(path), EXTENDS_KEY, "must be a path to another scene file")])
        parent = (path.parent / parent_ref)
        if not parent.is_file():
            raise ConfigError([(str(path), EXTENDS_KEY, f"no such file {parent_ref!r}")])
        merged = _load_raw(parent, origin, chain + (path,))
    return _merge(merged, data, origin, str(path))


def _format_loc(loc: tuple) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


_UNION_MEMBER_TAGS = {"float", "str", "int", "bool", "row", "grid", "Sun", "LedBank", "Hazard",
                      "none", "constrained-float"}


def _clean_loc(loc: tuple) -> tuple:
    return tuple(p for p in loc if not (isinstance(p, str) and
                                        (p in _UNION_MEMBER_TAGS or "[" in p)))


def _allowed_keys(loc: tuple) -> list[str]:
    """Field names valid at the parent of ``loc`` (best effort)."""
    model: Any = Scene
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        field = getattr(model, "model_fields", {}).get(part)
        if field is None:
            return []
        model = _model_of(field.annotation)
        if model is None:
            return []
    return sorted(getattr(model, "model_fields", {}))


def _model_of(annotation: Any):
    import typing

    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        found = _model_of(arg)
        if found is not None:
            return found
    return None


def _describe(err: dict, loc: tuple) -> str:
    kind = err["type"]
    if kind == "extra_forbidden":
        allowed = _allowed_keys(loc)
        return "unknown key" + (f" (allowed here: {', '.join(allowed)})" if allowed else "")
    if kind == "missing":
        return "required field is missing"
    msg = err["msg"].removeprefix("Value error, ")
    msg = msg[0].lower() + msg[1:]
    if "input" in err and not isinstance(err["input"], dict):
        msg += f" (got {err['input']!r})"
    return msg


def _origin_of(loc: tuple, origin: dict, default: str) -> str:
    """The file that last set ``loc``, a parent of it or a key below it
    (``origin`` is in merge order: children after their parents)."""
    found = default
    for key, source in origin.items():
        if key[: len(loc)] == loc or loc[: len(key)] == key:
            found = source
    return found


def load_scene(path: str | Path) -> Scene:
    """Load and validate a scene file (following ``extends:``)."""
    path = Path(path)
    shown = str(path)
    if not path.is_file():
        raise ConfigError([(shown, "(file)", "no such scene file")])
    origin: dict[tuple, str] = {}
    raw = _load_raw(path, origin)
    origin = {k: (shown if v == str(path.resolve()) else _relative(v)) for k, v in origin.items()}
    try:
        scene = Scene.model_validate(raw)
    except ValidationError as exc:
        problems, seen = [], set()
        for err in exc.errors():
            loc = _clean_loc(tuple(err["loc"]))
            key = (loc, err["type"] if err["type"] in ("missing", "extra_forbidden") else "")
            if key[0] in {s[0] for s in seen}:
                continue  # one message per field, even if several union members failed
            seen.add(key)
            problems.append((_origin_of(loc, origin, shown), _format_loc(loc), _describe(err, loc)))
        raise ConfigError(problems) from None
    _check_spectra(raw, origin, shown)
    return scene


def _relative(p: str) -> str:
    try:
        return str(Path(p).relative_to(Path.cwd()))
    except ValueError:
        return p


def _check_spectra(raw: dict, origin: dict, shown: str) -> None:
    from slsim.spectral import SpectrumError, load_curve

    problems = []
    rocks = (raw.get("world") or {}).get("rocks") or []
    rock_fields = tuple(("world", "rocks", i, "albedo") for i in range(len(rocks)) if isinstance(rocks, list))
    for loc in SPECTRUM_FIELDS + rock_fields:
        node: Any = raw
        for part in loc:
            if isinstance(part, int):
                node = node[part] if isinstance(node, list) and part < len(node) else None
            else:
                node = node.get(part) if isinstance(node, dict) else None
        if isinstance(node, str):
            try:
                load_curve(node)
            except SpectrumError as exc:
                problems.append((_origin_of(loc, origin, shown), _format_loc(loc), str(exc)))
    if problems:
        raise ConfigError(problems)
