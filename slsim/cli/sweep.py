"""``slsim sweep``: [SEED000] Eq. 1's contrast over laser power x wavelength
(x slant range x Sun elevation), closed form, and with ``--rendered`` on
rendered frames with the detector in the loop."""

from __future__ import annotations

import csv
import json
import math
import shutil
from pathlib import Path
from typing import Optional

import typer

from slsim.cli import JsonOpt, SceneArg, _fail, _load, _print_json, _run_failures, _warn_crop_metering, app

REPORT = "sweep.json"


def _checkpoint(out: Path) -> Path:
    """Where a rendered sweep keeps its finished frames until it is done."""
    return out.parent / f".{out.name}.sweep-frames"


def _prepare_checkpoint(out: Path, identity: dict) -> Path:
    """The checkpoint of this very sweep: reused if it holds the same
    sweep, else started afresh (seeded from a finished sweep in ``out``)."""
    cp = _checkpoint(out)
    marker = cp / "identity.json"
    same = marker.is_file() and json.loads(marker.read_text(encoding="utf-8")) == identity
    if not same:
        shutil.rmtree(cp, ignore_errors=True)
        finished = out / "frames"
        if (out / REPORT).is_file() and (finished / "identity.json").is_file() and \
                json.loads((finished / "identity.json").read_text(encoding="utf-8")) == identity:
            shutil.copytree(finished, cp)
        else:
            cp.mkdir(parents=True)
            marker.write_text(json.dumps(identity) + "\n")
    return cp


def _merge(analytic: list[dict], rendered: list[dict]) -> list[dict]:
    """Analytic rows with the rendered scores of the same grid point."""
    def key(r):
        e = r["sun_elevation_deg"]
        return r["sun"], None if e is None or e != e else round(e, 9), r["wavelength_nm"], r["laser_power_w"]

    by_key = {key(r): r for r in rendered}
    return [{**r, **{k: v for k, v in by_key.get(key(r), {}).items() if k not in r}} for r in analytic]


