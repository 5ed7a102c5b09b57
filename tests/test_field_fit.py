"""The laser-power fit (slsim.pipeline.field_fit): a synthetic "field" made
by slsim at a known power, with noise of its own, is fitted back by
re-exposing one rendered set over a grid of powers."""

import numpy as np
import pytest

from slsim.pipeline.field_fit import fit_laser_power, protocol_exposure_s, score_at_power

pytestmark = [pytest.mark.render, pytest.mark.slow]


@pytest.fixture(scope="module")
def day_set(tmp_path_factory, scene_kit):
    """30 half-size day frames (0.2 m apart, 35 % obstacles) with passes,
    under the protocol, of the assumed day scene (50 mW, gravel spread 0.3:
    false alarms that a power fit can read)."""
    pytest.importorskip("mitsuba")
    from support import with_overrides

    from slsim.pipeline.dataset import DatasetRequest, run_dataset
    from slsim.pipeline.protocol import apply_protocol

    from slsim.config import load_scene
    from support import ROOT

    assumed = load_scene(ROOT / "scenes" / "assumed" / "bumper_day_1p2m.yaml")
    raw = scene_kit.small(assumed, 646, 484).model_dump()
    # The obstacles' share pinned at the 35 % this set was sized for: with
    # the shipped day scene's 0.27 (Fig. 13's day counts) these 30 frames
    # leave the fit's lower end open (the grid's 0.05 W inside the interval).
    scene = with_overrides(raw, {"render.window_spp": 64, "render.laser_spp": 64, "world.obstacles.share": 0.35})
    scene, request = apply_protocol(scene, DatasetRequest(frames=30, seed=3, exr=True, crop="detector"))
    out = tmp_path_factory.mktemp("field") / "day"
    run_dataset(scene, out, request)
    return out


def test_the_protocol_shutter_follows_the_power(day_set):
    """t = 230 / (K median(s L + A)): more power, a shorter shutter, and at
    the set's own power the shutter the set was made with."""
    from slsim.pipeline.reexpose import read_source

    scene = read_source(day_set).scene
    own = protocol_exposure_s(scene, scene.projectors[0].power_w, "detector")
    assert own == pytest.approx(scene.camera.detector.exposure_s, rel=1e-9)
    assert protocol_exposure_s(scene, 0.2, "detector") < own


def test_the_fit_recovers_the_power_of_a_synthetic_field(day_set, tmp_path):
    """The field: the set re-exposed at 0.13 W with another noise seed,
    scored like the paper (its F1-best T): most clear frames still alarm.
    Fitted over 0.05-0.5 W on the set's own noise, its 95 % interval holds
    0.13 W and leaves out the grid's ends, where the false-alarm rate is
    far from the field's. Reading the false-alarm rate as its complement
    fails it."""
    field = score_at_power(day_set, 0.13, tmp_path, seed=77).confusion
    assert 0.6 * field.clear < field.fp < field.clear  # the power leaves its mark on the counts
    fit = fit_laser_power({"day": day_set}, {"day": field}, np.geomspace(0.05, 0.5, 13), tmp_path)
    f = fit.fit
    assert f.low is not None and f.high is not None
    assert f.low <= 0.13 <= f.high
    assert f.low > 0.05 and f.high < 0.5
    rates = [p.confusion.false_alarm_rate for p in fit.points]
    assert rates[0] > 0.8 and rates[-1] < 0.2  # the false alarms are what tells the powers apart


def test_slsim_fit_power_writes_the_fit_and_refuses_the_held_out_condition(day_set, tmp_path):
    """exit 0 with fit.json and fit.png; the 0.7 m day set (the blind
    condition) and a second set of one condition are refused, exit 2."""
    import json
    import shutil

    from typer.testing import CliRunner

    from slsim.cli import app

    result = CliRunner().invoke(app, ["fit-power", str(day_set), "--laser-power-w", "0.05:0.3:3:log",
                                      "-o", str(tmp_path / "fit")])
    assert result.exit_code == 0, result.output
    assert "laser power fitted to bumper_day_1p2m" in result.output
    fit = json.loads((tmp_path / "fit" / "fit.json").read_text())
    assert len(fit["laser_power_w"]["grid"]) == 3 and len(fit["points"]) == 3
    assert (tmp_path / "fit" / "fit.png").stat().st_size > 1000
    held = tmp_path / "held"
    shutil.copytree(day_set, held)
    manifest = json.loads((held / "dataset.json").read_text())
    manifest["identity"]["scene"]["name"] = "bumper_day_0p7m"
    (held / "dataset.json").write_text(json.dumps(manifest))
    for args in ([str(held)], [str(day_set), str(day_set)]):
        result = CliRunner().invoke(app, ["fit-power", *args])
        assert result.exit_code == 2, result.output
        assert "Traceback" not in result.output
    assert "held out for the blind prediction" in CliRunner().invoke(app, ["fit-power", str(held)]).output
