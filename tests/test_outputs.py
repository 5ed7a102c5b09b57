"""Outputs are committed as a unit, checked before any work, and refused
with one clear message (exit 2, no traceback, nothing half-written)."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from typer.testing import CliRunner

from slsim.cli import app
from slsim.products.atomic import OutputError, check_output_dir, check_output_file, committed_directory

TINY = """\
extends: {base}
name: tiny
camera:
  sensor: {{width_px: 64, height_px: 48}}
  lens: {{focal_length_mm: 0.1734}}
world:
  terrain_mesh: null
  rocks: []
  rock_field: {{density_per_m2: 0}}
render: {{window_px: 8, laser_spp: 16, window_spp: 16}}
"""


@pytest.fixture()
def tiny_scene(tmp_path, scene_dir):
    path = tmp_path / "tiny.yaml"
    path.write_text(TINY.format(base=scene_dir / "bumper_day_1p2m.yaml"))
    return path


def _cli(*args):
    result = CliRunner().invoke(app, [str(a) for a in args])
    return result.exit_code, result.output


def _entry_point(*args, **kw):
    """The installed entry point, as a user runs it."""
    return subprocess.run([sys.executable, "-c", "from slsim.cli import main; main()", *map(str, args)],
                          capture_output=True, text=True, **kw)


# --------------------------------------------------------------------------- the unit
def test_a_set_is_replaced_whole_or_not_at_all(tmp_path):
    out = tmp_path / "set"
    with committed_directory(out) as stage:
        (stage / "passes.exr").write_text("old passes")
        (stage / "frame.png").write_text("old frame")
        (stage / "scene.json").write_text("{}")
    # A run that dies after its first file leaves the old set untouched.
    with pytest.raises(KeyboardInterrupt):
        with committed_directory(out) as stage:
            (stage / "passes.exr").write_text("new passes")
            raise KeyboardInterrupt
    assert (out / "passes.exr").read_text() == "old passes"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["set"]  # no staging left
    # A run that completes replaces the set: the old frame does not linger.
    with committed_directory(out) as stage:
        (stage / "passes.exr").write_text("new passes")
        (stage / "scene.json").write_text("{}")
    assert sorted(p.name for p in out.iterdir()) == ["passes.exr", "scene.json"]


def test_stale_staging_of_a_dead_run_is_swept(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    pid = int(dead.stdout)
    stale = tmp_path / f".set.staging-{pid}"
    stale.mkdir()
    (stale / "passes.exr").write_text("half")
    with committed_directory(tmp_path / "set") as stage:
        (stage / "scene.json").write_text("{}")
    assert not stale.exists()


def test_outputs_respect_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        with committed_directory(tmp_path / "set") as stage:
            (stage / "scene.json").write_text("{}")
    finally:
        os.umask(old)
    assert (tmp_path / "set").stat().st_mode & 0o777 == 0o750
    assert (tmp_path / "set" / "scene.json").stat().st_mode & 0o777 == 0o640


@pytest.mark.parametrize("name, problem", [
    ("", "give a directory name"),
    ("f", "exists and is not a directory"),
    ("d", "is not an slsim output directory"),
    ("f/out", "is not a directory"),
])
def test_output_directories_that_cannot_be_used(tmp_path, name, problem):
    (tmp_path / "f").write_text("x")
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "notes.txt").write_text("the user's own file")
    with pytest.raises(OutputError, match=problem):
        check_output_dir(tmp_path / name if name else "")
    assert (tmp_path / "d" / "notes.txt").exists()


@pytest.mark.parametrize("name, suffixes, problem", [
    ("", (".png",), "give a file name"),
    ("e.png", (".exr",), r"must end in \.exr"),
    ("dir", (".png",), "must end in"),
])
def test_output_files_that_cannot_be_used(tmp_path, name, suffixes, problem):
    (tmp_path / "dir").mkdir()
    with pytest.raises(OutputError, match=problem):
        check_output_file(tmp_path / name if name else "", suffixes)


def test_a_directory_named_like_a_frame_is_refused(tmp_path):
    (tmp_path / "x.png").mkdir()
    with pytest.raises(OutputError, match="is a directory"):
        check_output_file(tmp_path / "x.png", (".png",))


# --------------------------------------------------------------------------- before the work
@pytest.mark.parametrize("args, problem", [
    (["-o", ""], "-o: give a directory name"),
    (["-o", "{file}"], "exists and is not a directory"),
    (["-o", "{file}/sub"], "is not a directory"),
    (["-o", "{tmp}/o", "--motion-blur-s", "inf"], "--motion-blur-s: must be a finite number"),
    (["-o", "{tmp}/o", "--motion-blur-s", "nan"], "--motion-blur-s: must be a finite number"),
    (["-o", "{tmp}/o", "--seed", "-1"], "--seed: must be in [0, 2^63)"),
    (["-o", "{tmp}/o", "--spp", "8"], "--spp: must be a power of 4"),
])
def test_render_refuses_before_rendering(tiny_scene, tmp_path, monkeypatch, args, problem):
    import slsim.pipeline.render_job as job

    monkeypatch.setattr(job, "render_scene_passes", lambda *a, **k: pytest.fail("rendered anyway"))
    (tmp_path / "file").write_text("x")
    args = [a.format(file=tmp_path / "file", tmp=tmp_path) for a in args]
    code, out = _cli("render", tiny_scene, *args)
    assert code == 2
    assert problem in out
    assert "Traceback" not in out
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("args, problem", [
    (["-o", ""], "-o: give a file name"),
    (["-o", "{tmp}/adir"], "must end in"),
    (["-o", "{tmp}/f.png", "--electrons", "{tmp}/e.png"], "--electrons {tmp}/e.png: must end in .exr"),
    (["-o", "{tmp}/f.png", "--exposure-s", "nan"], "--exposure-s: must be a finite number"),
    (["-o", "{tmp}/f.jpg"], "must end in .png or .tif or .tiff"),
])
def test_expose_refuses_before_reading(tiny_scene, tmp_path, args, problem):
    (tmp_path / "adir").mkdir()
    args = [a.format(tmp=tmp_path) for a in args]
    code, out = _cli("expose", tmp_path / "missing.exr", "--scene", tiny_scene, *args)
    assert code == 2
    assert problem.format(tmp=tmp_path) in out
    assert not list(tmp_path.glob("*.png")) and not list(tmp_path.glob("*.exr"))


def test_budget_plot_location_checked_first(tiny_scene, tmp_path):
    code, out = _cli("budget", tiny_scene, "--plot", tmp_path / "plot.jpg")
    assert code == 2 and "--plot" in out and "must end in .png" in out


def test_usage_errors_share_slsims_format(tiny_scene):
    for args in (["render", tiny_scene], ["bogus"], ["expose"]):
        r = _entry_point(*args)
        assert r.returncode == 2
        assert r.stderr.startswith("slsim: error: "), r.stderr
        assert "Traceback" not in r.stderr and "Usage:" not in r.stderr


# --------------------------------------------------------------------------- bad pass files
def test_corrupt_exr_is_one_line(tiny_scene, tmp_path):
    bad = tmp_path / "passes.exr"
    bad.write_bytes(b"v/1\x01" + os.urandom(4000))
    r = _entry_point("expose", bad, "--scene", tiny_scene, "-o", tmp_path / "f.png")
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "not a readable EXR file" in r.stderr, r.stderr
    assert not (tmp_path / "f.png").exists()


@pytest.mark.render
def test_render_set_is_consistent_and_frames_expose(renderer, tiny_scene, tmp_path):
    """A render with --expose writes the whole set at once; scene.json is
    strict JSON; expose then refuses a pass file holding NaN."""
    from slsim.products.io import read_passes_exr, write_passes_exr

    out = tmp_path / "out"
    code, text = _cli("render", tiny_scene, "-o", out, "--expose")
    assert code == 0, text
    assert sorted(p.name for p in out.iterdir()) == ["frame.png", "passes.exr", "preview.png", "reference.png",
                                                     "scene.json"]
    record = json.loads((out / "scene.json").read_text(), parse_constant=lambda c: pytest.fail(c))
    assert record["frames"]["exposure_s"] > 0
    # Re-rendering without --expose replaces the set whole: no stale frames.
    code, text = _cli("render", tiny_scene, "-o", out)
    assert code == 0 and sorted(p.name for p in out.iterdir()) == ["passes.exr", "preview.png", "scene.json"]
    # --electrons writes charge, labelled as charge (not a rate).
    import OpenEXR

    code, text = _cli("expose", out / "passes.exr", "--scene", tiny_scene, "-o", tmp_path / "e_frame.png",
                      "--electrons", tmp_path / "e.exr", "--exposure-s", "1e-3")
    assert code == 0, text
    with OpenEXR.File(str(tmp_path / "e.exr")) as f:
        units = f.header()["slsim_units"]
    assert "(e-)" in units and "e-/s" not in units
    # Distinct seeds never alias (2^31 - 1 used to give the bytes of seed 0).
    code, _ = _cli("render", tiny_scene, "-o", tmp_path / "s0", "--seed", "0")
    code2, _ = _cli("render", tiny_scene, "-o", tmp_path / "s1", "--seed", str(2**31 - 1))
    assert code == code2 == 0
    a, b = read_passes_exr(tmp_path / "s0" / "passes.exr"), read_passes_exr(tmp_path / "s1" / "passes.exr")
    assert not np.array_equal(a["sky"], b["sky"])
    passes = read_passes_exr(out / "passes.exr")
    passes["sun"][3, 4] = np.nan
    write_passes_exr(tmp_path / "nan.exr", passes)
    code, text = _cli("expose", tmp_path / "nan.exr", "--scene", tiny_scene, "-o", tmp_path / "f.png")
    assert code == 2 and "sun" in text and "NaN" in text
    assert not (tmp_path / "f.png").exists()


@pytest.mark.render
@pytest.mark.slow
def test_sigterm_leaves_nothing_half_written(renderer, scene_dir, tmp_path):
    """SIGTERM is handled like Ctrl-C: the staged set is removed, exit 130."""
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-c", "from slsim.cli import main; main()", "render",
                             str(scene_dir / "lunar_polar_day.yaml"), "-o", str(out), "--spp", "64"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(4.0)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_a_set_put_aside_by_a_dead_run_is_put_back(tmp_path):
    """A run killed between its two renames leaves the old set at
    ``.set.old-<pid>`` and no ``set``: the next run restores it first."""
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    aside = tmp_path / f".set.old-{int(dead.stdout)}"
    aside.mkdir()
    (aside / "scene.json").write_text('{"old": true}')
    with pytest.raises(RuntimeError):
        with committed_directory(tmp_path / "set"):
            raise RuntimeError("this run fails too")
    assert (tmp_path / "set" / "scene.json").read_text() == '{"old": true}'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["set"]


def test_names_with_glob_characters_sweep_their_own_staging(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    stale = tmp_path / f".out[1].staging-{int(dead.stdout)}"
    stale.mkdir()
    with committed_directory(tmp_path / "out[1]") as stage:
        (stage / "scene.json").write_text("{}")
    assert not stale.exists()


def test_continuous_dn_are_clipped_to_codes_not_wrapped(tmp_path):
    """With the ADC stage off the DN are continuous; a frame file holds the
    nearest N-bit codes (they used to wrap: 300.7 -> 44, -3.2 -> 253)."""
    from slsim.products.io import read_dn_frame, write_dn_frame

    write_dn_frame(tmp_path / "f.png", np.array([[300.7, -3.2, 12.5, 12.4]]), 8)
    np.testing.assert_array_equal(read_dn_frame(tmp_path / "f.png"), [[255, 0, 13, 12]])


def test_wrong_unit_warnings_print_even_when_the_scene_fails(tmp_path, scene_dir):
    path = tmp_path / "both.yaml"
    path.write_text(f"extends: {scene_dir / 'lunar_polar_day.yaml'}\nrig: {{baseline_m: 26}}\n"
                    "environment: {sun: {spectrum: spectrl2}}\n")
    r = _entry_point("design", path)
    assert r.returncode == 2
    lines = r.stderr.splitlines()
    assert lines[0].startswith("slsim: warning: ") and "rig.baseline_m" in lines[0]
    assert lines[1].startswith("slsim: error: ") and "environment.sun.spectrum" in lines[1]
