"""``slsim pixl ...``: [SEED001]'s structured-light pipeline and experiments
on rendered frames (calibrate, measure, thermal, approach, budget).

Each command checks its options and output folder before rendering,
writes ``OUT/report.json`` (last, as the set's manifest) and its plots
into a staging folder that replaces ``OUT`` whole, and prints its figures
beside the paper's (``--json``: the report)."""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import List, Optional

import typer

from slsim.cli import JsonOpt, SceneArg, _fail, _load, _print_json, _run_failures, app

pixl_app = typer.Typer(help="PIXL structured light (seed 001): calibration, ranging and the paper's experiments.",
                       no_args_is_help=True)
app.add_typer(pixl_app, name="pixl")

REPORT = "report.json"
OutOpt = typer.Option(..., "-o", "--out", help="Output folder (new, empty, or an earlier one of this command).",
                      show_default=False)
CalibrationOpt = typer.Option(None, "--calibration", help="A calibration.json from `slsim pixl calibrate` "
                              "(default: the rig's design geometry).", show_default=False)
SppOpt = typer.Option(None, "--spp", help="Laser samples per pixel (a power of 4; default: the scene's).",
                      show_default=False)
SeedOpt = typer.Option(0, "--seed", help="Noise and stage-error seed.")


def _out(out: Path) -> Path:
    from slsim.products.atomic import OutputError, check_output_dir

    try:
        return check_output_dir(out, "-o", REPORT)
    except OutputError as exc:
        _fail(str(exc))


def _calibration(path: Optional[Path]):
    if path is None:
        return None
    from slsim.perception.pixl_instrument import CalibrationFileError, PixlCalibration

    try:
        return PixlCalibration.load(path)
    except CalibrationFileError as exc:
        _fail(str(exc))


def _inputs(scene: Path, calibration: Optional[Path], out: Path, spp: Optional[int], seed: int):
    """The scene, the calibration (or None), the checked output folder and
    samples per pixel, each refused with one message before any work."""
    from slsim.config.adapters import camera_model, lit_projector
    from slsim.pipeline.pixl import check_calibration

    _seed(seed)
    cfg = _load(scene)
    _ranging_errors(lambda: lit_projector(cfg))
    cal = _calibration(calibration)
    if cal is not None:
        _ranging_errors(lambda: check_calibration(cal, cfg, camera_model(cfg)))
    return cfg, cal, _out(out), _spp(spp)


def _seed(seed: int) -> None:
    if not 0 <= seed < 2**32:
        _fail(f"--seed: must be in [0, 2^32) (got {seed})")


def _spp(spp: Optional[int]) -> Optional[int]:
    from slsim.pipeline.render_job import is_power_of_4

    if spp is not None and not is_power_of_4(spp):
        _fail(f"--spp: must be a power of 4 (got {spp})")
    return spp


@contextlib.contextmanager
def _bar(label: str):
    from slsim.cli import progress_bar

    with _run_failures(), progress_bar(label) as tick:
        yield tick


def _write(out: Path, report: dict, plots) -> None:
    """``plots``: (file name, callable(path)); the report is written last."""
    from slsim.products.atomic import committed_directory
    from slsim.products.io import to_json

    with _run_failures(), committed_directory(out) as staging:
        for name, draw in plots:
            draw(staging / name)
        if "calibration" in report and isinstance(report["calibration"], dict):
            (staging / "calibration.json").write_text(to_json(report["calibration"]) + "\n")
        (staging / REPORT).write_text(to_json(report) + "\n")


def _ranging_errors(fn):
    """Run ``fn``; an impossible request (a calibration of the other grid,
    a scene with both grids on) is one ``slsim: error:`` line, exit 2."""
    try:
        return fn()
    except ValueError as exc:
        _fail(str(exc))


