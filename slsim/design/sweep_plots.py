"""Plots of laser power x wavelength sweeps (:mod:`slsim.design.sweep`,
:mod:`slsim.pipeline.rendered_sweep`): heat maps over wavelength x power
with the contrast threshold T's contour, and the design answer against
wavelength."""

from __future__ import annotations

import math

import numpy as np


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _grid(rows: list[dict], key: str, select) -> tuple[list, list, np.ndarray]:
    """(wavelengths, powers, values[power, wavelength]) of column ``key``
    over the rows ``select`` keeps."""
    powers = sorted({r["laser_power_w"] for r in rows})
    lams = sorted({r["wavelength_nm"] for r in rows})
    out = np.full((len(powers), len(lams)), np.nan)
    for r in rows:
        if select(r) and r.get(key) is not None:
            out[powers.index(r["laser_power_w"]), lams.index(r["wavelength_nm"])] = r[key]
    return lams, powers, out


def plot_sweep(rows: list[dict], path) -> None:
    """Heat map of the contrast over wavelength x power with the threshold
    T contour, one panel per (range, Sun elevation) (at most four), and
    the power that reaches T against wavelength."""
    from matplotlib.colors import LogNorm

    plt = _pyplot()

    combos = list(dict.fromkeys((r["range_m"], r["sun_elevation_deg"], r["sun"]) for r in rows))[:4]
    powers = sorted({r["laser_power_w"] for r in rows})
    lams = sorted({r["wavelength_nm"] for r in rows})
    fig, axes = plt.subplots(1, len(combos) + 1, figsize=(4.2 * (len(combos) + 1), 3.6), squeeze=False)
    for ax, (rng, elev, sun) in zip(axes[0], combos):
        c = np.full((len(powers), len(lams)), np.nan)
        for r in rows:
            if (r["range_m"], r["sun_elevation_deg"], r["sun"]) == (rng, elev, sun):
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
        ax.set_title(f"{sun} Sun {elev:g} deg, range {rng:g} m", fontsize=9)
    ax = axes[0][-1]
    for rng, elev, sun in combos:
        sel = sorted({(r["wavelength_nm"], r["power_for_threshold_w"]) for r in rows
                      if (r["range_m"], r["sun_elevation_deg"], r["sun"]) == (rng, elev, sun)})
        ax.plot([s[0] for s in sel], [s[1] for s in sel], "o-", ms=3, label=f"{sun} {elev:g} deg, {rng:g} m")
    ax.set_yscale("log")
    ax.set_xlabel("wavelength [nm]")
    ax.set_ylabel("power for contrast T [W]")
    ax.set_title(f"the design answer: contrast {rows[0]['threshold']:g}", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)



def _case(r: dict) -> tuple[str, float | None]:
    """A row's (Sun model, elevation); None for a night scene's NaN."""
    e = r["sun_elevation_deg"]
    return r["sun"], (None if e is None or e != e else e)


def _label(case) -> str:
    sun, elev = case
    return f"{sun} Sun" if elev is None else f"{sun} Sun {elev:g} deg"


