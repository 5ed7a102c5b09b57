"""The layer contract of DESIGN.md ("The chain"), checked on the source.

Every ``import`` and ``from ... import`` in a module -- at top level or
inside functions -- counts. A room may not import the rooms listed
against it.

The physics below the schema (``physics``, ``rig``, ``spectral``) takes
plain numbers and dataclasses of its own: it never imports
``slsim.config``; :mod:`slsim.config.adapters` converts a scene for it.
"""

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "slsim"

#: What the physics below the schema may not import: every other room of
#: slsim (it may use ``slsim.constants`` and each other) and the renderer.
BELOW_THE_SCHEMA = {"slsim.config", "slsim.render", "slsim.world", "slsim.design", "slsim.camera",
                    "slsim.perception", "slsim.scoring", "slsim.products", "slsim.pipeline", "slsim.cli",
                    "slsim.interrupts", "slsim.report_tables", "mitsuba", "drjit", "pydantic"}

#: room -> rooms (or third-party packages) it must never import.
FORBIDDEN = {
    "camera": {"slsim.render", "slsim.world", "slsim.design", "slsim.pipeline", "slsim.cli", "mitsuba",
               "drjit", "trimesh"},
    "perception": {"slsim.render", "slsim.world", "slsim.design", "slsim.pipeline", "slsim.cli", "mitsuba",
                   "drjit", "trimesh"},
    "scoring": {"slsim.render", "slsim.world", "slsim.design", "slsim.pipeline", "slsim.cli", "mitsuba",
                "drjit", "trimesh"},
    "render": {"slsim.design", "slsim.camera", "slsim.pipeline", "slsim.cli"},
    "world": {"slsim.render", "slsim.design", "slsim.camera", "slsim.pipeline", "slsim.cli", "mitsuba"},
    "design": {"slsim.render", "slsim.world", "slsim.camera", "slsim.pipeline", "slsim.cli", "mitsuba"},
    "physics": BELOW_THE_SCHEMA,
    "rig": BELOW_THE_SCHEMA,
    "products": {"slsim.render", "slsim.world", "slsim.design", "slsim.camera", "slsim.pipeline", "slsim.cli",
                 "mitsuba"},
    "spectral": BELOW_THE_SCHEMA,
    "config": {"slsim.render", "slsim.world", "slsim.design", "slsim.camera", "slsim.pipeline", "slsim.cli"},
    "pipeline": {"slsim.cli"},
}


def imports_of(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
    return found


def _room(path: Path) -> str:
    rel = path.relative_to(PACKAGE)
    return rel.parts[0].removesuffix(".py") if len(rel.parts) > 1 else rel.stem


def _modules():
    return sorted(p for p in PACKAGE.rglob("*.py"))


def _violations(path: Path) -> list[str]:
    banned = FORBIDDEN.get(_room(path), set())
    if _room(path) != "cli":
        banned = banned | {"slsim.cli"}
    return sorted(m for m in imports_of(path)
                  if any(m == b or m.startswith(b + ".") for b in banned))


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_module_respects_the_layers(path):
    assert _violations(path) == []


def test_the_contract_can_fail(tmp_path):
    """The checker sees imports inside functions too."""
    fake = PACKAGE / "camera" / "chain.py"
    src = "def f():\n    from slsim.render.scene import RenderScene\n"
    probe = tmp_path / "probe.py"
    probe.write_text(src)
    assert "slsim.render.scene" in imports_of(probe)
    assert _room(fake) == "camera"


def test_every_room_exists():
    for room in ("physics", "products", "pipeline", "perception", "scoring", "camera", "render", "world",
                 "design", "config", "spectral"):
        init = PACKAGE / room / "__init__.py"
        assert init.is_file()
        doc = ast.get_docstring(ast.parse(init.read_text()))
        assert doc, f"slsim.{room} needs a module docstring"


@pytest.mark.parametrize("room", ["slsim.physics", "slsim.rig", "slsim.spectral"])
def test_physics_loads_no_config(room):
    """Importing a physics room, with every module in it, in a fresh
    interpreter leaves ``slsim.config`` (and pydantic) unloaded."""
    code = f"""
import importlib, json, pkgutil, sys
import {room} as room
for info in pkgutil.walk_packages(getattr(room, "__path__", []), room.__name__ + "."):
    importlib.import_module(info.name)
print(json.dumps(sorted(m for m in sys.modules if m.startswith(("slsim.config", "pydantic")))))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []


def test_the_config_probe_can_fail():
    """The probe above sees slsim.config when a module does load it."""
    code = ("import json, sys, slsim.config.adapters; "
            "print(json.dumps(sorted(m for m in sys.modules if m.startswith('slsim.config'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "slsim.config.models" in json.loads(out.stdout)