@pixl_app.command()
def calibrate(scene: Path = SceneArg, out: Path = OutOpt, as_json: bool = JsonOpt,
              step_mm: float = typer.Option(0.5, "--step-mm", help="Stage step [mm] (seed 001: 0.5)."),
              range_mm: Optional[List[float]] = typer.Option(None, "--range-mm", help="Near and far stand-off "
                                                             "from the X-ray tip [mm], given twice (default: "
                                                             "20-40 dense, 20-100 sparse).", show_default=False),
              gamma_deg: float = typer.Option(0.5, "--gamma-deg", help="Stage axis to boresight [deg]."),
              stage_error_um: float = typer.Option(5.0, "--stage-error-um", help="Stage on-axis error, 1 sigma [um]."),
              spp: Optional[int] = SppOpt, seed: int = SeedOpt) -> None:
    """Render a calibration sweep and fit every beam (seed 001 Sec VI).

    The stage steps the instrument away from a flat target; each beam's
    Eq. 16 line is fitted by Levenberg-Marquardt and Nelder-Mead. Writes
    OUT/calibration.json, OUT/report.json, OUT/calibration.png (Fig. 17-18)
    and OUT/location_maps.png."""
    from slsim.pipeline.pixl_calibrate import StageSweep, run_calibration
    from slsim.pipeline.pixl_plots import plot_calibration, plot_location_maps
    from slsim.config.adapters import lit_projector

    if range_mm is not None and len(range_mm) != 2:
        _fail(f"--range-mm: give it twice, near then far (got {len(range_mm)} value(s))")
    sweep = StageSweep(step_mm * 1e-3, None if range_mm is None else (range_mm[0] * 1e-3, range_mm[1] * 1e-3),
                       gamma_deg, stage_error_um * 1e-6, seed)
    _seed(seed)
    cfg = _load(scene)
    projector = _ranging_errors(lambda: lit_projector(cfg))
    _ranging_errors(lambda: sweep.check(projector.name))
    out = _out(out)
    spp = _spp(spp)
    with _bar("calibration sweep") as progress:
        run = _ranging_errors(lambda: run_calibration(cfg, sweep, spp, progress))
    report = run.report()
    report["calibration"] = run.calibration.to_dict()
    _write(out, report, [("calibration.png", lambda p: plot_calibration(run, p)),
                         ("location_maps.png", lambda p: plot_location_maps(run.maps, run.sample_difference_dn,
                                                                            run.sample_centroids_px, p))])
    if as_json:
        _print_json(report)
        return
    lm, nm = report["solvers"]["levenberg-marquardt"], report["solvers"]["nelder-mead"]
    typer.echo(f"calibration of the {report['projector']} grid: {report['steps']} steps of {step_mm:g} mm, "
               f"stand-off {report['standoff_range_mm'][0]:.1f}-{report['standoff_range_mm'][1]:.1f} mm")
    typer.echo(f"  centroid residual  {lm['centroid_residual_px']:.4f} px   (paper 0.2241 px, 1 sigma)")
    typer.echo(f"  distance residual  {lm['distance_residual_um']:.2f} um   (paper 15.85 um, 1 sigma)")
    typer.echo(f"  Levenberg-Marquardt {lm['seconds'] * 1e3:.0f} ms, Nelder-Mead {nm['seconds'] * 1e3:.0f} ms "
               f"(ratio {report['solvers']['time_ratio_lm_over_nm']:.3f})")
    if report["rank"] < report["parameters"]:
        typer.echo(f"  Jacobian rank {report['rank']} of {report['parameters']}: unobservable "
                   + ", ".join(f"{k} {v:+.2f}" for k, v in report["unobservable"][0].items() if abs(v) > 0.01)
                   + " (gamma held at 0)")
    else:
        typer.echo(f"  Jacobian rank {report['rank']} of {report['parameters']}: every parameter observable")
    typer.echo(f"  location maps: {report['location_maps']['overlapping_pairs']} overlapping pairs")
    typer.echo(f"wrote {out}")


TargetOpt = typer.Option(..., "--target", help="plane (centroid accuracy against the Cramér-Rao bound), edge "
                         "(Fig. 14), step (Fig. 15) or basalt (Fig. 21).", show_default=False)


