"""The layer contract of DESIGN.md ("The chain"), checked on the source.

Every ``import`` and ``from ... import`` in a module -- at top level or
inside functions -- counts. A room may not import the rooms listed
against it.
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "slsim"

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
    "physics": {"slsim.render", "slsim.world", "slsim.design", "slsim.camera", "slsim.pipeline", "slsim.cli",
                "mitsuba"},
    "products": {"slsim.render", "slsim.world", "slsim.design", "slsim.camera", "slsim.pipeline", "slsim.cli",
                 "mitsuba"},
    "spectral": {"slsim.render", "slsim.world", "slsim.design", "slsim.camera", "slsim.pipeline", "slsim.cli"},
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