@app.command()
def sweep(scene: Path = SceneArg,
          out: Path = typer.Option(..., "-o", "--out", help="Output folder (new, empty or an earlier sweep's).",
                                   show_default=False),
          laser_power_w: str = typer.Option(..., "--laser-power-w", help="Powers A:B:N [W], N values from A to B.",
                                            show_default=False),
          wavelength_nm: str = typer.Option(..., "--wavelength-nm", help="Wavelengths A:B:N [nm].",
                                            show_default=False),
          range_m: Optional[str] = typer.Option(None, "--range-m", help="Slant ranges A:B:N [m] (default: the "
                                                "scene's; analytic only).", show_default=False),
          sun_elevation_deg: Optional[str] = typer.Option(None, "--sun-elevation-deg", help="Sun elevations A:B:N "
                                                          "[deg] (default: the scene's).", show_default=False),
          filter_mode: str = typer.Option("track", "--filter", help="track (the band-pass filter moves with the "
                                          "laser) or fixed (the scene's filter)."),
          suns: str = typer.Option("scene", "--suns", help="Sun models side by side, comma-separated: scene, "
                                   "lunar (airless, ASTM G173 extraterrestrial), terrestrial (SPECTRL2 and sky)."),
          rendered: bool = typer.Option(False, "--rendered", help="Also render frames and run the detector."),
          frames: int = typer.Option(4, "--frames", help="Rendered frames per grid point (a short traverse)."),
          seed: int = typer.Option(0, "--seed", help="Seed of the rendered frames and their noise."),
          target_rate: float = typer.Option(0.9, "--target-rate", help="Dot detection rate the design answer "
                                            "asks for."),
          background: str = typer.Option("single", "--background", help="Detector background: single, "
                                         "reference or shifted (slsim score's)."),
          threshold_dn: float = typer.Option(50.0, "--threshold-dn", help="Detector threshold [DN]."),
          crop: Optional[str] = typer.Option(None, "--crop", help="With --rendered: render only the pixels "
                                             "`detector` reads (slsim dataset --crop's).", show_default=False),
          target_false_alarm_rate: Optional[float] = typer.Option(
              None, "--target-false-alarm-rate", help="With --rendered: report the power whose frame-level false-alarm "
              "rate falls to this (default: seed 000 Fig. 13's for its conditions).", show_default=False),
          as_json: bool = JsonOpt) -> None:
    """Seed 000 Eq. 1's laser-to-Sun contrast over a laser power x wavelength
    grid, closed form (Eq. 1-5): OUT/sweep.csv, OUT/sweep.png (heat maps
    with the threshold contour, and the power that reaches it at each
    wavelength) and OUT/sweep.json. With --rendered, K frames per Sun and
    elevation are rendered once and every power and wavelength scored on
    them: measured contrast, detection and false-alarm rates
    (OUT/rendered.png), and the power for --target-rate at each wavelength
    with its interval."""
    from slsim.design.sweep import COLUMNS, SweepGrid, analytic_sweep, parse_axis, parse_suns
    from slsim.design.sweep_plots import plot_rendered, plot_sweep
    from slsim.products.atomic import OutputError, check_output_dir, committed_directory
    from slsim.products.io import to_json

    try:
        grid = SweepGrid(parse_axis(laser_power_w, "--laser-power-w"), parse_axis(wavelength_nm, "--wavelength-nm"),
                         None if range_m is None else parse_axis(range_m, "--range-m"),
                         None if sun_elevation_deg is None else parse_axis(sun_elevation_deg, "--sun-elevation-deg"),
                         filter_mode)
        grid.check()
        sun_models = parse_suns(suns)
        request = None
        if crop is not None and not rendered:
            raise ValueError("--crop: only with --rendered (the closed form renders nothing)")
        if rendered:
            from slsim.perception import DetectorParams
            from slsim.pipeline.rendered_sweep import RenderedSweepRequest

            try:
                params = DetectorParams(background=background, threshold_dn=threshold_dn)
            except ValueError as exc:  # named by the option that set it
                raise ValueError(str(exc).replace("background:", "--background:", 1)
                                 .replace("threshold_dn:", "--threshold-dn:", 1)) from None
            request = RenderedSweepRequest(frames, seed, params, target_rate, crop=crop,
                                           target_false_alarm_rate=target_false_alarm_rate)
            request.check()
        elif target_false_alarm_rate is not None:
            raise ValueError("--target-false-alarm-rate: only with --rendered")
    except ValueError as exc:
        _fail(str(exc))
    cfg = _load(scene, render=rendered)
    if rendered:
        from dataclasses import replace

        from slsim.pipeline.rendered_sweep import sweep_protocol
        from slsim.scoring.confusion import PAPER_FIG13

        if target_false_alarm_rate is None and cfg.name in PAPER_FIG13:
            request = replace(request, target_false_alarm_rate=PAPER_FIG13[cfg.name].false_alarm_rate)
        request = sweep_protocol(cfg, request)
    try:
        out = check_output_dir(out, "-o", REPORT)
    except OutputError as exc:
        _fail(str(exc))
    try:
        rows = analytic_sweep(cfg, grid, suns=sun_models)
        rendered_rows, answers, identity = [], [], None
        if rendered:
            from slsim.pipeline.rendered_sweep import sweep_identity, sweep_tasks

            if cfg.hazard is None:
                raise ValueError(f"{scene}: hazard: the detector needs the scene's hazard section")
            sweep_tasks(cfg, grid, sun_models)  # refuse what cannot be rendered before any work
            if crop is not None:
                from slsim.pipeline.crop import frame_crop

                try:
                    _warn_crop_metering(scene, cfg, frame_crop(cfg, crop))
                except ValueError as exc:
                    raise ValueError(f"{scene}: {exc}") from None
            identity = json.loads(to_json(sweep_identity(cfg, grid, request, sun_models)))
    except ValueError as exc:
        _fail(str(exc))
    if rendered:
        from slsim.cli import progress_bar
        from slsim.pipeline.rendered_sweep import RENDERED_COLUMNS, run_rendered_sweep

        with _run_failures():
            checkpoint = _prepare_checkpoint(out, identity)
            with progress_bar("rendered sweep", unit="frame") as tick:
                rendered_rows, answers = run_rendered_sweep(cfg, grid, request, sun_models, checkpoint, tick)
        rows = _merge(rows, rendered_rows)
    columns = COLUMNS + (RENDERED_COLUMNS if rendered else ())
    answer = {}
    for r in rows:
        answer.setdefault((r["sun"], r["range_m"], r["sun_elevation_deg"]), {})[r["wavelength_nm"]] = \
            r["power_for_threshold_w"]
    report = {"scene": cfg.name, "points": len(rows), "filter": filter_mode, "threshold": rows[0]["threshold"],
              "suns": list(sun_models),
              "power_for_threshold_w": [{"sun": k[0], "range_m": k[1], "sun_elevation_deg": k[2],
                                         "by_wavelength_nm": {f"{w:g}": p for w, p in v.items()}}
                                        for k, v in answer.items()]}
    if rendered:
        from slsim.pipeline.rendered_sweep import protocol_shutters

        report["rendered"] = {"frames": frames, "seed": seed, "target_detection_rate": target_rate,
                              "target_false_alarm_rate": request.target_false_alarm_rate,
                              "detector": {"background": background, "threshold_dn": request.detector.threshold_dn},
                              "shutter": "protocol: dots on clear ground at "
                                         f"{cfg.protocol.target_dn:g} DN per grid point" if protocol_shutters(cfg)
                              else "one per frame (the scene's camera)",
                              "power_for_target_rate": answers}
    with _run_failures(), committed_directory(out) as staging:
        with open(staging / "sweep.csv", "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
            writer.writeheader()
            writer.writerows(rows)
        plot_sweep(rows, staging / "sweep.png")
        if rendered:
            plot_rendered(rows, answers, staging / "rendered.png", rows[0]["threshold"])
            shutil.copytree(checkpoint, staging / "frames")
        (staging / REPORT).write_text(to_json(report) + "\n")
    if rendered:
        shutil.rmtree(checkpoint, ignore_errors=True)
    if as_json:
        _print_json(report)
        return
    _say(cfg, rows, report, filter_mode, out)


def _say(cfg, rows: list[dict], report: dict, filter_mode: str, out: Path) -> None:
    """The sweep's answers in words."""
    if cfg.environment.sun is None and report["suns"] == ["scene"]:
        typer.echo(f"{len(rows)} grid points of {cfg.name}: no Sun, so any laser power clears the contrast")
    elif cfg.hazard is None:
        typer.echo(f"{len(rows)} grid points of {cfg.name}: the scene sets no hazard.contrast_threshold; "
                   f"contrasts in {out / 'sweep.csv'}")
    else:
        typer.echo(f"{len(rows)} grid points of {cfg.name} (filter {filter_mode}); power for contrast "
                   f"{report['threshold']:g} (Eq. 1):")
        for item in report["power_for_threshold_w"]:
            cells = ", ".join(f"{w} nm {p * 1e3:.3g} mW" for w, p in item["by_wavelength_nm"].items())
            e = item["sun_elevation_deg"]
            where = "no Sun" if e is None or e != e else f"Sun {e:g} deg"
            typer.echo(f"  {item['sun']}, range {item['range_m']:g} m, {where}: {cells}")
    rendered = report.get("rendered")
    if rendered:
        typer.echo(f"rendered ({rendered['frames']} frames each): power for a dot detection rate of "
                   f"{rendered['target_detection_rate']:g}:")
        for a in rendered["power_for_target_rate"]:
            if a["bound"] == "above":
                cell = "not reached in the sweep"
            elif a["bound"] == "below":
                cell = f"<= {a['power_w'] * 1e3:.3g} mW (met at the lowest power)"
            else:
                hi = a["power_high_w"]
                # An interval whose upper end the sweep never reached is open:
                # say so rather than print a placeholder.
                top = ("beyond the sweep's highest power" if hi is None or not math.isfinite(hi)
                       else f"{hi * 1e3:.3g} mW")
                cell = f"{a['power_w'] * 1e3:.3g} mW (interval {a['power_low_w'] * 1e3:.3g} mW to {top})"
            e = a["sun_elevation_deg"]
            where = "no Sun" if e is None or e != e else f"Sun {e:g} deg"
            if a.get("target_false_alarm_rate") is not None:
                pf = a["power_for_false_alarm_rate_w"]
                cell += (f"; false alarms at {100 * a['target_false_alarm_rate']:.3g} % from "
                         + ("no power in the sweep" if pf is None else f"{pf * 1e3:.3g} mW"))
            typer.echo(f"  {a['sun']}, {where}, {a['wavelength_nm']:g} nm: {cell}")
    typer.echo(f"wrote {out}")