@pixl_app.command()
def measure(scene: Path = SceneArg, target: str = TargetOpt, out: Path = OutOpt, as_json: bool = JsonOpt,
            calibration: Optional[Path] = CalibrationOpt,
            step_mm: Optional[float] = typer.Option(None, "--step-mm", help="Scan step [mm] (edge, step: 0.2; "
                                                    "basalt: 0.5).", show_default=False),
            frames: int = typer.Option(40, "--frames", help="Noise draws of the plane."),
            centroid: str = typer.Option("moments", "--centroid", help="moments (Eq. 9-10) or gaussian (a "
                                         "noise-weighted fit)."),
            speckle: bool = typer.Option(False, "--speckle", help="Render laser speckle (fully developed)."),
            spp: Optional[int] = SppOpt, seed: int = SeedOpt) -> None:
    """Range a target on rendered frames and print the paper's figure for it."""
    import numpy as np

    from slsim.pipeline import pixl_experiments as ex
    from slsim.pipeline.pixl_plots import plot_centroid_accuracy, plot_scan

    if target not in ex.TARGETS:
        _fail(f"--target: must be one of {', '.join(ex.TARGETS)} (got {target!r})")
    if centroid not in ("moments", "gaussian"):
        _fail(f"--centroid: must be moments or gaussian (got {centroid!r})")
    if frames < 2:
        _fail(f"--frames: at least 2 noise draws (got {frames})")
    if step_mm is not None and not step_mm > 0:
        _fail(f"--step-mm: must be > 0 (got {step_mm:g})")
    cfg, cal, out, spp = _inputs(scene, calibration, out, spp, seed)
    window, wide_spp = ex.WIDE_WINDOWS.get(target, (None, None))
    with _bar(f"measure {target}") as progress:
        ranging = _ranging_errors(lambda: ex.Ranging(cfg, ex.TARGETS[target], cal, spp or wide_spp, speckle,
                                                     method=centroid, window_px=window))
        if target == "plane":
            acc = ex.centroid_accuracy(ranging, frames, seed, progress)
            report = {"target": target, "centroid": centroid, "speckle": speckle, **acc.report()}
            plots = [("centroid_accuracy.png", lambda p: plot_centroid_accuracy(acc, p))]
        else:
            lo, hi, step = ex.SCANS_M[target]
            step = step if step_mm is None else step_mm * 1e-3
            offsets = np.arange(lo, hi + step / 2, step)
            scan = ex.lateral_scan(ranging, offsets, seed, progress)
            summary = _ranging_errors(lambda: {"edge": ex.edge_summary, "step": ex.step_summary,
                                               "basalt": ex.basalt_summary}[target](scan))
            report = {"target": target, "centroid": centroid, "speckle": speckle, "positions": len(offsets),
                      "offsets_mm": (offsets * 1e3).tolist(), **summary, "flags": scan.flags}
            plots = [(f"{target}.png", lambda p: plot_scan(scan, target, summary, p))]
    _write(out, report, plots)
    if as_json:
        _print_json(report)
        return
    _print_measure(report)
    typer.echo(f"wrote {out}")


def _print_measure(r: dict) -> None:
    t = r["target"]
    if t == "plane":
        typer.echo(f"centroid error {r['centroid_error_px_1sigma']:.4f} px (1 sigma; paper 0.2901 px), "
                   f"bias {r['bias_rms_px']:.4f} px rms")
        typer.echo(f"scatter / Cramér-Rao bound: median {r['scatter_over_crlb_median']:.2f}, "
                   f"worst {r['scatter_over_crlb_max']:.2f} ({r['frames']} noise draws)")
    elif t == "edge":
        typer.echo(f"centroid bias {r['centroid_bias_px_max']:.2f} px (paper ~4 px), distance change "
                   f"{r['distance_change_mm']:.3f} mm (paper 0.72 mm)")
    elif t == "step":
        typer.echo(f"distance change {r['distance_change_mm']:.3f} mm (true {r['true_change_mm']:.3f}; paper "
                   f"0.930 mm), transition {r['transition_width_mm']:.2f} mm wide, "
                   f"{100 * r['transition_nonlinearity']:.0f} % from linear")
    else:
        m, g = r["measured"], r["geometry"]
        typer.echo(f"dimple {m['dimple_depth_mm']:.2f} mm (geometry {g['dimple_depth_mm']:.2f}; paper ~2.4), "
                   f"edge {m['edge_step_mm']:.2f} mm (geometry {g['edge_step_mm']:.2f}; paper ~2)")
    for flag in r.get("flags", [])[:5]:
        typer.echo(f"  note: {flag}")


