"""Fault injection: what slsim promises when the machine, not the input,
goes wrong (README, "The promise").

* An output that cannot be written is refused before any work: exit 2,
  one line naming the path.
* A disk that fills or fails mid-write ends in one line and exit 1;
  nothing is half-written, the previous set stays whole, and a dataset
  resumes to the bytes of an uninterrupted run.
* SIGKILL of `slsim dataset` anywhere in a run, and a Dask worker killed
  mid-run, cost nothing but time: the rerun's files equal an uninterrupted
  run's.
* A frame that cannot be read, a truncated record file, a detector that
  hangs: one line naming the file or the frame.

Disk-full and read-only tests mount a small tmpfs and need root; the
permission test runs its command as an unprivileged user. Each skips
where the machine does not allow it.
"""

from __future__ import annotations

import builtins
import contextlib
import errno
import io
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = [pytest.mark.faults, pytest.mark.render]  # its sets and renders are tiny, but real

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "scenes"

#: A 64 x 48 px day bumper on flat ground: the cheapest scene every command takes.
TINY = """\
extends: {base}
name: tiny
camera:
  sensor: {{width_px: 64, height_px: 48}}
  lens: {{focal_length_mm: 0.1734}}
  speckle: null
world:
  terrain_mesh: null
  rocks: []
  rock_field: {{density_per_m2: 0}}
  obstacles: null
render: {{window_px: 8, laser_spp: 16, window_spp: 16}}
traverse: {{drive: steady}}
protocol: null
"""


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    """A folder every user can read (the unprivileged test reads the scene there)."""
    d = Path(tempfile.mkdtemp(prefix="slsim-faults-"))
    d.chmod(0o755)
    (d / "tiny.yaml").write_text(TINY.format(base=SCENES / "bumper_day_1p2m.yaml"))
    (d / "tiny.yaml").chmod(0o644)
    (d / "free").mkdir()
    (d / "free").chmod(0o777)  # where anyone may write
    yield d
    shutil.rmtree(d, ignore_errors=True)


@pytest.fixture(scope="module")
def tiny_set(work):
    """A finished 3-frame set with passes (what reexpose, score and fit-power read)."""
    out = work / "set"
    code, _, err = run_main("dataset", work / "tiny.yaml", "-o", out, "--frames", 3, "--exr")
    assert code == 0, err
    return out


def run_main(*args, as_user: tuple[str, dict] | None = None) -> tuple[int, str, str]:
    """The installed entry point in a fresh interpreter: (exit code, stdout,
    stderr); ``as_user``: (interpreter, environment) of :func:`unprivileged`."""
    exe, kw = sys.executable, {}
    if as_user is not None:
        exe, env = as_user
        kw = {"user": NOBODY, "group": NOBODY, "cwd": "/", "env": env}
    p = subprocess.run([exe, "-c", "from slsim.cli import main; main()", *map(str, args)],
                       capture_output=True, text=True, timeout=600, **kw)
    return p.returncode, p.stdout, p.stderr


NOBODY = 65534


def unprivileged(home: Path) -> tuple[str, dict] | None:
    """An interpreter and environment in which user ``nobody`` imports
    slsim (this one, or the system's of the same version with this
    environment's packages on the path); None where there is none."""
    paths = [p for p in sys.path if p.endswith("site-packages")] + [str(ROOT)]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(paths), "HOME": str(home)}
    for exe in (sys.executable, f"/usr/bin/python{sys.version_info.major}.{sys.version_info.minor}"):
        try:
            r = subprocess.run([exe, "-c", "import slsim.cli"], user=NOBODY, group=NOBODY, cwd="/", env=env,
                               capture_output=True, timeout=120)
        except OSError:
            continue
        if r.returncode == 0:
            return exe, env
    return None


def in_process(*args) -> tuple[int, str, str]:
    """slsim's ``main`` in this process (the same handlers as the entry
    point), its output caught at the file descriptors: (code, out, err)."""
    from slsim.cli import main

    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err, \
            _fds_to(out, err), _argv(["slsim", *map(str, args)]):
        code = 0
        try:
            main()
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        finally:
            for s, h in handlers.items():
                signal.signal(s, h)
        out.seek(0)
        err.seek(0)
        return code, out.read(), err.read()


