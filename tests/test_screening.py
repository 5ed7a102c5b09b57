"""Morris screening of the Fig. 13 unknowns (slsim.pipeline.screening):
the prior mapping, and the indices of an evaluator whose elementary effects
are known in closed form."""

import math

import numpy as np
import pytest

from slsim.config.models import Unknown
from slsim.pipeline.screening import screen_with, unit_to_value


def _unknown(name, lo, hi, log=False):
    return Unknown(name=name, fields=["projectors.laser.power_w"], prior=(lo, hi), source="test", log_scale=log)


def test_the_unit_cube_maps_onto_each_prior():
    lin, log = _unknown("a", 2.0, 6.0), _unknown("p", 0.01, 0.2, log=True)
    assert [unit_to_value(lin, x) for x in (0, 0.25, 1)] == pytest.approx([2.0, 3.0, 6.0])
    assert unit_to_value(log, 0.5) == pytest.approx(math.sqrt(0.01 * 0.2))
    assert unit_to_value(log, 1.0) == pytest.approx(0.2)


def test_morris_ranks_an_influential_unknown_above_an_idle_one():
    """y = 3 u_a + u_b^2 on the unit scale (u from each prior): every
    elementary effect of a is 3, so mu* = 3 and sigma = 0; c does nothing,
    mu* = 0; b's effects are positive, between 0 and 2."""
    a, b, c = _unknown("a", 0.0, 10.0), _unknown("b", 1.0, 2.0), _unknown("c", 0.01, 1.0, log=True)

    def evaluate(k, v):
        ua, ub = v["a"] / 10.0, v["b"] - 1.0
        return {"cond.f1": 3 * ua + ub**2}

    s = screen_with(evaluate, [a, b, c], trajectories=6, levels=4, seed=1)
    m = s.indices["cond.f1"]
    assert m["a"]["mu_star"] == pytest.approx(3.0) and m["a"]["sigma"] == pytest.approx(0.0, abs=1e-9)
    assert m["c"]["mu_star"] == pytest.approx(0.0, abs=1e-12)
    assert 0 < m["b"]["mu_star"] < 2
    assert len(s.points) == 6 * 4 and "a" in s.table()


@pytest.mark.render
@pytest.mark.slow
def test_slsim_screen_makes_a_set_per_point_and_writes_the_indices(tmp_path, scene_dir):
    """One small night condition, two unknowns, two trajectories: six
    points. A step in the laser power alone is re-exposed from the last
    rendered set (no folder of its own), and scores what a set rendered at
    that point scores; every other point is a finished set. screening.json
    holds mu* for every cell; an unknown no scene has is refused (exit 2);
    a rerun reuses the sets."""
    import json

    from typer.testing import CliRunner

    from slsim.cli import app

    scene = tmp_path / "night.yaml"
    scene.write_text(f"extends: {scene_dir / 'bumper_night_1p2m.yaml'}\n"
                     "camera: {sensor: {width_px: 320, height_px: 240}, lens: {focal_length_mm: 0.8669}}\n"
                     "render: {window_px: 10, laser_spp: 16, window_spp: 16}\n"
                     "protocol: {motion_blur: false}\n")
    args = ["screen", str(scene), "--unknowns", "speckle_contrast,laser_power", "--frames", "3",
            "--trajectories", "2", "-o", str(tmp_path / "out")]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    doc = json.loads((tmp_path / "out" / "screening.json").read_text())
    cells = {f"bumper_night_1p2m.{c}" for c in ("obstacle_accuracy", "false_alarm_rate", "f1")}
    assert len(doc["points"]) == 6 and set(doc["cells"]) == cells
    # A cell undefined at some point (no obstacle frame among three) is left out of the analysis.
    assert "bumper_night_1p2m.false_alarm_rate" in doc["morris"] and set(doc["morris"]) <= cells
    assert doc["morris"]["bumper_night_1p2m.false_alarm_rate"]["speckle_contrast"]["mu_star"] >= 0
    points = np.array(doc["points"])
    power_steps, last = [], None  # points that differ from the last rendered one in the power alone
    for k in range(6):
        if last is not None and np.flatnonzero(points[k] != last).tolist() == [1]:
            power_steps.append(k)
        else:
            last = points[k]
    assert len(power_steps) >= 2  # at least one per trajectory
    for k in range(6):
        made = (tmp_path / "out" / "points" / f"{k:04d}" / "bumper_night_1p2m" / "dataset.json").is_file()
        assert made == (k not in power_steps), k
    # the re-exposed point against a set rendered there
    from slsim.config import load_scene
    from slsim.config.unknowns import with_values
    from slsim.perception import DetectorParams
    from slsim.pipeline.dataset import run_dataset
    from slsim.pipeline.protocol import apply_protocol
    from slsim.pipeline.screening import screened_unknowns, unit_to_value
    from slsim.pipeline.sets import DatasetRequest
    from slsim.scoring.harness import builtin_detector, score_set
    from slsim.scoring.sweeps import sweep_set

    k = power_steps[0]
    cfg = load_scene(scene)
    chosen = screened_unknowns({cfg.name: cfg}, ["speckle_contrast", "laser_power"])
    varied, request = apply_protocol(with_values(cfg, {u.name: unit_to_value(u, x) for u, x in zip(chosen, points[k])}),
                                     DatasetRequest(frames=3, seed=0, reference_frames=True, crop="detector"))
    run_dataset(varied, tmp_path / "direct", request)
    t = sweep_set(tmp_path / "direct", DetectorParams()).best_threshold_dn()
    direct = score_set(tmp_path / "direct", builtin_detector(DetectorParams(threshold_dn=t))).confusion()
    assert doc["cells"]["bumper_night_1p2m.f1"][k] == pytest.approx(direct.f1, nan_ok=True)
    assert doc["cells"]["bumper_night_1p2m.false_alarm_rate"][k] == pytest.approx(direct.false_alarm_rate,
                                                                                   nan_ok=True)
    assert (tmp_path / "out" / "screening.png").is_file()
    first = tmp_path / "out" / "points" / "0000" / "bumper_night_1p2m" / "frames" / "000000.png"
    stamp = first.stat().st_mtime_ns
    assert CliRunner().invoke(app, args).exit_code == 0
    assert first.stat().st_mtime_ns == stamp  # the finished sets are kept
    bad = CliRunner().invoke(app, ["screen", str(scene), "--unknowns", "laser_colour", "-o", str(tmp_path / "b")])
    assert bad.exit_code == 2 and "laser_colour" in bad.output
