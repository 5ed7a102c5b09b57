"""``slsim render``: outputs, determinism, in-place pose updates, bad input."""

import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import SCENES

pytest.importorskip("mitsuba")

SMALL = """\
extends: {base}
name: small_{name}
camera:
  sensor: {{width_px: 160, height_px: 120}}
  lens: {{focal_length_mm: 0.4334}}
world:
  terrain_mesh: {{size_x_m: 3.6, size_y_m: 3.0, centre_y_m: 1.3, grid_spacing_m: 0.02}}
  rock_field: {{density_per_m2: 0}}
render: {{window_px: 8, laser_spp: 64, window_spp: 16}}
"""


def _small_scene(tmp_path, name="bumper_day_1p2m"):
    path = tmp_path / f"small_{name}.yaml"
    path.write_text(SMALL.format(base=SCENES / f"{name}.yaml", name=name))
    return path


def _run(*args):
    return subprocess.run([sys.executable, "-m", "slsim.cli", *map(str, args)], capture_output=True, text=True)


def test_render_writes_three_files_with_documented_channels(tmp_path):
    from slsim.products.io import read_passes_exr

    out = tmp_path / "out"
    proc = _run("render", _small_scene(tmp_path), "-o", out, "--seed", "4")
    assert proc.returncode == 0, proc.stderr
    assert {p.name for p in out.iterdir()} == {"passes.exr", "preview.png", "scene.json"}
    record = json.loads((out / "scene.json").read_text())
    passes = read_passes_exr(out / "passes.exr")
    assert set(passes) == set(record["passes"]) == {"sun", "sky", "laser_laser"}
    assert all(v.dtype == np.float32 and v.shape == (120, 160) for v in passes.values())
    assert record["variant"].endswith("spectral") and record["versions"]["mitsuba"].startswith("3.9")
    assert record["scene"]["camera"]["sensor"]["width_px"] == 160
    assert sum(record["dots"]["laser_laser"]["visible"]) >= 9
    # Same seed, same bytes; another seed, other noise.
    again = tmp_path / "again"
    assert _run("render", _small_scene(tmp_path), "-o", again, "--seed", "4").returncode == 0
    other = tmp_path / "other"
    assert _run("render", _small_scene(tmp_path), "-o", other, "--seed", "5").returncode == 0
    b, c = read_passes_exr(again / "passes.exr"), read_passes_exr(other / "passes.exr")
    assert all(passes[k].tobytes() == b[k].tobytes() for k in passes)
    assert any(passes[k].tobytes() != c[k].tobytes() for k in passes)


@pytest.mark.parametrize("args, problem", [(["--spp", "10"], "power of 4"), (["--quality", "best"], "fast")])
def test_render_rejects_bad_options_and_writes_nothing(tmp_path, args, problem):
    out = tmp_path / "out"
    proc = _run("render", _small_scene(tmp_path), "-o", out, *args)
    assert proc.returncode == 2 and problem in proc.stderr and "Traceback" not in proc.stderr
    assert not out.exists()


def test_render_bad_scene_exits_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(f"extends: {SCENES / 'bumper_night_1p2m.yaml'}\nrender: {{laser_spp: -4}}\n")
    proc = _run("render", bad, "-o", tmp_path / "out")
    assert proc.returncode == 2 and "render.laser_spp" in proc.stderr
    assert not (tmp_path / "out").exists()


