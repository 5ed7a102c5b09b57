"""[SEED001]'s experiments on rendered PIXL frames (Sec IV-VII).

* :func:`centroid_accuracy` -- a flat uniform plane at the nominal
  stand-off, many noise draws of one render: each spot's centroid error
  against the ray-cast truth and its scatter against the Cramér-Rao
  bound (paper: 0.29 px, 1 sigma).
* :func:`lateral_scan` -- the target moved across the instrument: the
  black/white edge (Fig. 14), the 0.93 mm step (Fig. 15) and the abraded
  basalt's profile (Fig. 21), summarised by :func:`edge_summary`,
  :func:`step_summary` and :func:`basalt_summary`.
* :func:`thermal_test` -- calibrated at 20 C, measured with the structure
  shrunk to its length at the operating temperature (Sec I, Fig. 3),
  against Table 1's requirements per stand-off band.
* :func:`approach_test` -- the sparse grid approaching a sample with a
  pebble on it: spots nearer than the plane fit predicts are hazards.

Every experiment renders on a bench (:mod:`slsim.pipeline.pixl`) and
ranges with a calibration: the one given (a ``slsim pixl calibrate``
file), else the design geometry's (the exact rendered rig), so the
figures isolate the image chain.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from slsim.config.models import Scene
from slsim.design.thermal import length_at_temperature_m
from slsim.perception.crlb import position_crlb_px
from slsim.perception.pixl_identify import location_maps
from slsim.perception.pixl_instrument import (
    DISTANCE_REQUIREMENTS_M,
    LATERAL_REQUIREMENTS_M,
    TIP_OFFSET_M,
    PixlCalibration,
    fit_plane,
)
from slsim.perception.pixl_ranging import measure
from slsim.perception.pixl_spots import moment_centroid
from slsim.pipeline.pixl import PixlBench, PixlFrame, bench_scene, check_calibration, design_calibration
from slsim.pipeline.pixl_calibrate import WORKING_RANGES_M

#: The target kinds of ``slsim pixl measure`` and the bench target each renders.
TARGETS = {"plane": {"kind": "plane", "size_m": 0.2},
           # The boundary 10 deg off the image's columns: it crosses the scan,
           # not along the CCD's axes (Fig. 14's bias is in both coordinates).
           "edge": {"kind": "edge", "size_m": 0.2, "edge_angle_deg": 80.0},
           "step": {"kind": "step", "size_m": 0.2}, "basalt": {"kind": "abraded_basalt"}}
#: Default lateral scans [m] of the target under the centre beam (its
#: spot's position u on the target): across the edge and the step at 0,
#: and along the basalt's diameter from outside the abraded disc (edge at
#: u = -12.5 mm, 7.5 mm of rock first) through its dimple (u = +6 mm).
#: Targets whose relief splits a spot render in wider windows, at
#: samples per pixel that keep the cost of a frame (the pieces of a spot
#: split by the 0.93 mm step lie 45 px apart; 96 px windows at 64 spp).
WIDE_WINDOWS = {"step": (96, 64), "basalt": (96, 64)}
SCANS_M = {"edge": (-0.003, 0.003, 0.0002), "step": (-0.003, 0.003, 0.0002), "basalt": (-0.020, 0.010, 0.0005)}


def _seeds(seed: int, tag: int, n: int) -> np.ndarray:
    return np.random.SeedSequence([seed, tag]).generate_state(n, np.uint32).astype(np.int64)


class Ranging:
    """A bench and the calibration and location maps that range its frames."""

    def __init__(self, scene: Scene, target: dict, calibration: PixlCalibration | None = None,
                 laser_spp: int | None = None, speckle: bool | float = False, baseline_m: float | None = None,
                 method: str = "moments", window_px: int | None = None, speckle_seed: int = 0):
        """``speckle``: True for fully developed speckle, a number for that
        point contrast (``camera.speckle.contrast``), False for the scene's own."""
        s = bench_scene(scene, target=target, laser_spp=laser_spp, baseline_m=baseline_m, window_px=window_px)
        if speckle is not False:
            raw = s.model_dump(mode="json")
            raw["camera"]["speckle"] = {"contrast": 1.0 if speckle is True else float(speckle), "seed": speckle_seed}
            s = Scene.model_validate(raw)
        self.bench = PixlBench(s)
        self.camera = self.bench.camera
        self.method = method
        if calibration is None:
            lo, hi = WORKING_RANGES_M.get(self.bench.projector.name, WORKING_RANGES_M["dense"])
            calibration = design_calibration(scene, self.camera, (lo + TIP_OFFSET_M, hi + TIP_OFFSET_M),
                                             _probe_radius_px(self.bench))
        else:
            check_calibration(calibration, self.bench.scene, self.camera)
        self.calibration = calibration
        self.maps = location_maps(calibration, self.camera)

    def measure(self, frame: PixlFrame):
        gain = self.bench.detector.gain_dn_per_e if self.method == "gaussian" else None
        return measure(frame.difference_dn, self.camera, self.calibration, self.maps, self.method, gain)

    def truth_points(self, frame: PixlFrame) -> np.ndarray:
        """Ray-cast hit of every beam in the camera frame of its pose [m] (NaN if not seen)."""
        p = frame.pose.to_camera(frame.truth.hit_m)
        p[~frame.truth.visible] = np.nan
        return p


