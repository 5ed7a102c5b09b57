"""Scene files: inheritance, validation and the clear-error contract."""

import subprocess
import sys

import pytest

from support import SCENES, load
from slsim.config import ConfigError, load_scene

SHIPPED = sorted(p.stem for p in SCENES.glob("*.yaml") if not p.name.startswith("_"))


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_scenes_validate(name):
    s = load(name)
    assert s.name == name


def test_expected_scenes_ship():
    assert {"bumper_day_0p7m", "bumper_day_1p2m", "bumper_night_1p2m", "lunar_polar_day",
            "lunar_polar_night", "pixl_dense", "pixl_sparse"} <= set(SHIPPED)


def test_day_and_night_differ_only_in_the_sun():
    day, night = load("bumper_day_1p2m").model_dump(), load("bumper_night_1p2m").model_dump()
    diff = {k for k in day if day[k] != night[k]}
    # ... and in what their field tests leave unknown: the Sun's place by
    # day, a night shutter longer than the day rule's; and in the share of
    # the path the obstacles take, which Fig. 13's obstacle counts set.
    assert diff == {"name", "description", "environment", "protocol", "unknowns", "world"}
    assert {k for k in day["world"] if day["world"][k] != night["world"][k]} == {"obstacles"}
    day["world"]["obstacles"].pop("share"), night["world"]["obstacles"].pop("share")
    assert day["world"] == night["world"]
    assert {k for k in day["protocol"] if day["protocol"][k] != night["protocol"][k]} == {"shutter_scale"}
    day_unknowns = {u["name"] for u in day["unknowns"]}
    night_unknowns = {u["name"] for u in night["unknowns"]}
    assert day_unknowns ^ night_unknowns == {"sun_elevation", "sun_azimuth", "night_shutter_scale"}
    assert night["environment"] == {"body": "earth", "sun": None}
    assert day["environment"]["sun"]["spectrum"] == "spectrl2" and day["environment"]["sun"]["elevation_deg"] == 50


def test_named_lists_merge_by_name():
    dense, sparse = load("pixl_dense"), load("pixl_sparse")
    assert [(p.name, p.enabled) for p in dense.projectors] == [("dense", True), ("sparse", False)]
    assert [(p.name, p.enabled) for p in sparse.projectors] == [("dense", False), ("sparse", True)]
    assert sparse.projectors[1].beam_count == 35 and sparse.projectors[1].power_w == 0.05


def test_seed_numbers_in_scenes():
    b = load("bumper_day_0p7m")
    assert (b.rig.baseline_m, b.rig.pitch_deg, b.rig.slant_range_m) == (0.26, 28, 0.7)
    assert b.projectors[0].beam_count == 11 and b.projectors[0].wavelength_nm == 660
    assert (b.camera.sensor.width_px, b.camera.sensor.height_px) == (1292, 964)
    p = load("pixl_sparse")
    assert p.camera.lens.f_number == 16 and p.camera.sensor.read_noise_e == 19
    assert load("lunar_polar_day").terrain.surface.material == "hapke"
    assert load("lunar_polar_day").terrain.surface.hapke == "apollo14_fra_mauro_sato2014"


# --------------------------------------------------------------------------- bad input
BASE = """\
name: t
environment: {body: earth, sun: null}
camera:
  sensor: {width_px: 64, height_px: 48, pixel_pitch_x_um: 5, pixel_pitch_y_um: 5,
           quantum_efficiency: qe_icx267, full_well_e: 1.0e4, read_noise_e: 10}
  lens: {focal_length_mm: 4, f_number: 4}
rig: {baseline_m: 0.2, pitch_deg: 30, slant_range_m: 1.0}
projectors:
  - name: laser
    wavelength_nm: 660
    power_w: POWER
    beams: {layout: row, count: 5, inter_beam_angle_deg: 2}
    waist_radius_x_mm: 1
    waist_radius_y_mm: 1
terrain: {surface: {albedo: 0.1}}
"""