def test_pose_update_in_place_equals_a_fresh_build():
    """A scene moved through mi.traverse renders what a scene built at that
    pose renders (no recompilation, no stale state)."""
    from slsim.config import load_scene
    from slsim.config.models import Scene
    from slsim.render.passes import render_passes
    from slsim.render.scene import RenderScene
    from slsim.rig import rig_pose
    from slsim.world import build_world

    raw = load_scene(SCENES / "bumper_day_1p2m.yaml").model_dump()
    raw["world"] = {"seed": 0}
    raw["camera"]["sensor"].update(width_px=128, height_px=96)
    raw["camera"]["lens"]["focal_length_mm"] = 3.5 * 128 / 1292
    near = Scene.model_validate(raw)
    raw["rig"]["slant_range_m"] = 1.0
    far = Scene.model_validate(raw)
    moved = RenderScene(near, build_world(near))
    render_passes(moved, seed=1)
    moved.set_pose(rig_pose(far.rig))
    a = render_passes(moved, seed=2)
    b = render_passes(RenderScene(far, build_world(far)), seed=2)
    np.testing.assert_allclose(a.dots["laser_laser"].pixel_uv, b.dots["laser_laser"].pixel_uv, atol=1e-4)
    for k in a.images:
        # Float32 pose round-off moves a few dot-edge samples: 0.5 % per pixel.
        np.testing.assert_allclose(a.images[k], b.images[k], rtol=5e-3, atol=1e-3 * b.images[k].max())
        assert a.images[k].sum() == pytest.approx(b.images[k].sum(), rel=2e-3)


def test_scalar_fallback_renders_the_same_physics(tmp_path):
    """Without libLLVM slsim falls back to scalar_spectral: the same scene
    renders there too, to the same Sun pass (1 %) and the same dot truth."""
    import os

    from slsim.products.io import read_passes_exr

    scene = tmp_path / "tiny.yaml"
    scene.write_text(f"""extends: {SCENES / 'bumper_day_1p2m.yaml'}
camera:
  sensor: {{width_px: 64, height_px: 48}}
  lens: {{focal_length_mm: 0.1734}}
world: {{seed: 0, terrain_mesh: null, rocks: [], rock_field: {{density_per_m2: 0}}}}
render: {{window_px: 4, laser_spp: 16, window_spp: 16}}
""")
    outs = {}
    for variant in ("scalar_spectral", None):
        env = dict(os.environ)
        env.pop("SLSIM_VARIANT", None)
        if variant:
            env["SLSIM_VARIANT"] = variant
        out = tmp_path / (variant or "default")
        proc = subprocess.run([sys.executable, "-m", "slsim.cli", "render", str(scene), "-o", str(out)],
                              capture_output=True, text=True, env=env)
        assert proc.returncode == 0, proc.stderr
        outs[variant] = (read_passes_exr(out / "passes.exr"), json.loads((out / "scene.json").read_text()))
    (scalar, s_rec), (default, d_rec) = outs["scalar_spectral"], outs[None]
    assert s_rec["variant"] == "scalar_spectral"
    assert scalar["sun"].sum() == pytest.approx(default["sun"].sum(), rel=0.01)
    np.testing.assert_allclose(s_rec["dots"]["laser_laser"]["pixel_uv"], d_rec["dots"]["laser_laser"]["pixel_uv"],
                               atol=1e-3)


def test_sun_moves_in_place_like_a_fresh_build():
    from slsim.config import load_scene
    from slsim.config.models import Scene
    from slsim.render.scene import RenderScene
    from slsim.world import build_world

    raw = load_scene(SCENES / "lunar_polar_day.yaml").model_dump()
    raw["world"] = {"seed": 0, "rocks": [{"rock_class": "ejecta_block", "position_m": [0.0, 0.6], "size_m": 0.2}]}
    raw["camera"]["sensor"].update(width_px=96, height_px=72)
    raw["camera"]["lens"]["focal_length_mm"] = 3.5 * 96 / 1292
    low = Scene.model_validate(raw)
    raw["environment"]["sun"].update(elevation_deg=30.0, azimuth_deg=200.0)
    high = Scene.model_validate(raw)
    moved = RenderScene(low, build_world(low))
    moved.render_group("sun", seed=1)
    moved.set_sun(30.0, 200.0)
    a = moved.render_group("sun", seed=1)
    b = RenderScene(high, build_world(high)).render_group("sun", seed=1)
    np.testing.assert_allclose(a, b, rtol=1e-3, atol=1e-4 * b.max())
    day = load_scene(SCENES / "bumper_day_1p2m.yaml").model_dump()
    day["world"] = {"seed": 0}
    day["camera"]["sensor"].update(width_px=32, height_px=24)
    earth = RenderScene(Scene.model_validate(day), build_world(Scene.model_validate(day)))
    with pytest.raises(ValueError, match="SPECTRL2"):
        earth.set_sun(10.0, 0.0)
