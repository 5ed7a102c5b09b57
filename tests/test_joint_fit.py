"""The joint grid fit (slsim.pipeline.joint_fit): a field drawn from a
known response surface is fitted back over (rendered unknown, power), and
each profile is the table's maximum over the other unknowns."""

import math
from pathlib import Path

import numpy as np
import pytest
from support import ROOT

from slsim.pipeline import joint_fit
from slsim.scoring.confusion import Confusion


def test_a_profile_is_the_maximum_over_the_other_unknowns():
    """A 3 x 4 table typed out: the spread's profile takes each row's
    maximum, the power's each column's."""
    table = np.array([[-9.0, -5.0, -7.0, -8.0],
                      [-6.0, -2.0, -1.0, -4.0],
                      [-3.0, -2.5, -6.0, -9.0]])
    points = [(0.1,), (0.2,), (0.3,)]
    spread = joint_fit.profile([0.1, 0.2, 0.3], lambda c: points[c[0]][0], table)
    assert spread.log_likelihood == (-5.0, -1.0, -2.5) and spread.best == 0.2
    powers = [0.05, 0.1, 0.2, 0.4]
    power = joint_fit.profile(powers, lambda c: powers[c[1]], table)
    assert power.log_likelihood == (-3.0, -2.0, -1.0, -4.0) and power.best == 0.2
    # chi-square 1 dof at 95 %: the interval ends where log L falls 1.92 below its top
    # (below: 0.1 + (1.92073 - 1) / (2 - 1) x (0.05 - 0.1); above: 0.2 + 1.92073 / 3 x (0.4 - 0.2))
    assert power.low == pytest.approx(0.053963, rel=1e-4)
    assert power.high == pytest.approx(0.328049, rel=1e-4)


def test_cells_that_tie_at_the_maximum_are_all_named():
    """Two powers with the same counts give the same log L: the best is the
    first in grid order, and both are listed; a power past the prior is
    not, though it scores higher."""
    f = Confusion(tp=90, fn=10, fp=20, tn=380)
    scored = []
    for k, spread in enumerate((0.1, 0.2)):
        for p, (tp, fp) in zip((0.05, 0.1, 0.2, 0.4), ((80, 60), (90, 20), (90, 20), (90, 20))):
            tp, fp = (tp, fp + 40) if k == 1 else (tp, fp)
            scored.append({"point": k, "condition": "day", "power_w": p, "tp": tp, "fn": 100 - tp, "fp": fp,
                           "tn": 400 - fp})
    scored[3].update(fp=19, tn=381)  # spread 0.1 at 0.4 W: closer still, but past the prior
    fit = joint_fit.from_scored(scored, {"day": f}, {"gravel_albedo_spread": [0.1, 0.2]}, [0.05, 0.1, 0.2, 0.4],
                                (0.05, 0.25))
    assert fit.best() == {"gravel_albedo_spread": 0.1, "laser_power": 0.1}
    assert fit.tied_best() == [{"gravel_albedo_spread": 0.1, "laser_power": 0.1},
                               {"gravel_albedo_spread": 0.1, "laser_power": 0.2}]
    assert fit.to_dict()["tied_best"] == fit.tied_best()


def test_the_grid_is_every_combination_with_the_first_unknown_slowest():
    grid = joint_fit.grid_points({"a": [2.0, 1.0], "b": [0.0, 3.0, 6.0]})
    assert grid == [(1.0, 0.0), (1.0, 3.0), (1.0, 6.0), (2.0, 0.0), (2.0, 3.0), (2.0, 6.0)]


def _rates(spread, power_w):
    """A response surface: false alarms fall with power and rise with the
    gravel's spread; obstacle accuracy rises with power."""
    fa = 1.0 / (1.0 + math.exp(6.0 * (math.log(power_w / 0.1) - 4.0 * (spread - 0.2))))
    acc = 0.85 + 0.14 * power_w / (power_w + 0.05)
    return acc, fa