@pixl_app.command()
def thermal(scene: Path = SceneArg, out: Path = OutOpt, as_json: bool = JsonOpt,
            calibration: Optional[Path] = CalibrationOpt,
            frames: int = typer.Option(5, "--frames", help="Noise draws per stand-off."),
            spp: Optional[int] = SppOpt, seed: int = SeedOpt) -> None:
    """Distance bias of a warm calibration used cold, against Table 1.

    Calibrated at rig.calibration_temperature_c, used at
    rig.operating_temperature_c with the structure shrunk by its CTE
    (seed 001 Sec I, Fig. 3)."""
    from slsim.pipeline.pixl_experiments import thermal_test
    from slsim.pipeline.pixl_plots import plot_thermal

    if frames < 2:
        _fail(f"--frames: at least 2 noise draws (got {frames})")
    cfg, cal, out, spp = _inputs(scene, calibration, out, spp, seed)
    with _bar("thermal") as progress:
        result = _ranging_errors(lambda: thermal_test(cfg, cal, frames=frames, laser_spp=spp, seed=seed,
                                                      progress=progress))
    _write(out, result, [("thermal.png", lambda p: plot_thermal(result, p))])
    if as_json:
        _print_json(result)
        return
    typer.echo(f"baseline {result['baseline_calibrated_mm']:.3f} -> {result['baseline_operating_mm']:.3f} mm "
               f"(paper 39.91); 53 mm reads {result['perceived_at_nominal_mm']:.2f} mm (paper 53.23)")
    for r in result["standoffs"]:
        typer.echo(f"  {r['standoff_mm']:5.1f} mm: bias {r['distance_bias_mm']:+.3f} mm, worst "
                   f"{r['distance_error_max_mm']:.3f} mm, lateral worst {r['lateral_error_max_mm']:.3f} mm")
    for band in result["distance_requirements"] + result["lateral_requirements"]:
        typer.echo(f"  Table 1 {band['band_mm'][0]:g}-{band['band_mm'][1]:g} mm: worst {band['worst_mm']:.3f} "
                   f"vs {band['requirement_3sigma_mm']:g} mm -> {'meets' if band['meets'] else 'FAILS'}")
    typer.echo(f"wrote {out}")


@pixl_app.command()
def approach(scene: Path = SceneArg, out: Path = OutOpt, as_json: bool = JsonOpt,
             calibration: Optional[Path] = CalibrationOpt,
             hazard_mm: float = typer.Option(1.0, "--hazard-mm", help="Height above the fitted plane that is a "
                                             "hazard [mm]."),
             spp: Optional[int] = SppOpt, seed: int = SeedOpt) -> None:
    """Approach a sample with a pebble and flag hazard spots.

    A hazard is a spot nearer than the plane fitted through the spots
    predicts (seed 001's sparse grid), stand-off by stand-off."""
    from slsim.pipeline.pixl_experiments import approach_test
    from slsim.pipeline.pixl_plots import plot_approach

    if not hazard_mm > 0:
        _fail(f"--hazard-mm: must be > 0 (got {hazard_mm:g})")
    cfg, cal, out, spp = _inputs(scene, calibration, out, spp, seed)
    with _bar("approach") as progress:
        result = _ranging_errors(lambda: approach_test(cfg, cal, hazard_m=hazard_mm * 1e-3, laser_spp=spp,
                                                       seed=seed, progress=progress))
    _write(out, result, [("approach.png", lambda p: plot_approach(result, p))])
    if as_json:
        _print_json(result)
        return
    for r in result["standoffs"]:
        typer.echo(f"  {r['standoff_mm']:5.1f} mm: {r['spots_ranged']} spots ranged, hazard spots "
                   f"{r['hazard_spots']} (on the pebble: {r['true_hazard_spots']})")
    typer.echo(f"missed {result['missed_total']} (and {result['unranged_true_hazards_total']} spots on the pebble "
               f"not ranged), false alarms {result['false_alarms_total']}; wrote {out}")


@pixl_app.command()
def budget(scene: Path = typer.Argument(Path("scenes/pixl_dense.yaml"), metavar="[SCENE]",
                                        help="PIXL scene (default scenes/pixl_dense.yaml)."),
           as_json: bool = JsonOpt,
           out: Optional[Path] = typer.Option(None, "-o", "--out", help="Also write OUT/report.json and "
                                              "OUT/budget.png.", show_default=False),
           samples: int = typer.Option(20000, "--samples", help="Monte Carlo draws."),
           centroid_px: float = typer.Option(0.29, "--centroid-px", help="Centroid error, 1 sigma [px] (seed "
                                             "001: 0.29; `slsim pixl measure --target plane` measures slsim's)."),
           calibration_um: float = typer.Option(15.85, "--calibration-um", help="Calibration distance residual, "
                                                "1 sigma [um] (seed 001: 15.85)."),
           seed: int = SeedOpt) -> None:
    """Seed 001 Table 2's error budget as a Monte Carlo over its terms."""
    from slsim.design.pixl_budget import BudgetInputs, run_budget
    from slsim.pipeline.pixl_plots import plot_budget

    _seed(seed)
    for name, value in (("--centroid-px", centroid_px), ("--calibration-um", calibration_um)):
        if not value >= 0:
            _fail(f"{name}: must be >= 0 (got {value:g})")
    if samples < 100:
        _fail(f"--samples: at least 100 draws (got {samples})")
    inputs = BudgetInputs(centroid_sigma_px=centroid_px, calibration_sigma_m=calibration_um * 1e-6,
                          samples=samples, seed=seed)
    cfg = _load(scene, render=False)
    if out is not None:
        out = _out(out)
    result = _ranging_errors(lambda: run_budget(cfg, inputs))
    if out is not None:
        _write(out, result, [("budget.png", lambda p: plot_budget(result, p))])
    if as_json:
        _print_json(result)
        return
    typer.echo(f"Table 2 Monte Carlo, {result['projector']} grid corner beam, {samples} draws (3 sigma, mm):")
    typer.echo("  term          " + "".join(f"{r['standoff_mm']:>8.0f}mm" for r in result["standoffs"]) + "   Table 2")
    for term, paper in result["table_2_mm"].items():
        vals = "".join(f"{r['terms'][term]['three_sigma_mm']:10.3f}" for r in result["standoffs"])
        typer.echo(f"  {term:<14}{vals}   {paper:.1f}")
    vals = "".join(f"{r['total']['three_sigma_mm']:10.3f}" for r in result["standoffs"])
    typer.echo(f"  {'total':<14}{vals}   {result['table_2_total_mm']:.1f} (RSS {result['table_2_rss_mm']:.2f})")
    if out is not None:
        typer.echo(f"wrote {out}")


