"""Bad scene input is refused at load time: one ``<file>: <field>: <problem>``
line per fault, raised as ConfigError (or a ConfigWarning for a value that
looks like the wrong unit), never a crash later or silent nonsense."""

import math
import shutil
import subprocess
import sys
import warnings

import numpy as np
import pytest

from support import SCENES
from slsim.config import ConfigError, ConfigWarning, load_scene, render_memory_bytes
from slsim.spectral import SpectrumError, load_curve
from slsim.spectral.registry import read_curve_csv

BUMPER = SCENES / "_bumper.yaml"
PIXL = SCENES / "_pixl.yaml"
NIGHT = "environment: {body: earth, sun: null}\n"


def _write(tmp_path, body: str, parent=BUMPER, name="scene.yaml"):
    path = tmp_path / name
    path.write_text(f"extends: {parent}\n{body}")
    return path


def _problems(path) -> list[str]:
    with pytest.raises(ConfigError) as err:
        load_scene(path)
    return str(err.value).splitlines()


def _assert_one(lines: list[str], file, field: str, *phrases: str, prefix: str = "") -> None:
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"{prefix}{file}: {field}: "), lines[0]
    for phrase in phrases:
        assert phrase in lines[0], (phrase, lines[0])


@pytest.fixture
def fresh_curves():
    """Curves are cached by name: start and end with an empty cache."""
    load_curve.cache_clear()
    yield
    load_curve.cache_clear()


@pytest.fixture
def spectra_copy(tmp_path, monkeypatch, fresh_curves):
    """A private copy of spectra/ as SLSIM_SPECTRA_DIR, to add bad curves to."""
    folder = tmp_path / "spectra"
    shutil.copytree(SCENES.parent / "spectra", folder)
    monkeypatch.setenv("SLSIM_SPECTRA_DIR", str(folder))
    return folder


CSV_HEADER = "# source: test\n# units: {units}\n# method: test\n# extrapolation: zero\nwavelength_nm,value\n"