@contextlib.contextmanager
def _argv(argv):
    saved = sys.argv
    sys.argv = argv
    try:
        yield
    finally:
        sys.argv = saved


@contextlib.contextmanager
def _fds_to(out, err):
    """Python's streams and descriptors 1 and 2 (native code's) into ``out``, ``err``."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    streams = sys.stdout, sys.stderr
    os.dup2(out.fileno(), 1)
    os.dup2(err.fileno(), 2)
    sys.stdout, sys.stderr = out, err
    try:
        yield
    finally:
        out.flush()
        err.flush()
        sys.stdout, sys.stderr = streams
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in saved:
            os.close(fd)


def files(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder``, hidden ones included, by relative path."""
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def one_error_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("slsim: protocol:")]
    assert len(lines) == 1, err
    assert lines[0].startswith("slsim: error: ") and "Traceback" not in err, err
    return lines[0]


# ----------------------------------------------------------------- mounts
def _mount(*options: str) -> Path | None:
    if os.geteuid() != 0 or shutil.which("mount") is None:
        return None
    d = Path(tempfile.mkdtemp(prefix="slsim-mnt-"))
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", ",".join(options), "tmpfs", str(d)], capture_output=True)
    if r.returncode != 0:
        d.rmdir()
        return None
    return d


def _umount(d: Path) -> None:
    subprocess.run(["umount", "-l", str(d)], capture_output=True)
    with contextlib.suppress(OSError):
        d.rmdir()


@pytest.fixture()
def read_only_dir():
    d = _mount("ro", "size=1m")
    if d is None:
        pytest.skip("mounting a tmpfs needs root")
    yield d
    _umount(d)


@pytest.fixture()
def small_disk():
    d = _mount("size=4m", "mode=1777")
    if d is None:
        pytest.skip("mounting a tmpfs needs root")
    yield d
    _umount(d)


def fill(disk: Path, leave_bytes: int) -> Path:
    """Fill ``disk`` until ``leave_bytes`` or fewer are free."""
    free = shutil.disk_usage(disk).free
    ballast = disk / "ballast"
    with open(ballast, "wb") as f:
        with contextlib.suppress(OSError):
            f.write(b"\0" * max(free - leave_bytes, 0))
    return ballast


# ---------------------------------------------------------------- 1. refused up front
#: Every command's every output, with ``{bad}`` where the location goes.
OUTPUTS = {
    "render -o": ["render", "{scene}", "-o", "{bad}"],
    "expose -o": ["expose", "{work}/missing.exr", "--scene", "{scene}", "-o", "{bad}.png"],
    "expose --electrons": ["expose", "{work}/missing.exr", "--scene", "{scene}", "-o", "{work}/free/f.png",
                           "--electrons", "{bad}.exr"],
    "budget --plot": ["budget", "{scene}", "--plot", "{bad}.png"],
    "dataset -o": ["dataset", "{scene}", "-o", "{bad}", "--frames", "2"],
    "reexpose -o": ["reexpose", "{set}", "-o", "{bad}"],
    "fig13 -o": ["fig13", "-o", "{bad}", "--frames", "2", "--scenes", str(SCENES)],
    "sweep -o": ["sweep", "{scene}", "-o", "{bad}", "--laser-power-w", "0.01:0.1:3", "--wavelength-nm", "660"],
    "sweep --rendered -o": ["sweep", "{scene}", "-o", "{bad}", "--laser-power-w", "0.01:0.1:3",
                            "--wavelength-nm", "660", "--rendered", "--frames", "2"],
    "pixl calibrate -o": ["pixl", "calibrate", str(SCENES / "pixl_dense.yaml"), "-o", "{bad}"],
    "pixl budget -o": ["pixl", "budget", str(SCENES / "pixl_dense.yaml"), "-o", "{bad}"],
    "score --plots": ["score", "{set}", "--plots", "{bad}"],
    "fit-power -o": ["fit-power", "{set}", "-o", "{bad}"],
    "fit -o": ["fit", str(SCENES / "bumper_night_1p2m.yaml"), "-o", "{bad}", "--vary", "lens_blur=0,3"],
    "screen -o": ["screen", str(SCENES / "bumper_night_1p2m.yaml"), "-o", "{bad}", "--unknowns", "laser_power"],
}


