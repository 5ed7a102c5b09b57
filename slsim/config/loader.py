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
  (:func:`render_memory_bytes`).

Values that are valid but look like the wrong unit raise a
:class:`ConfigWarning` (same message format) instead; see
:data:`UNIT_WARNINGS` for the rules.
"""

from __future__ import annotations

import difflib
import math
import os
import warnings
from pathlib import Path
from typing import Any, Iterable

import numpy as np
import yaml
from pydantic import BaseModel, ValidationError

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

#: The unit heuristics behind :class:`ConfigWarning`: (field, rule, likely
#: mistake). Angles of fans and mounts below 1 deg are rare, radians typed
#: as degrees are not (28 deg = 0.49 rad). Roll, yaw and Sun elevation are
#: not checked: small values there are ordinary.
UNIT_WARNINGS = (
    ("projectors[i].wavelength_nm", "< 100", "micrometres typed as nm (0.66 for 660)"),
    ("rig.pitch_deg", "0 < x < 1", "radians typed as degrees"),
    ("projectors[i].beams.inter_beam_angle_deg, pitch_x_deg, pitch_y_deg", "< 1", "radians"),
    ("projectors[i].toe_in_x_deg, toe_in_y_deg", "0 < |x| < 1", "radians"),
    ("projectors[i].power_w", "> 10", "milliwatts typed as W"),
    ("projectors[i].waist_radius_x_mm, waist_radius_y_mm", "> 50", "micrometres typed as mm"),
    ("camera.sensor.pixel_pitch_x_um, pixel_pitch_y_um", "< 0.5", "millimetres typed as um"),
    ("camera.lens.focal_length_mm", "< 0.1", "metres typed as mm"),
    ("rig.baseline_m", "> 5", "millimetres or centimetres typed as m"),
    ("rig.slant_range_m", "> 50", "millimetres or centimetres typed as m"),
)

#: Memory per pixel of a render (see :func:`render_memory_bytes`): one
#: float32 [e-/s] for each pass, kept for the whole render.
PASS_BYTES_PER_PIXEL = 4
#: Mitsuba's film while a pass renders (four float32 accumulators: a
#: 100000 x 100000 px sensor failed on a 149 GiB = 16 B/px allocation).
FILM_BYTES_PER_PIXEL = 16
#: float64 working frames of exposure and the detector chain (mean signal,
#: charge, noise, digital numbers).
WORKING_FRAMES_FLOAT64 = 4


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


def load_scene(path: str | Path) -> Scene:
    """Load and validate a scene file (following ``extends:``).

    Raises :class:`ConfigError` for anything invalid (see the module
    docstring) and warns with :class:`ConfigWarning` for values that look
    like the wrong unit.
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
    found = _scene_problems(scene)
    refused = {loc for loc, _ in found}
    for loc, problem in _unit_warnings(scene):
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