# --------------------------------------------------------------------------- cases
#: id -> (parent, child body, field, phrases of the problem)
CASES = {
    # A. scenes that used to validate and then crash the renderer or design
    "fan_too_wide_row": (BUMPER, NIGHT + "projectors:\n  - name: laser\n    beams: {layout: row, count: 11, "
                         "inter_beam_angle_deg: 20}\n",
                         "projectors[0].beams", ("fan is too wide", "evanescent", "1.71", "beams.count",
                                                  "beams.inter_beam_angle_deg")),
    "fan_too_wide_grid": (PIXL, "projectors:\n  - {name: sparse, beams: {layout: grid, rows: 5, columns: 7, "
                          "pitch_x_deg: 30, pitch_y_deg: 4}}\n",
                          "projectors[1].beams", ("fan is too wide", "evanescent", "beams.rows and beams.columns",
                                                   "beams.pitch_x_deg")),
    "central_beam_at_the_sky": (BUMPER, NIGHT + "projectors:\n  - {name: laser, toe_in_y_deg: 70}\n",
                                "projectors[0]", ("central beam points above the horizon", "toe_in_y_deg 70",
                                                 "projectors[0].toe_in_x_deg and toe_in_y_deg")),
    "camera_sees_the_underside": (BUMPER, NIGHT + "rig: {pitch_deg: 80}\n"
                                  "terrain: {slope_deg: 20, slope_azimuth_deg: 0}\n",
                                  "rig.pitch_deg", ("from behind", "terrain.slope_deg 20", "raise rig.pitch_deg",
                                                   "lower terrain.slope_deg")),
    "projector_below_the_ground": (BUMPER, NIGHT + "rig: {roll_deg: 90, baseline_m: 3}\n",
                                   "rig.baseline_m", ("below the ground", "shorten rig.baseline_m", "rig.roll_deg")),
    "sun_on_the_horizon": (BUMPER, "environment: {body: moon, sun: {elevation_deg: 0}}\n",
                           "environment.sun.elevation_deg", ("above the horizon", "`sun: null`", "(got 0)")),
    "sun_below_the_horizon": (BUMPER, "environment: {body: moon, sun: {elevation_deg: -10}}\n",
                              "environment.sun.elevation_deg", ("above the horizon", "`sun: null`")),
    "laser_at_10nm": (BUMPER, NIGHT + "projectors:\n  - {name: laser, wavelength_nm: 10}\n",
                      "projectors[0].wavelength_nm", ("camera sees nothing at 10 nm", "zero over the laser line",
                                                      "responds from")),
    "laser_at_1mm": (BUMPER, NIGHT + "projectors:\n  - {name: laser, wavelength_nm: 1.0e6}\n",
                     "projectors[0].wavelength_nm", ("camera sees nothing at 1e+06 nm",)),
    "laser_in_micrometres": (BUMPER, NIGHT + "projectors:\n  - {name: laser, wavelength_nm: 0.66}\n",
                             "projectors[0].wavelength_nm", ("camera sees nothing at 0.66 nm", "micrometres")),
    "laser_outside_the_pixl_filter_chain": (PIXL, "projectors:\n  - {name: dense, wavelength_nm: 1500}\n",
                                            "projectors[0].wavelength_nm", ("camera sees nothing at 1500 nm",)),
    "spectrl2_on_the_moon": (BUMPER, "environment: {body: moon, sun: {spectrum: spectrl2, elevation_deg: 30}}\n",
                             "environment.sun.spectrum",
                             ("'spectrl2'", "Earth's atmosphere",
                              "on the Moon set environment.sun.spectrum to blackbody")),
    "g173_global_on_mars": (PIXL, "environment: {sun: {spectrum: astm_g173_global}}\n",
                            "environment.sun.spectrum", ("'astm_g173_global'", "on Mars set environment.sun.spectrum")),
    "g173_direct_on_the_moon": (BUMPER, "environment: {body: moon, sun: {spectrum: astm_g173_direct, "
                                "elevation_deg: 30}}\n", "environment.sun.spectrum", ("Earth's atmosphere",)),
    "sensor_too_big": (BUMPER, NIGHT + "camera: {sensor: {width_px: 100000, height_px: 100000}}\n",
                       "camera.sensor.width_px", ("100000 x 100000 px", "physical memory", "GiB")),
    # B. silent nonsense
    "power_inf": (BUMPER, NIGHT + "projectors:\n  - {name: laser, power_w: .inf}\n",
                  "projectors[0].power_w", ("finite number", "(got inf)")),
    "power_nan": (BUMPER, NIGHT + "projectors:\n  - {name: laser, power_w: .nan}\n",
                  "projectors[0].power_w", ("finite number",)),
    "pitch_nan": (BUMPER, NIGHT + "rig: {pitch_deg: .nan}\n", "rig.pitch_deg", ("finite number",)),
    "yaw_minus_inf": (BUMPER, NIGHT + "rig: {yaw_deg: -.inf}\n", "rig.yaw_deg", ("finite number",)),
    "rock_position_inf": (BUMPER, NIGHT + "world: {rocks: [{rock_class: aggregate, position_m: [0, .inf], "
                          "size_m: 0.1}]}\n", "world.rocks[0].position_m[1]", ("finite number",)),
    "albedo_inf": (BUMPER, NIGHT + "terrain: {surface: {albedo: .inf}}\n", "terrain.surface.albedo",
                   ("finite number",)),
    "power_yes": (BUMPER, NIGHT + "projectors:\n  - {name: laser, power_w: yes}\n",
                  "projectors[0].power_w", ("a number is expected, not a boolean: YAML reads unquoted "
                                            "yes/no/on/off/true/false as booleans (got True)",)),
    "beam_count_on": (BUMPER, NIGHT + "projectors:\n  - {name: laser, beams: {count: on}}\n",
                      "projectors[0].beams.count", ("not a boolean",)),
    "albedo_true": (BUMPER, NIGHT + "terrain: {surface: {albedo: true}}\n", "terrain.surface.albedo",
                    ("not a boolean",)),
    "sensor_width_off": (BUMPER, NIGHT + "camera: {sensor: {width_px: off}}\n", "camera.sensor.width_px",
                         ("not a boolean",)),
    "enabled_as_a_number": (BUMPER, NIGHT + "projectors:\n  - {name: laser, enabled: 1}\n",
                            "projectors[0].enabled", ("valid boolean", "(got 1)")),
    "stage_as_a_number": (BUMPER, NIGHT + "camera: {detector: {stages: {adc: 0}}}\n",
                          "camera.detector.stages.adc", ("valid boolean",)),
    "enabled_as_a_string": (BUMPER, NIGHT + "projectors:\n  - {name: laser, enabled: 'yes'}\n",
                            "projectors[0].enabled", ("valid boolean",)),
    "sun_no": (BUMPER, "environment: {body: earth, sun: no}\n", "environment.sun", ("(got False)", "`sun: null`")),
    "name_no": (BUMPER, NIGHT + "name: no\n", "name", ("valid string", "(got False)", "quote the value")),
    "albedo_5": (BUMPER, NIGHT + "terrain: {surface: {albedo: 5}}\n", "terrain.surface.albedo",
                 ("less than or equal to 1", "(got 5)")),
    "qe_2p5": (BUMPER, NIGHT + "camera: {sensor: {quantum_efficiency: 2.5}}\n",
               "camera.sensor.quantum_efficiency", ("less than or equal to 1",)),
    "lens_transmission_1p3": (BUMPER, NIGHT + "camera: {lens: {transmission: 1.3}}\n",
                              "camera.lens.transmission", ("less than or equal to 1",)),
    "filter_1p3": (BUMPER, NIGHT + "camera: {filter: 1.3}\n", "camera.filter", ("less than or equal to 1",)),
    "rock_albedo_2": (BUMPER, NIGHT + "world: {rocks: [{rock_class: aggregate, position_m: [0, 1], size_m: 0.1, "
                      "albedo: 2}]}\n", "world.rocks[0].albedo", ("less than or equal to 1",)),
    "duplicate_key": (BUMPER, NIGHT + "projectors:\n  - name: laser\n    power_w: 0.05\n    power_w: 0.07\n",
                      "projectors[0].power_w", ("duplicate key 'power_w' at line 6 (first at line 5)",)),
    "duplicate_top_level_key": (BUMPER, NIGHT + "rig: {pitch_deg: 20}\nrig: {pitch_deg: 30}\n",
                                "rig", ("duplicate key 'rig' at line 4 (first at line 3)",)),
    "duplicate_nested_key": (BUMPER, NIGHT + "camera:\n  lens: {f_number: 4, f_number: 8}\n",
                             "camera.lens.f_number",
                             ("duplicate key 'f_number' at line 4, column 23 (first at column 10)",)),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_scene_is_one_config_error_naming_file_and_field(tmp_path, case):
    parent, body, field, phrases = CASES[case]
    path = _write(tmp_path, body, parent)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        lines = _problems(path)
    _assert_one(lines, path, field, *phrases)


@pytest.mark.parametrize("case", ["sensor_too_big", "duplicate_key", "power_yes", "laser_at_10nm"])
def test_cli_exits_2_with_one_line_and_no_traceback(tmp_path, case):
    parent, body, field, phrases = CASES[case]
    path = _write(tmp_path, body, parent)
    # Render memory stops only the commands that render (the closed-form
    # design of a huge sensor is a valid question: test_faults.py).
    command = ["render", str(path), "-o", str(tmp_path / "out")] if case == "sensor_too_big" else \
        ["design", str(path), "--json"]
    proc = subprocess.run([sys.executable, "-m", "slsim.cli", *command], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stdout == "" and "Traceback" not in proc.stderr
    _assert_one([line for line in proc.stderr.splitlines() if line.strip()], path, field, *phrases,
                prefix="slsim: error: ")


# --------------------------------------------------------------------------- the checks against the code they guard
GEOMETRIES = {
    "bumper": "",
    "toe_up_still_lands": "projectors:\n  - {name: laser, toe_in_y_deg: 50}\n",
    "toe_up_to_the_sky": "projectors:\n  - {name: laser, toe_in_y_deg: 70}\n",
    "toe_sideways_too_far": "projectors:\n  - {name: laser, toe_in_x_deg: -95}\n",
    "steep_pitch_down_slope": "rig: {pitch_deg: 80}\nterrain: {slope_deg: 20, slope_azimuth_deg: 0}\n",
    "steep_pitch_up_slope": "rig: {pitch_deg: 80}\nterrain: {slope_deg: 20, slope_azimuth_deg: 180}\n",
    "projector_underground": "rig: {roll_deg: 90, baseline_m: 3}\n",
    "rolled_but_above": "rig: {roll_deg: 90, baseline_m: 1}\n",
}


@pytest.mark.parametrize("case", sorted(GEOMETRIES))
def test_geometry_check_agrees_with_the_design(tmp_path, case):
    """load_scene refuses exactly the rigs whose central dot the design
    cannot place (slsim.design.sources.central_dot_geometry)."""
    from slsim.config.loader import _load_raw
    from slsim.config.models import Scene
    from slsim.design.sources import central_dot_geometry
    from slsim.rig import beam_directions_projector
    from slsim.config.adapters import beam_fan

    path = _write(tmp_path, NIGHT + GEOMETRIES[case])
    scene = Scene.model_validate(_load_raw(path, {}))  # the model alone accepts every one of them
    try:
        for p in scene.projectors:
            beam_directions_projector(beam_fan(p))
            central_dot_geometry(scene, p)
        design_ok = True
    except ValueError:
        design_ok = False
    try:
        load_scene(path)
        loader_ok = True
    except ConfigError:
        loader_ok = False
    assert loader_ok == design_ok
    assert design_ok == (case in ("bumper", "toe_up_still_lands", "steep_pitch_up_slope", "rolled_but_above"))


def test_fan_check_agrees_with_the_grating(tmp_path):
    """The evanescent limit is the one beam_directions_projector enforces:
    11 beams reach sin = 5 sin(gamma) = 1 at gamma = 11.537 deg."""
    from slsim.rig import beam_directions_projector
    from slsim.config.adapters import beam_fan

    limit = math.degrees(math.asin(0.2))
    for angle, ok in ((limit - 0.01, True), (limit + 0.01, False)):
        path = _write(tmp_path, NIGHT + f"projectors:\n  - {{name: laser, beams: {{inter_beam_angle_deg: {angle}}}}}\n")
        if ok:
            beam_directions_projector(beam_fan(load_scene(path).projectors[0]))
        else:
            assert "evanescent" in _problems(path)[0]


def test_camera_response_check_is_the_laser_band(tmp_path):
    """A line just inside the bumper chain's band is accepted (the budget
    then sees a non-zero laser rate); just outside it is refused."""
    from slsim.config.adapters import camera_response

    scene = load_scene(SCENES / "bumper_night_1p2m.yaml")
    resp = camera_response(scene)
    wl = np.arange(300.0, 1300.0, 1.0)
    seen = wl[resp.quantum_efficiency(wl) * resp.filter(wl) * resp.lens(wl) > 0]
    top = seen[-1]
    inside = _write(tmp_path, NIGHT + f"projectors:\n  - {{name: laser, wavelength_nm: {top + 3}}}\n", name="in.yaml")
    outside = _write(tmp_path, NIGHT + f"projectors:\n  - {{name: laser, wavelength_nm: {top + 5}}}\n", name="out.yaml")
    load_scene(inside)  # +/- 4 line widths of 1 nm still overlap the band
    _assert_one(_problems(outside), outside, "projectors[0].wavelength_nm", f"responds from {seen[0]:g} to {top:g} nm")


# --------------------------------------------------------------------------- memory
def test_render_memory_estimate():
    day, night = load_scene(SCENES / "bumper_day_1p2m.yaml"), load_scene(SCENES / "bumper_night_1p2m.yaml")
    pixels = 1292 * 964
    # Day: sun, sky and laser passes; night: the laser pass only.
    assert render_memory_bytes(day) - render_memory_bytes(night) == 2 * 4 * pixels
    assert 4 * pixels < render_memory_bytes(night) < 100 * pixels


def test_memory_limit_is_the_machines(tmp_path, monkeypatch):
    import slsim.config.checks as checks

    path = _write(tmp_path, NIGHT + "camera: {sensor: {width_px: 1292}}\n")
    load_scene(path)
    monkeypatch.setattr(checks, "physical_memory_bytes", lambda: 2**20)
    _assert_one(_problems(path), path, "camera.sensor.width_px", "1292 x 964 px", "0.000977 GiB of physical memory")


# --------------------------------------------------------------------------- named curves
@pytest.mark.parametrize("field, yaml_field, units, kind", [
    ("camera.sensor.quantum_efficiency", "camera: {sensor: {quantum_efficiency: bad_curve}}", "electrons per photon",
     "quantum efficiency"),
    ("camera.lens.transmission", "camera: {lens: {transmission: bad_curve}}", "transmittance", "transmittance"),
    ("camera.filter", "camera: {filter: bad_curve}", "transmittance", "transmittance"),
    ("terrain.surface.albedo", "terrain: {surface: {albedo: bad_curve}}", "reflectance", "reflectance"),
    ("world.rocks[0].albedo", "world: {rocks: [{rock_class: aggregate, position_m: [0, 1], size_m: 0.1, "
                              "albedo: bad_curve}]}", "reflectance", "reflectance"),
])
def test_curve_above_one_is_refused_for_fractions(tmp_path, spectra_copy, field, yaml_field, units, kind):
    (spectra_copy / "bad_curve.csv").write_text(CSV_HEADER.format(units=units) + "400,0.5\n660,1.7\n900,0.5\n")
    path = _write(tmp_path, NIGHT + yaml_field + "\n")
    _assert_one(_problems(path), path, field, f"curve 'bad_curve' reaches 1.7 at 660 nm; a {kind} must lie in [0, 1]")


def test_relative_led_spectrum_may_exceed_one(tmp_path, spectra_copy):
    (spectra_copy / "bright_led.csv").write_text(CSV_HEADER.format(units="relative") + "400,0\n450,30\n900,0\n")
    path = _write(tmp_path, "leds: {spectrum: bright_led}\n", parent=PIXL)
    assert load_scene(path).leds.spectrum == "bright_led"


@pytest.mark.parametrize("row, problem", [
    ("660,nan", "numbers must be finite (no NaN or inf), got '660,nan'"),
    ("660,inf", "numbers must be finite (no NaN or inf), got '660,inf'"),
    ("660,-0.2", "value must not be negative, got -0.2"),
    ("-5,0.2", "wavelength must be positive, got -5 nm"),
    ("500,0.2", "wavelengths must increase strictly (500 nm after 500 nm)"),
])
def test_bad_csv_row_names_file_and_line(tmp_path, spectra_copy, row, problem):
    csv = spectra_copy / "bad_rows.csv"
    csv.write_text(CSV_HEADER.format(units="reflectance") + f"400,0.1\n500,0.2\n{row}\n900,0.3\n")
    with pytest.raises(SpectrumError) as err:
        read_curve_csv(csv)
    assert str(err.value) == f"{csv}:8: {problem}"
    # ... and a scene naming the curve is a ConfigError naming the field and the CSV line.
    path = _write(tmp_path, NIGHT + "terrain: {surface: {albedo: bad_rows}}\n")
    _assert_one(_problems(path), path, "terrain.surface.albedo", f"{csv}:8: {problem}")


def test_non_utf8_csv_names_file_and_line(tmp_path, spectra_copy):
    csv = spectra_copy / "latin1.csv"
    csv.write_bytes((CSV_HEADER.format(units="reflectance") + "400,0.1\n500,0.2\n").replace(
        "# source: test", "# source: caf\xe9").encode("latin-1"))
    with pytest.raises(SpectrumError) as err:
        read_curve_csv(csv)
    assert str(err.value) == f"{csv}:1: not UTF-8 text (byte 0xe9); save the file as UTF-8"
    path = _write(tmp_path, NIGHT + "terrain: {surface: {albedo: latin1}}\n")
    _assert_one(_problems(path), path, "terrain.surface.albedo", f"{csv}:1: not UTF-8 text")


# --------------------------------------------------------------------------- spectra directory
def test_missing_spectra_dir_is_named(tmp_path, monkeypatch, fresh_curves):
    missing = tmp_path / "no_such_dir"
    monkeypatch.setenv("SLSIM_SPECTRA_DIR", str(missing))
    lines = _problems(SCENES / "bumper_night_1p2m.yaml")
    assert lines and all(f"(SLSIM_SPECTRA_DIR={missing} does not exist (unset it to use the shipped spectra/))"
                         in line for line in lines)
    assert lines[0].endswith("_bumper.yaml: camera.sensor.quantum_efficiency: unknown spectrum 'qe_icx267' "
                             f"(SLSIM_SPECTRA_DIR={missing} does not exist (unset it to use the shipped spectra/)); "
                             "known: cie:LED-B1, cie:LED-B2, cie:LED-B3, cie:LED-B4, cie:LED-B5, cie:LED-BH1, "
                             "cie:LED-RGB1, cie:LED-V1, cie:LED-V2")


def test_empty_spectra_dir_is_named(tmp_path, monkeypatch, fresh_curves):
    empty = tmp_path / "empty"
    empty.mkdir()
    monkeypatch.setenv("SLSIM_SPECTRA_DIR", str(empty))
    with pytest.raises(SpectrumError) as err:
        load_curve("qe_icx267")
    assert f"(SLSIM_SPECTRA_DIR={empty} holds no .csv files" in str(err.value)


def test_good_spectra_dir_is_not_blamed(fresh_curves):
    with pytest.raises(SpectrumError) as err:
        load_curve("qe_nonesuch")
    assert str(err.value).startswith("unknown spectrum 'qe_nonesuch'; known: ")


# --------------------------------------------------------------------------- files
def test_non_utf8_scene_names_file_and_line(tmp_path):
    path = tmp_path / "latin1.yaml"
    path.write_bytes(f"extends: {BUMPER}\n{NIGHT}description: caf\xe9\n".encode("latin-1"))
    _assert_one(_problems(path), path, "line 3", "not UTF-8 text (byte 0xe9)")


def test_non_utf8_parent_is_named(tmp_path):
    parent = tmp_path / "parent.yaml"
    parent.write_bytes(f"extends: {BUMPER}\ndescription: \xff\n".encode("latin-1"))
    child = _write(tmp_path, NIGHT, parent=parent, name="child.yaml")
    _assert_one(_problems(child), parent, "line 2", "not UTF-8")


def test_child_typo_in_a_projector_name_blames_the_child(tmp_path):
    """pixl_sparse-like child that misspells 'sparse': the new entry lacks
    every required field, and that is the child's fault."""
    path = _write(tmp_path, "projectors:\n  - {name: sparce, enabled: true}\n", parent=PIXL, name="child.yaml")
    lines = _problems(path)
    assert len(lines) == 5
    fields = ["wavelength_nm", "power_w", "beams", "waist_radius_x_mm", "waist_radius_y_mm"]
    for line, field in zip(lines, fields):
        assert line.startswith(f"{path}: projectors[2].{field}: required field is missing"), line
    assert "projectors entry 'sparce' is new in this file" in lines[0] and "did you mean 'sparse'?" in lines[0]
    assert "did you mean" not in "".join(lines[1:])  # the hint comes once


def test_child_setting_a_bad_value_in_a_parent_entry_is_blamed(tmp_path):
    path = _write(tmp_path, "projectors:\n  - {name: sparse, power_w: -1}\n", parent=PIXL, name="child.yaml")
    _assert_one(_problems(path), path, "projectors[1].power_w", "greater than 0")


# --------------------------------------------------------------------------- unit warnings
WARNINGS = {
    # A flat (unphysical) camera response sees 0.85 nm: only the unit looks wrong.
    "wavelength_in_um": (BUMPER, "camera: {sensor: {quantum_efficiency: 0.5}, lens: {transmission: 1}, filter: 1}\n"
                         "projectors:\n  - {name: laser, wavelength_nm: 0.85}\n",
                         "projectors[0].wavelength_nm", "0.85 um = 850 nm"),
    "pitch_in_radians": (BUMPER, "rig: {pitch_deg: 0.49}\n", "rig.pitch_deg", "0.49 rad = 28.07 deg"),
    "beam_angle_in_radians": (BUMPER, "projectors:\n  - {name: laser, beams: {inter_beam_angle_deg: 0.0266}}\n",
                              "projectors[0].beams.inter_beam_angle_deg", "looks like radians"),
    "grid_pitch_in_radians": (PIXL, "projectors:\n  - {name: sparse, beams: {pitch_y_deg: 0.07}}\n",
                              "projectors[1].beams.pitch_y_deg", "looks like radians"),
    "toe_in_radians": (PIXL, "projectors:\n  - {name: dense, toe_in_x_deg: 0.646}\n",
                       "projectors[0].toe_in_x_deg", "looks like radians"),
    "power_in_mw": (BUMPER, "projectors:\n  - {name: laser, power_w: 50}\n", "projectors[0].power_w",
                    "looks like milliwatts"),
    "waist_in_um": (BUMPER, "projectors:\n  - {name: laser, waist_radius_y_mm: 500}\n",
                    "projectors[0].waist_radius_y_mm", "looks like micrometres"),
    "pixel_pitch_in_mm": (BUMPER, "camera: {sensor: {pixel_pitch_x_um: 0.00465}}\n",
                          "camera.sensor.pixel_pitch_x_um", "looks like millimetres"),
    "focal_length_in_m": (BUMPER, "camera: {lens: {focal_length_mm: 0.0035}}\n", "camera.lens.focal_length_mm",
                          "looks like metres"),
    "baseline_in_mm": (BUMPER, "rig: {baseline_m: 260}\n", "rig.baseline_m", "looks like millimetres"),
    "slant_range_in_mm": (BUMPER, "rig: {slant_range_m: 1200}\n", "rig.slant_range_m", "looks like millimetres"),
}


@pytest.mark.parametrize("case", sorted(WARNINGS))
def test_value_in_the_wrong_unit_warns_naming_file_and_field(tmp_path, case):
    parent, body, field, phrase = WARNINGS[case]
    path = _write(tmp_path, (NIGHT if parent == BUMPER else "") + body, parent)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        load_scene(path)
    ours = [str(w.message) for w in caught if issubclass(w.category, ConfigWarning)]
    assert len(ours) == 1, ours
    assert ours[0].startswith(f"{path}: {field}: ") and phrase in ours[0], ours[0]


def test_refused_field_is_not_also_warned_about(tmp_path):
    path = _write(tmp_path, CASES["laser_in_micrometres"][1])
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConfigWarning)
        lines = _problems(path)
    _assert_one(lines, path, "projectors[0].wavelength_nm",
                "sees nothing at 0.66 nm (micrometres? wavelengths are in nm): ")


@pytest.mark.parametrize("name", sorted(p.stem for p in SCENES.glob("*.yaml") if not p.name.startswith("_")))
def test_shipped_scenes_raise_no_warning(name):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_scene(SCENES / f"{name}.yaml")


# --------------------------------------------------------------------------- angle conventions
def test_documented_angle_senses_match_the_geometry():
    """Sun azimuth: clockwise from above (+90 = right, +x). Rig yaw:
    counter-clockwise (+ looks left, -x). Roll: + turns camera x towards
    image down, so the image content turns counter-clockwise."""
    from slsim.config.models import Rig, Sun, Terrain
    from slsim.config.adapters import rig_mount, sun_direction
    from slsim.rig import rig_pose

    assert "CLOCKWISE" in Sun.model_fields["azimuth_deg"].description
    assert "COUNTER-CLOCKWISE" in Rig.model_fields["yaw_deg"].description
    assert "COUNTER-CLOCKWISE" in Rig.model_fields["roll_deg"].description
    assert "CLOCKWISE" in Terrain.model_fields["slope_azimuth_deg"].description

    assert sun_direction(Sun(elevation_deg=10, azimuth_deg=90))[0] > 0.9
    base = dict(baseline_m=0.26, pitch_deg=28, slant_range_m=1.2)
    axis = rig_pose(rig_mount(Rig(**base, yaw_deg=30))).camera_to_rover[:, 2]
    assert axis[0] < 0  # looks left
    level, rolled = rig_pose(rig_mount(Rig(**base))), rig_pose(rig_mount(Rig(**base, roll_deg=10)))
    assert rolled.projector_position_m[2] < level.projector_position_m[2]  # the projector side dips
    # A fixed point right of the image centre moves up (image y is down) in the rolled camera.
    point = level.camera_position_m + level.camera_to_rover @ np.array([0.1, 0.0, 1.0])
    x, y, _ = rolled.camera_to_rover.T @ (point - rolled.camera_position_m)
    assert x > 0 and y < 0


def test_holes_need_a_terrain_mesh(tmp_path, scene_dir):
    path = tmp_path / "holes.yaml"
    path.write_text(f"extends: {scene_dir / 'bumper_night_1p2m.yaml'}\n"
                    "world: {terrain_mesh: null, holes: [{position_m: [0, 0.5], diameter_m: 0.2, depth_m: 0.1}]}\n")
    with pytest.raises(ConfigError) as err:
        load_scene(path)
    assert str(err.value) == f"{path}: world.holes: holes are dug into a terrain mesh; this scene has none " \
                             "(world.terrain_mesh is null): give world.terrain_mesh or remove world.holes"


def test_obstacles_need_a_swath(tmp_path, scene_dir):
    """Obstacles line the hazard swath, so a scene without a hazard section
    cannot place them; a flat-world variant of a scene with obstacles loads
    (the flat world places none)."""
    path = tmp_path / "flat.yaml"
    path.write_text(f"extends: {scene_dir / 'bumper_night_1p2m.yaml'}\nworld: {{terrain_mesh: null}}\n")
    assert load_scene(path).world.obstacles is not None
    path.write_text(f"extends: {scene_dir / 'pixl_sparse.yaml'}\nworld: {{obstacles: {{share: 0.3}}}}\n")
    with pytest.raises(ConfigError) as err:
        load_scene(path)
    assert "world.obstacles: obstacles line the hazard swath; this scene has no `hazard` section" in str(err.value)
