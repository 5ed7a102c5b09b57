"""Plots of the PIXL experiments, after [SEED001]'s figures (PNG)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _figure(rows: int, cols: int = 1, size=(7.0, 2.6)):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(rows, cols, figsize=(size[0] * cols, size[1] * rows), squeeze=False)
    return fig, axes[:, 0] if cols == 1 else axes


def _save(fig, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)


def plot_calibration(run, path: Path) -> None:
    """Fig. 17 (each spot's centroid over the stage's travel, with the
    fitted model) and Fig. 18 (centroid and distance residuals)."""
    from slsim.perception.pixl_calibration import model_centroids

    fig, ax = _figure(3)
    travel_mm = run.steps * run.step_m * 1e3
    for k, fit in enumerate(run.lm.fits):
        m = model_centroids(fit.parameters, run.steps, run.step_m, run.calibration.focal_px)
        ax[0].plot(travel_mm, run.measured_px[:, k, 0], ".", ms=2, color="C0")
        ax[0].plot(travel_mm, m[:, 0], "-", lw=0.6, color="k")
        ax[0].plot(travel_mm, run.measured_px[:, k, 1], ".", ms=2, color="C1")
        ax[0].plot(travel_mm, m[:, 1], "-", lw=0.6, color="k")
    ax[0].set_ylabel("centroid [px]")
    ax[0].set_title("Fig. 17: centroids x (blue), y (orange) over the travel; Eq. 15-16 fit (black)")
    r = run.lm.centroid_residual_px
    ax[1].plot(travel_mm, r[..., 0], ".", ms=2, color="C0")
    ax[1].plot(travel_mm, r[..., 1], ".", ms=2, color="C1")
    ax[1].set_ylabel("residual [px]")
    ax[1].set_title(f"Fig. 18: centroid residual {run.lm.centroid_rms_px:.3f} px rms (paper 0.224 px)")
    ax[2].plot(travel_mm, run.lm.distance_residual_m * 1e6, ".", ms=2, color="C2")
    ax[2].set_ylabel("distance residual [um]")
    ax[2].set_xlabel("stage travel [mm]")
    ax[2].set_title(f"distance residual {run.lm.distance_rms_m * 1e6:.2f} um rms (paper 15.85 um)")
    _save(fig, path)


def plot_location_maps(maps, difference_dn: np.ndarray, centroids_px: np.ndarray, path: Path) -> None:
    """Fig. 13: every beam's location map over a frame, with its centroids."""
    fig, ax = _figure(1, size=(7.5, 5.8))
    a = ax[0]
    a.imshow(difference_dn, cmap="gray", vmin=0, vmax=max(float(np.max(difference_dn)), 1.0))
    colours = np.zeros(difference_dn.shape + (4,))
    import matplotlib

    cmap = matplotlib.colormaps["tab20"]
    for k, m in enumerate(maps.maps):
        colours[m] = np.array(cmap(k % 20)) * [1, 1, 1, 0] + [0, 0, 0, 0.25]
    a.imshow(colours)
    ok = np.all(np.isfinite(centroids_px), axis=1)
    a.plot(centroids_px[ok, 0] - 0.5, centroids_px[ok, 1] - 0.5, "r+", ms=8)
    for k in np.flatnonzero(ok):
        a.annotate(str(k), centroids_px[k] + [6, -6], color="yellow", fontsize=7)
    a.set_title(f"location maps ({len(maps.maps)} beams, {len(maps.overlaps)} overlapping pairs) and centroids")
    _save(fig, path)


def plot_centroid_accuracy(acc, path: Path) -> None:
    """Each spot's centroid scatter against its Cramér-Rao bound, and its bias."""
    fig, ax = _figure(2)
    k = np.arange(len(acc.truth_px))
    for axis, name in ((0, "x"), (1, "y")):
        ax[0].plot(k + 0.15 * axis, acc.scatter_px[:, axis], "o", ms=4, label=f"scatter {name}")
        ax[0].plot(k + 0.15 * axis, acc.crlb_px[:, axis], "k_", ms=10)
    ax[0].set_ylabel("1 sigma [px]")
    ax[0].set_title("centroid scatter over noise draws (dots) and the Cramér-Rao bound (bars)")
    ax[0].legend(fontsize=7)
    bias = acc.mean_px - acc.truth_px
    ax[1].bar(k - 0.2, bias[:, 0], 0.4, label="x")
    ax[1].bar(k + 0.2, bias[:, 1], 0.4, label="y")
    ax[1].set_ylabel("bias [px]")
    ax[1].set_xlabel("beam")
    ax[1].set_title(f"mean centroid minus ray-cast spot centre; error {acc.error_rms_px:.3f} px rms (paper 0.29 px)")
    ax[1].legend(fontsize=7)
    _save(fig, path)


