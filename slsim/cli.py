"""The ``slsim`` command line: a thin shell over the library.

Each command parses its arguments, loads the scene through
:func:`slsim.config.load_scene` and prints what the library returns. Bad
input (a scene file that does not validate, a missing file) prints one
message naming the file, the field and the problem, and exits with code 2.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Optional

import typer

from slsim import __version__

app = typer.Typer(
    name="slsim",
    help="Simulate laser-dot structured-light sensors on planetary surfaces.\n\n"
         "Scenes are YAML files (see scenes/). Start with `slsim design SCENE` for the "
         "closed-form rig design and `slsim budget SCENE` for the radiometric and noise budget.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)

USAGE_ERROR = 2


def _fail(message: str) -> None:
    typer.echo(f"slsim: error: {message}", err=True)
    raise typer.Exit(USAGE_ERROR)


def _load(scene_path: Path):
    from slsim.config import ConfigError, load_scene

    try:
        return load_scene(scene_path)
    except ConfigError as exc:
        _fail(str(exc))


def _jsonable(obj):
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if hasattr(obj, "tolist"):
        return _jsonable(obj.tolist())
    return obj


def _print_json(data: dict) -> None:
    typer.echo(json.dumps(_jsonable(data), indent=2, allow_nan=False))


SceneArg = typer.Argument(..., metavar="SCENE", help="Scene YAML file, e.g. scenes/bumper_night_1p2m.yaml.",
                          show_default=False)
JsonOpt = typer.Option(False, "--json", help="Print machine-readable JSON instead of a table.")


@app.command()
def design(scene: Path = SceneArg, as_json: bool = JsonOpt) -> None:
    """Closed-form rig design from seed 000 Eq. 1-10 and seed 001's thermal terms.

    Reports slant range and ground distance, the disparity of the minimum
    obstacle (Eq. 8), range resolution per pixel (Eq. 7), beams required for
    the swath (Eq. 9), dot spacing against that disparity (Eq. 10), the
    stop-distance check (Eq. 6) and the laser-to-Sun contrast (Eq. 1-5).
    """
    from slsim.design import design as run_design
    from slsim.report_tables import design_table

    result = run_design(_load(scene))
    if as_json:
        _print_json(result.to_dict())
    else:
        design_table(result)


@app.command()
def budget(scene: Path = SceneArg, as_json: bool = JsonOpt) -> None:
    """Radiometric and noise budget of the centre dot pixel (seed 001 Sec II).

    Photo-electron rates per source (Sun, laser, LED bank, dark current),
    the exposure that fills the well, shot / read / quantisation / dark
    noise at that exposure and the resulting SNR.
    """
    from slsim.design import budget as run_budget
    from slsim.report_tables import budget_table

    result = run_budget(_load(scene))
    if as_json:
        _print_json(result.to_dict())
    else:
        budget_table(result)


@app.command()
def render(
    scene: Path = SceneArg,
    out: Path = typer.Option(..., "-o", "--out", help="Output directory (created if needed).", show_default=False),
    spp: Optional[int] = typer.Option(None, "--spp", min=1, help="Samples per pixel for every pass "
                                      "(default: the scene's render section; laser passes need a power of 4)."),
    seed: Optional[int] = typer.Option(None, "--seed", min=0, help="Random seed (default: the scene's)."),
    quality: Optional[str] = typer.Option(None, "--quality", help="fast (direct light) or full (interreflections)."),
) -> None:
    """Render every light pass of a scene with Mitsuba 3 (spectral).

    Writes OUT/passes.exr (one float32 channel per pass -- sun, sky,
    laser_<projector>, leds -- in photo-electrons per second per pixel),
    OUT/preview.png (tone-mapped; laser light in red) and OUT/scene.json
    (resolved scene, package versions, variant, ray-cast dot positions).
    """
    if quality not in (None, "fast", "full"):
        _fail(f"--quality: must be 'fast' or 'full' (got {quality!r})")
    if spp is not None and not _is_power_of_4(spp):
        _fail(f"--spp: laser passes use a low-discrepancy sampler whose sample count must be a power of 4 "
              f"(got {spp})")
    cfg = _load(scene)
    from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    from slsim.render.job import render_to_directory

    with Progress(SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(),
                  transient=True) as bar:
        task = bar.add_task("render", total=None)
        record = render_to_directory(cfg, out, spp=spp, seed=seed, quality=quality,
                                     progress=lambda name: bar.update(task, description=f"render: {name}"))
    typer.echo(f"wrote {out / 'passes.exr'} ({', '.join(record['passes'])}), {out / 'preview.png'}, "
               f"{out / 'scene.json'} [{record['variant']}]")


def _is_power_of_4(n: int) -> bool:
    return n > 0 and n & (n - 1) == 0 and (n.bit_length() - 1) % 2 == 0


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
        typer.echo(f"slsim {__version__}")
        raise typer.Exit()


@app.callback()
def _root(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="Print the version and exit.")) -> None:
    pass


def main() -> None:
    try:
        app()
    except KeyboardInterrupt:  # pragma: no cover
        sys.exit(130)


if __name__ == "__main__":  # pragma: no cover
    main()
