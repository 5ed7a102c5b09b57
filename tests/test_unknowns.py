"""The scenes' unknowns (slsim.config.unknowns): every input seed 000 does
not give is listed with a prior and a source, the scene's value lies in
its prior, and the fields an unknown names can be read and set."""

import json

import pytest
from typer.testing import CliRunner

from slsim.cli import app
from slsim.config.unknowns import UnknownError, get_field, provenance, unknown_value, with_values
from support import load

#: What the field-validation issue asks to be written down, at least.
REQUIRED = {"laser_power", "beam_waist", "beam_divergence", "beam_nonuniformity", "lens_blur",
            "gravel_albedo_spread", "pebble_size", "speckle_contrast"}


@pytest.mark.parametrize("name,extra", [("bumper_day_1p2m", {"sun_elevation", "sun_azimuth"}),
                                        ("bumper_day_0p7m", {"sun_elevation", "sun_azimuth"}),
                                        ("bumper_night_1p2m", {"night_shutter_scale"})])
def test_each_fig13_condition_lists_its_unknowns_inside_their_priors(name, extra):
    scene = load(name)
    rows = {u["name"]: u for u in provenance(scene)}
    assert REQUIRED | extra <= set(rows)
    for u in rows.values():
        lo, hi = u["prior"]
        assert lo <= u["value"] <= hi, u
        assert len(u["source"]) > 30
        if u["status"] == "inferred":  # from the two 1.2 m conditions, never the held-out 0.7 m one
            assert u["fitted_to"] == ["bumper_night_1p2m", "bumper_day_1p2m"]
            assert u["interval"][0] <= u["value"] <= u["interval"][1]
        else:
            assert u["status"] == "assumed" and u["interval"] is None
    assert {n for n, u in rows.items() if u["status"] == "inferred"} == {
        "laser_power", "beam_waist", "lens_blur", "gravel_albedo_spread", "label_miss_rate", "label_contact_height"}


def test_an_unknown_sets_every_field_it_names_and_the_scene_is_checked_again():
    scene = load("bumper_day_1p2m")
    wide = with_values(scene, {"beam_waist": 2.5, "laser_power": 0.12})
    laser = wide.projectors[0]
    assert (laser.waist_radius_x_mm, laser.waist_radius_y_mm, laser.power_w) == (2.5, 2.5, 0.12)
    assert unknown_value(wide, "beam_waist") == 2.5 and scene.projectors[0].power_w == 0.1265
    with pytest.raises(ValueError, match="power_w"):
        with_values(scene, {"laser_power": -1.0})  # the model refuses it, naming the field
    with pytest.raises(UnknownError, match="no unknown 'laser_watts'"):
        with_values(scene, {"laser_watts": 0.1})
    assert get_field(scene, "projectors.laser.beams.count") == 11
    raw = scene.model_dump()
    raw["camera"]["speckle"] = None  # switched off: the unknown stays listed, with no value
    plain = type(scene).model_validate(raw)
    assert unknown_value(plain, "speckle_contrast") is None
    with pytest.raises(UnknownError, match="switched off"):
        with_values(plain, {"speckle_contrast": 0.5})


def test_an_unknown_that_names_no_field_is_a_config_error(tmp_path):
    """exit 2, one line naming the file and the unknown."""
    base = (load.__globals__["SCENES"] / "bumper_night_1p2m.yaml").resolve()
    bad = tmp_path / "bad.yaml"
    bad.write_text(f"extends: {base}\nunknowns:\n  - {{name: laser_power, fields: [projectors.laser.power_mw], "
                   "prior: [0.01, 0.2], source: x}\n")
    result = CliRunner().invoke(app, ["unknowns", str(bad)])
    assert result.exit_code == 2
    assert "unknowns laser_power" in result.output and "power_mw" in result.output
    assert "Traceback" not in result.output and len(result.output.strip().splitlines()) == 1


def test_slsim_unknowns_prints_and_writes_json():
    path = load.__globals__["SCENES"] / "bumper_night_1p2m.yaml"
    result = CliRunner().invoke(app, ["unknowns", str(path), "--json"])
    assert result.exit_code == 0
    rows = json.loads(result.output)[str(path)]
    assert {r["name"] for r in rows} >= REQUIRED
    shutter = next(r for r in rows if r["name"] == "night_shutter_scale")
    assert shutter["fields"] == ["protocol.shutter_scale"] and shutter["value"] == 3


#: The values every unknown had before the fit, typed out (scenes/assumed).
ASSUMED = {"laser_power": 0.05, "beam_waist": 1.5, "lens_blur": 0.0, "gravel_albedo_spread": 0.3}


@pytest.mark.parametrize("name", ["bumper_night_1p2m", "bumper_day_1p2m", "bumper_day_0p7m"])
def test_the_assumed_set_stays_loadable_and_differs_only_in_what_was_fitted(name):
    """scenes/assumed/<condition>.yaml is the shipped condition with the
    fitted unknowns back at their assumed values and status: every other
    field is the shipped scene's (the 0.7 m day scene also goes back to
    its F1-best threshold, which the fit fixed), and the paper's labeller
    is not modelled: it scores on slsim's geometric label."""
    from slsim.config import load_scene
    from support import ROOT

    shipped = load(name)
    assumed = load_scene(ROOT / "scenes" / "assumed" / f"{name}.yaml")
    rows = {u["name"]: u for u in provenance(assumed)}
    for unknown, value in ASSUMED.items():
        assert rows[unknown]["value"] == value and rows[unknown]["status"] == "assumed"
        assert rows[unknown]["fitted_to"] == [] and rows[unknown]["interval"] is None
    for unknown in ("label_miss_rate", "label_contact_height"):
        assert rows[unknown]["value"] is None and rows[unknown]["status"] == "assumed"
    assert assumed.hazard.hand_label is None and shipped.hazard.hand_label is not None
    back = with_values(assumed, {u: unknown_value(shipped, u) for u in ASSUMED}).model_dump()
    mine = shipped.model_dump()
    for d in (back, mine):
        d.pop("description")
        d["unknowns"] = [u["name"] for u in d["unknowns"]]
        d["protocol"].pop("threshold_dn")
        d["hazard"].pop("hand_label")
    assert back == mine
    assert assumed.protocol.threshold_dn == "f1_best"