def plot_scan(scan, kind: str, summary: dict, path: Path) -> None:
    """Fig. 14 / 15 (centroid x, y and distance of the centre spot over
    the scan) or Fig. 21 (the basalt's height profile)."""
    k = scan.centre
    x = scan.offsets_m * 1e3
    if kind == "basalt":
        fig, ax = _figure(1, size=(7.5, 3.4))
        for name, style in (("geometry", "k-"), ("measured", "o")):
            ax[0].plot(summary[name]["profile_x_mm"], summary[name]["profile_mm"], style, ms=3, lw=0.8, label=name)
        ax[0].set_xlabel("spot position across the sample (camera x) [mm]")
        ax[0].set_ylabel("height over the abraded plane [mm]")
        m = summary["measured"]
        ax[0].set_title(f"Fig. 21: dimple {m['dimple_depth_mm']:.2f} mm, edge {m['edge_step_mm']:.2f} mm "
                        f"(geometry {summary['geometry']['dimple_depth_mm']:.2f}, "
                        f"{summary['geometry']['edge_step_mm']:.2f} mm)")
        ax[0].legend(fontsize=7)
        _save(fig, path)
        return
    fig, ax = _figure(3)
    for axis, name in ((0, "x"), (1, "y")):
        ax[axis].plot(x, scan.centroid_px[:, k, axis], "o", ms=3, label="centroid")
        ax[axis].plot(x, scan.truth_px[:, k, axis], "k-", lw=0.8, label="ray-cast centre")
        ax[axis].set_ylabel(f"{name} [px]")
        ax[axis].legend(fontsize=7)
    ax[2].plot(x, (scan.points_m[:, k, 2] - np.nanmedian(scan.points_m[:3, k, 2])) * 1e3, "o", ms=3)
    ax[2].plot(x, (scan.truth_points_m[:, k, 2] - np.nanmedian(scan.truth_points_m[:3, k, 2])) * 1e3, "k-", lw=0.8)
    ax[2].set_ylabel("distance [mm]")
    ax[2].set_xlabel("target translation [mm]")
    fig_no = "Fig. 14" if kind == "edge" else "Fig. 15"
    ax[0].set_title(f"{fig_no}: {kind} crossing the centre spot")
    _save(fig, path)


def plot_thermal(result: dict, path: Path) -> None:
    """Distance bias and worst error per stand-off against Table 1."""
    fig, ax = _figure(1, size=(7.0, 3.2))
    s = [r["standoff_mm"] for r in result["standoffs"]]
    ax[0].plot(s, [r["distance_bias_mm"] for r in result["standoffs"]], "o-", label="distance bias")
    ax[0].plot(s, [r["distance_error_max_mm"] for r in result["standoffs"]], "s--", label="worst |error|")
    for band in result["distance_requirements"]:
        ax[0].hlines(band["requirement_3sigma_mm"], *band["band_mm"], colors="r", label="Table 1 (3 sigma)")
    ax[0].set_xlabel("stand-off from the X-ray tip [mm]")
    ax[0].set_ylabel("[mm]")
    ax[0].set_title(f"calibrated at {result['temperatures_c'][0]:g} C, used at {result['temperatures_c'][1]:g} C")
    ax[0].legend(fontsize=7)
    _save(fig, path)


def plot_approach(result: dict, path: Path) -> None:
    """Spots ranged and hazards flagged (and truly there) per stand-off."""
    fig, ax = _figure(1, size=(7.0, 3.2))
    rows = result["standoffs"]
    s = [r["standoff_mm"] for r in rows]
    ax[0].plot(s, [r["spots_ranged"] for r in rows], "o-", label="spots ranged")
    ax[0].plot(s, [len(r["hazard_spots"]) for r in rows], "s-", label="hazard spots flagged")
    ax[0].plot(s, [len(r["true_hazard_spots"]) for r in rows], "k--", label="spots on the pebble (truth)")
    ax[0].invert_xaxis()
    ax[0].set_xlabel("stand-off [mm] (approaching)")
    ax[0].legend(fontsize=7)
    ax[0].set_title(f"sparse-grid hazard on approach: spots > {result['hazard_mm']:g} mm above the fitted plane")
    _save(fig, path)


def plot_budget(result: dict, path: Path) -> None:
    """Each term's 3 sigma at each stand-off beside Table 2's allocation."""
    fig, ax = _figure(1, size=(7.0, 3.2))
    terms = list(result["table_2_mm"])
    w = 0.8 / (len(result["standoffs"]) + 1)
    x = np.arange(len(terms) + 1)
    ax[0].bar(x - 0.4 + w / 2, [result["table_2_mm"][t] for t in terms] + [result["table_2_total_mm"]], w,
              color="0.6", label="Table 2")
    for i, row in enumerate(result["standoffs"]):
        vals = [row["terms"][t]["three_sigma_mm"] for t in terms] + [row["total"]["three_sigma_mm"]]
        ax[0].bar(x - 0.4 + w * (i + 1.5), vals, w, label=f"slsim {row['standoff_mm']:g} mm")
    ax[0].set_xticks(x, terms + ["total"])
    ax[0].set_ylabel("3 sigma [mm]")
    ax[0].legend(fontsize=7)
    ax[0].set_title("Table 2 error budget: Monte Carlo per term")
    _save(fig, path)


def plot_speckle_fit(fit, path: Path) -> None:
    """The flat-plane centroid error against the speckle contrast, the
    paper's 0.29 px and the contrast inferred from it, with its interval."""
    fig, ax = _figure(1, size=(6.0, 3.4))
    ax = ax[0]
    ax.plot(fit.contrasts, fit.rms_px, "o-", label="slsim, flat plane")
    ax.axhline(fit.target_px, color="k", lw=0.8, label=f"seed 001: {fit.target_px:g} px")
    if fit.contrast is not None:
        ax.axvline(fit.contrast, color="C3", lw=1.0, label=f"inferred contrast {fit.contrast:.2f}")
        if fit.low is not None:
            ax.axvspan(fit.low, fit.high, color="C3", alpha=0.15, lw=0, label="95 % interval")
    ax.set_xlabel("speckle point contrast")
    ax.set_ylabel("centroid error, 1 sigma [px]")
    ax.legend(fontsize=7)
    _save(fig, path)