def plot_rendered(rows: list[dict], answers: list[dict], path, threshold: float) -> None:
    """Rendered sweep: per Sun model and elevation (a row of panels each,
    at most four), heat maps of the measured contrast (median over the
    dots; infinite for dots in shadow, drawn at the top of the scale), the
    detection rate and the false alarms per frame, each with the contour
    of the analytic contrast T (dashed) and, on the contrast map, the
    measured one (solid); then the power for the target detection rate
    against wavelength with its interval, beside the analytic power for
    contrast T."""
    from matplotlib.colors import LogNorm

    plt = _pyplot()
    combos = list(dict.fromkeys(_case(r) for r in rows))[:4]
    fig, axes = plt.subplots(len(combos) + 1, 3, figsize=(13, 3.3 * (len(combos) + 1)), squeeze=False)
    for k, case in enumerate(combos):
        def mine(r, case=case):
            return _case(r) == case
        lams, powers, analytic = _grid(rows, "contrast_ratio", mine)
        panels = (("measured_contrast_median", "measured contrast (median)", None),
                  ("detection_rate", "detection rate", (0.0, 1.0)),
                  ("false_alarms_per_frame", "false alarms per frame", None))
        for ax, (key, label, limits) in zip(axes[k], panels):
            _, _, z = _grid(rows, key, mine)
            if key == "measured_contrast_median":
                finite = z[np.isfinite(z)]
                top = float(finite.max()) * 2 if finite.size else 10.0
                z = np.where(np.isinf(z), top, z)
                norm = LogNorm(vmin=max(np.nanmin(z), 1.0), vmax=max(np.nanmax(z), 1.01))
                mesh = ax.pcolormesh(lams, powers, z, shading="nearest", norm=norm)
                if len(lams) > 1 and len(powers) > 1 and np.nanmin(z) < threshold < np.nanmax(z):
                    ax.contour(lams, powers, z, levels=[threshold], colors="w", linewidths=1.5)
            else:
                lo, hi = limits or (0.0, max(float(np.nanmax(z)) if np.isfinite(z).any() else 1.0, 1e-9))
                mesh = ax.pcolormesh(lams, powers, z, shading="nearest", vmin=lo, vmax=hi)
            fig.colorbar(mesh, ax=ax, label=label)
            if (len(lams) > 1 and len(powers) > 1 and np.isfinite(analytic).all()
                    and analytic.min() < threshold < analytic.max()):
                ax.contour(lams, powers, analytic, levels=[threshold], colors="w", linestyles="--", linewidths=1)
            ax.set_yscale("log")
            ax.set_xlabel("wavelength [nm]")
            ax.set_ylabel("laser power [W]")
            ax.set_title(f"{_label(case)}: {label}", fontsize=9)
    ax = axes[-1][0]
    for case in combos:
        sel = sorted((a["wavelength_nm"], a["power_w"], a["power_low_w"], a["power_high_w"]) for a in answers
                     if _case(a) == case)
        lam = np.array([s[0] for s in sel])
        p, lo, hi = (np.array([s[j] if s[j] is not None else np.nan for s in sel], float) for j in (1, 2, 3))
        yerr = np.vstack([np.nan_to_num(p - lo), np.nan_to_num(hi - p)])
        line = ax.errorbar(lam, p, yerr=yerr, fmt="o-", ms=3, capsize=2, label=f"{_label(case)}: rendered")
        _, _, analytic = _grid(rows, "power_for_threshold_w", lambda r, case=case: _case(r) == case)
        ax.plot(lam, analytic[0], "--", color=line[0].get_color(), lw=1,
                label=f"{_label(case)}: analytic, contrast {threshold:g}")
    ax.set_yscale("log")
    ax.set_xlabel("wavelength [nm]")
    ax.set_ylabel("laser power [W]")
    target = answers[0]["target_rate"] if answers else float("nan")
    ax.set_title(f"power for detection rate {target:g} ({answers[0]['confidence']:.0%} interval)"
                 if answers else "power for the target rate", fontsize=9)
    ax.legend(fontsize=7)
    _rate_lines(axes[-1][1], axes[-1][2], rows, combos[0], threshold)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _rate_lines(rate_ax, contrast_ax, rows: list[dict], case, threshold: float) -> None:
    """Detection rate (with its interval) and measured contrast against
    power, a line per wavelength (at most six), for the first Sun."""
    mine = [r for r in rows if _case(r) == case]
    lams = sorted({r["wavelength_nm"] for r in mine})
    for lam in lams[::max(1, math.ceil(len(lams) / 6))]:
        sel = sorted((r for r in mine if r["wavelength_nm"] == lam), key=lambda r: r["laser_power_w"])
        p = np.array([r["laser_power_w"] for r in sel])
        rate = np.array([r["detection_rate"] for r in sel], float)
        lo = np.array([r["detection_rate_low"] for r in sel], float)
        hi = np.array([r["detection_rate_high"] for r in sel], float)
        line = rate_ax.plot(p, rate, "o-", ms=3, label=f"{lam:g} nm")[0]
        rate_ax.fill_between(p, lo, hi, color=line.get_color(), alpha=0.15)
        c = np.array([r["measured_contrast_median"] for r in sel], float)
        contrast_ax.plot(p, np.where(np.isfinite(c), c, np.nan), "o-", ms=3, color=line.get_color(), label=f"{lam:g} nm")
    for ax, label in ((rate_ax, "detection rate"), (contrast_ax, "measured contrast (median)")):
        ax.set_xscale("log")
        ax.set_xlabel("laser power [W]")
        ax.set_ylabel(label)
        ax.set_title(f"{_label(case)}: {label}", fontsize=9)
        ax.legend(fontsize=7)
    contrast_ax.set_yscale("log")
    if math.isfinite(threshold):
        contrast_ax.axhline(threshold, color="k", ls=":", lw=1)