# --------------------------------------------------------------------------- checks on the typed scene
def physical_memory_bytes() -> int | None:
    """This machine's physical memory (``None`` where the OS does not say)."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):
        return None


def render_memory_bytes(scene: Scene) -> int:
    """Estimated peak memory [bytes] of rendering and exposing ``scene``.

    Per pixel: one float32 [e-/s] per pass kept for the whole render
    (:data:`PASS_BYTES_PER_PIXEL` x the number of passes: Sun, sky,
    one per projector, LEDs), Mitsuba's film of the pass being rendered
    (:data:`FILM_BYTES_PER_PIXEL`) and a handful of float64 working frames
    of exposure and the detector chain (:data:`WORKING_FRAMES_FLOAT64`).
    A lower bound: geometry, textures and Python copies come on top.
    """
    sensor = scene.camera.sensor
    per_pixel = (PASS_BYTES_PER_PIXEL * len(_pass_names(scene)) + FILM_BYTES_PER_PIXEL
                 + 8 * WORKING_FRAMES_FLOAT64)
    return sensor.width_px * sensor.height_px * per_pixel


def _gib(n: float) -> str:
    return f"{n / 2**30:.3g} GiB"


def _scene_problems(scene: Scene) -> list[tuple[tuple, str]]:
    """Faults of a scene that validates field by field but cannot be
    designed or rendered: (field path, problem)."""
    problems = _sun_problems(scene) + _geometry_problems(scene) + _response_problems(scene)
    need, have = render_memory_bytes(scene), physical_memory_bytes()
    if have and need > have:
        s, n = scene.camera.sensor, len(_pass_names(scene))
        problems.append((("camera", "sensor", "width_px"),
                         f"a {s.width_px} x {s.height_px} px sensor needs about {_gib(need)} to render "
                         f"(estimate: {n} float32 pass{'es' if n != 1 else ''} plus working frames), more "
                         f"than this machine's {_gib(have)} of physical memory"))
    return problems


def _pass_names(scene: Scene) -> list[str]:
    from slsim.products.passes import scene_pass_names

    return scene_pass_names(scene)


def _sun_problems(scene: Scene) -> list[tuple[tuple, str]]:
    from slsim.physics.sunlight import TERRESTRIAL_SPECTRA

    sun, body = scene.environment.sun, scene.environment.body
    if sun is not None and sun.spectrum in TERRESTRIAL_SPECTRA and body != "earth":
        where = {"moon": "the Moon", "mars": "Mars"}.get(body, body)
        return [(("environment", "sun", "spectrum"),
                 f"{sun.spectrum!r} is a spectrum under the Earth's atmosphere; on {where} use "
                 f"blackbody or astm_g173_extraterrestrial")]
    return []


def _geometry_problems(scene: Scene) -> list[tuple[tuple, str]]:
    """Beam fans that cannot exist, and central beams that never meet the
    ground or target (the checks of the design's central-dot geometry)."""
    from slsim.rig import (beam_directions_projector, central_ground_point, grating_orders,
                           grating_period_nm, intersect_plane, rig_pose)

    rig, terrain = scene.rig, scene.terrain
    pose = rig_pose(rig)
    normal = terrain.normal
    ground = central_ground_point(rig)
    slope = (f" with terrain.slope_deg {terrain.slope_deg:g} towards azimuth {terrain.slope_azimuth_deg:g}"
             if terrain.slope_deg else "")
    if pose.camera_to_rover[:, 2] @ normal >= 0:
        return [(("rig", "pitch_deg"), f"the optical axis (pitch_deg {rig.pitch_deg:g}{slope}) meets the "
                                       "terrain plane from behind: the camera would look at the underside "
                                       "of the ground")]
    if (pose.projector_position_m - ground) @ normal <= 0:
        return [(("rig", "baseline_m"), f"the projector, {rig.baseline_m:g} m along camera +x (roll_deg "
                                        f"{rig.roll_deg:g}{slope}), sits on or below the ground/target plane")]
    problems = []
    for i, proj in enumerate(scene.projectors):
        orders = grating_orders(proj)
        period_x, period_y = grating_period_nm(proj)
        u = orders[:, 0] * proj.wavelength_nm / period_x
        v = orders[:, 1] * proj.wavelength_nm / period_y
        reach = float(np.max(np.hypot(u, v)))
        if reach >= 1:
            problems.append((("projectors", i, "beams"),
                             f"the fan is too wide: the outermost grating orders would need a direction "
                             f"sine of {reach:.3g} (> 1, evanescent); use fewer beams or smaller beam "
                             f"angles"))
            continue
        d = pose.camera_to_rover @ beam_directions_projector(proj)[int(np.argmin(np.abs(orders).sum(axis=1)))]
        point = intersect_plane(pose.projector_position_m, d[None, :], ground, normal)[0]
        if np.all(np.isfinite(point)):
            continue
        what = ("points above the horizon, at the sky" if d[2] >= 0
                else "never meets the ground/target plane")
        if proj.toe_in_x_deg or proj.toe_in_y_deg:
            problems.append((("projectors", i),
                             f"the central beam {what}: toe_in_x_deg {proj.toe_in_x_deg:g} and "
                             f"toe_in_y_deg {proj.toe_in_y_deg:g} turn it away from the ground "
                             f"(rig.pitch_deg {rig.pitch_deg:g})"))
        else:
            problems.append((("rig", "pitch_deg"), f"projector {proj.name!r}: the central beam {what} "
                                                   f"(pitch_deg {rig.pitch_deg:g}{slope})"))
    return problems


#: Wide grid on which the camera's sensitive band is reported [nm].
_BAND_GRID_NM = np.arange(100.0, 3000.0 + 0.5, 1.0)


def _response_problems(scene: Scene) -> list[tuple[tuple, str]]:
    """Lasers the camera cannot see: QE x filter x lens is zero over the
    laser line +/- 4 line widths (the renderer's laser grid)."""
    from slsim.physics import radiometry as rad
    from slsim.physics.response import camera_response

    resp = camera_response(scene)

    def chain(wl: np.ndarray) -> np.ndarray:
        return resp.quantum_efficiency(wl) * resp.filter(wl) * resp.lens(wl)

    problems, band = [], None
    for i, proj in enumerate(scene.projectors):
        wl = rad.line_grid_nm(proj.wavelength_nm, proj.line_width_nm, samples=161)
        wl = wl[wl > 0]
        if wl.size and np.any(chain(wl) > 0):
            continue
        if band is None:
            seen = _BAND_GRID_NM[chain(_BAND_GRID_NM) > 0]
            band = (f"it responds from {seen[0]:g} to {seen[-1]:g} nm" if seen.size
                    else "it responds at no wavelength: check camera.sensor.quantum_efficiency, "
                         "camera.filter and camera.lens.transmission")
        unit = " (micrometres? wavelengths are in nm)" if proj.wavelength_nm < 100 else ""
        problems.append((("projectors", i, "wavelength_nm"),
                         f"the camera sees nothing at {proj.wavelength_nm:g} nm{unit}: QE x filter x lens "
                         f"transmission is zero over the laser line +/- 4 line widths "
                         f"({proj.wavelength_nm - 4 * proj.line_width_nm:g} to "
                         f"{proj.wavelength_nm + 4 * proj.line_width_nm:g} nm); {band}"))
    return problems


def _unit_warnings(scene: Scene) -> list[tuple[tuple, str]]:
    """Valid values that look like the wrong unit (:data:`UNIT_WARNINGS`)."""
    out: list[tuple[tuple, str]] = []

    def radians(loc: tuple, value: float) -> None:
        if 0 < abs(value) < 1:
            out.append((loc, f"{value:g} looks like radians; this angle is in degrees "
                             f"({value:g} rad = {math.degrees(value):.4g} deg)"))

    rig, cam = scene.rig, scene.camera
    radians(("rig", "pitch_deg"), rig.pitch_deg)
    for i, p in enumerate(scene.projectors):
        if p.wavelength_nm < 100:
            out.append((("projectors", i, "wavelength_nm"),
                        f"{p.wavelength_nm:g} nm looks like micrometres; wavelengths are in nm "
                        f"({p.wavelength_nm:g} um = {p.wavelength_nm * 1000:g} nm)"))
        beams = p.beams
        angles = (("inter_beam_angle_deg",) if hasattr(beams, "inter_beam_angle_deg")
                  else ("pitch_x_deg", "pitch_y_deg"))
        for name in angles:
            radians(("projectors", i, "beams", name), getattr(beams, name))
        for name in ("toe_in_x_deg", "toe_in_y_deg"):
            radians(("projectors", i, name), getattr(p, name))
        if p.power_w > 10:
            out.append((("projectors", i, "power_w"), f"{p.power_w:g} W looks like milliwatts; power is in W "
                                                      f"({p.power_w:g} mW = {p.power_w / 1000:g} W)"))
        for name in ("waist_radius_x_mm", "waist_radius_y_mm"):
            if getattr(p, name) > 50:
                out.append((("projectors", i, name), f"{getattr(p, name):g} mm looks like micrometres; "
                                                     "waist radii are in mm"))
    for name in ("pixel_pitch_x_um", "pixel_pitch_y_um"):
        v = getattr(cam.sensor, name)
        if v < 0.5:
            out.append((("camera", "sensor", name), f"{v:g} um looks like millimetres (or metres); "
                                                    "pixel pitches are in um"))
    if cam.lens.focal_length_mm < 0.1:
        out.append((("camera", "lens", "focal_length_mm"),
                    f"{cam.lens.focal_length_mm:g} mm looks like metres; focal lengths are in mm"))
    if rig.baseline_m > 5:
        out.append((("rig", "baseline_m"), f"{rig.baseline_m:g} m looks like millimetres or centimetres; "
                                           "the baseline is in m"))
    if rig.slant_range_m > 50:
        out.append((("rig", "slant_range_m"), f"{rig.slant_range_m:g} m looks like millimetres or "
                                              "centimetres; the slant range is in m"))
    return out