def _args(spec, work, tiny_set, bad):
    return [a.format(scene=work / "tiny.yaml", work=work, set=tiny_set, bad=bad) for a in spec]


def _assert_refused(code, out, err, bad, started_s):
    assert code == 2, (code, out, err)
    line = one_error_line(err)
    assert str(bad) in line, line
    assert time.monotonic() - started_s < 60, "refused only after work"


@pytest.mark.parametrize("where", ["proc", "sys", "under_a_file"])
@pytest.mark.parametrize("command", list(OUTPUTS))
def test_unwritable_outputs_are_refused_before_any_work(work, tiny_set, command, where):
    if where in ("proc", "sys") and not Path(f"/{where}").is_dir():
        pytest.skip(f"no /{where} here")
    (work / "a_file").write_text("x")
    bad = {"proc": Path("/proc/slsim-out"), "sys": Path("/sys/slsim-out"),
           "under_a_file": work / "a_file" / "out"}[where]
    t0 = time.monotonic()
    code, out, err = in_process(*_args(OUTPUTS[command], work, tiny_set, bad))
    _assert_refused(code, out, err, bad, t0)
    assert not (work / "free" / "f.png").exists()  # expose --electrons wrote nothing beside it


@pytest.mark.parametrize("command", list(OUTPUTS))
def test_a_read_only_mount_is_refused_before_any_work(work, tiny_set, read_only_dir, command):
    bad = read_only_dir / "out"
    t0 = time.monotonic()
    code, out, err = in_process(*_args(OUTPUTS[command], work, tiny_set, bad))
    _assert_refused(code, out, err, bad, t0)
    assert "Read-only file system" in err


@pytest.mark.parametrize("command", ["render -o", "expose --electrons", "dataset -o", "sweep -o",
                                     "budget --plot"])
def test_a_folder_without_permission_is_refused_for_an_unprivileged_user(work, tiny_set, command):
    locked = work / "locked"
    locked.mkdir(exist_ok=True)
    locked.chmod(0o555)
    bad = locked / "out"
    user = None  # this user, already unprivileged; as root, nobody
    if os.geteuid() == 0:
        home = work / "home"
        home.mkdir(exist_ok=True)
        os.chown(home, NOBODY, NOBODY)
        user = unprivileged(home)
        if user is None:
            pytest.skip("user nobody cannot run slsim here")
    t0 = time.monotonic()
    code, out, err = run_main(*_args(OUTPUTS[command], work, tiny_set, bad), as_user=user)
    _assert_refused(code, out, err, bad, t0)
    assert "Permission denied" in err
    assert not (work / "free" / "f.png").exists()


def test_closed_form_commands_take_a_sensor_too_big_to_render(work):
    """design, budget and sweep render nothing: a 100000 x 100000 px sensor
    is a valid design question; render refuses it (memory)."""
    huge = work / "huge.yaml"
    huge.write_text(f"extends: {SCENES / 'bumper_day_1p2m.yaml'}\nname: huge\n"
                    "camera: {sensor: {width_px: 100000, height_px: 100000}}\n")
    from slsim.config.checks import physical_memory_bytes

    if (physical_memory_bytes() or 0) > 600 * 2**30:
        pytest.skip("this machine could render it")
    assert in_process("design", huge, "--json")[0] == 0
    assert in_process("budget", huge, "--json")[0] == 0
    assert in_process("sweep", huge, "-o", work / "huge_sweep", "--laser-power-w", "0.01:0.1:3",
                      "--wavelength-nm", "660")[0] == 0
    code, _, err = in_process("render", huge, "-o", work / "huge_render")
    assert code == 2 and "camera.sensor.width_px" in one_error_line(err) and "physical memory" in err
    assert not (work / "huge_render").exists()