BAD_CASES = {
    "unknown_key": (BASE.replace("power_w: POWER", "power_w: 0.05\n    colour: red"),
                    "projectors[0].colour", "unknown key (allowed here: beam_nonuniformity, beam_pattern_seed, beams, "),
    "missing_field": (BASE.replace("power_w: POWER", "power_w: 0.05").replace("    waist_radius_y_mm: 1\n", ""),
                      "projectors[0].waist_radius_y_mm", "required field is missing"),
    "wrong_type": (BASE.replace("power_w: POWER", "power_w: lots"), "projectors[0].power_w",
                   "input should be a valid number, unable to parse string as a number (got 'lots')"),
    "negative_power": (BASE.replace("power_w: POWER", "power_w: -0.05"), "projectors[0].power_w",
                       "input should be greater than 0 (got -0.05)"),
    "bad_spectrum": (BASE.replace("power_w: POWER", "power_w: 0.05").replace("qe_icx267", "qe_nonesuch"),
                     "camera.sensor.quantum_efficiency", "unknown spectrum 'qe_nonesuch'; known: "),
    "bad_yaml": (BASE.replace("power_w: POWER", "power_w: [0.05"), "line 12, column 10",
                 "invalid YAML: expected ',' or ']', but got ':'"),
    "bad_rock_spectrum": (BASE.replace("power_w: POWER", "power_w: 0.05")
                          + "world: {rocks: [{rock_class: small_angular, position_m: [0, 1], size_m: 0.1, "
                            "albedo: rock_unobtainium}]}\n", "world.rocks[0].albedo",
                          "unknown spectrum 'rock_unobtainium'; known: "),
    "impossible_range": (BASE.replace("power_w: POWER", "power_w: 0.05")
                         + "world: {rock_field: {min_size_m: 0.5, max_size_m: 0.1}}\n",
                         "world.rock_field", "min_size_m must be smaller than max_size_m (got 0.5 and 0.1)"),
}


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_bad_scene_raises_config_error_naming_file_and_field(tmp_path, case):
    text, field, problem = BAD_CASES[case]
    path = tmp_path / f"{case}.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as err:
        load_scene(path)
    (line,) = str(err.value).splitlines()
    assert line.startswith(f"{path}: {field}: {problem}"), line


@pytest.mark.parametrize("case", ["unknown_key", "missing_field", "wrong_type", "negative_power"])
def test_cli_bad_scene_exits_2_without_traceback(tmp_path, case):
    text, field, problem = BAD_CASES[case]
    path = tmp_path / f"{case}.yaml"
    path.write_text(text)
    proc = subprocess.run([sys.executable, "-m", "slsim.cli", "design", str(path), "--json"],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr + proc.stdout
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"slsim: error: {path}: {field}: {problem}"), lines
    assert proc.stdout == ""


def test_errors_name_the_file_that_set_the_value(tmp_path):
    (tmp_path / "base.yaml").write_text(BASE.replace("power_w: POWER", "power_w: -1"))
    (tmp_path / "child.yaml").write_text("extends: base.yaml\nname: child\n")
    with pytest.raises(ConfigError) as err:
        load_scene(tmp_path / "child.yaml")
    assert str(err.value) == f"{tmp_path / 'base.yaml'}: projectors[0].power_w: input should be greater than 0 (got -1)"


def test_circular_extends_is_reported(tmp_path):
    (tmp_path / "a.yaml").write_text("extends: b.yaml\n")
    (tmp_path / "b.yaml").write_text("extends: a.yaml\n")
    with pytest.raises(ConfigError) as err:
        load_scene(tmp_path / "a.yaml")
    a, b = tmp_path / "a.yaml", tmp_path / "b.yaml"
    assert str(err.value) == f"{a}: extends: circular extends: {a} -> {b} -> {a}"


def test_missing_scene_file(tmp_path):
    with pytest.raises(ConfigError) as err:
        load_scene(tmp_path / "nope.yaml")
    assert str(err.value) == f"{tmp_path / 'nope.yaml'}: (file): no such scene file"
