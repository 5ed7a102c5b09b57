"""``slsim unknowns``, ``slsim fit-power``, ``slsim fit``, ``slsim
fit-labels``, ``slsim screen`` and ``slsim predict``: the inputs of a scene
that no seed paper gives, with their priors, sources and status; their
screening, their fit to seed 000's field counts, and the held-out
condition predicted over the fit (README, "Field validation")."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from slsim.cli import JsonOpt, _fail, _load, _print_json, _run_failures, app

#: Seed 000's condition kept out of every fit, to be predicted blind.
HELD_OUT = "bumper_day_0p7m"


def _value(v: float | None) -> str:
    return "off (not modelled in this scene)" if v is None else f"{v:.4g}"


@app.command()
def unknowns(
    scenes: List[Path] = typer.Argument(..., metavar="SCENE...", help="Scene YAML files.", show_default=False),
    as_json: bool = JsonOpt,
) -> None:
    """List each scene's unknowns: the value it holds, the prior range and
    its source, and whether the value is assumed or inferred (with the
    conditions it was fitted to and its interval)."""
    from slsim.config.unknowns import provenance

    rows = {str(path): provenance(_load(path)) for path in scenes}
    if as_json:
        _print_json(rows)
        return
    for path, entries in rows.items():
        typer.echo(f"{path}:" + ("" if entries else " no unknowns"))
        for u in entries:
            unit = f" {u['unit']}" if u["unit"] and u["value"] is not None else ""
            status = u["status"]
            if status == "inferred":
                lo, hi = u["interval"] or (float("nan"), float("nan"))
                status += f" from {', '.join(u['fitted_to'])}, interval [{_value(lo)}, {_value(hi)}]"
            typer.echo(f"  {u['name']}: {_value(u['value'])}{unit} ({status}); prior "
                       f"[{_value(u['prior'][0])}, {_value(u['prior'][1])}]{unit}: {u['source']}")


def _power_grid(powers: str) -> tuple[float, ...]:
    """``--laser-power-w`` as at least three powers > 0 W; exit 2 otherwise."""
    from slsim.design.sweep import parse_axis

    try:
        grid = parse_axis(powers, "--laser-power-w")
    except ValueError as exc:
        _fail(str(exc))
    if len(grid) < 3 or min(grid) <= 0:
        _fail(f"--laser-power-w: give at least three powers > 0 W (got {powers!r})")
    return grid


@app.command("fit-power")
def fit_power(
    sets: List[Path] = typer.Argument(..., metavar="SET...", help="Finished `slsim dataset --exr` sets of the "
                                      "conditions to fit jointly (seed 000 Fig. 13's night and day 1.2 m).",
                                      show_default=False),
    powers: str = typer.Option("0.02:0.4:13:log", "--laser-power-w", help="The power grid [W]: A:B:N, A:B:N:log "
                               "or v1,v2,..."),
    out: Optional[Path] = typer.Option(None, "-o", "--out", help="Folder for fit.json and fit.png.",
                                       show_default=False),
    seed: Optional[int] = typer.Option(None, "--seed", help="Noise seed of the re-exposures (default: each set's)."),
    as_json: bool = JsonOpt,
) -> None:
    """Fit the laser power to seed 000's Fig. 13 counts: each set is
    re-exposed at every power of the grid under its protocol (no render),
    scored, and the likelihood of the paper's counts (their posterior
    predictive law given the simulated counts) profiled.
    The 0.7 m day condition is held out for the blind prediction and
    refused here."""
    import tempfile

    from slsim.pipeline.field_fit import fit_laser_power, plot_power_fit
    from slsim.pipeline.reexpose import read_source
    from slsim.products.io import to_json
    from slsim.scoring.confusion import PAPER_FIG13
    from slsim.scoring.likelihood import interval_text

    grid = _power_grid(powers)
    if out is not None:
        _work_dir(out)
    by_condition = {}
    for folder in sets:
        try:
            name = read_source(folder).scene.name
        except (OSError, ValueError) as exc:
            _fail(f"{folder}: {exc}")
        if name == HELD_OUT:
            _fail(f"{folder}: {name} is held out for the blind prediction; fit the night and day 1.2 m sets")
        if name not in PAPER_FIG13:
            _fail(f"{folder}: scene {name!r} is no Fig. 13 condition ({', '.join(PAPER_FIG13)})")
        if name in by_condition:
            _fail(f"{folder}: a second set of {name}")
        by_condition[name] = folder
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    with _run_failures(), tempfile.TemporaryDirectory(prefix="slsim-fit-") as work, \
            Progress(TextColumn("fit"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                     transient=True) as bar:
        task = bar.add_task("points", total=len(grid) * len(by_condition))
        fit = fit_laser_power(by_condition, {n: PAPER_FIG13[n] for n in by_condition}, grid, Path(work), seed,
                              progress=lambda d, t: bar.update(task, completed=d))
    result = {"conditions": sorted(by_condition), **fit.to_dict()}
    if out is not None:
        with _run_failures():
            out.mkdir(parents=True, exist_ok=True)
            from slsim.products.atomic import committed_files

            with committed_files(out / "fit.json") as (tmp,):
                tmp.write_text(to_json(result) + "\n")
            result["plot"] = str(plot_power_fit(fit, out / "fit.png"))
    if as_json:
        _print_json(result)
        return
    typer.echo(f"laser power fitted to {', '.join(sorted(by_condition))}: {interval_text(fit.fit, 'W')}")
    for p in fit.points:
        c = p.confusion
        typer.echo(f"  {p.condition} at {p.power_w * 1e3:.4g} mW (T {p.threshold_dn:g} DN): obstacle accuracy "
                   f"{c.obstacle_accuracy:.3f}, false alarms {c.false_alarm_rate:.3f}, F1 {c.f1:.3f}")
    if out is not None:
        typer.echo(f"fit: {out / 'fit.json'}\nplot: {result['plot']}")


@app.command("fit-labels")
def fit_labels(
    run: Path = typer.Argument(..., metavar="FIG13_OUT", help="A finished `slsim fig13 -o FIG13_OUT` run.",
                               show_default=False),
    as_json: bool = JsonOpt,
) -> None:
    """Fit seed 000's hand labels (slsim.scoring.labelling: each end of an
    encounter a frame early or late, and the height a dot must climb the
    rock to be labelled on it) to the night and day 1.2 m counts of a
    finished fig13 run's verdicts, and predict the held-out 0.7 m day
    condition with them. Nothing is rendered or detected again."""
    from slsim.pipeline.label_fit import fit_labeller, fit_text, table

    try:
        result = fit_labeller(run)
    except ValueError as exc:
        _fail(str(exc))
    if as_json:
        _print_json(result)
        return
    typer.echo(fit_text(result))
    typer.echo(table(result))


def _rendered_grid(specs: list[str]) -> dict[str, list[float]]:
    """``--vary NAME=A:B:N`` (or ``NAME=v1,v2,...``) as name -> values; exit 2 on a bad one."""
    from slsim.design.sweep import parse_axis

    grid = {}
    for spec in specs:
        name, sep, values = spec.partition("=")
        name = name.strip()
        if not sep or not name or not values.strip():
            _fail(f"--vary {spec!r}: give NAME=A:B:N or NAME=v1,v2,...")
        try:
            grid[name] = list(parse_axis(values, f"--vary {name}"))
        except ValueError as exc:
            _fail(f"--vary {spec!r}: {exc}")
        if len(set(grid[name])) < 2:
            _fail(f"--vary {spec!r}: give at least two values")
    return grid


def _work_dir(out: Path) -> Path:
    """``-o`` of a resumable command, refused (exit 2) before any work when
    nothing can be written there."""
    from slsim.products.atomic import OutputError, check_work_dir

    try:
        return check_work_dir(out)
    except OutputError as exc:
        _fail(str(exc))


def _fit_scenes(scenes: List[Path], what: str) -> dict:
    """The Fig. 13 conditions to fit, by name; the held-out one refused (exit 2)."""
    from slsim.scoring.confusion import PAPER_FIG13

    cfgs = {}
    for path in scenes:
        cfg = _load(path)
        if cfg.name == HELD_OUT:
            _fail(f"{path}: {cfg.name} is held out for the blind prediction; {what} the night and day 1.2 m scenes")
        if cfg.name in cfgs:
            _fail(f"{path}: a second scene named {cfg.name}")
        cfgs[cfg.name] = cfg
    return cfgs


@app.command()
def fit(
    scenes: List[Path] = typer.Argument(..., metavar="SCENE...", help="The conditions to fit jointly (seed 000 "
                                        "Fig. 13's night and day 1.2 m; the 0.7 m day scene is held out).",
                                        show_default=False),
    vary: List[str] = typer.Option([], "--vary", help="A rendered unknown and its grid, NAME=A:B:N[:log] or "
                                   "NAME=v1,v2,... (repeatable: the grid is their product).", show_default=False),
    powers: str = typer.Option("0.02:0.4:13:log", "--laser-power-w", help="The power grid [W] (re-exposed, no "
                               "render): A:B:N, A:B:N:log or v1,v2,..."),
    out: Path = typer.Option(..., "-o", "--out", help="Folder for the sets (resumable), fit.json and fit.png.",
                             show_default=False),
    frames: int = typer.Option(300, "--frames", help="Frames per condition and rendered point."),
    seed: int = typer.Option(0, "--seed", help="Render and noise seed of every set."),
    as_json: bool = JsonOpt,
) -> None:
    """Fit the laser power and the rendered unknowns jointly to seed 000's
    Fig. 13 counts: a protocol set per condition at every rendered point,
    re-exposed at every power, scored at its F1-best T; the likelihood of
    the paper's TP/FN and FP/TN (their posterior predictive law given the
    simulated counts) summed over the conditions and profiled for each
    unknown."""
    from slsim.pipeline.cell_cache import StaleCell
    from slsim.pipeline.joint_fit import fit_unknowns, plot_joint_fit
    from slsim.products.atomic import OutputError
    from slsim.products.io import to_json
    from slsim.scoring.confusion import PAPER_FIG13
    from slsim.scoring.likelihood import interval_text

    cfgs = _fit_scenes(scenes, "fit")
    _work_dir(out)
    for name in cfgs:
        if name not in PAPER_FIG13:
            _fail(f"scene {name!r} is no Fig. 13 condition ({', '.join(PAPER_FIG13)})")
    grid = _rendered_grid(vary)
    power_grid = _power_grid(powers)
    if frames < 2:
        _fail(f"--frames: at least 2 (got {frames})")
    for name, values in grid.items():
        owners = [c for c in cfgs.values() if any(u.name == name for u in c.unknowns)]
        if not owners:
            _fail(f"--vary {name}: no scene has this unknown (`slsim unknowns`)")
        lo, hi = next(u.prior for u in owners[0].unknowns if u.name == name)
        if min(values) < lo or max(values) > hi:
            _fail(f"--vary {name}: the grid leaves the prior [{lo:g}, {hi:g}]")
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    cells = len(power_grid) * len(cfgs)
    for values in grid.values():
        cells *= len(values)
    with _run_failures(), Progress(TextColumn("fit"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                                   transient=True) as bar:
        task = bar.add_task("cells", total=cells)
        try:
            result = fit_unknowns(cfgs, {n: PAPER_FIG13[n] for n in cfgs}, grid, power_grid, frames, out, seed,
                                  progress=lambda d, t: bar.update(task, completed=d))
        except (StaleCell, OutputError) as exc:
            _fail(str(exc))
        from slsim.products.atomic import committed_files

        document = {"conditions": sorted(cfgs), "frames": frames, "seed": seed, **result.to_dict()}
        with committed_files(out / "fit.json") as (tmp,):
            tmp.write_text(to_json(document) + "\n")
        plot = plot_joint_fit(result, out / "fit.png")
    if as_json:
        _print_json({**document, "plot": str(plot)})
        return
    typer.echo(f"fitted jointly to {', '.join(sorted(cfgs))} ({frames} frames per condition and point):")
    for name, p in result.profiles.items():
        typer.echo(f"  {name}: {interval_text(p, 'W' if name == 'laser_power' else '')}")
    ties = result.tied_best()
    if len(ties) > 1:
        typer.echo(f"  the maximum is shared by {len(ties)} cells (the best values are the first, in grid order):")
        for cell in ties:
            typer.echo("    " + ", ".join(f"{n} {v:.4g}" for n, v in cell.items()))
    typer.echo(f"fit: {out / 'fit.json'}\nplot: {plot}")


@app.command()
def screen(
    scenes: List[Path] = typer.Argument(..., metavar="SCENE...", help="The conditions' scene files (Fig. 13: "
                                        "the night and day 1.2 m; the 0.7 m day scene is held out).",
                                        show_default=False),
    unknowns_: str = typer.Option(..., "--unknowns", help="Comma-separated unknowns to screen (`slsim unknowns`).",
                                  show_default=False),
    out: Path = typer.Option(..., "-o", "--out", help="Folder for the sets (resumable), screening.json and "
                             "screening.png.", show_default=False),
    frames: int = typer.Option(100, "--frames", help="Frames per condition and point."),
    trajectories: int = typer.Option(4, "--trajectories", help="Morris trajectories (points: r (k + 1))."),
    levels: int = typer.Option(4, "--levels", help="Morris grid levels."),
    seed: int = typer.Option(0, "--seed", help="Seed of the design and of every set."),
    as_json: bool = JsonOpt,
) -> None:
    """Morris screening (SALib) of the Fig. 13 cells -- obstacle accuracy,
    false alarms and F1 per condition -- against each unknown over its
    prior: a small set per condition at every design point, made under the
    protocol and scored at its F1-best T."""
    from slsim.pipeline.screening import fig13_evaluator, plot_screening, screen_with, screened_unknowns
    from slsim.products.io import to_json

    if frames < 2 or trajectories < 2 or levels < 2:
        _fail(f"--frames, --trajectories and --levels: each at least 2 (got {frames}, {trajectories}, {levels})")
    cfgs = _fit_scenes(scenes, "screen")
    _work_dir(out)
    names = [n.strip() for n in unknowns_.split(",") if n.strip()]
    try:
        chosen = screened_unknowns(cfgs, names)
    except ValueError as exc:
        _fail(str(exc))
    if len(chosen) < 1:
        _fail("--unknowns: name at least one unknown")
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    with _run_failures(), Progress(TextColumn("screen"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                                   transient=True) as bar:
        task = bar.add_task("points", total=trajectories * (len(chosen) + 1))
        result = screen_with(fig13_evaluator(cfgs, frames, out, seed), chosen, trajectories, levels, seed,
                             progress=lambda d, t: bar.update(task, completed=d))
        from slsim.products.atomic import committed_files

        with committed_files(out / "screening.json") as (tmp,):
            tmp.write_text(to_json({"conditions": sorted(cfgs), "frames": frames, **result.to_dict()}) + "\n")
        plot = plot_screening(result, out / "screening.png")
    if as_json:
        _print_json({"conditions": sorted(cfgs), **result.to_dict(), "plot": str(plot)})
        return
    typer.echo(result.table())
    typer.echo(f"screening: {out / 'screening.json'}\nplot: {plot}")


def _fit_document(path: Path) -> dict:
    """``FIT_OUT/fit.json`` read, or exit 2 naming the file."""
    import json

    doc = path / "fit.json" if path.is_dir() else path
    try:
        data = json.loads(doc.read_text())
    except FileNotFoundError:
        _fail(f"{doc}: no fit here (run `slsim fit ... -o {path}` first)")
    except (OSError, ValueError) as exc:
        _fail(f"{doc}: not a readable fit ({exc})")
    if not isinstance(data, dict):
        _fail(f"{doc}: not a `slsim fit` result (no object at the top)")
    return data


@app.command()
def predict(
    fit_out: Path = typer.Argument(..., metavar="FIT_OUT", help="A finished `slsim fit -o FIT_OUT` (or its "
                                   "fit.json).", show_default=False),
    scene: Path = typer.Argument(..., metavar="SCENE", help="The held-out condition (seed 000's day 0.7 m).",
                                 show_default=False),
    out: Path = typer.Option(..., "-o", "--out", help="Folder for the sets and scored cells (resumable), "
                             "predict.json and predict.png.", show_default=False),
    threshold_from: str = typer.Option("bumper_day_1p2m", "--threshold-from", help="The fitted condition whose "
                                       "F1-best T at each cell the held-out one is scored at."),
    as_json: bool = JsonOpt,
) -> None:
    """Predict the held-out Fig. 13 condition blind, with the fit's
    uncertainty: simulated at every cell of the fit's grid that carries
    weight, each cell weighted by the fitted conditions' likelihood, and
    the paper's counts placed on the resulting predictive laws. The fit and
    the scenes are not changed."""
    from slsim.pipeline.cell_cache import StaleCell
    from slsim.pipeline.held_out import plot_held_out, predict_held_out, prediction_text
    from slsim.products.io import to_json
    from slsim.scoring.confusion import PAPER_FIG13

    doc = _fit_document(fit_out)
    cfg = _load(scene)
    if cfg.name not in PAPER_FIG13:
        _fail(f"{scene}: {cfg.name!r} is no Fig. 13 condition ({', '.join(PAPER_FIG13)})")
    _work_dir(out)
    from slsim.pipeline.held_out import fit_cells

    fitted = doc.get("conditions", [])
    if threshold_from not in fitted:
        _fail(f"--threshold-from: {threshold_from!r} is no condition of the fit ({', '.join(fitted)})")
    try:
        fit_cells(doc, threshold_from)
    except (ValueError, KeyError, TypeError) as exc:
        _fail(f"{fit_out}: {exc}")
    if cfg.name in fitted:
        _fail(f"{scene}: {cfg.name} was fitted ({fit_out}), so it cannot be predicted blind")
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    with _run_failures(), Progress(TextColumn("predict"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                                   transient=True) as bar:
        task = bar.add_task("cells", total=None)
        try:
            result = predict_held_out(doc, cfg, PAPER_FIG13[cfg.name], out, threshold_from,
                                      progress=lambda d, t: bar.update(task, completed=d, total=t))
        except StaleCell as exc:
            _fail(str(exc))
        except ValueError as exc:
            _fail(f"{scene}: {exc}")
        from slsim.products.atomic import committed_files

        document = {"fit": str(fit_out), "frames": doc["frames"], "seed": doc["seed"], **result.to_dict()}
        with committed_files(out / "predict.json") as (tmp,):
            tmp.write_text(to_json(document) + "\n")
        plot = plot_held_out(result, out / "predict.png")
    if as_json:
        _print_json({**document, "plot": str(plot)})
        return
    typer.echo(prediction_text(result))
    typer.echo(f"prediction: {out / 'predict.json'}\nplot: {plot}")
