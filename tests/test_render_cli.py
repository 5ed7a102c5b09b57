"""``slsim render``: outputs, determinism, in-place pose updates, bad input."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from slsim.cli import app

pytest.importorskip("mitsuba")

runner = CliRunner()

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


def _small_scene(tmp_path, scene_dir, name="bumper_day_1p2m"):
    """The shipped scene on a 160 x 120 sensor with its real field of view
    (f = 3.5 mm x 160 / 1292) and a coarser terrain."""
    path = tmp_path / f"small_{name}.yaml"
    path.write_text(SMALL.format(base=scene_dir / f"{name}.yaml", name=name))
    return path


def _render(*args):
    result = runner.invoke(app, ["render", *map(str, args)])
    assert result.exit_code == 0, result.output
    return result


@pytest.mark.render
def test_render_writes_three_files_with_documented_channels(tmp_path, scene_dir, renderer):
    from slsim.products.io import read_passes_exr

    scene = _small_scene(tmp_path, scene_dir)
    out = tmp_path / "out"
    _render(scene, "-o", out, "--seed", "4")
    assert {p.name for p in out.iterdir()} == {"passes.exr", "preview.png", "scene.json"}
    record = json.loads((out / "scene.json").read_text())
    passes = read_passes_exr(out / "passes.exr")
    assert set(passes) == set(record["passes"]) == {"sun", "sky", "laser_laser"}
    assert all(v.dtype == np.float32 and v.shape == (120, 160) for v in passes.values())
    assert record["variant"] == renderer and record["versions"]["mitsuba"].startswith("3.9")
    head = subprocess.run(["git", "-C", str(Path(__file__).resolve().parents[1]), "rev-parse", "HEAD"],
                          capture_output=True, text=True)
    if head.returncode == 0:  # a git checkout: its revision is recorded
        assert record["versions"]["git"].split("+")[0] == head.stdout.strip()
    assert record["scene"]["camera"]["sensor"]["width_px"] == 160
    assert sum(record["dots"]["laser_laser"]["visible"]) >= 9
    # Same seed, same bytes; another seed, other noise.
    again, other = tmp_path / "again", tmp_path / "other"
    _render(scene, "-o", again, "--seed", "4")
    _render(scene, "-o", other, "--seed", "5")
    b, c = read_passes_exr(again / "passes.exr"), read_passes_exr(other / "passes.exr")
    assert all(passes[k].tobytes() == b[k].tobytes() for k in passes)
    assert any(passes[k].tobytes() != c[k].tobytes() for k in passes)


@pytest.mark.parametrize("args, problem", [(["--spp", "10"], "power of 4"), (["--quality", "best"], "fast")])
def test_render_rejects_bad_options_and_writes_nothing(tmp_path, scene_dir, args, problem):
    out = tmp_path / "out"
    result = runner.invoke(app, ["render", str(_small_scene(tmp_path, scene_dir)), "-o", str(out), *args])
    assert result.exit_code == 2 and problem in result.stderr
    assert isinstance(result.exception, SystemExit)  # a clean exit, not an uncaught error
    assert not out.exists()


def test_render_bad_scene_exits_2_from_the_real_entry_point(tmp_path, scene_dir):
    """Through ``python -m slsim.cli`` (the process: exit code 2, one
    message naming the field, no traceback)."""
    bad = tmp_path / "bad.yaml"
    bad.write_text(f"extends: {scene_dir / 'bumper_night_1p2m.yaml'}\nrender: {{laser_spp: -4}}\n")
    proc = subprocess.run([sys.executable, "-m", "slsim.cli", "render", str(bad), "-o", str(tmp_path / "out")],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "render.laser_spp" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.render
def test_pose_update_in_place_equals_a_fresh_build(scene_kit, renderer):
    """A scene moved through mi.traverse renders what a scene built at that
    pose renders (no recompilation, no stale state): every full-frame pass,
    the dot truth and the dot windows. The ambient bands are fixed when a
    scene is built (from its slant range), so the composed passes are
    compared outside both scenes' bands."""
    from slsim.render.passes import render_passes
    from slsim.rig import rig_pose
    from slsim.config.adapters import rig_mount

    near = scene_kit.small(scene_kit.variant("bumper_day_1p2m"), 128, 96)
    far = scene_kit.small(scene_kit.variant("bumper_day_1p2m", **{"rig.slant_range_m": 1.0}), 128, 96)
    moved = scene_kit.build(near)
    render_passes(moved, seed=1)
    moved.set_pose(rig_pose(rig_mount(far.rig)))
    fresh = scene_kit.build(far)
    a, b = render_passes(moved, seed=2), render_passes(fresh, seed=2)
    np.testing.assert_allclose(a.dots["laser_laser"].pixel_uv, b.dots["laser_laser"].pixel_uv, atol=1e-4)
    outside = np.ones((96, 128), bool)
    m = 4  # the PSF carries a band's (differently sampled) light ~1e-3 as far as 4 px
    for rs in (moved, fresh):
        bands = rs.layout.bands
        for x0, y0 in bands.origins:
            outside[max(y0 - m, 0):y0 + bands.height + m, max(x0 - m, 0):x0 + bands.width + m] = False
    assert outside.mean() > 0.8
    for k in a.images:
        if k in moved.projectors:
            x, y = a.images[k], b.images[k]
        else:
            x, y = a.images[k][outside], b.images[k][outside]
            np.testing.assert_allclose(moved.render_group(k, seed=7), fresh.render_group(k, seed=7), rtol=5e-3,
                                       atol=1e-3 * y.max())
        # Float32 pose round-off moves a few dot-edge samples: 0.5 % per pixel.
        np.testing.assert_allclose(x, y, rtol=5e-3, atol=1e-3 * y.max())
        assert x.sum() == pytest.approx(y.sum(), rel=2e-3)