def _probe_radius_px(bench: PixlBench) -> float:
    from slsim.perception.pixl_spots import detect_spots
    from slsim.pipeline.pixl_calibrate import spot_radius_px

    frame = bench.frame(bench.pose(), seed=1)
    return spot_radius_px(frame.difference_dn, detect_spots(frame.difference_dn, bench.camera))


# --------------------------------------------------------------------------- centroid accuracy
def spot_crlb_px(frame: PixlFrame, beam: int, read_noise_e: float, gain_dn_per_e: float,
                 offset_dn: float = 0.0) -> np.ndarray:
    """The Cramér-Rao bound (sigma_x, sigma_y) [px] of beam ``beam``'s spot:
    its own noise-free laser electrons (the rendered dot tile x exposure:
    PSF and pixels included, no neighbour's light) shifted sub-pixel, on
    the frame's background, with read noise and the ADC's whole codes
    (:func:`slsim.perception.crlb.quantised_information`). The laser-off
    frame holds no information on the spot's position, so the pair's
    bound is the laser-on frame's; subtracting it can only add noise."""
    tiles = [(x0, y0, tile) for k, x0, y0, tile in frame.dot_e or [] if k == beam]
    if not tiles:
        return np.full(2, np.nan)
    x0, y0, win = tiles[0]
    h, w = frame.background_e.shape
    ys, xs = slice(max(y0, 0), min(y0 + win.shape[0], h)), slice(max(x0, 0), min(x0 + win.shape[1], w))
    win = win[ys.start - y0:ys.stop - y0, xs.start - x0:xs.stop - x0]
    c0 = moment_centroid(win, np.ones(win.shape, bool))

    def mean_image(x, y):
        return ndimage.shift(win, (y - c0[1], x - c0[0]), order=3, mode="constant")

    return position_crlb_px(mean_image, tuple(c0), frame.background_e[ys, xs], read_noise_e, step_px=0.01,
                            gain_dn_per_e=gain_dn_per_e, offset_dn=offset_dn)


@dataclass
class CentroidAccuracy:
    """Per beam: the ray-cast truth [px], the centroid's mean and scatter
    over noise draws [px], its Cramér-Rao bound [px]; the rms error of
    every centroid against the truth [px] (the paper's figure)."""

    truth_px: np.ndarray
    mean_px: np.ndarray
    scatter_px: np.ndarray
    crlb_px: np.ndarray
    error_rms_px: float
    frames: int
    spot_signal_e: np.ndarray
    #: Every centroid's error against the truth, (frames, beams, 2) [px] (NaN: not ranged).
    errors_px: np.ndarray | None = None

    def report(self) -> dict:
        ratio = self.scatter_px / self.crlb_px
        bias = self.mean_px - self.truth_px
        return {"frames": self.frames, "beams": int(len(self.truth_px)),
                "centroid_error_px_1sigma": self.error_rms_px, "paper_px_1sigma": 0.2901,
                "bias_rms_px": float(np.sqrt(np.nanmean(np.sum(bias**2, axis=1)))),
                "scatter_px_median": np.nanmedian(self.scatter_px, axis=0).tolist(),
                "crlb_px_median": np.nanmedian(self.crlb_px, axis=0).tolist(),
                "scatter_over_crlb_median": float(np.nanmedian(ratio)),
                "scatter_over_crlb_max": float(np.nanmax(ratio)),
                "spot_signal_e_median": float(np.nanmedian(self.spot_signal_e))}


