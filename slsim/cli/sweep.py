"""``slsim sweep``: [SEED000] Eq. 1's contrast over laser power x wavelength
(x slant range x Sun elevation), closed form."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Optional

import typer

from slsim.cli import JsonOpt, SceneArg, _fail, _load, _print_json, _run_failures, app

REPORT = "sweep.json"


@app.command()
def sweep(scene: Path = SceneArg,
          out: Path = typer.Option(..., "-o", "--out", help="Output folder (new, empty or an earlier sweep's).",
                                   show_default=False),
          laser_power_w: str = typer.Option(..., "--laser-power-w", help="Powers A:B:N [W], N values from A to B.",
                                            show_default=False),
          wavelength_nm: str = typer.Option(..., "--wavelength-nm", help="Wavelengths A:B:N [nm].",
                                            show_default=False),
          range_m: Optional[str] = typer.Option(None, "--range-m", help="Slant ranges A:B:N [m] (default: the "
                                                "scene's).", show_default=False),
          sun_elevation_deg: Optional[str] = typer.Option(None, "--sun-elevation-deg", help="Sun elevations A:B:N "
                                                          "[deg] (default: the scene's).", show_default=False),
          filter_mode: str = typer.Option("track", "--filter", help="track (the band-pass filter moves with the "
                                          "laser) or fixed (the scene's filter)."),
          as_json: bool = JsonOpt) -> None:
    """Seed 000 Eq. 1's laser-to-Sun contrast over a laser power x wavelength
    grid, closed form (Eq. 1-5): OUT/sweep.csv, OUT/sweep.png (heat maps
    with the threshold contour, and the power that reaches it at each
    wavelength) and OUT/sweep.json."""
    from slsim.design.sweep import COLUMNS, SweepGrid, analytic_sweep, parse_axis, plot_sweep
    from slsim.products.atomic import OutputError, check_output_dir, committed_directory
    from slsim.products.io import to_json

    try:
        grid = SweepGrid(parse_axis(laser_power_w, "--laser-power-w"), parse_axis(wavelength_nm, "--wavelength-nm"),
                         None if range_m is None else parse_axis(range_m, "--range-m"),
                         None if sun_elevation_deg is None else parse_axis(sun_elevation_deg, "--sun-elevation-deg"),
                         filter_mode)
        grid.check()
    except ValueError as exc:
        _fail(str(exc))
    cfg = _load(scene)
    try:
        out = check_output_dir(out, "-o", REPORT)
    except OutputError as exc:
        _fail(str(exc))
    try:
        rows = analytic_sweep(cfg, grid)
    except ValueError as exc:
        _fail(str(exc))
    answer = {}
    for r in rows:
        answer.setdefault((r["range_m"], r["sun_elevation_deg"]), {})[r["wavelength_nm"]] = r["power_for_threshold_w"]
    report = {"scene": cfg.name, "points": len(rows), "filter": filter_mode, "threshold": rows[0]["threshold"],
              "power_for_threshold_w": [{"range_m": k[0], "sun_elevation_deg": k[1],
                                         "by_wavelength_nm": {f"{w:g}": p for w, p in v.items()}}
                                        for k, v in answer.items()]}
    with _run_failures(), committed_directory(out) as staging:
        with open(staging / "sweep.csv", "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=COLUMNS)
            writer.writeheader()
            writer.writerows(rows)
        plot_sweep(rows, staging / "sweep.png")
        (staging / REPORT).write_text(to_json(report) + "\n")
    if as_json:
        _print_json(report)
        return
    if cfg.environment.sun is None:
        typer.echo(f"{len(rows)} grid points of {cfg.name}: no Sun, so any laser power clears the contrast")
    elif cfg.hazard is None:
        typer.echo(f"{len(rows)} grid points of {cfg.name}: the scene sets no hazard.contrast_threshold; "
                   f"contrasts in {out / 'sweep.csv'}")
    else:
        typer.echo(f"{len(rows)} grid points of {cfg.name} (filter {filter_mode}); power for contrast "
                   f"{report['threshold']:g}:")
    for item in report["power_for_threshold_w"] if cfg.environment.sun is not None and cfg.hazard else []:
        cells = ", ".join(f"{w} nm {p * 1e3:.3g} mW" for w, p in item["by_wavelength_nm"].items())
        typer.echo(f"  range {item['range_m']:g} m, Sun {item['sun_elevation_deg']:g} deg: {cells}")
    typer.echo(f"wrote {out}")