# ---------------------------------------------------------------- 2. disk full, I/O errors
def test_a_full_disk_leaves_the_previous_render_whole(work, small_disk):
    out = small_disk / "render"
    assert in_process("render", work / "tiny.yaml", "-o", out, "--seed", 1)[0] == 0
    before = files(out)
    fill(small_disk, 4096)
    code, _, err = in_process("render", work / "tiny.yaml", "-o", out, "--seed", 2)
    assert code == 1
    assert "No space left on device" in one_error_line(err)
    assert files(out) == before
    assert sorted(p.name for p in small_disk.iterdir()) == ["ballast", "render"]  # no staging left


def test_a_full_disk_stops_a_dataset_that_then_resumes_to_the_same_bytes(work, small_disk):
    ref = work / "ref_set"
    args = [work / "tiny.yaml", "--frames", 4, "--seed", 7, "--reference-frames"]
    assert in_process("dataset", *args, "-o", ref)[0] == 0
    whole = files(ref)
    size = sum(len(b) for b in whole.values())
    out = small_disk / "set"
    ballast = fill(small_disk, size // 2)
    code, _, err = in_process("dataset", *args, "-o", out)
    assert code == 1
    assert "No space left on device" in one_error_line(err)
    assert not (out / "labels.jsonl").exists() and not (out / "dataset.json").exists() or \
        json.loads((out / "dataset.json").read_text()).get("complete") is False
    assert not [p for p in out.rglob(".*") if p.is_file()], "a staged file was left behind"
    ballast.unlink()
    assert in_process("dataset", *args, "-o", out)[0] == 0
    assert files(out) == whole


class WriteFault:
    """``open`` for writing under ``root`` fails with ``code`` from the
    ``after``-th call on (Python writers, PIL, matplotlib, JSON); OpenEXR's
    native writer is failed through slsim's own wrapper."""

    def __init__(self, root: Path, code: int, after: int):
        self.root, self.code, self.after, self.calls = str(root), code, after, 0
        self._open = builtins.open

    def _fault(self, path):
        self.calls += 1
        if self.calls > self.after:
            raise OSError(self.code, os.strerror(self.code), str(path))

    def open(self, file, mode="r", *args, **kwargs):
        if isinstance(file, (str, os.PathLike)) and any(c in mode for c in "wax+") and \
                os.path.abspath(os.fspath(file)).startswith(self.root):
            self._fault(file)
        return self._open(file, mode, *args, **kwargs)

    def install(self, monkeypatch):
        import slsim.products.io as sio

        monkeypatch.setattr(builtins, "open", self.open)
        monkeypatch.setattr(io, "open", self.open)
        real_exr = sio._write_exr

        def exr(path, *a, **k):
            if os.path.abspath(os.fspath(path)).startswith(self.root):
                self._fault(path)
            return real_exr(path, *a, **k)

        monkeypatch.setattr(sio, "_write_exr", exr)


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EIO])
@pytest.mark.parametrize("after", [0, 1, 2])
def test_every_render_writer_fails_cleanly(work, tmp_path, monkeypatch, code, after):
    """passes.exr, preview.png, scene.json in turn: the previous set stays."""
    out = tmp_path / "render"
    assert in_process("render", work / "tiny.yaml", "-o", out, "--seed", 1)[0] == 0
    before = files(out)
    fault = WriteFault(tmp_path, code, after)
    fault.install(monkeypatch)
    result = in_process("render", work / "tiny.yaml", "-o", out, "--seed", 2)
    monkeypatch.undo()
    assert fault.calls > after, "the fault was never reached"
    assert result[0] == 1
    assert os.strerror(code) in one_error_line(result[2])
    assert files(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["render"]


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EIO])
def test_every_expose_writer_fails_cleanly(work, tmp_path, monkeypatch, code):
    rendered = tmp_path / "r"
    assert in_process("render", work / "tiny.yaml", "-o", rendered)[0] == 0
    dest = tmp_path / "out"
    dest.mkdir()
    for after in (0, 1):  # the frame, then the electrons
        fault = WriteFault(dest, code, after)
        fault.install(monkeypatch)
        result = in_process("expose", rendered / "passes.exr", "--scene", work / "tiny.yaml",
                            "-o", dest / "f.png", "--electrons", dest / "e.exr")
        monkeypatch.undo()
        assert fault.calls > after
        assert result[0] == 1 and os.strerror(code) in one_error_line(result[2])
        assert list(dest.iterdir()) == []  # neither file, and no staged one


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EIO])
@pytest.mark.parametrize("after", [0, 3, 6, 8, 10])
def test_every_dataset_writer_fails_cleanly_and_the_set_resumes(work, tmp_path, monkeypatch, code, after):
    """Frames, records, labels.jsonl, the schema, README and dataset.json
    each in turn (11 writes: 3 frames of a frame and a record, the record
    files of a resumable set, then the 4 set files)."""
    args = [work / "tiny.yaml", "--frames", 3, "--seed", 11]
    ref = tmp_path / "ref"
    assert in_process("dataset", *args, "-o", ref)[0] == 0
    out = tmp_path / "set"
    fault = WriteFault(out, code, after)
    fault.install(monkeypatch)
    result = in_process("dataset", *args, "-o", out)
    monkeypatch.undo()
    assert fault.calls > after
    assert result[0] == 1 and os.strerror(code) in one_error_line(result[2])
    assert not [p for p in out.rglob(".*") if p.is_file()], "a staged file was left behind"
    assert in_process("dataset", *args, "-o", out)[0] == 0
    assert files(out) == files(ref)


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EIO])
def test_plot_and_report_writers_fail_cleanly(work, tiny_set, tmp_path, monkeypatch, code):
    cases = {"budget": ["budget", work / "tiny.yaml", "--plot", "{base}/plot.png"],
             "score": ["score", tiny_set, "--plots", "{base}/plots"],
             "sweep": ["sweep", work / "tiny.yaml", "-o", "{base}/sweep", "--laser-power-w", "0.01:0.1:3",
                       "--wavelength-nm", "660"],
             "reexpose": ["reexpose", tiny_set, "-o", "{base}/reexposed", "--laser-power-w", "0.2"],
             "pixl budget": ["pixl", "budget", SCENES / "pixl_dense.yaml", "-o", "{base}/pixl", "--samples", "200"]}
    for name, spec in cases.items():
        base = tmp_path / name.replace(" ", "_")
        base.mkdir()
        fault = WriteFault(base, code, 0)
        fault.install(monkeypatch)
        result = in_process(*[str(a).format(base=base) for a in spec])
        monkeypatch.undo()
        assert fault.calls > 0, name
        assert result[0] == 1 and os.strerror(code) in one_error_line(result[2]), (name, result)
        assert [p for p in base.rglob("*") if p.is_file()] == [], name


