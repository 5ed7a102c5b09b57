"""The command line: JSON keys, tables, help and a light import."""

import json
import subprocess
import sys

import pytest
from typer.testing import CliRunner

from slsim.cli import app

runner = CliRunner()


def _json(*args):
    result = runner.invoke(app, list(args))
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def test_design_json_is_the_library_report(scene_dir, scene_kit):
    from slsim.design import design

    d = _json("design", str(scene_dir / "bumper_night_1p2m.yaml"), "--json")
    report = design(scene_kit.load("bumper_night_1p2m")).to_dict()
    for key in ("min_disparity_px", "range_resolution_m_per_px", "beams_required", "dot_spacing_px",
                "contrast_ratio", "contrast_ok", "stop_distance_ok"):
        assert d[key] == report[key]
    assert d["min_disparity_px"] == pytest.approx(15.9, rel=0.05)  # seed 000 Sec V (r = 1.18 m there)


def test_budget_json_is_the_library_report(scene_dir, scene_kit):
    from slsim.design import budget

    b = _json("budget", str(scene_dir / "pixl_sparse.yaml"), "--json")
    report = budget(scene_kit.load("pixl_sparse")).to_dict()
    assert set(b["electron_rate_e_per_s"]) >= {"sun", "laser", "led"}
    assert set(b["noise_e"]) >= {"shot", "read", "quantisation", "dark"}
    for group in ("electron_rate_e_per_s", "noise_e"):
        assert b[group] == pytest.approx(report[group], rel=1e-12)
    assert b["snr"] == pytest.approx(report["snr"], rel=1e-12)
    assert b["exposure_to_full_well_s"] == pytest.approx(report["exposure_to_full_well_s"], rel=1e-12)


def test_tables_print(scene_dir):
    out = runner.invoke(app, ["design", str(scene_dir / "bumper_day_1p2m.yaml")])
    assert out.exit_code == 0 and "min disparity" in out.stdout and "contrast" in out.stdout
    out = runner.invoke(app, ["budget", str(scene_dir / "pixl_dense.yaml")])
    assert out.exit_code == 0 and "SNR" in out.stdout


@pytest.mark.parametrize("args", [["--help"], ["design", "--help"], ["budget", "--help"], ["spectra", "--help"]])
def test_help(args):
    out = runner.invoke(app, args)
    assert out.exit_code == 0 and "Usage" in out.stdout


def test_help_shows_units_and_axes_as_written():
    """Help texts are plain text: a unit in brackets is not eaten as a
    style, and ``A:B:N`` does not turn into an emoji."""
    out = runner.invoke(app, ["sweep", "--help"])
    assert "A:B:N [W]" in out.stdout and "[nm]" in out.stdout


def test_spectra_listing_and_unknown_name():
    out = runner.invoke(app, ["spectra"])
    assert "qe_pixl_ccd" in out.stdout
    out = runner.invoke(app, ["spectra", "lunar_soil_12001"])
    assert "not a measurement" in out.stdout
    out = runner.invoke(app, ["spectra", "nonesuch"])
    assert out.exit_code == 2


def test_missing_scene_file_exits_2(tmp_path):
    out = runner.invoke(app, ["design", str(tmp_path / "none.yaml")])
    assert out.exit_code == 2 and "no such scene file" in out.stderr


def test_import_is_light():
    """A fresh interpreter (the point of the test: what importing loads)."""
    code = ("import sys, slsim, slsim.config, slsim.cli; "
            "heavy = [m for m in ('mitsuba', 'drjit', 'colour', 'pvlib', 'matplotlib') if m in sys.modules]; "
            "print(heavy)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_budget_plot_is_written(tmp_path, scene_dir):
    out = tmp_path / "budget.png"
    result = runner.invoke(app, ["budget", str(scene_dir / "pixl_sparse.yaml"), "--plot", str(out)])
    assert result.exit_code == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000
