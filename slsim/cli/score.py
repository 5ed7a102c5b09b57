"""``slsim detect``, ``slsim score`` and ``slsim fig13``: the virtual-bumper
detector on frames, and detectors scored against labelled sets."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import List, Optional

import typer

from slsim.cli import (CropOpt, JsonOpt, WorldSeedOpt, _check_crop, _fail, _load, _print_json, _run_failures,
                       _with_protocol, _with_world_seed, app)

REGRESSED = 1

BackgroundOpt = typer.Option("single", "--background", help="reference (subtract the laser-off frame), single "
                             "(a fixed threshold on the frame) or shifted (subtract the ROI moved up by "
                             "--shift-rows): seed 000 Sec IV.")
ThresholdOpt = typer.Option(None, "--threshold", help="Binary threshold T on the signal [DN] (default: the detector's, 50).", show_default=False)
MinPixelsOpt = typer.Option(2, "--min-pixels", help="Smallest cluster kept as a dot [pixels].")
CentroidOpt = typer.Option("binary", "--centroid", help="binary (mean pixel position, the paper's) or "
                           "intensity (DN-weighted).")
ShiftOpt = typer.Option(None, "--shift-rows", help="Rows the background ROI is moved by (default 2 D + 1).",
                        show_default=False)


def _params(background: str, threshold: float | None, min_pixels: int, centroid: str, shift_rows: int | None):
    """The detector's settings from the options (``threshold`` None: its default)."""
    from slsim.perception import DetectorParams

    chosen = {} if threshold is None else {"threshold_dn": threshold}
    try:
        return DetectorParams(background=background, min_pixels=min_pixels, centroid=centroid,
                              shift_rows=shift_rows, **chosen)
    except ValueError as exc:
        field, problem = str(exc).split(": ", 1)
        _fail(f"{_OPTIONS.get(field, field)}: {problem}")


_OPTIONS = {"background": "--background", "threshold_dn": "--threshold", "min_pixels": "--min-pixels",
            "centroid": "--centroid", "shift_rows": "--shift-rows"}


def _read_frame(path: Path, option: str):
    from slsim.products.io import read_dn_frame

    try:
        return read_dn_frame(path)
    except (OSError, ValueError) as exc:
        _fail(f"{option} {path}: not a readable image ({exc})")


@app.command()
def detect(
    frame: Path = typer.Argument(..., metavar="FRAME", help="Laser-on frame (PNG/TIFF of DN).", show_default=False),
    scene: Path = typer.Option(..., "--scene", help="The scene whose rig took the frame.", show_default=False),
    reference: Optional[Path] = typer.Option(None, "--reference", help="Laser-off frame of the same pose.",
                                             show_default=False),
    crop_origin: Optional[str] = typer.Option(None, "--crop-origin", help="X0,Y0: the frame is a crop from "
                                              "this sensor pixel (a --crop set's records and dataset.json "
                                              "give it as crop.x0_px, crop.y0_px).", show_default=False),
    as_json: bool = JsonOpt, background: str = BackgroundOpt, threshold: Optional[float] = ThresholdOpt,
    min_pixels: int = MinPixelsOpt, centroid: str = CentroidOpt, shift_rows: Optional[int] = ShiftOpt,
) -> None:
    """Run seed 000's virtual-bumper detector on one frame: the dots it finds
    and its obstacle decision (which rule fired). Dots are printed in
    sensor coordinates (those of the labels), a cropped frame's included."""
    from slsim.perception import calibration_from_scene
    from slsim.perception import detect as run_detector

    params = _params(background, threshold, min_pixels, centroid, shift_rows)
    origin = _crop_origin(crop_origin)
    cfg = _load(scene)
    try:
        calibration = calibration_from_scene(cfg)
    except ValueError as exc:
        _fail(f"{scene}: {exc}")
    image = _read_frame(frame, "FRAME")
    ref = _read_frame(reference, "--reference") if reference is not None else None
    sensor = (calibration.height_px, calibration.width_px)
    if origin is None and image.shape != sensor:
        _fail(f"{frame}: {image.shape[1]} x {image.shape[0]} px, not the {sensor[1]} x {sensor[0]} px sensor of "
              f"{scene}; a cropped frame needs --crop-origin X0,Y0 (its record's crop.x0_px, crop.y0_px)")
    if origin is not None:
        try:
            calibration = calibration.in_window(origin[0], origin[1], image.shape[1], image.shape[0])
        except ValueError as exc:
            _fail(f"--crop-origin {crop_origin}: {exc}")
    try:
        result = run_detector(image, calibration, ref, params)
    except ValueError as exc:
        _fail(f"{frame}: {exc}")
    if origin is not None:
        result.dots_px = result.dots_px + origin  # into sensor coordinates (an (K, 2) array plus (x0, y0))
    if as_json:
        _print_json({"frame": str(frame), **result.to_dict(), "calibration": calibration.to_dict(),
                     "crop_origin_px": list(origin or (0, 0))})
        return
    verdict = f"OBSTACLE ({result.rule})" if result.hazard else "clear"
    typer.echo(f"{frame}: {verdict}: {len(result.dots_px)} dots of {calibration.beams} beams "
               f"(dd = {calibration.delta_d_px:.2f} px, ROI {calibration.roi()})")
    for k, (x, y) in enumerate(result.dots_px):
        d = "" if result.disparities_px is None else f"  disparity {result.disparities_px[k]:+.2f} px"
        typer.echo(f"  dot {k}: x {x:8.2f}  y {y:7.2f}  {int(result.sizes_px[k])} px{d}")