def test_an_unreadable_frame_stops_scoring_with_one_line_naming_it(tiny_set, monkeypatch):
    import slsim.products.io as sio

    bad = tiny_set / "frames" / "000001.png"
    real_open = builtins.open

    def failing_open(file, mode="r", *a, **k):
        if isinstance(file, (str, os.PathLike)) and os.path.abspath(os.fspath(file)) == str(bad):
            raise OSError(errno.EIO, os.strerror(errno.EIO), str(bad))
        return real_open(file, mode, *a, **k)

    monkeypatch.setattr(builtins, "open", failing_open)
    monkeypatch.setattr(io, "open", failing_open)
    assert sio  # the frame readers open through builtins.open (PIL, hashlib reads)
    code, _, err = in_process("score", tiny_set)
    monkeypatch.undo()
    line = one_error_line(err)
    assert code == 1 and str(bad) in line and "Input/output error" in line


@pytest.mark.parametrize("name", ["labels.jsonl", "dataset.json"])
def test_a_truncated_record_file(work, tmp_path, name):
    """`slsim score` refuses the set with one line naming the file. `slsim
    dataset` run again rebuilds a damaged labels.jsonl from the frames'
    records, to the bytes of an untouched set; a damaged dataset.json (the
    set's identity) is refused, naming it, and nothing is touched."""
    args = [work / "tiny.yaml", "--frames", 3, "--seed", 13]
    out = tmp_path / "set"
    assert in_process("dataset", *args, "-o", out)[0] == 0
    whole = files(out)
    target = out / name
    target.write_bytes(target.read_bytes()[: len(target.read_bytes()) // 2])
    code, _, err = in_process("score", out)
    line = one_error_line(err)
    assert code == 2 and str(out) in line and (name in line or "not an slsim set" in line), line
    damaged = files(out)
    code, _, err = in_process("dataset", *args, "-o", out)
    if name == "labels.jsonl":
        assert code == 0, err
        assert files(out) == whole
    else:
        line = one_error_line(err)
        assert code == 2 and str(out / name) in line and "damaged" in line, line
        assert files(out) == damaged


def test_a_detector_program_that_hangs_is_stopped_naming_the_frame(tiny_set, tmp_path):
    hang = tmp_path / "hang.sh"
    hang.write_text("#!/bin/sh\nsleep 600\n")
    hang.chmod(0o755)
    t0 = time.monotonic()
    code, _, err = in_process("score", tiny_set, "--detector-cmd", f"{hang} {{frame}}",
                              "--detector-timeout-s", "1")
    line = one_error_line(err)
    assert time.monotonic() - t0 < 30, "the hung program's group outlived the timeout"
    assert code == 1 and "timed out after 1 s" in line and "000000.png" in line, line
    assert in_process("score", tiny_set, "--detector-cmd", f"{hang} {{frame}}",
                      "--detector-timeout-s", "0")[0] == 2


# ---------------------------------------------------------------- library noise
def test_a_truncated_exr_prints_slsims_line_only(work, tmp_path):
    """OpenEXR's C++ core prints ``Warning: Exception raised reading pixel
    data ...`` on stdout for a truncated file; the user sees slsim's one
    line on stderr and nothing else (a fresh interpreter: the descriptors
    as a user's shell has them)."""
    from slsim.products.io import write_passes_exr

    good = tmp_path / "good.exr"
    write_passes_exr(good, {"sun": np.random.default_rng(0).random((48, 64), dtype=np.float32)})
    bad = tmp_path / "passes.exr"
    data = good.read_bytes()
    bad.write_bytes(data[: len(data) // 2])
    code, out, err = run_main("expose", bad, "--scene", work / "tiny.yaml", "-o", tmp_path / "f.png")
    assert code == 2 and out == ""
    assert "not a readable EXR file" in one_error_line(err) and str(bad) in err
    assert err.count("\n") == 1, err
    assert not (tmp_path / "f.png").exists()


# ---------------------------------------------------------------- 3. kills
def _kill_when(proc, ready, timeout_s=300.0):
    deadline = time.monotonic() + timeout_s
    while proc.poll() is None and time.monotonic() < deadline:
        if ready():
            break
        time.sleep(0.002)
    if proc.poll() is None:
        proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)


def _staged(folder: Path, pattern: str):
    return lambda: any(folder.glob(pattern))


@pytest.mark.slow
def test_sigkill_anywhere_in_a_dataset_run_then_rerun_gives_the_same_bytes(work, tmp_path):
    """Ten kill points spread over a run of 3 frames (with reference frames
    and passes): at start-up, during a frame's render, between a frame's
    files, between frames, while labels.jsonl and dataset.json are
    written. Each killed run is run again; the files equal an uninterrupted
    run's."""
    args = ["dataset", work / "tiny.yaml", "--frames", 3, "--seed", 17, "--reference-frames", "--exr"]
    ref = tmp_path / "ref"
    assert run_main(*args, "-o", ref)[0] == 0
    whole = files(ref)

    points = {
        "start-up": lambda out: (lambda: time.sleep(0.5) or True),
        "first frame's files": lambda out: _staged(out / "frames", ".000000*.tmp-*"),
        "first record": lambda out: _staged(out / "labels", "000000.json"),
        "second frame's render": lambda out: _staged(out / "labels", "000000.json"),
        "second frame's files": lambda out: _staged(out / "frames", ".000001*.tmp-*"),
        "after two frames": lambda out: _staged(out / "labels", "000001.json"),
        "third frame's files": lambda out: _staged(out / "frames", ".000002*.tmp-*"),
        "last record": lambda out: _staged(out / "labels", "000002.json"),
        "labels.jsonl": lambda out: _staged(out, ".labels.jsonl.tmp-*"),
        "dataset.json": lambda out: _staged(out, ".dataset.json.tmp-*"),
    }
    delays = {"second frame's render": 0.3}
    reached = []
    for name, trigger in points.items():
        # A staged file lives for milliseconds: on a loaded machine the poll
        # can miss it and the run finishes unkilled, so a point gets up to
        # three tries (each rerun and compared all the same).
        for attempt in range(3):
            out = tmp_path / f"{name.replace(' ', '_').replace(chr(39), '')}-{attempt}"
            proc = subprocess.Popen([sys.executable, "-c", "from slsim.cli import main; main()",
                                     *map(str, args), "-o", str(out)],
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            ready = trigger(out)
            delay = delays.get(name, 0.0)
            _kill_when(proc, (lambda r=ready, d=delay: r() and (time.sleep(d) or True)))
            killed = proc.returncode == -signal.SIGKILL
            code, _, err = run_main(*args, "-o", out)
            assert code == 0, (name, err)
            assert files(out) == whole, name
            if killed:
                break
        reached.append(killed)
    assert sum(reached) >= 8, f"only {sum(reached)} of {len(points)} kill points were reached in three tries"


def _descendants(pid: int) -> list[int]:
    kids = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        with contextlib.suppress(OSError):
            kids += [int(c) for c in (task / "children").read_text().split()]
    return kids + [d for k in kids for d in _descendants(k)]


@pytest.mark.slow
def test_a_dask_worker_killed_mid_run_costs_only_time(work, tmp_path):
    pytest.importorskip("distributed")
    if not Path("/proc/self/task").is_dir():
        pytest.skip("needs /proc to find the workers")
    args = ["dataset", work / "tiny.yaml", "--frames", 6, "--seed", 19]
    ref = tmp_path / "ref"
    assert run_main(*args, "-o", ref)[0] == 0
    out = tmp_path / "two"
    proc = subprocess.Popen([sys.executable, "-c", "from slsim.cli import main; main()", *map(str, args),
                             "-o", str(out), "--workers", "2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    killed = None
    deadline = time.monotonic() + 300
    while proc.poll() is None and time.monotonic() < deadline and killed is None:
        if any((out / "labels").glob("*.json")) if (out / "labels").is_dir() else False:
            workers = [p for p in _descendants(proc.pid)
                       if b"worker" in Path(f"/proc/{p}/cmdline").read_bytes() or
                       b"spawn" in Path(f"/proc/{p}/cmdline").read_bytes()]
            if workers:
                killed = workers[-1]
                os.kill(killed, signal.SIGKILL)
        time.sleep(0.01)
    stdout, stderr = proc.communicate(timeout=600)
    if killed is None:
        pytest.skip("the run finished before a worker could be killed")
    assert proc.returncode == 0, stderr
    assert files(out) == files(ref)


def test_native_output_is_silenced_and_restored_across_threads(tmp_path):
    """Threads that overlap in :func:`quiet_native` (re-exposure's EXR pool)
    leave descriptors 1 and 2 where they were."""
    import threading

    from slsim.products.quiet import quiet_native

    before = [os.fstat(fd) for fd in (1, 2)]
    gate = threading.Barrier(4)

    def work():
        with quiet_native():
            gate.wait(timeout=10)
            os.write(1, b"native noise\n")
            time.sleep(0.01)

    threads = [threading.Thread(target=work) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    after = [os.fstat(fd) for fd in (1, 2)]
    assert [(s.st_dev, s.st_ino) for s in after] == [(s.st_dev, s.st_ino) for s in before]
