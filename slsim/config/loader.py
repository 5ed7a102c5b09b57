"""Read scene YAML files: ``extends:`` inheritance, validation, clear errors.

A scene file may start with ``extends: <path>`` (relative to the file).
The parent is loaded first and the child's mappings are merged into it
key by key. Lists of named mappings (``projectors``) merge item by item on
``name`` (a new name is appended); other lists and scalars replace the
parent's. So a day and a night variant differ only in what differs.

Every problem is reported as a :class:`ConfigError` naming the file that
set the offending value, the dotted field path and the problem
(``<file>: <field>: <problem>``, one line each). Besides the typed model
(:mod:`.models`: unknown keys, types, ranges, no NaN/inf, no booleans for
numbers nor numbers for switches, a Sun above the horizon, fractions in
[0, 1]) :func:`load_scene` refuses, before anything is rendered:

* duplicate keys in a YAML mapping (YAML would keep the last silently);
* files that are not UTF-8 text;
* unknown spectrum names, malformed curve files, and curves outside
  [0, 1] where a reflectance, transmittance or QE is expected;
* Sun spectra under the Earth's atmosphere on the Moon or Mars;
* beam fans so wide that grating orders are evanescent;
* a central beam that never meets the ground or target (or a camera
  that views the terrain plane from behind, or a projector below it);
* a laser line (+/- 4 line widths) where QE x filter x lens is zero;
* a sensor whose render would not fit in physical memory
  (:func:`slsim.config.checks.render_memory_bytes`), unless the scene is
  loaded for a closed-form command (``render=False``).

Values that are valid but look like the wrong unit raise a
:class:`ConfigWarning` (same message format) instead; see
:data:`slsim.config.checks.UNIT_WARNINGS` for the rules.
"""

from __future__ import annotations

import difflib
import warnings
from pathlib import Path
from typing import Any, Iterable

import numpy as np
import yaml
from pydantic import BaseModel, ValidationError

from slsim.config.checks import render_problems, scene_problems, unit_warnings
from slsim.config.models import Scene

EXTENDS_KEY = "extends"
#: Scene fields that name a spectral curve (checked against ``spectra/``),
#: with what the curve is (``None``: a relative spectrum, any scale).
SPECTRUM_FIELDS = (
    (("camera", "sensor", "quantum_efficiency"), "quantum efficiency"),
    (("camera", "lens", "transmission"), "transmittance"),
    (("camera", "filter"), "transmittance"),
    (("terrain", "surface", "albedo"), "reflectance"),
    (("leds", "spectrum"), None),
)

class ConfigWarning(UserWarning):
    """A valid scene value that looks like a mistake (usually a unit).
    ``str()`` is ``<file>: <field>: <problem>``."""


class ConfigError(ValueError):
    """An invalid scene file. ``str()`` is the message shown to users."""

    def __init__(self, problems: Iterable[tuple[str, str, str]]):
        self.problems = list(problems)
        super().__init__("\n".join(f"{f}: {field}: {msg}" for f, field, msg in self.problems))


def _read_yaml(path: Path) -> dict:
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ConfigError([(str(path), "(file)", exc.strerror or str(exc))]) from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise ConfigError([(str(path), f"line {line}", f"not UTF-8 text (byte 0x{data[exc.start]:02x}); "
                                                      "save the file as UTF-8")]) from None
    loader = yaml.SafeLoader(text)
    try:
        node = loader.get_single_node()
        dupes = _duplicate_keys(node) if node is not None else []
        if dupes:
            raise ConfigError([(str(path), _format_loc(loc),
                                f"duplicate key {loc[-1]!r} at {at} (first at {first}); "
                                "YAML would silently keep the last one") for loc, at, first in dupes])
        data = loader.construct_document(node) if node is not None else None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "(yaml)"
        problem = getattr(exc, "problem", None) or str(exc)
        raise ConfigError([(str(path), where, f"invalid YAML: {problem}")]) from None
    finally:
        loader.dispose()
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError([(str(path), "(top level)", "a scene file must be a mapping of keys")])
    return data