def test_the_fit_recovers_the_values_a_field_was_drawn_at(monkeypatch, tmp_path):
    """Two conditions, each with n frames per rendered point; the field's
    counts are binomial draws at (spread 0.2, 0.1 W). The fit's maximum is
    there, and both intervals hold it; a second field at (0.3, 0.2 W) moves
    the maximum there (the fit reads the field, not a constant)."""
    from slsim.pipeline import field_fit

    n_sim = 4000

    def fake_set(scene, values, frames, folder, seed, crop):
        return Path(f"{values['gravel_albedo_spread']}")

    def fake_score(folder, power_w, work_dir, seed=None, params=None, condition=None):
        acc, fa = _rates(float(str(folder)), power_w)
        obstacles = n_sim // 3
        clear = n_sim - obstacles
        tp, fp = round(acc * obstacles), round(fa * clear)
        c = Confusion(tp=tp, tn=clear - fp, fp=fp, fn=obstacles - tp)
        return field_fit.PowerPoint(condition, power_w, None, 40.0, c)

    monkeypatch.setattr(joint_fit, "condition_set", fake_set)
    monkeypatch.setattr(field_fit, "score_at_power", fake_score)
    monkeypatch.setattr(joint_fit, "cell_key", lambda scene, values, *a, **kw: repr((values, kw)))

    class _Scene:
        unknowns = [type("U", (), {"name": "gravel_albedo_spread"})()]

    rng = np.random.default_rng(7)
    powers = np.geomspace(0.025, 0.4, 9)
    for truth in ((0.2, 0.1), (0.3, 0.2)):
        field = {}
        for name, (obstacles, clear) in {"night": (430, 1100), "day": (150, 480)}.items():
            acc, fa = _rates(*truth)
            tp, fp = rng.binomial(obstacles, acc), rng.binomial(clear, fa)
            field[name] = Confusion(tp=int(tp), tn=int(clear - fp), fp=int(fp), fn=int(obstacles - tp))
        fit = joint_fit.fit_unknowns({"night": _Scene(), "day": _Scene()}, field,
                                     {"gravel_albedo_spread": [0.1, 0.2, 0.3, 0.4]}, powers, 10, tmp_path)
        best = fit.best()
        assert best["gravel_albedo_spread"] == truth[0]
        assert best["laser_power"] == pytest.approx(truth[1], rel=0.2)
        power = fit.profiles["laser_power"]
        assert power.low is not None and power.low <= truth[1] <= (power.high or math.inf)
        assert fit.log_likelihood.shape == (4, 9)
        assert len(fit.scored) == 4 * 9 * 2
    # powers past the prior are scored, not fitted: the best stays inside it
    bounded = joint_fit.from_scored(list(fit.scored), field, {"gravel_albedo_spread": [0.1, 0.2, 0.3, 0.4]}, powers,
                                    (0.025, 0.12))
    assert bounded.best()["laser_power"] <= 0.12 and max(bounded.profiles["laser_power"].values) <= 0.12
    assert bounded.log_likelihood.shape == (4, 9)