def centroid_accuracy(ranging: Ranging, frames: int = 20, seed: int = 0, progress=None) -> CentroidAccuracy:
    """One render of the plane at the nominal stand-off, ``frames`` noise
    draws (module doc)."""
    bench = ranging.bench
    passes = bench.render(bench.pose(), seed=seed)
    n = len(ranging.calibration.beams)
    cents = np.full((frames, n, 2), np.nan)
    first = None
    for i, s in enumerate(_seeds(seed, 1, frames)):
        frame = bench.expose(passes, seed=int(s), exposure_s=None if first is None else first.exposure_s)
        first = first or frame
        m = ranging.measure(frame)
        cents[i, m.trusted] = m.centroid_px[m.trusted]
        if progress:
            progress(i + 1, frames)
    truth = first.truth.pixel_uv.copy()
    truth[~first.truth.visible] = np.nan
    det = bench.detector
    crlb = np.full((n, 2), np.nan)
    signal = np.full(n, np.nan)
    for k in range(n):
        if np.isfinite(truth[k]).all():
            crlb[k] = spot_crlb_px(first, k, det.read_noise_e, det.gain_dn_per_e, det.black_offset_dn)
            signal[k] = sum(float(tile.sum()) for j, _, _, tile in first.dot_e if j == k)
    err = cents - truth[None]
    rms = float(np.sqrt(np.nanmean(np.sum(err**2, axis=2))))
    return CentroidAccuracy(truth, np.nanmean(cents, axis=0), np.nanstd(cents, axis=0, ddof=1), crlb, rms, frames,
                            signal, err)


# --------------------------------------------------------------------------- lateral scans
@dataclass
class Scan:
    """A lateral scan: the offsets [m] (the centre beam's spot position u
    on the target), and per offset and beam the centroid and its ray-cast
    truth [px], the measured and true points in the home camera frame [m]."""

    offsets_m: np.ndarray
    centroid_px: np.ndarray
    truth_px: np.ndarray
    points_m: np.ndarray
    truth_points_m: np.ndarray
    flags: list[str]

    @property
    def centre(self) -> int:
        return self.centroid_px.shape[1] // 2


def lateral_scan(ranging: Ranging, offsets_m: np.ndarray, seed: int = 0, progress=None) -> Scan:
    """Render and range the bench with the instrument moved across by each
    of ``offsets_m`` (along camera x = target u), one noise draw each."""
    bench = ranging.bench
    n, p = len(ranging.calibration.beams), len(offsets_m)
    cents, truth = np.full((p, n, 2), np.nan), np.full((p, n, 2), np.nan)
    pts, tpts = np.full((p, n, 3), np.nan), np.full((p, n, 3), np.nan)
    flags = []
    for i, (off, s) in enumerate(zip(offsets_m, _seeds(seed, 2, p))):
        frame = bench.frame(bench.pose(0.0, (float(off), 0.0)), seed=int(s))
        m = ranging.measure(frame)
        shift = np.array([off, 0.0, 0.0])
        cents[i, m.trusted] = m.centroid_px[m.trusted]
        pts[i] = m.points_m + shift
        tp = ranging.truth_points(frame)
        tpts[i] = tp + shift
        tu = frame.truth.pixel_uv.copy()
        tu[~frame.truth.visible] = np.nan
        truth[i] = tu
        if m.flags():
            flags.append(f"offset {off * 1e3:+.2f} mm: " + "; ".join(m.flags()))
        if progress:
            progress(i + 1, p)
    return Scan(np.asarray(offsets_m, float), cents, truth, pts, tpts, flags)