@pytest.mark.render
@pytest.mark.slow
def test_scalar_fallback_renders_the_same_physics(tmp_path, scene_dir, renderer):
    """Without libLLVM slsim falls back to scalar_spectral: the same scene
    renders there too, to the same Sun pass (1 %) and the same dot truth.
    The scalar render runs in its own process (the variant is chosen once
    per process); the reference is this session's variant, in-process."""
    from slsim.products.io import read_passes_exr

    scene = tmp_path / "tiny.yaml"
    scene.write_text(f"""extends: {scene_dir / 'bumper_day_1p2m.yaml'}
camera:
  sensor: {{width_px: 64, height_px: 48}}
  lens: {{focal_length_mm: 0.1734}}
world: {{seed: 0, terrain_mesh: null, rocks: [], rock_field: {{density_per_m2: 0}}}}
render: {{window_px: 4, laser_spp: 16, window_spp: 16}}
""")
    env = dict(os.environ, SLSIM_VARIANT="scalar_spectral")
    proc = subprocess.run([sys.executable, "-m", "slsim.cli", "render", str(scene), "-o", str(tmp_path / "scalar")],
                          capture_output=True, text=True, env=env)
    assert proc.returncode == 0, proc.stderr
    _render(scene, "-o", tmp_path / "default")
    outs = {}
    for name in ("scalar", "default"):
        out = tmp_path / name
        outs[name] = (read_passes_exr(out / "passes.exr"), json.loads((out / "scene.json").read_text()))
    (scalar, s_rec), (default, d_rec) = outs["scalar"], outs["default"]
    assert s_rec["variant"] == "scalar_spectral" and d_rec["variant"] == renderer
    assert scalar["sun"].sum() == pytest.approx(default["sun"].sum(), rel=0.01)
    np.testing.assert_allclose(s_rec["dots"]["laser_laser"]["pixel_uv"], d_rec["dots"]["laser_laser"]["pixel_uv"],
                               atol=1e-3)


@pytest.mark.render
def test_sun_moves_in_place_like_a_fresh_build(scene_kit, renderer):
    rock = [{"rock_class": "ejecta_block", "position_m": [0.0, 0.6], "size_m": 0.2}]
    low = scene_kit.small(scene_kit.variant("lunar_polar_day", **{"world.rocks": rock}), 96, 72)
    high = scene_kit.small(scene_kit.variant("lunar_polar_day", **{
        "world.rocks": rock, "environment.sun.elevation_deg": 30.0, "environment.sun.azimuth_deg": 200.0}), 96, 72)
    moved = scene_kit.build(low)
    before = moved.render_group("sun", seed=1)
    moved.set_sun(30.0, 200.0)
    a = moved.render_group("sun", seed=1)
    b = scene_kit.build(high).render_group("sun", seed=1)
    assert not np.allclose(a, before, rtol=0.1)  # the Sun really moved
    np.testing.assert_allclose(a, b, rtol=1e-3, atol=1e-4 * b.max())
    earth = scene_kit.build(scene_kit.small(scene_kit.variant("bumper_day_1p2m"), 32, 24))
    with pytest.raises(ValueError, match="SPECTRL2"):
        earth.set_sun(10.0, 0.0)