def test_a_rerun_or_a_grown_grid_scores_only_the_cells_it_lacks(monkeypatch, tmp_path):
    """Sets and scored cells are kept by value: a rerun scores nothing and
    makes no set; a value added between two and a new power score only the
    new cells (and make sets only where a cell is new); a kept cell made for
    another scene is refused."""
    from slsim.config import load_scene
    from slsim.config.unknowns import with_values
    from slsim.pipeline import field_fit
    from slsim.pipeline.cell_cache import StaleCell

    calls = {"sets": [], "scores": []}

    def fake_set(scene, values, frames, folder, seed, crop):
        calls["sets"].append((scene.name, values["gravel_albedo_spread"]))
        return Path(folder)

    def fake_score(folder, power_w, work_dir, seed=None, params=None, condition=None):
        calls["scores"].append((condition, Path(folder).parent.name, power_w))
        return field_fit.PowerPoint(condition, power_w, None, 40.0, Confusion(tp=9, tn=18, fp=2, fn=1))

    monkeypatch.setattr(joint_fit, "condition_set", fake_set)
    monkeypatch.setattr(field_fit, "score_at_power", fake_score)
    scenes = {n: load_scene(ROOT / "scenes" / f"{n}.yaml") for n in ("bumper_night_1p2m", "bumper_day_1p2m")}
    field = {n: Confusion(tp=90, tn=180, fp=20, fn=10) for n in scenes}

    def run(spreads, powers, sc=scenes):
        calls["sets"].clear()
        calls["scores"].clear()
        return joint_fit.fit_unknowns(sc, field, {"gravel_albedo_spread": spreads}, powers, 10, tmp_path)

    first = run([0.1, 0.3], [0.05, 0.1, 0.2])
    assert len(calls["scores"]) == 2 * 3 * 2 and len(calls["sets"]) == 4
    assert (tmp_path / "scored" / "gravel_albedo_spread=0.3" / "bumper_day_1p2m_0.1W.json").is_file()
    again = run([0.1, 0.3], [0.05, 0.1, 0.2])
    assert calls["scores"] == calls["sets"] == [] and again.to_dict() == first.to_dict()
    grown = run([0.1, 0.2, 0.3], [0.05, 0.1, 0.14, 0.2])
    new = sorted((p, w) for _, p, w in calls["scores"])
    assert new == sorted([("gravel_albedo_spread=0.2", w) for w in (0.05, 0.1, 0.14, 0.2)] * 2
                         + [("gravel_albedo_spread=0.1", 0.14)] * 2 + [("gravel_albedo_spread=0.3", 0.14)] * 2)
    assert sorted(calls["sets"]) == sorted((n, v) for n in scenes for v in (0.1, 0.2, 0.3))
    assert grown.log_likelihood.shape == (3, 4) and len(grown.scored) == 3 * 4 * 2
    # the cells kept at the old points are the ones scored before, in place
    old = {(c["gravel_albedo_spread"], c["condition"], c["power_w"]): c["tp"] for c in first.scored}
    assert all(old[k] == c["tp"] for c in grown.scored
               if (k := (c["gravel_albedo_spread"], c["condition"], c["power_w"])) in old)
    changed = dict(scenes, bumper_day_1p2m=with_values(scenes["bumper_day_1p2m"], {"beam_waist": 1.5}))
    with pytest.raises(StaleCell, match="bumper_day_1p2m_0.05W.json: scored for another scene"):
        run([0.1, 0.3], [0.05, 0.1, 0.2], changed)


def test_the_power_is_not_a_rendered_unknown(tmp_path):
    with pytest.raises(ValueError, match="re-exposure"):
        joint_fit.fit_unknowns({}, {}, {"laser_power": [0.1, 0.2]}, [0.1, 0.2, 0.3], 10, tmp_path)


@pytest.mark.parametrize("args, message", [
    (["--vary", "lens_blur"], "NAME=A:B:N"),
    (["--vary", "lens_blur=1"], "at least two values"),
    (["--vary", "lens_blur=0:9:3"], "leaves the prior [0, 6]"),
    (["--vary", "beam_colour=1,2"], "no scene has this unknown"),
    (["--laser-power-w", "0.1:0.2:2"], "at least three powers"),
])
def test_slsim_fit_refuses_a_bad_grid_with_one_line(tmp_path, args, message):
    from typer.testing import CliRunner

    from slsim.cli import app

    scene = str(ROOT / "scenes" / "bumper_day_1p2m.yaml")
    result = CliRunner().invoke(app, ["fit", scene, *args, "-o", str(tmp_path / "o")])
    assert result.exit_code == 2 and message in result.output, result.output
    assert "Traceback" not in result.output and not (tmp_path / "o").exists()


def test_slsim_fit_refuses_a_kept_cell_of_another_scene_with_one_line(tmp_path):
    from typer.testing import CliRunner

    from slsim.cli import app

    out = tmp_path / "o"
    stale = out / "scored" / "gravel_albedo_spread=0.1" / "bumper_day_1p2m_0.1W.json"
    stale.parent.mkdir(parents=True)
    stale.write_text('{"key": "made for another scene", "tp": 1}\n')
    scene = str(ROOT / "scenes" / "bumper_day_1p2m.yaml")
    result = CliRunner().invoke(app, ["fit", scene, "--vary", "gravel_albedo_spread=0.1,0.2", "--laser-power-w",
                                      "0.1,0.15,0.2", "--frames", "4", "-o", str(out)])
    assert result.exit_code == 2 and "bumper_day_1p2m_0.1W.json: scored for another scene" in result.output
    assert "Traceback" not in result.output and not (out / "fit.json").exists() and not (out / "sets").exists()


def test_slsim_fit_refuses_the_held_out_condition(tmp_path):
    from typer.testing import CliRunner

    from slsim.cli import app

    scene = str(ROOT / "scenes" / "bumper_day_0p7m.yaml")
    result = CliRunner().invoke(app, ["fit", scene, "-o", str(tmp_path / "o")])
    assert result.exit_code == 2 and "held out for the blind prediction" in result.output
