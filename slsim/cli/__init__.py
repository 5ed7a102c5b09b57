"""The ``slsim`` command line: a thin shell over the library.

Each command parses its arguments, loads the scene through
:func:`slsim.config.load_scene` and prints what the library returns. Bad
input (a scene file that does not validate, a missing file) prints one
message naming the file, the field and the problem, and exits with code 2.
"""

from __future__ import annotations

import contextlib
import math
import sys
from pathlib import Path
from typing import Optional

import typer

from slsim import __version__, interrupts

app = typer.Typer(
    name="slsim",
    help="Simulate laser-dot structured-light sensors on planetary surfaces.\n\n"
         "Scenes are YAML files (see scenes/). Start with `slsim design SCENE` for the "
         "closed-form rig design and `slsim budget SCENE` for the radiometric and noise budget.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    # Help texts are plain: "[W]" is a unit, not a Rich style, and "A:B:N" no emoji.
    rich_markup_mode=None,
    context_settings={"help_option_names": ["-h", "--help"]},
)

USAGE_ERROR = 2


def _fail(message: str) -> None:
    typer.echo(f"slsim: error: {message}", err=True)
    raise typer.Exit(USAGE_ERROR)


def _load(scene_path: Path, render: bool = True):
    """Load a scene; errors exit 2, wrong-unit warnings print as
    ``slsim: warning: <file>: <field>: ...``. ``render=False`` for the
    closed-form commands (:func:`slsim.config.load_scene`)."""
    import warnings

    from slsim.config import ConfigError, ConfigWarning, load_scene

    failure = None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ConfigWarning)
        try:
            scene = load_scene(scene_path, render=render)
        except ConfigError as exc:
            failure = str(exc)
    for w in caught:  # before the error: a wrong unit often explains it
        if issubclass(w.category, ConfigWarning):
            typer.echo(f"slsim: warning: {w.message}", err=True)
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    if failure is not None:
        _fail(failure)
    return scene


WorldSeedOpt = typer.Option(None, "--world-seed", help="Replace the scene's world.seed (>= 0): another terrain, "
                            "rock field, obstacle course and hand drive.", show_default=False)


def _with_world_seed(cfg, world_seed: int | None):
    """``cfg`` with its ``world.seed`` replaced (``--world-seed``; None: as it is)."""
    if world_seed is None:
        return cfg
    if world_seed < 0:
        _fail(f"--world-seed: must be >= 0 (got {world_seed})")
    raw = cfg.model_dump()
    raw["world"]["seed"] = world_seed
    return type(cfg).model_validate(raw)


RUN_FAILED = 1