@pixl_app.command()
def speckle(scene: Path = SceneArg, out: Path = OutOpt, as_json: bool = JsonOpt,
            contrasts: str = typer.Option("0.2,0.35,0.5,0.65,0.8,1.0", "--contrasts",
                                          help="Speckle contrasts to render (comma-separated, in (0, 1])."),
            renders: int = typer.Option(3, "--renders", help="Speckle patterns (surface patches) per contrast."),
            frames: int = typer.Option(8, "--frames", help="Noise draws per render."),
            predict: bool = typer.Option(True, "--predict/--no-predict", help="Then render the calibration, "
                                         "edge and step at the inferred contrast."),
            seed: int = SeedOpt) -> None:
    """Infer the speckle contrast from seed 001's 0.29 px centroid figure
    alone, then predict its calibration residuals and edge and step
    figures with it (no further fitting)."""
    from slsim.pipeline.pixl_field import infer_speckle_contrast, predict_with_speckle
    from slsim.pipeline.pixl_plots import plot_speckle_fit

    try:
        grid = sorted({float(c) for c in contrasts.split(",") if c.strip()})
    except ValueError:
        _fail(f"--contrasts: comma-separated numbers in (0, 1] (got {contrasts!r})")
    if len(grid) < 2 or not all(0 < c <= 1 for c in grid):
        _fail(f"--contrasts: at least two contrasts in (0, 1] (got {contrasts!r})")
    if renders < 1 or frames < 2:
        _fail(f"--renders must be >= 1 and --frames >= 2 (got {renders}, {frames})")
    cfg, _, out, _ = _inputs(scene, None, out, None, seed)
    with _bar("speckle contrasts") as progress:
        fit = _ranging_errors(lambda: infer_speckle_contrast(cfg, grid, renders, frames, seed, progress=progress))
    report = {"inferred_from": "seed 001 Sec IV: centroid accuracy 0.2901 px (1 sigma), flat plane",
              "speckle": fit.to_dict()}
    if predict and fit.contrast is not None:
        with _bar("predictions") as progress:
            report["predicted"] = _ranging_errors(lambda: predict_with_speckle(cfg, fit.contrast, seed, progress))
    _write(out, report, [("speckle.png", lambda p: plot_speckle_fit(fit, p))])
    if as_json:
        _print_json(report)
        return
    s = report["speckle"]
    lo, hi = s["interval"]
    if s["contrast"] is None:
        typer.echo(f"no contrast of {grid} gives 0.2901 px: centroid errors {[round(r, 3) for r in fit.rms_px]} px")
    else:
        ends = "not bounded by the grid" if lo is None else f"[{lo:.3f}, {hi:.3f}] (95 %, {s['spots']} spots)"
        typer.echo(f"speckle contrast inferred from 0.2901 px: {s['contrast']:.3f} {ends}")
    p = report.get("predicted")
    if p:
        c, e, st = p["calibration_residuals"], p["edge"], p["step"]
        typer.echo(f"predicted calibration residuals {c['centroid_residual_px']:.3f} px, "
                   f"{c['distance_residual_um']:.2f} um (paper 0.224 px, 15.85 um)")
        typer.echo(f"predicted edge bias {e['centroid_bias_px_max']:.2f} px, {e['distance_change_mm']:.3f} mm "
                   f"(paper ~4 px, 0.72 mm); step {st['distance_change_mm']:.3f} mm (paper 0.93 mm)")
    typer.echo(f"wrote {out}")