def _crop_origin(text: str | None) -> tuple[int, int] | None:
    """``--crop-origin X0,Y0`` as two integers >= 0 (None when not given)."""
    if text is None:
        return None
    try:
        x0, y0 = (int(v) for v in text.split(","))
    except ValueError:
        _fail(f"--crop-origin: expected X0,Y0, two whole numbers of pixels (got {text!r})")
    if x0 < 0 or y0 < 0:
        _fail(f"--crop-origin: X0 and Y0 must be >= 0 (got {text!r})")
    return x0, y0


def _detector(detector: str | None, detector_cmd: str | None, params, timeout_s: float = 60.0):
    from slsim.scoring.harness import CommandDetector, builtin_detector, load_detector

    if detector and detector_cmd:
        _fail("--detector and --detector-cmd: give one or the other")
    if not (math.isfinite(timeout_s) and timeout_s > 0):
        _fail(f"--detector-timeout-s: must be a number of seconds > 0 (got {timeout_s:g})")
    try:
        if detector:
            return load_detector(detector), detector
        if detector_cmd:
            return CommandDetector(detector_cmd, timeout_s), detector_cmd
    except ValueError as exc:
        _fail(str(exc))
    return builtin_detector(params), f"slsim ({params.background}, T = {params.threshold_dn:g} DN)"


