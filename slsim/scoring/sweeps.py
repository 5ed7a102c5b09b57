"""Parameter sweeps of slsim's detector on labelled sets ([SEED000] Fig. 11-12).

* F1 against the binary threshold T, per condition (Fig. 11: day and
  night optima differ);
* F1, precision and recall against the disparity limit, with the analytic
  dd of Eq. 8 marked (Fig. 12: the paper's empirical optimum, 15 px, lies
  near its analytic 15.9 px).

Each frame is decoded once; every threshold is run on it, and the
disparity sweep re-decides the detections of the chosen threshold (the
dots do not depend on the disparity limit).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from slsim.perception import DetectorParams, detect
from slsim.perception.bumper import decide
from slsim.products.dataset import read_finished_set
from slsim.products.io import read_dn_frame
from slsim.scoring.confusion import Confusion, confusion
from slsim.scoring.harness import frame_paths, set_calibration

#: Default grids: thresholds [DN] and disparity limits [px].
THRESHOLDS_DN = tuple(range(10, 250, 10))
DISPARITIES_PX = tuple(np.round(np.arange(1.0, 30.01, 1.0), 1))


@dataclass(frozen=True)
class Sweep:
    condition: str
    thresholds_dn: tuple[float, ...]
    by_threshold: tuple[Confusion, ...]
    disparities_px: tuple[float, ...]
    by_disparity: tuple[Confusion, ...]
    analytic_dd_px: float

    def best_threshold_dn(self) -> float:
        """The threshold of highest F1; of several, the middle one (the
        centre of a plateau, farthest from both failure modes)."""
        f1 = np.nan_to_num([c.f1 for c in self.by_threshold], nan=-1.0)
        best = np.flatnonzero(f1 == f1.max())
        return float(self.thresholds_dn[int(best[len(best) // 2])])

    def to_dict(self) -> dict:
        return {"thresholds_dn": list(self.thresholds_dn), "f1_by_threshold": [c.f1 for c in self.by_threshold],
                "best_threshold_dn": self.best_threshold_dn(), "disparities_px": list(self.disparities_px),
                "f1_by_disparity": [c.f1 for c in self.by_disparity],
                "precision_by_disparity": [c.precision for c in self.by_disparity],
                "recall_by_disparity": [c.recall for c in self.by_disparity], "analytic_dd_px": self.analytic_dd_px}


def sweep_set(folder: Path, params: DetectorParams = DetectorParams(), thresholds_dn=THRESHOLDS_DN,
              disparities_px=DISPARITIES_PX) -> Sweep:
    """Both sweeps on the finished set in ``folder``; the disparity sweep at ``params.threshold_dn``."""
    folder = Path(folder)
    manifest, records = read_finished_set(folder)
    scene, calibration = set_calibration(manifest)
    truth, by_t, dots = [], [[] for _ in thresholds_dn], []
    for record in records:
        frame_path, reference_path = frame_paths(folder, record)
        frame = read_dn_frame(frame_path)
        reference = None if reference_path is None else read_dn_frame(reference_path)
        truth.append(bool(record["hazard"]["hazard"]))
        for k, t in enumerate(thresholds_dn):
            by_t[k].append(detect(frame, calibration, reference, replace(params, threshold_dn=float(t))).hazard)
        dots.append(detect(frame, calibration, reference, params).dots_px)
    by_d = [confusion(truth, [decide(d, calibration, float(limit))[0] for d in dots]) for limit in disparities_px]
    return Sweep(scene.name, tuple(float(t) for t in thresholds_dn), tuple(confusion(truth, p) for p in by_t),
                 tuple(float(d) for d in disparities_px), tuple(by_d), calibration.delta_d_px)


def plot_sweeps(sweeps: list[Sweep], out_dir: Path) -> list[Path]:
    """``f1_vs_threshold.png`` (all conditions) and one
    ``disparity_<condition>.png`` each; returns the paths written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    fig, ax = plt.subplots(figsize=(6, 4))
    for s in sweeps:
        ax.plot(s.thresholds_dn, [c.f1 for c in s.by_threshold], marker="o", ms=3, label=s.condition)
    ax.set(xlabel="binary threshold T [DN]", ylabel="F1", title="F1 vs binary threshold (seed 000 Fig. 11)",
           ylim=(0, 1.02))
    ax.grid(alpha=0.3)
    ax.legend()
    paths.append(out_dir / "f1_vs_threshold.png")
    fig.savefig(paths[-1], dpi=120, bbox_inches="tight")
    plt.close(fig)
    for s in sweeps:
        fig, ax = plt.subplots(figsize=(6, 4))
        for name, values in (("F1", [c.f1 for c in s.by_disparity]), ("precision", [c.precision for c in s.by_disparity]),
                             ("recall", [c.recall for c in s.by_disparity])):
            ax.plot(s.disparities_px, values, label=name)
        ax.axvline(s.analytic_dd_px, color="k", ls="--", lw=1, label=f"analytic dd = {s.analytic_dd_px:.1f} px")
        ax.set(xlabel="disparity limit [px]", ylabel="score", ylim=(0, 1.02),
               title=f"{s.condition}: disparity limit (seed 000 Fig. 12)")
        ax.grid(alpha=0.3)
        ax.legend()
        paths.append(out_dir / f"disparity_{s.condition}.png")
        fig.savefig(paths[-1], dpi=120, bbox_inches="tight")
        plt.close(fig)
    return paths