@contextlib.contextmanager
def progress_bar(label: str, unit: str = ""):
    """A progress bar with an ETA on stderr (hidden when it is not a
    terminal); yields ``tick(done, total)``."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    console = Console(stderr=True)
    with Progress(TextColumn(label), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(), transient=True,
                  console=console, disable=not console.is_terminal) as bar:
        task = bar.add_task(unit or label, total=None)
        yield lambda done, total: bar.update(task, completed=done, total=total)


def _os_error_line(exc: OSError) -> str:
    """``slsim: error: FILE: REASON`` for a failed read or write."""
    where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
    return f"slsim: error: {where}{exc.strerror or exc}"


@contextlib.contextmanager
def _run_failures():
    """A run that fails for a reason outside the input (a full disk, a
    renderer that cannot start) ends in one ``slsim: error:`` line and exit
    1, never a traceback; staged outputs are removed by their writers."""
    from slsim.render.variant import RendererUnavailable

    try:
        yield
    except OSError as exc:
        typer.echo(_os_error_line(exc), err=True)
        raise typer.Exit(RUN_FAILED) from None
    except RendererUnavailable as exc:
        typer.echo(f"slsim: error: {exc}", err=True)
        raise typer.Exit(RUN_FAILED) from None


def _print_json(data: dict) -> None:
    from slsim.products.io import to_json

    typer.echo(to_json(data))


CropOpt = typer.Option(None, "--crop", help="Render only the pixels a consumer reads: `detector` (the "
                       "detector's ROI, grown by the PSF, the motion smear and a margin). Frames are the crop; "
                       "labels stay in sensor coordinates.", show_default=False)
SceneArg = typer.Argument(..., metavar="SCENE", help="Scene YAML file, e.g. scenes/bumper_night_1p2m.yaml.",
                          show_default=False)
JsonOpt = typer.Option(False, "--json", help="Print machine-readable JSON instead of a table.")


@app.command()
def design(scene: Path = SceneArg, as_json: bool = JsonOpt) -> None:
    """Closed-form rig design from [SEED000] Eq. 1-10 and [SEED001]'s thermal terms.

    Reports slant range and ground distance, the disparity of the minimum
    obstacle (Eq. 8), range resolution per pixel (Eq. 7), beams required for
    the swath (Eq. 9), dot spacing against that disparity (Eq. 10), the
    stop-distance check (Eq. 6) and the laser-to-Sun contrast (Eq. 1-5).
    """
    from slsim.design import design as run_design
    from slsim.report_tables import design_table

    result = run_design(_load(scene, render=False))
    if as_json:
        _print_json(result.to_dict())
    else:
        design_table(result)


@app.command()
def budget(scene: Path = SceneArg, as_json: bool = JsonOpt,
           plot: Optional[Path] = typer.Option(None, "--plot", help="Also save a PNG of the spectra: light "
                                               "on the target per source, and the camera's response.")) -> None:
    """Radiometric and noise budget of the centre dot pixel ([SEED001] Sec II).

    Photo-electron rates per source (Sun, laser, LED bank, dark current),
    the exposure that fills the well, shot / read / quantisation / dark
    noise at that exposure and the resulting SNR.
    """
    from slsim.design import budget as run_budget
    from slsim.products.atomic import OutputError, check_output_file
    from slsim.report_tables import budget_table

    if plot is not None:
        try:
            check_output_file(plot, (".png",), "--plot")
        except OutputError as exc:
            _fail(str(exc))
    cfg = _load(scene, render=False)
    result = run_budget(cfg)
    if as_json:
        _print_json(result.to_dict())
    else:
        budget_table(result)
    if plot is not None:
        from slsim.design.plots import plot_budget

        with _run_failures():
            plot_budget(cfg, plot)
        if not as_json:
            typer.echo(f"wrote {plot}")


@app.command()
def render(
    scene: Path = SceneArg,
    out: Path = typer.Option(..., "-o", "--out", help="Output directory (created if needed; an earlier "
                             "slsim output there is replaced whole).", show_default=False),
    spp: Optional[int] = typer.Option(None, "--spp", help="Samples per pixel for every pass "
                                      "(default: the scene's render section); a power of 4, as the dot "
                                      "windows and ambient bands use a low-discrepancy sampler (they take "
                                      "at least 4)."),
    seed: Optional[int] = typer.Option(None, "--seed", help="Random seed >= 0 (default: the scene's)."),
    quality: Optional[str] = typer.Option(None, "--quality", help="fast (direct light) or full (interreflections)."),
    expose_now: bool = typer.Option(False, "--expose", help="Also expose laser-on and laser-off frames "
                                    "(OUT/frame.png, OUT/reference.png) with the scene's detector."),
    motion_exposure_s: Optional[float] = typer.Option(None, "--motion-blur-s", help="Integrate the "
                                                      "passes over this exposure (seconds) while the rover drives at "
                                                      "traverse.speed_m_per_s (motion blur)."),
    motion_method: str = typer.Option("subframes", "--motion-method", help="subframes (exact: sub-frame "
                                      "renders) or image (image-space smear, faster)."),
) -> None:
    """Render every light pass of a scene with Mitsuba 3 (spectral).

    Writes OUT/passes.exr (one float32 channel per pass -- sun, sky,
    laser_<projector>, leds -- in photo-electrons per second per pixel),
    OUT/preview.png (tone-mapped; laser light in red) and OUT/scene.json
    (resolved scene, package versions, variant, ray-cast dot positions),
    all committed together.
    """
    from slsim.pipeline.render_job import RenderRequest, render_to_directory
    from slsim.products.atomic import OutputError, check_output_dir

    request = RenderRequest(spp=spp, seed=seed, quality=quality, motion_exposure_s=motion_exposure_s,
                            motion_method=motion_method, expose=expose_now)
    try:
        request.check()
        check_output_dir(out)
    except (ValueError, OutputError) as exc:
        _fail(str(exc))
    cfg = _load(scene)
    if motion_exposure_s and cfg.traverse.speed_m_per_s == 0:
        typer.echo(f"slsim: warning: --motion-blur-s: {scene}: traverse.speed_m_per_s is 0, so nothing moves "
                   f"during the exposure (no blur)", err=True)
    from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    with _run_failures(), Progress(SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(),
                                   transient=True) as bar:
        task = bar.add_task("render", total=None)
        record = render_to_directory(cfg, out, request,
                                     progress=lambda name: bar.update(task, description=f"render: {name}"))
    typer.echo(f"wrote {out / 'passes.exr'} ({', '.join(record['passes'])}), {out / 'preview.png'}, "
               f"{out / 'scene.json'} [{record['variant']}]")
    if "frames" in record:
        typer.echo(f"wrote {out / 'frame.png'}, {out / 'reference.png'} "
                   f"(exposure {record['frames']['exposure_s'] * 1e3:.4g} ms)")


@app.command()
def expose(
    passes: Path = typer.Argument(..., metavar="PASSES", help="passes.exr written by `slsim render`.",
                                  show_default=False),
    scene: Path = typer.Option(..., "--scene", help="The scene the passes were rendered from.", show_default=False),
    out: Path = typer.Option(..., "-o", "--out", help="DN frame to write (.png or .tif; 16-bit when the ADC "
                             "has more than 8 bits).", show_default=False),
    exposure_s: Optional[float] = typer.Option(None, "--exposure-s", help="Fixed shutter in seconds (default: the "
                                               "scene's detector.exposure_s, else auto-exposure)."),
    auto: bool = typer.Option(False, "--auto-exposure", help="Expose the laser frame to "
                              "detector.auto_exposure.target_dn (seed 000: dots at 230 of 255)."),
    laser_scale: float = typer.Option(1.0, "--laser-scale", help="Scale every enabled laser's power (>= 0)."),
    sun_off: bool = typer.Option(False, "--sun-off", help="Switch the Sun and sky off."),
    reference: bool = typer.Option(False, "--reference", help="Write the laser-off reference frame instead "
                                   "(same exposure, its own noise draw)."),
    seed: int = typer.Option(0, "--seed", help="Noise seed (>= 0)."),
    electrons: Optional[Path] = typer.Option(None, "--electrons", help="Also write the frame's charge "
                                             "image (.exr, electrons)."),
) -> None:
    """Expose a frame from rendered passes through the camera's detector chain.

    Exposure, PRNU, photon shot noise, dark current (DSNU, hot pixels),
    full well and blooming, read noise, gain and offset, ADC -- each stage
    switchable in the scene's camera.detector.stages.
    """
    from slsim.products.atomic import OutputError, check_output_file, committed_files
    from slsim.products.io import FRAME_FORMATS, ProductError, read_passes_exr, write_dn_frame, write_electrons_exr

    if exposure_s is not None and auto:
        _fail("--exposure-s and --auto-exposure: give one or the other")
    if exposure_s is not None and not (math.isfinite(exposure_s) and exposure_s >= 0):
        _fail(f"--exposure-s: must be a finite number of seconds >= 0 (got {exposure_s:g})")
    if not (math.isfinite(laser_scale) and laser_scale >= 0):
        _fail(f"--laser-scale: must be a finite number >= 0 (got {laser_scale:g})")
    if seed < 0:
        _fail(f"--seed: must be >= 0 (got {seed})")
    try:
        targets = [check_output_file(out, tuple(FRAME_FORMATS), "-o")]
        if electrons is not None:
            targets.append(check_output_file(electrons, (".exr",), "--electrons"))
    except OutputError as exc:
        _fail(str(exc))
    if len(targets) == 2 and targets[0].resolve() == targets[1].resolve():
        _fail("-o and --electrons: name two different files")
    cfg = _load(scene)
    from slsim.camera.frames import PassError, expose_frames

    try:
        images = read_passes_exr(passes)
        pair = expose_frames(cfg, images, seed=seed, exposure_s=exposure_s, auto_exposure=auto or None,
                             laser_scale=laser_scale, sun=not sun_off)
    except (ProductError, PassError) as exc:
        _fail(f"{passes}: {exc}" if isinstance(exc, PassError) else str(exc))
    frame = pair.laser_off if reference else pair.laser_on
    with _run_failures(), committed_files(*targets) as temps:
        write_dn_frame(temps[0], frame.dn, cfg.camera.sensor.adc_bits, FRAME_FORMATS[out.suffix.lower()])
        if electrons is not None:
            write_electrons_exr(temps[1], frame.electrons)
    typer.echo(f"wrote {out} ({'reference' if reference else 'laser-on'} frame, exposure "
               f"{pair.exposure_s * 1e3:.4g} ms, max {int(frame.dn.max())} DN)")


@app.command()
def dataset(
    scene: Path = typer.Argument(..., metavar="SCENE|export", help="Scene YAML file; or `export` to convert "
                                 "the finished set FOLDER (see --coco).", show_default=False),
    folder: Optional[Path] = typer.Argument(None, metavar="[FOLDER]", help="With `export`: the set's folder.",
                                            show_default=False),
    out: Optional[Path] = typer.Option(None, "-o", "--out", help="Output folder (new or empty, or a set to "
                                       "finish).", show_default=False),
    coco: Optional[Path] = typer.Option(None, "--coco", help="With `export`: write COCO keypoint annotations "
                                        "(.json) here, the hazard label as the category.", show_default=False),
    frames: Optional[int] = typer.Option(None, "--frames", help="Number of frames along the traverse.",
                                         show_default=False),
    seed: int = typer.Option(0, "--seed", help="The set's render and noise seed (>= 0): frame i depends only "
                             "on it, the scene and i. The world and the drive come from the scene's world.seed, "
                             "so sets that differ only in --seed share their terrain, rocks and poses."),
    world_seed: Optional[int] = WorldSeedOpt,
    reference_frames: bool = typer.Option(False, "--reference-frames", help="Also write the laser-off frames."),
    exr: bool = typer.Option(False, "--exr", help="Also write each frame's passes (EXR, e-/s)."),
    truth_images: bool = typer.Option(False, "--truth-images", help="Also write per-pixel truth (EXR: depth_m, "
                                      "object_id; ids named in each record's truth_objects)."),
    motion_blur_s: Optional[float] = typer.Option(None, "--motion-blur-s", help="Integrate each frame over "
                                                  "this many seconds of driving (motion blur)."),
    motion_method: str = typer.Option("subframes", "--motion-method", help="subframes (exact: sub-frame "
                                      "renders) or image (image-space smear, faster)."),
    workers: Optional[int] = typer.Option(None, "--workers", help="Local Dask worker processes, cores / N "
                                          "Mitsuba threads each. Default 1: in this process, without Dask "
                                          "(the faster on a machine with few cores)."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="Address of a running Dask "
                                            "distributed scheduler to send the frames to (tcp://HOST:PORT)."),
    crop: Optional[str] = CropOpt,
) -> None:
    """Render a labelled traverse: frames, dot truth and hazard labels.

    The rover drives the scene's traverse; each frame's laser-on DN frame
    goes to OUT/frames/, its label record to OUT/labels/ and, once all are
    done, OUT/labels.jsonl, OUT/dataset.json and OUT/README.md (which
    describes every field). Run the same command again after an
    interruption: finished frames are kept, the rest are made, and the
    files equal those of an uninterrupted run.

    `slsim dataset export FOLDER --coco FILE.json` writes a finished set's
    labels as COCO keypoint annotations.
    """
    from slsim.pipeline.dataset import DEFAULT_WORKERS, DatasetRequest, check_dataset_dir, run_dataset
    from slsim.products.atomic import OutputError, check_work_dir

    if str(scene) == "export":
        _export_coco(folder, coco)
        return
    if folder is not None or coco is not None:
        _fail("FOLDER and --coco go with `slsim dataset export FOLDER --coco FILE.json`")
    if out is None or frames is None:
        _fail("slsim dataset SCENE needs -o OUT and --frames N")
    request = DatasetRequest(frames=frames, seed=seed, reference_frames=reference_frames, exr=exr,
                             truth_images=truth_images, motion_blur_s=motion_blur_s, motion_method=motion_method,
                             crop=crop)
    if workers is not None and workers < 1:
        _fail(f"--workers: must be >= 1 (got {workers})")
    if scheduler is not None and workers is not None:
        _fail("--workers and --scheduler: give one or the other")
    workers = DEFAULT_WORKERS if workers is None else workers
    cfg = _with_world_seed(_load(scene), world_seed)
    if motion_blur_s and cfg.traverse.speed_m_per_s == 0:
        typer.echo(f"slsim: warning: --motion-blur-s: {scene}: traverse.speed_m_per_s is 0, so nothing moves "
                   "and the frames are still", err=True)
    try:
        request.check()
    except ValueError as exc:
        _fail(str(exc))
    _check_crop(scene, cfg, request)
    try:
        check_work_dir(out)  # the location first: the protocol's metering renders
    except OutputError as exc:
        _fail(str(exc))
    cfg, request = _with_protocol(scene, cfg, request)
    try:
        check_dataset_dir(out, cfg, request)
    except (ValueError, OutputError) as exc:
        _fail(str(exc))
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    with _run_failures(), Progress(TextColumn("dataset"), BarColumn(), MofNCompleteColumn(),
                                   TimeRemainingColumn(), transient=True) as bar:
        task = bar.add_task("frames", total=frames)
        manifest = run_dataset(cfg, out, request, progress=lambda done, total: bar.update(task, completed=done),
                               workers=workers, scheduler=scheduler)
    c = manifest["counts"]
    typer.echo(f"wrote {out}: {frames} frames ({c['hazard']} hazard, {c['clear']} clear, "
               f"{c['transition']} at an obstacle's edge) [{manifest['variant']}]")


@app.command()
def reexpose(
    source: Path = typer.Argument(..., metavar="SRC", help="A finished set made with --exr.", show_default=False),
    out: Path = typer.Option(..., "-o", "--out", help="Output folder (new or empty, or this re-exposure to "
                             "finish).", show_default=False),
    laser_power_w: Optional[float] = typer.Option(None, "--laser-power-w", help="Every enabled projector's "
                                                  "power [W] (default: the set's).", show_default=False),
    exposure_s: Optional[float] = typer.Option(None, "--exposure-s", help="A fixed shutter for every frame [s] "
                                               "(default: the set's camera, auto-exposure included).",
                                               show_default=False),
    seed: Optional[int] = typer.Option(None, "--seed", help="Seed of the new noise (default: the set's).",
                                       show_default=False),
    exr: bool = typer.Option(True, "--exr/--no-exr", help="Keep each frame's passes in OUT (rescaled to the new "
                             "power), so OUT can be re-exposed in turn."),
) -> None:
    """Re-expose a finished set from its stored passes, without rendering:
    a new laser power, shutter or noise seed costs the camera chain alone.

    OUT is a finished set like `slsim dataset`'s (frames, labels,
    dataset.json, README). At the set's own settings it is the set, byte
    for byte. Run the same command again after an interruption to finish it.
    """
    from slsim.pipeline.reexpose import ReexposeRequest, Reexposure, read_source, run_reexpose
    from slsim.products.atomic import OutputError

    request = ReexposeRequest(laser_power_w, exposure_s, seed, exr)
    try:
        request.check()
    except ValueError as exc:
        _fail(str(exc))
    try:
        src = read_source(source)
        job = Reexposure(src, request)
    except ValueError as exc:
        _fail(str(exc))
    except (KeyError, TypeError):
        _fail(f"{source}: dataset.json does not describe an slsim set this version can read")
    try:
        from slsim.pipeline.sets import check_dataset_dir

        if Path(out).resolve() == Path(source).resolve():
            raise OutputError(f"-o {out}: is the source set; choose a new folder")
        check_dataset_dir(out, job.scene, job.dataset_request, job.identity)
    except OutputError as exc:
        _fail(str(exc))
    with _run_failures(), progress_bar("reexpose", unit="frames") as tick:
        try:
            manifest = run_reexpose(source, out, request, progress=tick, processes=True)
        except ValueError as exc:  # a source frame's passes that cannot be read
            _fail(str(exc))
    c = manifest["counts"]
    typer.echo(f"wrote {out}: {manifest['frames']} frames re-exposed from {source} ({c['hazard']} hazard, "
               f"{c['clear']} clear)")


def _check_crop(path: Path, cfg, request) -> None:
    """Refuse a ``--crop`` the scene at ``path`` has no region for, naming
    both; warn that an auto-exposing scene meters the crop."""
    from slsim.pipeline.sets import request_crop

    try:
        crop = request_crop(cfg, request)
    except ValueError as exc:
        _fail(f"{path}: {exc}")
    _warn_crop_metering(path, cfg, crop)


def _with_protocol(path: Path, cfg, request):
    """The scene and request a set is made with under the scene's protocol
    (:mod:`slsim.pipeline.protocol`: its fixed shutter, metered on clear
    frames, and its motion blur), saying what it set."""
    from slsim.pipeline.protocol import apply_protocol, meter

    with _run_failures():
        try:
            fixed, request = apply_protocol(cfg, request)
        except ValueError as exc:
            _fail(f"{path}: protocol: {exc}")
    if fixed is not cfg:
        metering = meter(cfg, request.crop)
        m, error = metering.to_record(), metering.level_relative_error()
        blur = f", motion blur over it" if request.motion_blur_s else ""
        typer.echo(f"slsim: protocol: {path}: shutter {fixed.camera.detector.exposure_s * 1e3:.4g} ms (the median "
                   f"peak of {m['dots']} dots on clear ground at {cfg.protocol.target_dn:g} DN"
                   f"{'' if cfg.protocol.shutter_scale == 1 else f', x{cfg.protocol.shutter_scale:g}'}; "
                   f"+-{100 * error:.1f} % from which dots were metered){blur}", err=True)
    return fixed, request


def _warn_crop_metering(path: Path, cfg, crop) -> None:
    if cfg.protocol is not None and cfg.protocol.shutter == "dots_at_target":
        return  # one fixed shutter, metered on whole dots
    if crop is not None and cfg.camera.detector.exposure_s is None:
        typer.echo(f"slsim: warning: --crop: {path}: camera.detector.exposure_s is null, so auto-exposure meters "
                   "the crop, not the whole frame (a cropped frame can be brighter than the whole one); set a "
                   "fixed shutter for the whole frame's pixels", err=True)


def _export_coco(folder: Path | None, coco: Path | None) -> None:
    from slsim.products.atomic import OutputError, check_output_file, committed_files
    from slsim.products.dataset import MANIFEST, coco_annotations
    from slsim.products.io import to_json

    if folder is None or coco is None:
        _fail("slsim dataset export FOLDER --coco FILE.json: give the set's folder and the output file")
    if not (folder / MANIFEST).is_file():
        _fail(f"{folder}: not an slsim set (no {MANIFEST})")
    try:
        check_output_file(coco, (".json",), "--coco")
        data = coco_annotations(folder)
    except (OutputError, ValueError) as exc:
        _fail(str(exc))
    with _run_failures(), committed_files(coco) as (tmp,):
        tmp.write_text(to_json(data) + "\n")
    typer.echo(f"wrote {coco}: {len(data['images'])} images, {len(data['annotations'])} keypoint annotations")


@app.command()
def spectra(name: Optional[str] = typer.Argument(None, help="Curve to describe; omit to list all.")) -> None:
    """List the spectral curves scenes may name, or describe one."""
    from slsim.spectral import SpectrumError, available_curves, load_curve

    if name is None:
        for n in available_curves():
            typer.echo(n)
        return
    try:
        curve = load_curve(name)
    except SpectrumError as exc:
        _fail(str(exc))
    for key, value in curve.metadata.items():
        typer.echo(f"{key}: {value}")
    wl = curve.wavelengths_nm
    typer.echo(f"range: {wl[0]:g}-{wl[-1]:g} nm, {len(wl)} samples")


def _version(value: bool) -> None:
    if value:
        from slsim.render.variant import git_revision

        rev = git_revision()
        typer.echo(f"slsim {__version__}" + (f" (git {rev})" if rev else ""))
        raise typer.Exit()


@app.callback()
def _root(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="Print the version and exit.")) -> None:
    pass


def _terminate(signum, frame):  # pragma: no cover - exercised by a subprocess test
    interrupts.request()  # waits for native code under way (slsim.interrupts)


def _caused_by_interrupt(exc: BaseException) -> bool:
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def _click_exception_type():
    """The ClickException class behind typer's errors (typer >= 0.22
    vendors click as ``typer._click``; older versions use click itself)."""
    try:
        from typer._click.exceptions import ClickException
    except ImportError:  # pragma: no cover - older typer
        from click.exceptions import ClickException
    return ClickException


def main() -> None:
    """Entry point. Usage errors print in slsim's one format
    (``slsim: error: ...``) and exit 2; SIGTERM is handled as SIGINT
    (staged outputs are removed, committed ones kept), both exit 130."""
    import signal

    signal.signal(signal.SIGTERM, _terminate)
    signal.signal(signal.SIGINT, _terminate)
    try:
        code = app(standalone_mode=False)
    except _click_exception_type() as exc:
        message, ctx = exc.format_message().strip(), getattr(exc, "ctx", None)
        if message:  # (empty when the help was shown for a bare command)
            where = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
            typer.echo(f"slsim: error: {message}{where}", err=True)
        sys.exit(exc.exit_code)
    except (KeyboardInterrupt, typer.Abort):  # pragma: no cover
        code = 130
    except OSError as exc:
        # A disk that fills or fails where no command caught it: still one
        # line and exit 1 (every writer stages its files, so nothing is
        # half-written).
        typer.echo(_os_error_line(exc), err=True)
        sys.exit(RUN_FAILED)
    except RuntimeError as exc:
        # Dr.Jit wraps an interrupt raised inside a render in a RuntimeError.
        if not _caused_by_interrupt(exc):
            raise
        code = 130
    if code != 130 and interrupts.pending():  # a request no section or commit raised
        code = 130
    if code == 130:
        typer.echo("slsim: interrupted; nothing was half-written", err=True)
    sys.exit(code if isinstance(code, int) else 0)


# The detector and scoring commands (they use the helpers above).
from slsim.cli import score as _score_commands  # noqa: E402,F401
from slsim.cli import pixl as _pixl_commands  # noqa: E402,F401
from slsim.cli import sweep as _sweep_commands  # noqa: E402,F401
from slsim.cli import field as _field_commands  # noqa: E402,F401