def edge_summary(scan: Scan) -> dict:
    """Fig. 14: the centre spot's centroid bias [px] against the ray-cast
    truth as the black/white boundary crosses it, and the distance change
    it causes [mm] (the truth is a flat plane)."""
    k = scan.centre
    bias = scan.centroid_px[:, k] - scan.truth_px[:, k]
    z = scan.points_m[:, k, 2]
    return {"centroid_bias_px_max": float(np.nanmax(np.hypot(*bias.T))),
            "centroid_bias_x_px_max": float(np.nanmax(np.abs(bias[:, 0]))),
            "centroid_bias_y_px_max": float(np.nanmax(np.abs(bias[:, 1]))),
            "distance_change_mm": float((np.nanmax(z) - np.nanmin(z)) * 1e3),
            "paper": {"centroid_bias_px": 4.0, "distance_change_mm": 0.72}}


def step_summary(scan: Scan) -> dict:
    """Fig. 15: the centre spot's distance across the 0.93 mm step: the
    change between the ends, the true change, the transition's 10-90 %
    width [mm of travel] and its largest departure from a straight line
    between those points, as a fraction of the step."""
    k = scan.centre
    z = scan.points_m[:, k, 2]
    zt = scan.truth_points_m[:, k, 2]
    x = scan.offsets_m
    ok = np.isfinite(z)
    if ok.sum() < 6:
        nan = float("nan")
        return {"distance_change_mm": nan, "true_change_mm": nan, "transition_width_mm": nan,
                "transition_nonlinearity": nan, "note": f"the centre spot was ranged at {int(ok.sum())} positions",
                "paper": {"step_mm": 0.93, "transition": "linear"}}
    x, z, zt = x[ok], z[ok], zt[ok]
    lo, hi = np.median(z[:3]), np.median(z[-3:])
    frac = (z - lo) / (hi - lo)
    i10 = int(np.argmax(frac >= 0.1))
    i90 = int(np.argmax(frac >= 0.9))
    seg = slice(i10, i90 + 1)
    line = np.interp(x[seg], [x[i10], x[i90]], [frac[i10], frac[i90]])
    return {"distance_change_mm": float(abs(hi - lo) * 1e3),
            "true_change_mm": float(abs(np.median(zt[-3:]) - np.median(zt[:3])) * 1e3),
            "transition_width_mm": float((x[i90] - x[i10]) * 1e3),
            "transition_nonlinearity": float(np.max(np.abs(frac[seg] - line))) if i90 > i10 else float("nan"),
            "paper": {"step_mm": 0.93, "transition": "linear"}}


def _robust_plane(points: np.ndarray, keep_m: float = 0.3e-3, rounds: int = 8):
    """A plane through most points: refitted without the points more than
    ``keep_m`` or 3 robust sigmas (1.4826 x the median absolute distance)
    from it, started from the points nearest the median depth (the
    boresight is near the surface's normal)."""
    p = points[np.all(np.isfinite(points), axis=1)]
    dz = np.abs(p[:, 2] - np.median(p[:, 2]))
    keep = dz <= max(keep_m, 1.4826 * float(np.median(dz)))
    plane = fit_plane(p[keep] if keep.sum() >= 3 else p)
    for _ in range(rounds):
        d = np.abs(plane.signed_distance_m(p))
        new = d <= max(keep_m, 3 * 1.4826 * float(np.median(d)))
        if new.sum() < 3 or np.array_equal(new, keep):
            break
        keep = new
        plane = fit_plane(p[keep])
    return plane


def profile(points: np.ndarray, plane_points: np.ndarray) -> tuple[np.ndarray, object]:
    """Heights of ``points`` above the robust plane of ``plane_points``
    (positive towards the camera) [m]."""
    plane = _robust_plane(plane_points.reshape(-1, 3))
    return plane.signed_distance_m(points.reshape(-1, 3)).reshape(points.shape[:-1]), plane


def _outside_run(h: np.ndarray, on_plane_m: float = 0.3e-3, run: int = 3) -> np.ndarray:
    """The scan's first positions, before the profile settles on the
    abraded plane (``run`` ranged positions in a row within
    ``on_plane_m`` of it): the rock outside the disc."""
    on = np.abs(h) < on_plane_m
    finite = np.flatnonzero(np.isfinite(h))
    for i in range(len(finite) - run + 1):
        if on[finite[i:i + run]].all():
            return np.arange(len(h)) < finite[i]
    return np.zeros(len(h), bool)


