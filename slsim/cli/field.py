"""``slsim unknowns``: the inputs of a scene that no seed paper gives, with
their priors, sources and status (README, "Field validation")."""

from __future__ import annotations

from pathlib import Path
from typing import List

import typer

from slsim.cli import JsonOpt, _load, _print_json, app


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