def _duplicate_keys(node: yaml.Node, loc: tuple = (), seen: set | None = None) -> list[tuple[tuple, str, str]]:
    """(path, where, where first) of every key repeated in a mapping of the
    composed document (``<<`` merge keys excepted): "line N", with the
    column where both are on one line (flow mappings)."""
    seen = set() if seen is None else seen
    if id(node) in seen:  # aliases
        return []
    seen.add(id(node))
    out = []
    if isinstance(node, yaml.MappingNode):
        first: dict[tuple, yaml.Mark] = {}
        for key, value in node.value:
            if key.tag == "tag:yaml.org,2002:merge" or not isinstance(key, yaml.ScalarNode):
                out += _duplicate_keys(value, loc, seen)
                continue
            mark, ident = key.start_mark, (key.tag, key.value)
            if ident in first:
                prev = first[ident]
                if prev.line == mark.line:
                    at = f"line {mark.line + 1}, column {mark.column + 1}"
                    was = f"column {prev.column + 1}"
                else:
                    at, was = f"line {mark.line + 1}", f"line {prev.line + 1}"
                out.append((loc + (key.value,), at, was))
            else:
                first[ident] = mark
            out += _duplicate_keys(value, loc + (key.value,), seen)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            out += _duplicate_keys(item, loc + (i,), seen)
    return out


def _merge(base: dict, override: dict, origin: dict, source: str, prefix: tuple = (),
           added: dict | None = None) -> dict:
    """Recursively merge ``override`` into a copy of ``base``, recording in
    ``origin`` which file set each path (and in ``added`` the named-list
    entries a file introduced)."""
    out = dict(base)
    for key, value in override.items():
        path = prefix + (key,)
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value, origin, source, path, added)
        elif _named_items(value) and _named_items(out.get(key)):
            out[key] = _merge_named(out[key], value, origin, source, path, added)
        else:
            out[key] = value
            for p in [p for p in origin if p[: len(path)] == path]:
                del origin[p]
            origin[path] = source
    return out


