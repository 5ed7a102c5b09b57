"""``slsim reexpose``: a finished set's stored passes exposed anew, with no
render -- the set itself at its own settings, the laser linear in power,
resumable, and refusals before any work."""

import filecmp
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from slsim.cli import app

runner = CliRunner()


def _same_tree(a: Path, b: Path) -> list[str]:
    """Relative paths that differ (missing on either side, or other bytes)."""
    names = sorted({p.relative_to(a) for p in a.rglob("*") if p.is_file()}
                   | {p.relative_to(b) for p in b.rglob("*") if p.is_file()})
    return [str(n) for n in names if not ((a / n).is_file() and (b / n).is_file()
                                          and filecmp.cmp(a / n, b / n, shallow=False))]


@pytest.fixture(scope="module")
def night_set(tmp_path_factory, scene_dir, renderer):
    """Four night frames with their passes and laser-off frames."""
    root = tmp_path_factory.mktemp("reexpose")
    out = root / "A"
    result = runner.invoke(app, ["dataset", str(scene_dir / "bumper_night_1p2m.yaml"), "-o", str(out),
                                 "--frames", "4", "--exr", "--reference-frames", "--seed", "3"])
    assert result.exit_code == 0, result.output
    return out


@pytest.mark.render
def test_reexposed_at_its_own_settings_the_set_is_itself_byte_for_byte(night_set, tmp_path):
    out = tmp_path / "B"
    result = runner.invoke(app, ["reexpose", str(night_set), "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert _same_tree(night_set, out) == []


def _dot_signal(folder: Path) -> tuple[float, float]:
    """Mean laser-on minus laser-off DN over 5 x 5 windows on every seen dot
    of every frame, and its standard error from the DN noise (shot + read,
    both frames)."""
    from slsim.products.io import read_dn_frame

    total, var, n = 0.0, 0.0, 0
    manifest = json.loads((folder / "dataset.json").read_text())
    scene = manifest["identity"]["scene"]
    gain = 255 / scene["camera"]["sensor"]["full_well_e"]
    read = scene["camera"]["sensor"]["read_noise_e"]
    for line in (folder / "labels.jsonl").read_text().splitlines():
        record = json.loads(line)
        on = read_dn_frame(folder / record["files"]["frame"]["path"]).astype(float)
        off = read_dn_frame(folder / record["files"]["reference"]["path"]).astype(float)
        for x, y, v in record["dots"]["laser_laser"]["keypoints"]:
            if v == 2:
                c, r = int(x), int(y)
                a, b = on[r - 2:r + 3, c - 2:c + 3], off[r - 2:r + 3, c - 2:c + 3]
                assert a.max() < 255  # nothing saturates: the signal is linear in the light
                total += (a - b).sum()
                var += (gain * (a + b) + 2 * (gain * read) ** 2 + 2 / 12).sum()
                n += a.size
    return total / n, np.sqrt(var) / n


@pytest.mark.render
def test_twice_the_power_gives_twice_the_dot_signal_within_shot_noise(night_set, tmp_path):
    """At a fixed shutter, the laser-on minus laser-off signal in the dot
    windows doubles with the power (its passes are linear in the light),
    within the frames' own shot and read noise; the written passes are the
    stored ones scaled, and the ambient-free frames elsewhere do not change."""
    from slsim.products.io import read_passes_exr

    one, two = tmp_path / "P1", tmp_path / "P2"
    for out, power in ((one, "0.02"), (two, "0.04")):
        result = runner.invoke(app, ["reexpose", str(night_set), "-o", str(out), "--laser-power-w", power,
                                     "--exposure-s", "0.0008"])
        assert result.exit_code == 0, result.output
    s1, e1 = _dot_signal(one)
    s2, e2 = _dot_signal(two)
    assert s1 > 20 * e1  # a real signal
    assert abs(s2 - 2 * s1) < 4 * np.hypot(e2, 2 * e1), (s1, s2, e1, e2)
    a = read_passes_exr(one / "frames" / "000000.exr")["laser_laser"]
    b = read_passes_exr(two / "frames" / "000000.exr")["laser_laser"]
    src = read_passes_exr(night_set / "frames" / "000000.exr")["laser_laser"]
    assert np.array_equal(a, src * np.float32(0.02 / 0.1265)) and np.array_equal(b, src * np.float32(0.04 / 0.1265))
    manifest = json.loads((two / "dataset.json").read_text())
    assert manifest["identity"]["scene"]["projectors"][0]["power_w"] == 0.04
    assert manifest["identity"]["scene"]["camera"]["detector"]["exposure_s"] == 0.0008
    assert manifest["identity"]["reexposed"]["render_seed"] == 3
    records = [json.loads(line) for line in (two / "labels.jsonl").read_text().splitlines()]
    assert all(r["exposure_s"] == 0.0008 for r in records)
    source = [json.loads(line) for line in (night_set / "labels.jsonl").read_text().splitlines()]
    assert [r["dots"] for r in records] == [r["dots"] for r in source]  # labels untouched


@pytest.mark.render
def test_another_seed_draws_other_noise_and_the_same_light(night_set, tmp_path):
    from slsim.products.io import read_dn_frame

    out = tmp_path / "S"
    assert runner.invoke(app, ["reexpose", str(night_set), "-o", str(out), "--seed", "9", "--no-exr"]).exit_code == 0
    assert not list((out / "frames").glob("*.exr"))
    a = read_dn_frame(night_set / "frames" / "000001.png").astype(float)
    b = read_dn_frame(out / "frames" / "000001.png").astype(float)
    assert not np.array_equal(a, b)
    assert abs(a.mean() - b.mean()) < 0.05 * max(a.mean(), 1.0)


@pytest.mark.render
def test_an_interrupted_reexposure_finishes_to_the_same_bytes(night_set, tmp_path):
    from slsim.pipeline.reexpose import ReexposeRequest, run_reexpose

    request = ReexposeRequest(laser_power_w=0.08)
    clean, cut = tmp_path / "clean", tmp_path / "cut"
    run_reexpose(night_set, clean, request)

    def stop(done, total):
        if done == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_reexpose(night_set, cut, request, progress=stop)
    assert not json.loads((cut / "dataset.json").read_text())["complete"]
    (cut / "frames" / "000001.png").write_bytes(b"torn")  # a damaged frame is redone
    run_reexpose(night_set, cut, request)
    assert _same_tree(clean, cut) == []


@pytest.mark.render
def test_worker_processes_give_the_threads_bytes(night_set, tmp_path, monkeypatch):
    """A long set goes to worker processes: the same files as on threads."""
    from slsim.pipeline import reexpose

    request = reexpose.ReexposeRequest(laser_power_w=0.03, exposure_s=0.001)
    reexpose.run_reexpose(night_set, tmp_path / "threads", request)
    monkeypatch.setattr(reexpose, "PROCESS_MIN_FRAMES", 1)
    monkeypatch.setattr(reexpose, "CHUNK_FRAMES", 1)
    seen = []
    reexpose.run_reexpose(night_set, tmp_path / "processes", request, progress=lambda d, t: seen.append(d),
                          processes=True)
    assert _same_tree(tmp_path / "threads", tmp_path / "processes") == []
    assert seen == [0, 1, 2, 3, 4]


def _refused(args, *untouched: Path):
    before = {p: sorted(x.name for x in p.rglob("*")) if p.exists() else None for p in untouched}
    result = runner.invoke(app, args)
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.exit_code == 2, result.output
    assert len(lines) == 1 and lines[0].startswith("slsim: error: ") and "Traceback" not in result.output
    for p, names in before.items():
        assert (sorted(x.name for x in p.rglob("*")) if p.exists() else None) == names
    return lines[0]


@pytest.mark.render
def test_a_set_without_passes_and_a_mismatched_out_are_refused(night_set, tmp_path, scene_dir):
    bare = tmp_path / "bare"
    assert runner.invoke(app, ["dataset", str(scene_dir / "bumper_night_1p2m.yaml"), "-o", str(bare),
                               "--frames", "1"]).exit_code == 0
    line = _refused(["reexpose", str(bare), "-o", str(tmp_path / "X")], tmp_path / "X")
    assert "--exr" in line and str(bare) in line
    other = tmp_path / "other"
    assert runner.invoke(app, ["reexpose", str(night_set), "-o", str(other), "--laser-power-w", "0.1"]).exit_code == 0
    line = _refused(["reexpose", str(night_set), "-o", str(other), "--laser-power-w", "0.2"], other)
    assert "another scene, seed or options" in line
    assert "source" in _refused(["reexpose", str(night_set), "-o", str(night_set)], night_set)
    assert "--laser-power-w" in _refused(["reexpose", str(night_set), "-o", str(tmp_path / "Y"),
                                          "--laser-power-w", "0"], tmp_path / "Y")
    assert "not an slsim set" in _refused(["reexpose", str(tmp_path / "nothing"), "-o", str(tmp_path / "Z")],
                                          tmp_path / "Z")
