"""The virtual-bumper hazard detector of [SEED000] Sec IV, step by step.

1. **ROI** from the calibration (:mod:`slsim.perception.calibration`).
2. **Background** (:data:`BACKGROUNDS`): ``reference`` subtracts the
   laser-off frame of the same pose; ``single`` keeps the frame as it is (a
   fixed threshold T must then beat L_laser / L_sun, Eq. 1); ``shifted``
   subtracts the "background ROI", the same window moved ``shift_rows``
   rows up (down where it would leave the image), which stands in for the
   background under slowly varying terrain.
3. **Binary image**: pixels above ``threshold_dn`` are one.
4. **Clusters**: connected components, 8-connectivity (OpenCV); each cluster's
   centroid is the mean position of its pixels ("binary", the paper's) or
   their DN-weighted mean ("intensity"); clusters of fewer than
   ``min_pixels`` pixels are dropped.
5. **Decision** (Sec IV "Obstacle Decision"): fewer dots than beams is an
   obstacle (rule ``missing``: occlusion, a wide obstacle, a slope). With
   as many dots as beams, dots and expected dots are paired in order of x,
   and any |x_detected - x_expected| > dd is an obstacle (``disparity``).
   More dots than beams cannot be paired; slsim calls that an obstacle
   too (``extra``: the bright terrain spots of the paper's Fig. 14 that it
   counts among false alarms).

Coordinates as in :mod:`slsim.perception.calibration`.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from slsim.perception.calibration import BumperCalibration

BACKGROUNDS = ("reference", "single", "shifted")
CENTROIDS = ("binary", "intensity")


@dataclass(frozen=True)
class DetectorParams:
    """The detector's settings (module doc)."""

    background: str = "single"
    threshold_dn: float = 50.0
    min_pixels: int = 2
    #: Rows the background ROI is moved by (``shifted``); None: 2 D + 1,
    #: the first window clear of the ROI.
    shift_rows: int | None = None
    centroid: str = "binary"
    #: Disparity limit [px]; None: the calibration's dd (Eq. 8).
    disparity_px: float | None = None

    def __post_init__(self):
        if self.background not in BACKGROUNDS:
            raise ValueError(f"background: must be one of {', '.join(BACKGROUNDS)} (got {self.background!r})")
        if self.centroid not in CENTROIDS:
            raise ValueError(f"centroid: must be one of {', '.join(CENTROIDS)} (got {self.centroid!r})")
        if not np.isfinite(self.threshold_dn):
            raise ValueError(f"threshold_dn: must be a finite number (got {self.threshold_dn})")
        if self.min_pixels < 1:
            raise ValueError(f"min_pixels: must be >= 1 (got {self.min_pixels})")
        if self.shift_rows is not None and self.shift_rows < 1:
            raise ValueError(f"shift_rows: must be >= 1 (got {self.shift_rows})")
        if self.disparity_px is not None and not self.disparity_px > 0:
            raise ValueError(f"disparity_px: must be > 0 (got {self.disparity_px})")


@dataclass(slots=True)
class Detection:
    """A detector's verdict on one frame."""

    hazard: bool
    #: Which rule fired: ``missing``, ``extra``, ``disparity``; None when clear.
    rule: str | None
    #: Detected dots (K, 2) as (x, y) [px], left to right.
    dots_px: np.ndarray
    #: Pixels per dot (K,).
    sizes_px: np.ndarray
    #: x_detected - x_expected per beam (N,) when K == N, else None.
    disparities_px: np.ndarray | None = None

    def to_dict(self) -> dict:
        return {"hazard": bool(self.hazard), "rule": self.rule, "dots": np.asarray(self.dots_px).tolist(),
                "sizes": np.asarray(self.sizes_px).tolist(),
                "disparities": None if self.disparities_px is None else self.disparities_px.tolist()}


# ---------------------------------------------------------------------- steps
def roi_signal(frame: np.ndarray, calibration: BumperCalibration, params: DetectorParams,
               reference: np.ndarray | None = None) -> tuple[np.ndarray, tuple[int, int]]:
    """Step 2: the ROI's signal (DN; the frame's own pixels for ``single``,
    float32 differences otherwise) and its top-left pixel (x0, y0)."""
    frame = np.asarray(frame)
    if frame.shape != (calibration.height_px, calibration.width_px):
        raise ValueError(f"frame is {frame.shape[1]}x{frame.shape[0]} px; the calibration is for "
                         f"{calibration.width_px}x{calibration.height_px}")
    x0, y0, x1, y1 = calibration.roi()
    roi = frame[y0:y1 + 1, x0:x1 + 1]
    if params.background == "single":
        return roi, (x0, y0)
    roi = roi.astype(np.float32)
    if params.background == "reference":
        if reference is None:
            raise ValueError("background 'reference' needs the laser-off reference frame")
        reference = np.asarray(reference)
        if reference.shape != frame.shape:
            raise ValueError(f"reference frame is {reference.shape[1]}x{reference.shape[0]} px; the frame is "
                             f"{frame.shape[1]}x{frame.shape[0]}")
        roi -= reference[y0:y1 + 1, x0:x1 + 1]
    elif params.background == "shifted":
        roi -= frame[_shifted_rows(calibration, params, y0, y1), x0:x1 + 1]
    return roi, (x0, y0)