def _named_items(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(
        isinstance(v, dict) and isinstance(v.get("name"), str) for v in value)


def _merge_named(base: list, override: list, origin: dict, source: str, prefix: tuple,
                 added: dict | None = None) -> list:
    out = list(base)
    parent_names = [item["name"] for item in base]
    index = {item["name"]: i for i, item in enumerate(out)}
    for item in override:
        i = index.setdefault(item["name"], len(out))
        if i == len(out):
            out.append({})
            # A new entry belongs to the file that adds it: its missing
            # fields are that file's fault, not the parent's.
            origin[prefix + (i,)] = source
            if added is not None:
                added[prefix + (i,)] = (item["name"], parent_names)
        out[i] = _merge(out[i], item, origin, source, prefix + (i,), added)
    return out


def _load_raw(path: Path, origin: dict, chain: tuple[Path, ...] = (), added: dict | None = None) -> dict:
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
        merged = _load_raw(parent, origin, chain + (path,), added)
    return _merge(merged, data, origin, str(path), (), added)


def _format_loc(loc: tuple) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


_UNION_MEMBER_TAGS = {"float", "str", "int", "bool", "row", "grid", "Sun", "LedBank", "Hazard",
                      "none", "constrained-float", "Protocol"}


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
        if isinstance(err["input"], bool) and kind in ("string_type", "literal_error", "enum"):
            msg += "; YAML reads unquoted yes/no/on/off/true/false as booleans: quote the value"
        elif isinstance(err["input"], bool) and loc == ("environment", "sun"):
            msg += "; night, with no Sun, is `sun: null`"
    return msg


def _origin_of(loc: tuple, origin: dict, default: str) -> str:
    """The file that last set ``loc``, a parent of it or a key below it
    (``origin`` is in merge order: children after their parents)."""
    found = default
    for key, source in origin.items():
        if key[: len(loc)] == loc or loc[: len(key)] == key:
            found = source
    return found


def load_scene(path: str | Path, render: bool = True) -> Scene:
    """Load and validate a scene file (following ``extends:``).

    Raises :class:`ConfigError` for anything invalid (see the module
    docstring) and warns with :class:`ConfigWarning` for values that look
    like the wrong unit. ``render=False`` loads a scene for the closed-form
    commands (design, budget, sweep): what only a render needs (the memory
    check) is not asked of it.
    """
    path = Path(path)
    shown = str(path)
    if not path.is_file():
        raise ConfigError([(shown, "(file)", "no such scene file")])
    origin: dict[tuple, str] = {}
    added: dict[tuple, tuple[str, list[str]]] = {}
    raw = _load_raw(path, origin, added=added)
    origin = {k: (shown if v == str(path.resolve()) else _relative(v)) for k, v in origin.items()}
    try:
        scene = Scene.model_validate(raw)
    except ValidationError as exc:
        problems, seen, hinted = [], set(), set()
        for err in exc.errors():
            loc = _clean_loc(tuple(err["loc"]))
            key = (loc, err["type"] if err["type"] in ("missing", "extra_forbidden") else "")
            if key[0] in {s[0] for s in seen}:
                continue  # one message per field, even if several union members failed
            seen.add(key)
            msg = _describe(err, loc)
            entry = next((a for a in added if loc[: len(a)] == a), None)
            if entry is not None and entry not in hinted:
                hinted.add(entry)
                msg += _new_entry_hint(entry, *added[entry])
            problems.append((_origin_of(loc, origin, shown), _format_loc(loc), msg))
        raise ConfigError(problems) from None
    _check_spectra(raw, origin, shown)
    found = scene_problems(scene) + (render_problems(scene) if render else [])
    refused = {loc for loc, _ in found}
    for loc, problem in unit_warnings(scene):
        if loc not in refused:  # an error on the field already says it
            warnings.warn(ConfigWarning(f"{_origin_of(loc, origin, shown)}: {_format_loc(loc)}: {problem}"),
                          stacklevel=2)
    if found:
        raise ConfigError([(_origin_of(loc, origin, shown), _format_loc(loc), problem) for loc, problem in found])
    return scene


def _new_entry_hint(entry: tuple, name: str, parent_names: list[str]) -> str:
    close = difflib.get_close_matches(name, parent_names, n=1)
    listing = ", ".join(repr(n) for n in parent_names)
    guess = f"; did you mean {close[0]!r}?" if close else ""
    return (f" ({_format_loc(entry[:-1])} entry {name!r} is new in this file -- the parent has {listing}; "
            f"a name that matches none adds an entry instead of changing one{guess})")


def _relative(p: str) -> str:
    try:
        return str(Path(p).relative_to(Path.cwd()))
    except ValueError:
        return p


def _node_at(raw: Any, loc: tuple) -> Any:
    node = raw
    for part in loc:
        if isinstance(part, int):
            node = node[part] if isinstance(node, list) and part < len(node) else None
        else:
            node = node.get(part) if isinstance(node, dict) else None
    return node


def _check_spectra(raw: dict, origin: dict, shown: str) -> None:
    """Every named curve must load; curves standing for a reflectance,
    transmittance or QE must stay within [0, 1]."""
    from slsim.spectral import SpectrumError, load_curve

    problems = []
    rocks = (raw.get("world") or {}).get("rocks") or []
    rock_fields = tuple((("world", "rocks", i, "albedo"), "reflectance")
                        for i in range(len(rocks)) if isinstance(rocks, list))
    for loc, kind in SPECTRUM_FIELDS + rock_fields:
        name = _node_at(raw, loc)
        if not isinstance(name, str):
            continue
        try:
            curve = load_curve(name)
        except SpectrumError as exc:
            problems.append((_origin_of(loc, origin, shown), _format_loc(loc), str(exc)))
            continue
        values = curve.values
        if kind is not None and (values.min() < 0 or values.max() > 1):
            i = int(np.argmax(np.abs(values - 0.5)))
            problems.append((_origin_of(loc, origin, shown), _format_loc(loc),
                             f"curve {name!r} reaches {values[i]:g} at {curve.wavelengths_nm[i]:g} nm; "
                             f"a {kind} must lie in [0, 1]"))
    if problems:
        raise ConfigError(problems)
