"""Pictures a reader can see the dots in, and the Fig. 13 agreement as a plot.

A bumper frame is 1292 x 964 px and its dots are 1-3 px: at any page width
they vanish. :func:`frame_panel` draws the whole frame with the detector's
ROI outlined, and under it the ROI enlarged to the panel's width, with the
ray-cast truth of every beam (``seen`` a red circle, ``hidden`` an orange
cross, ``off_image`` counted in the title, as the beam lands outside the
frame) and the detector's dots (cyan +) on top.

:func:`plot_agreement` puts slsim's obstacle accuracy, false-alarm rate and
F1 per condition, with their 95 % intervals (Clopper-Pearson for the rates,
the bootstrap's for F1), beside the paper's (Clopper-Pearson on its counts).

Both take plain arrays and the scores document, never a renderer or a
world: they draw real frames as well as rendered ones.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

#: Marker style per truth class (seed 000 Sec IV's dots as slsim labels them).
TRUTH_STYLE = {"seen": dict(marker="o", mfc="none", mec="#ff3b30", ms=9, mew=1.4, ls="none"),
               "hidden": dict(marker="x", color="#ff9500", ms=8, mew=1.6, ls="none")}
DETECTION_STYLE = dict(color="#32d7ff", ms=15, mew=1.4, ls="none")

#: A detection's "+" has its arms stop short of the centre (at this fraction
#: of their length), so the 1-3 px dot it marks stays visible under it.
DETECTION_GAP = 0.4

#: How the legend names each truth state.
TRUTH_LABELS = {"seen": "truth: seen", "hidden": "truth: hidden", "off_image": "truth: off the image"}


def _open_cross():
    """The detection marker: a "+" open at its centre (a matplotlib Path)."""
    from matplotlib.path import Path as MarkerPath

    g = DETECTION_GAP
    arms = [(0, g), (0, 1), (0, -g), (0, -1), (g, 0), (1, 0), (-g, 0), (-1, 0)]
    return MarkerPath(arms, [MarkerPath.MOVETO, MarkerPath.LINETO] * 4)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def frame_panel(fig, cell, frame_dn: np.ndarray, truth_uv: np.ndarray, visibility, detected_uv: np.ndarray,
                roi: tuple[int, int, int, int], title: str, vmax: float = 255.0, margin_px: int = 6):
    """Draw one frame in ``cell`` of ``fig`` (a GridSpec cell): the frame
    above, the ROI (x0, y0, x1, y1, inclusive, frame pixels) enlarged below
    (module doc). Positions are frame pixels with centres at +0.5.
    Returns the two axes (frame, enlarged ROI)."""
    from matplotlib.gridspec import GridSpecFromSubplotSpec
    from matplotlib.patches import Rectangle

    frame = np.asarray(frame_dn, float)
    uv = np.asarray(truth_uv, float).reshape(-1, 2)
    vis = np.asarray(visibility, dtype=object).reshape(-1)
    det = np.asarray(detected_uv, float).reshape(-1, 2)
    h, w = frame.shape
    x0, y0, x1, y1 = roi
    x0, y0 = max(x0 - margin_px, 0), max(y0 - margin_px, 0)
    x1, y1 = min(x1 + margin_px, w - 1), min(y1 + margin_px, h - 1)
    ratio = (y1 - y0 + 1) / (x1 - x0 + 1)
    inner = GridSpecFromSubplotSpec(2, 1, subplot_spec=cell, height_ratios=[h / w, max(ratio, 0.12)], hspace=0.08)
    top, zoom = fig.add_subplot(inner[0]), fig.add_subplot(inner[1])
    off = int(np.sum(vis == "off_image"))
    top.imshow(frame, cmap="gray", vmin=0, vmax=vmax, interpolation="nearest")
    top.add_patch(Rectangle((x0 - 0.5, y0 - 0.5), x1 - x0 + 1, y1 - y0 + 1, fill=False, ec="#32d7ff", lw=1.2))
    top.set_title(title + (f"  ({off} beam{'s' if off != 1 else ''} off the image)" if off else ""), fontsize=9)
    top.axis("off")
    zoom.imshow(frame[y0:y1 + 1, x0:x1 + 1], cmap="gray", vmin=0, vmax=vmax, interpolation="nearest",
                extent=(x0 - 0.5, x1 + 0.5, y1 + 0.5, y0 - 0.5))
    for state, style in TRUTH_STYLE.items():
        sel = vis == state
        if np.any(sel):
            zoom.plot(uv[sel, 0] - 0.5, uv[sel, 1] - 0.5, label=TRUTH_LABELS[state], **style)
    detection = {**DETECTION_STYLE, "marker": _open_cross()}
    if len(det):
        zoom.plot(det[:, 0] - 0.5, det[:, 1] - 0.5, label="detected", **detection)
    zoom.set_xlim(x0 - 0.5, x1 + 0.5)
    zoom.set_ylim(y1 + 0.5, y0 - 0.5)
    zoom.set_xticks([])
    zoom.set_yticks([])
    for side in zoom.spines.values():
        side.set_color("#32d7ff")
    # Every class is listed with its count, the empty ones too: "hidden (0)" says none was.
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], label=f"{TRUTH_LABELS[state]} ({int(np.sum(vis == state))})", **style)
               for state, style in TRUTH_STYLE.items()]
    handles += [Line2D([], [], ls="none", label=f"{TRUTH_LABELS['off_image']} ({off})"),
                Line2D([], [], label=f"detected ({len(det)})", **detection)]
    zoom.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.04), ncol=2, fontsize=7,
                frameon=False, handlelength=1.2)
    return top, zoom


def frames_figure(panels: list[dict], path: Path, columns: int = 2, width_in: float = 12.0) -> Path:
    """Several :func:`frame_panel` s side by side in one PNG (each dict
    holds the panel's keyword arguments), written in one commit."""
    from slsim.products.atomic import committed_files

    plt = _pyplot()
    rows = -(-len(panels) // columns)
    h, w = np.asarray(panels[0]["frame_dn"]).shape
    x0, y0, x1, y1 = panels[0]["roi"]
    aspect = h / w + max((y1 - y0 + 13) / (x1 - x0 + 13), 0.12) + 0.18  # frame, zoom, titles, legend
    fig = plt.figure(figsize=(width_in, rows * width_in / columns * aspect))
    grid = fig.add_gridspec(rows, columns, wspace=0.05, hspace=0.18)
    for k, panel in enumerate(panels):
        frame_panel(fig, grid[k // columns, k % columns], **panel)
    with committed_files(Path(path)) as (tmp,):
        fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return Path(path)


def proportion_interval(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Clopper-Pearson interval of k successes in n trials."""
    from scipy.stats import beta

    a = 1 - level
    lo = 0.0 if k == 0 else float(beta.ppf(a / 2, k, n - k + 1))
    hi = 1.0 if k == n else float(beta.ppf(1 - a / 2, k + 1, n - k))
    return lo, hi


FIGURES = (("obstacle_accuracy", "obstacle accuracy"), ("false_alarm_rate", "false-alarm rate"), ("f1", "F1"))


def agreement_rows(document: dict) -> list[dict]:
    """Per condition the paper reports and figure: slsim's and the paper's
    value and interval, from ``slsim fig13``'s scores document."""
    rows = []
    for name, c in document["conditions"].items():
        for key, label in FIGURES:
            entry = c.get(key)
            if not isinstance(entry, dict) or "paper" not in entry:
                continue
            s, p = entry["slsim"], entry["paper"]
            if key == "f1":
                mine, mine_ci = s["value"], tuple(s["interval"])
                theirs, theirs_ci = p["value"], None
            else:
                mine, mine_ci = s["rate"], proportion_interval(s["count"], s["of"])
                theirs, theirs_ci = p["rate"], proportion_interval(p["count"], p["of"])
            exact = (c.get("exact_label") or {}).get(key)
            exact_value = None if exact is None else \
                exact["slsim"]["value"] if key == "f1" else exact["slsim"]["rate"]
            rows.append({"condition": name, "figure": key, "label": label, "slsim": mine, "slsim_interval": mine_ci,
                         "paper": theirs, "paper_interval": theirs_ci, "agrees": bool(entry["agrees"]),
                         "fitted": bool(c.get("fitted", False)), "exact_label": exact_value})
    return rows


def plot_agreement(document: dict, path: Path) -> Path:
    """slsim's Fig. 13 figures with intervals beside the paper's (module doc)."""
    from slsim.products.atomic import committed_files

    plt = _pyplot()
    rows = agreement_rows(document)
    names = list(dict.fromkeys(r["condition"] for r in rows))
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8))
    ours = "slsim, hand labels modelled" if any(r["exact_label"] is not None for r in rows) else "slsim"
    for ax, (key, label) in zip(axes, FIGURES):
        for i, name in enumerate(names):
            r = next((r for r in rows if r["condition"] == name and r["figure"] == key), None)
            if r is None:
                continue
            for dx, value, ci, colour, who in ((-0.12, r["slsim"], r["slsim_interval"], "#0a84ff", "slsim"),
                                               (0.12, r["paper"], r["paper_interval"], "#444444", "seed 000")):
                err = None if ci is None else [[value - ci[0]], [ci[1] - value]]
                ax.errorbar(i + dx, value, yerr=err, fmt="o" if who == "slsim" else "s", color=colour, capsize=3,
                            label=(ours if who == "slsim" else who) if i == 0 else None)
            if r["exact_label"] is not None:  # the agreement is on the modelled hand labels: the exact label beside
                ax.plot(i - 0.3, r["exact_label"], "o", mfc="none", color="#0a84ff",
                        label="slsim, exact label" if i == 0 else None)
            if not r["agrees"]:
                ax.annotate("differs", (i, max(r["slsim"], r["paper"])), textcoords="offset points",
                            xytext=(0, 10), ha="center", fontsize=7, color="#d70015")
        ax.set_xticks(range(len(names)))
        ax.set_xticklabels([n.replace("bumper_", "") + ("\n(fitted)" if any(
            r["fitted"] for r in rows if r["condition"] == n) else "\n(blind)") for n in names], fontsize=8)
        ax.set_title(label, fontsize=10)
        ax.set_xlim(-0.5, len(names) - 0.5)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=8, loc="lower left")
    fig.suptitle("seed 000 Fig. 13: slsim (95 % intervals) beside the paper", fontsize=10)
    fig.tight_layout()
    with committed_files(Path(path)) as (tmp,):
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return Path(path)


def set_frame_panel(folder: Path, index: int, threshold_dn: float, title: str | None = None) -> dict:
    """:func:`frame_panel`'s arguments for frame ``index`` of a finished
    set: its laser-on DN frame, every beam's truth from its record (moved
    into a cropped set's frame coordinates), and slsim's detector at
    ``threshold_dn`` (the set's own background rule: ``single``)."""
    from dataclasses import replace

    from slsim.perception import DetectorParams
    from slsim.perception.bumper import detect
    from slsim.products.dataset import read_finished_set
    from slsim.products.io import read_dn_frame
    from slsim.scoring.harness import set_calibration, set_crop

    folder = Path(folder)
    manifest, records = read_finished_set(folder)
    scene, calibration = set_calibration(manifest)
    ox, oy = set_crop(manifest, scene).origin_px
    record = records[index]
    frame = read_dn_frame(folder / record["files"]["frame"]["path"])
    uv, vis = [], []
    for truth in record["dots"].values():
        for beam in truth["beams"]:
            u, v = beam["pixel_uv"] if beam.get("pixel_uv") is not None else (None, None)
            uv.append((np.nan if u is None else u - ox, np.nan if v is None else v - oy))
            vis.append(beam["visibility"])
    found = detect(frame, calibration, params=replace(DetectorParams(), threshold_dn=threshold_dn))
    label = "obstacle" if record["hazard"]["hazard"] else "clear"
    verdict = "obstacle" if found.hazard else "clear"
    if title is None:
        title = f"{scene.name}, frame {index}: {label}; detector at T {threshold_dn:g} DN: {verdict}"
    return {"frame_dn": frame, "truth_uv": np.array(uv, float), "visibility": vis,
            "detected_uv": np.asarray(found.dots_px, float), "roi": calibration.roi(),
            "title": title, "vmax": float(2 ** scene.camera.sensor.adc_bits - 1)}


def render_frame_panel(folder: Path, threshold_dn: float = 50.0, title: str | None = None) -> dict:
    """:func:`frame_panel`'s arguments for a ``slsim render --expose``
    folder: ``frame.png``, the dots' truth from ``scene.json`` and slsim's
    detector at ``threshold_dn``."""
    import json
    from dataclasses import replace

    from slsim.config.models import Scene
    from slsim.perception import DetectorParams, calibration_from_scene
    from slsim.perception.bumper import detect
    from slsim.products.io import read_dn_frame

    folder = Path(folder)
    record = json.loads((folder / "scene.json").read_text(encoding="utf-8"))
    scene = Scene.model_validate(record["scene"])
    frame = read_dn_frame(folder / "frame.png")
    uv, vis = [], []
    for truth in record["dots"].values():
        for p, state in zip(truth["pixel_uv"], truth["visibility"]):
            uv.append((np.nan, np.nan) if p is None or None in p else tuple(p))
            vis.append(state)
    calibration = calibration_from_scene(scene)
    found = detect(frame, calibration, params=replace(DetectorParams(), threshold_dn=threshold_dn))
    return {"frame_dn": frame, "truth_uv": np.array(uv, float), "visibility": vis,
            "detected_uv": np.asarray(found.dots_px, float), "roi": calibration.roi(),
            "title": title or f"{scene.name}: detector at T {threshold_dn:g} DN",
            "vmax": float(2 ** scene.camera.sensor.adc_bits - 1)}