def basalt_summary(scan: Scan) -> dict:
    """Fig. 21: the centre spot's height profile over the plane fitted to
    the abraded area (every spot of every frame, robustly), the dimple's
    depth (the deepest point on the disc) and the abrasion edge's step
    (the median height of the rock the scan starts on, outside the disc),
    measured and from the ray-cast geometry, computed the same way at the
    positions where the spot was ranged."""
    out = {}
    ranged = np.isfinite(scan.points_m[:, scan.centre, 2])
    if ranged.sum() < 3:
        raise ValueError(f"the centre spot was ranged at {int(ranged.sum())} of {len(ranged)} positions: "
                         f"no profile")
    for name, pts in (("measured", scan.points_m), ("geometry", scan.truth_points_m)):
        h, plane = profile(pts[:, scan.centre], pts)
        h = np.where(ranged, h, np.nan)
        outside = _outside_run(h)
        disc = np.where(outside, np.nan, h)
        out[name] = {"dimple_depth_mm": float(-np.nanmin(disc)) * 1e3,
                     "edge_step_mm": float(np.nanmedian(h[outside])) * 1e3 if np.isfinite(h[outside]).any()
                     else float("nan"),
                     "plane_rms_um": plane.rms_m * 1e6, "profile_mm": (h * 1e3).tolist(),
                     # where each profile point lies across the sample (home camera x) [mm]
                     "profile_x_mm": (pts[:, scan.centre, 0] * 1e3).tolist(),
                     "outside_positions": int(np.isfinite(h[outside]).sum())}
    m, g = out["measured"], out["geometry"]
    out["dimple_error_mm"] = m["dimple_depth_mm"] - g["dimple_depth_mm"]
    out["edge_error_mm"] = m["edge_step_mm"] - g["edge_step_mm"]
    out["paper"] = {"dimple_depth_mm": 2.4, "edge_step_mm": 2.0}
    return out


# --------------------------------------------------------------------------- thermal
def thermal_test(scene: Scene, calibration: PixlCalibration | None = None, standoffs_m=None, frames: int = 5,
                 laser_spp: int | None = None, seed: int = 0, progress=None) -> dict:
    """Calibrated at ``rig.calibration_temperature_c``, measured with the
    baseline at ``rig.operating_temperature_c`` (CTE of the structure):
    per stand-off, the distance and lateral bias and 3-sigma scatter of
    every spot against the ray-cast truth, and Table 1's verdict."""
    rig = scene.rig
    b_op = length_at_temperature_m(rig.baseline_m, rig.structure_cte_per_k, rig.calibration_temperature_c,
                                   rig.operating_temperature_c)
    # Without a calibration file, Ranging takes the design geometry of the
    # scene as given: the 20 C drawings, not the shrunk rig it renders.
    ranging = Ranging(scene, {"kind": "plane", "size_m": 0.4}, calibration, laser_spp, baseline_m=b_op)
    lo, hi = WORKING_RANGES_M.get(ranging.bench.projector.name, WORKING_RANGES_M["dense"])
    standoffs = np.asarray(standoffs_m if standoffs_m is not None else np.linspace(lo, hi, 5), float)
    bench, rows = ranging.bench, []
    for i, s in enumerate(standoffs):
        passes = bench.render(bench.pose(s + TIP_OFFSET_M - rig.slant_range_m), seed=seed + i)
        dz, lat = [], []
        for fs in _seeds(seed, 3 + i, frames):
            frame = bench.expose(passes, seed=int(fs))
            m = ranging.measure(frame)
            t = ranging.truth_points(frame)
            dz.append(m.points_m[:, 2] - t[:, 2])
            lat.append(np.hypot(*(m.points_m[:, :2] - t[:, :2]).T))
        dz, lat = np.array(dz), np.array(lat)
        rows.append({"standoff_mm": s * 1e3, "distance_bias_mm": float(np.nanmean(dz) * 1e3),
                     "distance_3sigma_mm": float(3 * np.nanstd(dz) * 1e3),
                     "distance_error_max_mm": float(np.nanmax(np.abs(dz)) * 1e3),
                     "lateral_error_max_mm": float(np.nanmax(lat) * 1e3), "spots": int(np.isfinite(dz[0]).sum())})
        if progress:
            progress(i + 1, len(standoffs))

    def verdict(requirements, key):
        out = []
        for (a, b), req in requirements:
            sel = [r for r in rows if a - 1e-9 <= r["standoff_mm"] / 1e3 <= b + 1e-9]
            if not sel:
                continue
            worst = max(r[key] for r in sel)
            out.append({"band_mm": [a * 1e3, b * 1e3], "requirement_3sigma_mm": req * 1e3, "worst_mm": worst,
                        "meets": bool(worst <= req * 1e3)})
        return out

    nominal = rig.slant_range_m
    return {"baseline_calibrated_mm": rig.baseline_m * 1e3, "baseline_operating_mm": b_op * 1e3,
            "temperatures_c": [rig.calibration_temperature_c, rig.operating_temperature_c],
            "perceived_at_nominal_mm": nominal * rig.baseline_m / b_op * 1e3,
            "paper": {"baseline_operating_mm": 39.91, "perceived_at_nominal_mm": 53.23},
            "standoffs": rows, "distance_requirements": verdict(DISTANCE_REQUIREMENTS_M, "distance_error_max_mm"),
            "lateral_requirements": verdict(LATERAL_REQUIREMENTS_M, "lateral_error_max_mm")}