@app.command()
def score(
    sets: List[Path] = typer.Argument(..., metavar="DATASET...", help="Finished `slsim dataset` folders, one "
                                      "per condition.", show_default=False),
    detector: Optional[str] = typer.Option(None, "--detector", help="A Python detector, package.module:callable "
                                           "(README: the interface).", show_default=False),
    detector_cmd: Optional[str] = typer.Option(None, "--detector-cmd", help="A detector program: \"CMD {frame} "
                                               "{reference} {calibration}\", printing JSON.", show_default=False),
    as_json: bool = JsonOpt, background: str = BackgroundOpt, threshold: Optional[float] = ThresholdOpt,
    min_pixels: int = MinPixelsOpt, centroid: str = CentroidOpt, shift_rows: Optional[int] = ShiftOpt,
    plots: Optional[Path] = typer.Option(None, "--plots", help="Write the threshold and disparity sweeps of "
                                         "slsim's detector here (PNG).", show_default=False),
    baseline: Optional[Path] = typer.Option(None, "--baseline", help="Scores JSON of an earlier run "
                                            "(`slsim score --json`): exit 1 if this run is worse.",
                                            show_default=False),
    max_drop: float = typer.Option(0.01, "--max-drop", help="Tolerated F1 drop / false-alarm rise with "
                                   "--baseline."),
    timeout_s: float = typer.Option(60.0, "--detector-timeout-s", help="With --detector-cmd: seconds the "
                                    "program may take on one frame before the run stops, naming the frame."),
) -> None:
    """Score a hazard detector on labelled sets: seed 000's Fig. 13 table
    (with and without transition frames), dot-level scores and, with
    --baseline, a regression check (exit 1 naming the frames that changed)."""
    from slsim.scoring.harness import DetectorError, check_scores, regressions, score_set, scores_to_dict
    from slsim.scoring.table import fig13_table

    params = _params(background, threshold, min_pixels, centroid, shift_rows)
    fn, name = _detector(detector, detector_cmd, params, timeout_s)
    if plots is not None:
        from slsim.products.atomic import OutputError, check_work_dir

        try:
            check_work_dir(plots, "--plots")
        except OutputError as exc:
            _fail(str(exc))
    if not 0 <= max_drop < 1:
        _fail(f"--max-drop: must be in [0, 1) (got {max_drop})")
    base = None
    if baseline is not None:
        try:
            base = json.loads(baseline.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            _fail(f"--baseline {baseline}: not a readable JSON file (write one with `slsim score --json`)")
        try:
            check_scores(base)
        except ValueError as exc:
            _fail(f"--baseline {baseline}: {exc} (write one with `slsim score --json`)")
    scores = {}
    for folder in sets:
        try:
            with _run_failures():  # an unreadable frame file: exit 1, one line
                s = score_set(folder, fn)
        except ValueError as exc:
            _fail(str(exc))
        except DetectorError as exc:
            typer.echo(f"slsim: error: {folder}: {exc}", err=True)
            raise typer.Exit(REGRESSED) from None
        key = s.name if s.name not in scores else f"{s.name} ({folder})"
        scores[key] = s
    result = scores_to_dict(scores, name)
    if plots is not None:
        with _run_failures():
            result["plots"] = [str(p) for p in _sweep_plots(sets, params, plots)]
    problems = regressions(result, base, max_drop) if base is not None else []
    result["regressions"] = problems
    if as_json:
        _print_json(result)
    else:
        typer.echo(f"detector: {name}")
        typer.echo(fig13_table(scores))
        for key, sc in scores.items():
            d = sc.dots.to_dict()
            err = "-" if d["median_error_px"] is None else f"{d['median_error_px']:.2f} / {d['rms_error_px']:.2f} px"
            typer.echo(f"dots, {key}: {d['matched']} of {d['truth']} seen dots matched within {d['radius_px']:g} px, "
                       f"{d['missed']} missed, {d['spurious']} spurious; centroid error median / RMS {err}")
        for p in result.get("plots", []):
            typer.echo(f"plot: {p}")
    for p in problems:
        typer.echo(f"slsim: regression: {p}", err=True)
    if problems:
        raise typer.Exit(REGRESSED)


def _sweep_plots(sets, params, out_dir: Path) -> list[Path]:
    from slsim.scoring.sweeps import plot_sweeps, sweep_set

    return plot_sweeps([sweep_set(folder, params) for folder in sets], out_dir)


def _fig13_pictures(out: Path, scores: dict, chosen: dict, document: dict) -> list[Path]:
    """The agreement plot (when the paper reports a condition) and, per
    condition, its first clear and first obstacle frame with the ROI
    enlarged, the truth and the detections (:mod:`slsim.scoring.figures`)."""
    from slsim.scoring.figures import frames_figure, plot_agreement, set_frame_panel

    made = []
    if any(isinstance(c.get("f1"), dict) for c in document["conditions"].values()):
        made.append(plot_agreement(document, out / "plots" / "agreement.png"))
    panels = []
    for name, score in scores.items():
        for want in (False, True):
            k = next((f.index for f in score.frames if f.truth == want), None)
            if k is not None:
                panels.append(set_frame_panel(out / name, k, chosen[name]))
    if panels:
        made.append(frames_figure(panels, out / "plots" / "frames.png"))
    return made


def _hand_labeller(cfg):
    """The scene's model of the paper's hand labels
    (:class:`~slsim.scoring.labelling.HandLabeller`); None: the geometric label."""
    from slsim.scoring.labelling import HandLabeller

    return HandLabeller.of_scene(cfg)


def _hand_labelled(folder: Path, score, labeller):
    """(labeller, counts rounded to frames, expected counts) of a scored
    set under the scene's hand-label model."""
    from slsim.pipeline.label_fit import set_frames

    try:
        expected, counts = labeller.counts(*set_frames(folder, {f.index: f.predicted for f in score.frames}))
    except ValueError as exc:
        _fail(f"{folder}: hazard.hand_label: {exc}")
    return labeller, counts, expected


def _paper_frames() -> dict[str, int]:
    """Frames per condition of [SEED000] Fig. 13."""
    from slsim.scoring.confusion import PAPER_FIG13

    return {name: c.total for name, c in PAPER_FIG13.items()}


@app.command()
def fig13(
    out: Path = typer.Option(..., "-o", "--out", help="Folder for the sets (one per condition), the scores "
                             "and the plots; run again to finish an interrupted run.", show_default=False),
    frames: Optional[int] = typer.Option(None, "--frames", help="Frames per condition (default: the paper's "
                                         "529, 629 and 1,544).", show_default=False),
    seed: int = typer.Option(0, "--seed", help="Render and noise seed of every set (the worlds and drives come "
                             "from the scenes' world.seed)."),
    world_seed: Optional[int] = WorldSeedOpt,
    conditions: Optional[str] = typer.Option(None, "--conditions", help="Comma-separated scene names (default: the three of Fig. 13).", show_default=False),
    scenes: Path = typer.Option(Path("scenes"), "--scenes", help="Folder holding the scene files."),
    background: str = BackgroundOpt,
    threshold: Optional[float] = typer.Option(None, "--threshold", help="Binary threshold T [DN]; default: "
                                              "each condition's F1-best T of the Fig. 11 sweep, as the paper "
                                              "chose its day and night thresholds.", show_default=False),
    min_pixels: int = MinPixelsOpt, centroid: str = CentroidOpt, shift_rows: Optional[int] = ShiftOpt,
    crop: Optional[str] = CropOpt, as_json: bool = JsonOpt,
) -> None:
    """Reproduce seed 000's experiment: render the Fig. 13 conditions as
    labelled traverses (laser-on and laser-off frames), run slsim's
    detector, print the table beside the paper's with the agreement of
    each figure (Fisher exact test, F1's bootstrap interval), and write
    OUT/scores.json and the sweeps' plots in OUT/plots. Where a scene
    models the paper's hand labels (hazard.hand_label), the agreement is
    computed on them and the exact label's follows."""
    from dataclasses import replace

    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    from slsim.pipeline.dataset import DatasetRequest, check_dataset_dir, run_dataset
    from slsim.products.atomic import OutputError, check_work_dir, committed_files
    from slsim.products.io import to_json
    from slsim.scoring.harness import builtin_detector, score_set, scores_to_dict
    from slsim.scoring.sweeps import plot_sweeps, sweep_set
    from slsim.config.unknowns import fitted_to
    from slsim.pipeline.protocol import protocol_threshold
    from slsim.scoring.agreement import Agreement, agreement_table, fig13_document
    from slsim.scoring.confusion import PAPER_FIG13
    from slsim.scoring.table import fig13_table

    params = _params(background, threshold, min_pixels, centroid, shift_rows)
    try:
        check_work_dir(out)  # before any protocol metering renders
    except OutputError as exc:
        _fail(str(exc))
    names = list(_paper_frames()) if conditions is None else [c.strip() for c in conditions.split(",") if c.strip()]
    if not names:
        _fail("--conditions: name at least one scene")
    if frames is not None and frames < 1:
        _fail(f"--frames: must be >= 1 (got {frames})")
    jobs = []
    for name in names:
        path = scenes / f"{name}.yaml"
        if not path.is_file():
            _fail(f"--conditions {name}: no scene file {path}")
        cfg = _with_world_seed(_load(path), world_seed)
        request = DatasetRequest(frames=frames or _paper_frames().get(name, 200), seed=seed, reference_frames=True,
                                 crop=crop)
        try:
            request.check()
        except ValueError as exc:
            _fail(str(exc))
        _check_crop(path, cfg, request)
        cfg, request = _with_protocol(path, cfg, request)
        try:
            check_dataset_dir(out / name, cfg, request)
        except OutputError as exc:
            _fail(str(exc))
        jobs.append((name, cfg, request))
    console = Console(stderr=True)
    scores, sweeps, chosen = {}, [], {}
    with _run_failures():
        for name, cfg, request in jobs:
            with Progress(TextColumn(name), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                          transient=True, console=console, disable=not console.is_terminal) as bar:
                task = bar.add_task("frames", total=request.frames)
                run_dataset(cfg, out / name, request, progress=lambda d, t: bar.update(task, completed=d))
            sweep = sweep_set(out / name, params)
            if threshold is None and protocol_threshold(cfg) is None and sweep.best_threshold_dn() != params.threshold_dn:
                sweep = sweep_set(out / name, replace(params, threshold_dn=sweep.best_threshold_dn()))
            fixed_t = threshold if threshold is not None else protocol_threshold(cfg)
            mine = replace(params, threshold_dn=fixed_t if fixed_t is not None else sweep.best_threshold_dn())
            chosen[name] = mine.threshold_dn
            sweeps.append(sweep)
            scores[name] = score_set(out / name, builtin_detector(mine))
        plots = plot_sweeps(sweeps, out / "plots")
        how = ", ".join(f"{n} {t:g}" for n, t in chosen.items())
        label = f"slsim ({params.background} image, T [DN]: {how})"
        fitted = {name: fitted_to(cfg, name) for name, cfg, _ in jobs}
        labellers = {name: _hand_labeller(cfg) for name, cfg, _ in jobs}
        exact = {n: Agreement(s.confusion(), PAPER_FIG13[n]) for n, s in scores.items() if n in PAPER_FIG13}
        hand = {n: _hand_labelled(out / n, scores[n], labellers[n]) for n in exact if labellers[n] is not None}
        agreements = {n: Agreement(hand[n][1], PAPER_FIG13[n]) if n in hand else a for n, a in exact.items()}
        result = fig13_document(scores_to_dict(scores, label), agreements, fitted)
        for n, (labeller, counts, expected) in hand.items():
            result["conditions"][n]["hand_label"] = {**labeller.to_dict(), "counts": counts.to_dict(),
                                                     "expected": expected}
            result["conditions"][n]["exact_label"] = exact[n].to_dict()
        result.update({"thresholds_dn": chosen, "sweeps": {s.condition: s.to_dict() for s in sweeps}})
        with committed_files(out / "scores.json") as (tmp,):
            tmp.write_text(to_json(result) + "\n")
        plots += _fig13_pictures(out, scores, chosen, result)
    if as_json:
        _print_json({**result, "plots": [str(p) for p in plots]})
        return
    typer.echo(f"seed 000 Fig. 13: {label}"
               f"{' (F1-best per condition, Fig. 11)' if threshold is None else ''}, beside the paper:")
    typer.echo(fig13_table(scores, paper=True))
    tags = fitted if any(fitted.values()) else {}
    if hand:
        kinds = {lab: [n for n, (other, _, _) in hand.items() if other == lab] for lab, _, _ in hand.values()}
        how = "; ".join(f"{', '.join(ns)}: miss rate per end {lab.miss_rate_per_end:g}, contact "
                        f"{100 * lab.min_contact_m:g} cm" for lab, ns in kinds.items())
        typer.echo(f"with the paper's hand labels modelled (hazard.hand_label; {how}), expected counts:")
    if agreements:
        typer.echo("agreement with the paper (two-sided Fisher exact test; F1: 95 % bootstrap interval):")
        typer.echo(agreement_table(agreements, tags))
    if hand:
        typer.echo("with slsim's exact label (the table above):")
        typer.echo(agreement_table({n: exact[n] for n in hand}, tags))
    for n in names:
        typer.echo(f"frames: {out / n / 'frames'} (labels: {out / n / 'labels.jsonl'})")
    typer.echo(f"scores: {out / 'scores.json'}")
    for p in plots:
        typer.echo(f"plot: {p}")