def _shifted_rows(calibration: BumperCalibration, params: DetectorParams, y0: int, y1: int) -> slice:
    shift = params.shift_rows or 2 * calibration.rows_d + 1
    if y0 - shift >= 0:
        return slice(y0 - shift, y1 - shift + 1)
    if y1 + shift < calibration.height_px:
        return slice(y0 + shift, y1 + shift + 1)
    raise ValueError(f"shift_rows {shift}: the background ROI leaves the image both ways")


def binarize(signal: np.ndarray, threshold_dn: float) -> np.ndarray:
    """Step 3: one where the signal is above the threshold."""
    return signal > threshold_dn


def components(binary: np.ndarray) -> tuple[np.ndarray, int]:
    """Step 4: 8-connected clusters: (labels, count), labels 1..count, 0 background."""
    count, labels = cv2.connectedComponents(_as_mask(binary), connectivity=8, ltype=cv2.CV_32S)
    return labels, int(count) - 1


def cluster_centroids(labels: np.ndarray, count: int, weights: np.ndarray | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Step 4: centroids (count, 2) as (x, y) in the labels' pixel frame
    (pixel centres at +0.5) and sizes (count,) of clusters 1..count; the
    mean pixel position, or weighted by ``weights`` (the signal)."""
    if count == 0:
        return np.zeros((0, 2)), np.zeros(0, int)
    rows, cols = np.nonzero(labels)
    lab = labels[rows, cols]
    w = np.ones(len(lab)) if weights is None else np.clip(np.asarray(weights, float)[rows, cols], 0.0, None)
    total = np.bincount(lab, weights=w, minlength=count + 1)[1:]
    sizes = np.bincount(lab, minlength=count + 1)[1:]
    with np.errstate(invalid="ignore", divide="ignore"):
        x = np.bincount(lab, weights=w * cols, minlength=count + 1)[1:] / total + 0.5
        y = np.bincount(lab, weights=w * rows, minlength=count + 1)[1:] / total + 0.5
    return np.column_stack([x, y]), sizes


def _as_mask(binary: np.ndarray) -> np.ndarray:
    if binary.dtype == np.uint8 and binary.flags.c_contiguous:
        return binary
    return np.ascontiguousarray(binary, dtype=bool).view(np.uint8)


def _mask(signal: np.ndarray, threshold_dn: float) -> np.ndarray:
    """:func:`binarize` as a 0/1 uint8 mask (OpenCV's threshold on 8-bit
    frames: for integer DN, x > floor(T) is x > T)."""
    if signal.dtype == np.uint8 and threshold_dn >= 0:
        return cv2.threshold(signal, threshold_dn, 1, cv2.THRESH_BINARY)[1]
    return _as_mask(signal > threshold_dn)


def _clusters(binary: np.ndarray, signal: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Step 4 in one pass: (centroids, sizes), intensity-weighted by ``signal`` if given."""
    mask = _as_mask(binary)
    # 16-bit labels halve OpenCV's time on a bumper ROI. They hold the labels
    # of any ROI under 2 x 65535 pixels: each 8-connected cluster takes at
    # least one pixel and the background pixel that parts it from the next.
    ltype = cv2.CV_16U if mask.size < 2 * 65535 else cv2.CV_32S
    count, labels, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8, ltype=ltype)
    if signal is not None:
        return cluster_centroids(labels, count - 1, signal)
    centroids = centroids[1:]
    centroids += 0.5
    return centroids, stats[1:, cv2.CC_STAT_AREA]


def size_filter(centroids: np.ndarray, sizes: np.ndarray, min_pixels: int) -> tuple[np.ndarray, np.ndarray]:
    """Step 4: drop clusters of fewer than ``min_pixels`` pixels."""
    keep = sizes >= min_pixels
    return centroids[keep], sizes[keep]


def decide(dots_px: np.ndarray, calibration: BumperCalibration, disparity_px: float | None = None
           ) -> tuple[bool, str | None, np.ndarray | None]:
    """Step 5: (hazard, rule, disparities) for dots sorted by x (module doc)."""
    n, k = calibration.beams, len(dots_px)
    if k < n:
        return True, "missing", None
    if k > n:
        return True, "extra", None
    limit = calibration.delta_d_px if disparity_px is None else disparity_px
    disparities = np.asarray(dots_px, float)[:, 0] - calibration.expected_px[:, 0]
    if np.any(np.abs(disparities) > limit):
        return True, "disparity", disparities
    return False, None, disparities


# ---------------------------------------------------------------------- detector
def detect(frame: np.ndarray, calibration: BumperCalibration, reference: np.ndarray | None = None,
           params: DetectorParams = DetectorParams()) -> Detection:
    """Steps 1-5 on one frame (DN, 2-D)."""
    signal, (x0, y0) = roi_signal(frame, calibration, params, reference)
    binary = _mask(signal, params.threshold_dn)
    centroids, sizes = _clusters(binary, signal if params.centroid == "intensity" else None)
    kept = np.flatnonzero(sizes >= params.min_pixels)  # the size filter
    order = kept[np.argsort(centroids[kept, 0], kind="stable")]
    dots, sizes = centroids[order], sizes[order]
    dots += calibration.roi_origin_px
    hazard, rule, disparities = decide(dots, calibration, params.disparity_px)
    return Detection(hazard, rule, dots, sizes, disparities)