# --------------------------------------------------------------------------- hazard on approach
def approach_test(scene: Scene, calibration: PixlCalibration | None = None, standoffs_m=None,
                  hazard_m: float = 1.0e-3, laser_spp: int | None = None, seed: int = 0, progress=None) -> dict:
    """The lit grid (the sparse one, in [SEED001]) approaching a plane with
    a pebble: at each stand-off, the plane fitted robustly to the spots,
    the spots more than ``hazard_m`` nearer than it predicts (hazards), and
    the same from the ray-cast truth (heights above the sample's plane)."""
    ranging = Ranging(scene, {"kind": "pebble", "size_m": 0.4}, calibration, laser_spp)
    bench = ranging.bench
    lo, hi = WORKING_RANGES_M.get(bench.projector.name, WORKING_RANGES_M["dense"])
    standoffs = np.asarray(standoffs_m if standoffs_m is not None else np.linspace(hi, lo, 9), float)
    rows = []
    for i, (s, fs) in enumerate(zip(standoffs, _seeds(seed, 4, len(standoffs)))):
        depth = s + TIP_OFFSET_M - scene.rig.slant_range_m
        frame = bench.frame(bench.pose(depth), seed=int(fs))
        m = ranging.measure(frame)
        # Heights above the sample's plane: the bench's target lies in z = 0 of the rover frame.
        truth_h = np.where(frame.truth.visible, frame.truth.hit_m[:, 2], np.nan)
        flagged = np.zeros(len(m.trusted), bool)
        if m.trusted.sum() >= 3:
            plane = _robust_plane(m.points_m[m.trusted])
            h = plane.signed_distance_m(np.where(m.trusted[:, None], m.points_m, 0.0))
            flagged = m.trusted & (h > hazard_m)
        true_hazard = np.nan_to_num(truth_h, nan=-1.0) > hazard_m
        seen = m.trusted
        rows.append({"standoff_mm": s * 1e3, "spots_ranged": int(seen.sum()),
                     "hazard_spots": np.flatnonzero(flagged).tolist(),
                     "true_hazard_spots": np.flatnonzero(true_hazard & seen).tolist(),
                     "missed": np.flatnonzero(true_hazard & seen & ~flagged).tolist(),
                     # on the pebble but never ranged (missing, clipped, blended, ambiguous)
                     "unranged_true_hazards": np.flatnonzero(true_hazard & ~seen).tolist(),
                     "false_alarms": np.flatnonzero(flagged & ~true_hazard).tolist(),
                     "hazard": bool(flagged.any()), "flags": m.flags()})
        if progress:
            progress(i + 1, len(standoffs))
    return {"projector": bench.projector.name, "hazard_mm": hazard_m * 1e3,
            "pebble": {"radius_mm": bench.scene.world.target.pebble_radius_m * 1e3,
                       "offset_mm": [v * 1e3 for v in bench.scene.world.target.pebble_offset_m]},
            "standoffs": rows,
            "missed_total": int(sum(len(r["missed"]) for r in rows)),
            "unranged_true_hazards_total": int(sum(len(r["unranged_true_hazards"]) for r in rows)),
            "false_alarms_total": int(sum(len(r["false_alarms"]) for r in rows))}
