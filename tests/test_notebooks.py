"""Every notebook's code cells run, in order, from the repository root."""

import json
import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))

pytestmark = pytest.mark.render


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_runs(path, tmp_path, monkeypatch, scene_dir, renderer):
    cells = json.loads(path.read_text())["cells"]
    code = ["".join(c["source"]) for c in cells if c["cell_type"] == "code"]
    assert code
    # Run in a scratch copy of the root's layout: scenes and spectra are read, out/ is written.
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("SLSIM_NOTEBOOK_SMALL", "1")  # the notebooks' small-size switch
    os.symlink(scene_dir, tmp_path / "scenes")
    namespace: dict = {}
    for i, src in enumerate(code):
        exec(compile(src, f"{path.name}[{i}]", "exec"), namespace)
    if path.name == "quickstart.ipynb":
        assert (tmp_path / "out" / "quickstart_dots.png").is_file()
        # What the notebook prints is what the README promises.
        assert namespace["d"].min_disparity_px == pytest.approx(15.39, abs=0.01)
        assert namespace["dots"].visible.sum() == 11
        # Auto-exposure: the brightest pixel at 230 of 255 (seed 000), within shot noise.
        assert 222 <= namespace["pair"].laser_on.dn.max() <= 238
    if path.name == "01_sensor_design.ipynb":
        assert (tmp_path / "out" / "notebooks" / "01" / "sweep.png").is_file()
        assert namespace["d"].min_disparity_px == pytest.approx(15.39, abs=0.01)
        assert len(namespace["rows"]) == 8 * 5 * 2
    if path.name == "04_pixl.ipynb":
        for name in ("calibration.png", "location_maps.png", "basalt.png"):
            assert (tmp_path / "out" / "notebooks" / "04" / name).is_file()
        # seed 001's figures, which the small run still beats or meets
        assert namespace["report"]["centroid_residual_px"] < 0.5
        assert namespace["report"]["distance_residual_um"] < 50
        assert abs(namespace["m"]["dimple_depth_mm"] - 2.4) < 0.3
        assert all(row["distance_bias_mm"] > 0 for row in namespace["thermal"]["standoffs"])
    if path.name == "02_render_day_night.ipynb":
        assert (tmp_path / "out" / "notebooks" / "02" / "day_night.png").is_file()
        # Poisson shot noise from two noise draws of one render: 6400 pixels
        # estimate the variance to 1.8 %, so 10 % holds the ratio at 1.
        assert namespace["shot_ratio"] == pytest.approx(1.0, abs=0.1)
    if path.name == "03_virtual_bumper.ipynb":
        score = namespace["scores"]["bumper_night_1p2m"]
        assert len(score.frames) == 6
        assert (tmp_path / "out" / "notebooks" / "03" / "plots").is_dir()
        assert len(namespace["mine"]["bumper_night_1p2m"].frames) == 6
