"""Laser power x wavelength sweeps of [SEED000] Eq. 1, closed form.

At every grid point -- laser power P [W], wavelength lambda [nm], and
optionally the slant range [m] and the Sun's elevation [deg] -- the
centre dot pixel's laser and Sun photo-electron rates come from Eq. 2-5
(:mod:`slsim.design.sources`), and the contrast is Eq. 1,
C = (L_laser + L_sun) / L_sun.

* **Power costs nothing.** The laser rate is linear in P, so it is
  evaluated once per (lambda, range, elevation) and scaled; the power
  that reaches the scene's threshold T (``hazard.contrast_threshold``)
  is P_T = (T - 1) L_sun / (L_laser / P).
* **The filter tracks the laser** (``filter_mode="track"``, default): the
  scene's band-pass curve is moved by lambda - lambda_0 (lambda_0 the
  scene's laser wavelength), keeping its shape -- a filter bought for
  each wavelength. ``fixed`` keeps the scene's filter, so the laser walks
  out of its pass band. QE, lens, albedo and the solar spectrum are read
  at each wavelength as they are.

Every enabled projector moves to lambda together; the brightest sets the
contrast, as in ``slsim design``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from slsim.config.models import Scene
from slsim.design import sources
from slsim.physics.response import CameraResponse
from slsim.spectral import Curve, resolve_curve
from slsim.spectral.registry import make_sd

FILTER_MODES = ("track", "fixed")
COLUMNS = ("laser_power_w", "wavelength_nm", "range_m", "sun_elevation_deg", "laser_rate_e_per_s",
           "sun_rate_e_per_s", "contrast_ratio", "threshold", "meets_threshold", "power_for_threshold_w")


@dataclass(frozen=True)
class SweepGrid:
    """The axes (each a tuple of values); ``ranges_m`` and
    ``sun_elevations_deg`` None keep the scene's."""

    powers_w: tuple[float, ...]
    wavelengths_nm: tuple[float, ...]
    ranges_m: tuple[float, ...] | None = None
    sun_elevations_deg: tuple[float, ...] | None = None
    filter_mode: str = "track"

    def check(self) -> None:
        """ValueError naming the option for anything impossible."""
        for option, values, low in (("--laser-power-w", self.powers_w, 0.0), ("--wavelength-nm", self.wavelengths_nm, 0.0),
                                    ("--range-m", self.ranges_m, 0.0)):
            if values is not None and not all(math.isfinite(v) and v > low for v in values):
                raise ValueError(f"{option}: every value must be > 0 (got {list(values)})")
        if self.sun_elevations_deg is not None and not all(0 < e <= 90 for e in self.sun_elevations_deg):
            raise ValueError(f"--sun-elevation-deg: every value must be in (0, 90] (got {list(self.sun_elevations_deg)})")
        if self.filter_mode not in FILTER_MODES:
            raise ValueError(f"--filter: must be track or fixed (got {self.filter_mode!r})")


def parse_axis(text: str, option: str) -> tuple[float, ...]:
    """``A:B:N`` -> N values evenly from A to B (``A`` alone: one value)."""
    parts = text.split(":")
    try:
        if len(parts) == 1:
            return (float(parts[0]),)
        if len(parts) == 3:
            a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
            if n < 1:
                raise ValueError
            return tuple(np.linspace(a, b, n).tolist())
    except ValueError:
        pass
    raise ValueError(f"{option}: give A:B:N (N values from A to B) or one number (got {text!r})")


def shifted_curve(curve: Curve, shift_nm: float) -> Curve:
    """``curve`` moved by ``shift_nm`` along the wavelength axis, same shape."""
    extrapolation = curve.metadata.get("extrapolation", "zero")
    sd = make_sd(curve.wavelengths_nm + shift_nm, curve.values, f"{curve.name}+{shift_nm:g}nm",
                 "zero" if extrapolation == "zero" else "constant")
    return Curve(sd.name, sd, {**curve.metadata, "method": f"{curve.name} moved by {shift_nm:g} nm"})


def _variant(scene: Scene, wavelength_nm: float, range_m: float | None, elevation_deg: float | None) -> Scene:
    raw = scene.model_dump(mode="json")
    for p in raw["projectors"]:
        if p["enabled"]:
            p["wavelength_nm"] = float(wavelength_nm)
    if range_m is not None:
        raw["rig"]["slant_range_m"] = float(range_m)
    if elevation_deg is not None and raw["environment"]["sun"] is not None:
        raw["environment"]["sun"]["elevation_deg"] = float(elevation_deg)
    return Scene.model_validate(raw)


