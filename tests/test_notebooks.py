"""Every notebook's code cells run, in order, from the repository root."""

import json
import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))

pytest.importorskip("mitsuba")


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_runs(path, tmp_path, monkeypatch):
    cells = json.loads(path.read_text())["cells"]
    code = ["".join(c["source"]) for c in cells if c["cell_type"] == "code"]
    assert code
    # Run in a scratch copy of the root's layout: scenes and spectra are read, out/ is written.
    monkeypatch.chdir(tmp_path)
    os.symlink(ROOT / "scenes", tmp_path / "scenes")
    namespace: dict = {}
    for i, src in enumerate(code):
        exec(compile(src, f"{path.name}[{i}]", "exec"), namespace)
    if path.name == "quickstart.ipynb":
        assert (tmp_path / "out" / "quickstart_dots.png").is_file()