def _rates(scene: Scene, filter_curve: Curve) -> tuple[float, float]:
    """(laser rate per watt of the brightest enabled projector, Sun rate) [e-/s]."""
    cam = scene.camera
    response = CameraResponse(resolve_curve(cam.sensor.quantum_efficiency), filter_curve,
                              resolve_curve(cam.lens.transmission))
    best = None
    for proj in scene.projectors:
        if not proj.enabled:
            continue
        g = sources.central_dot_geometry(scene, proj)
        rate = sources.laser_rate_e_per_s(scene, proj, g, sources.laser_spot(scene, proj, g), response)
        if best is None or rate / proj.power_w > best[0]:
            best = (rate / proj.power_w, g)
    if best is None:
        raise ValueError(f"{scene.name}: no enabled projector to sweep")
    return best[0], sources.sun_rate_e_per_s(scene, best[1], response)


def analytic_sweep(scene: Scene, grid: SweepGrid, progress=None) -> list[dict]:
    """One row per grid point (:data:`COLUMNS`), power fastest."""
    grid.check()
    lit = [p for p in scene.projectors if p.enabled]
    if not lit:
        raise ValueError(f"{scene.name}: no enabled projector to sweep")
    lambda0 = lit[0].wavelength_nm
    base_filter = resolve_curve(scene.camera.filter)
    threshold = scene.hazard.contrast_threshold if scene.hazard is not None else float("nan")
    ranges = grid.ranges_m or (scene.rig.slant_range_m,)
    sun = scene.environment.sun
    elevations = grid.sun_elevations_deg or ((sun.elevation_deg,) if sun is not None else (float("nan"),))
    rows, total, done = [], len(ranges) * len(elevations) * len(grid.wavelengths_nm), 0
    for r in ranges:
        for e in elevations:
            for lam in grid.wavelengths_nm:
                variant = _variant(scene, lam, r, None if math.isnan(e) else e)
                filt = base_filter if grid.filter_mode == "fixed" else shifted_curve(base_filter, lam - lambda0)
                per_w, sun_rate = _rates(variant, filt)
                p_t = (threshold - 1) * sun_rate / per_w if per_w > 0 and math.isfinite(threshold) else float("nan")
                for p in grid.powers_w:
                    laser = per_w * p
                    c = (laser + sun_rate) / sun_rate if sun_rate > 0 else float("inf")
                    rows.append({"laser_power_w": p, "wavelength_nm": lam, "range_m": r, "sun_elevation_deg": e,
                                 "laser_rate_e_per_s": laser, "sun_rate_e_per_s": sun_rate, "contrast_ratio": c,
                                 "threshold": threshold, "meets_threshold": bool(c > threshold),
                                 "power_for_threshold_w": p_t})
                done += 1
                if progress:
                    progress(done, total)
    return rows


def plot_sweep(rows: list[dict], path) -> None:
    """Heat map of the contrast over wavelength x power with the threshold
    T contour, one panel per (range, Sun elevation) (at most four), and
    the power that reaches T against wavelength."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    combos = list(dict.fromkeys((r["range_m"], r["sun_elevation_deg"]) for r in rows))[:4]
    powers = sorted({r["laser_power_w"] for r in rows})
    lams = sorted({r["wavelength_nm"] for r in rows})
    fig, axes = plt.subplots(1, len(combos) + 1, figsize=(4.2 * (len(combos) + 1), 3.6), squeeze=False)
    for ax, (rng, elev) in zip(axes[0], combos):
        c = np.full((len(powers), len(lams)), np.nan)
        for r in rows:
            if (r["range_m"], r["sun_elevation_deg"]) == (rng, elev):
                c[powers.index(r["laser_power_w"]), lams.index(r["wavelength_nm"])] = r["contrast_ratio"]
        finite = np.isfinite(c)
        if finite.any():
            mesh = ax.pcolormesh(lams, powers, np.where(finite, c, np.nan), shading="nearest",
                                 norm=LogNorm(vmin=max(np.nanmin(c), 1.0), vmax=max(np.nanmax(c), 1.01)))
            fig.colorbar(mesh, ax=ax, label="contrast (Eq. 1)")
            t = rows[0]["threshold"]
            if math.isfinite(t) and len(powers) > 1 and len(lams) > 1 and np.nanmin(c) < t < np.nanmax(c):
                ax.contour(lams, powers, c, levels=[t], colors="w", linewidths=1.5)
        ax.set_xlabel("wavelength [nm]")
        ax.set_ylabel("laser power [W]")
        ax.set_title(f"range {rng:g} m, Sun {elev:g} deg", fontsize=9)
    ax = axes[0][-1]
    for rng, elev in combos:
        sel = sorted({(r["wavelength_nm"], r["power_for_threshold_w"]) for r in rows
                      if (r["range_m"], r["sun_elevation_deg"]) == (rng, elev)})
        ax.plot([s[0] for s in sel], [s[1] for s in sel], "o-", ms=3, label=f"{rng:g} m, {elev:g} deg")
    ax.set_yscale("log")
    ax.set_xlabel("wavelength [nm]")
    ax.set_ylabel("power for contrast T [W]")
    ax.set_title(f"the design answer: contrast {rows[0]['threshold']:g}", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
