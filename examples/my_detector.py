"""An example hazard detector for `slsim score --detector`.

    slsim score out/night_set --detector examples/my_detector.py:my_detector

It follows seed 000 Sec IV in a dozen lines of NumPy and SciPy, written
independently of slsim's own detector: threshold the ROI, label the
8-connected blobs, and call the frame an obstacle when a dot is missing,
an extra one appears, or a dot has moved along its row by more than the
calibration's disparity limit. Copy it and change what you want to test.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

THRESHOLD_DN = 50.0
MIN_PIXELS = 2


def my_detector(frame, reference, calibration):
    """frame: 2-D DN array (laser on); reference: the laser-off frame or
    None; calibration: a BumperCalibration (expected_px, delta_d_px, roi())."""
    x0, y0, x1, y1 = calibration.roi()
    roi = np.asarray(frame, float)[y0:y1 + 1, x0:x1 + 1]
    if reference is not None:
        roi = roi - np.asarray(reference, float)[y0:y1 + 1, x0:x1 + 1]
    labels, count = ndimage.label(roi > THRESHOLD_DN, structure=np.ones((3, 3)))
    index = np.arange(1, count + 1)
    sizes = ndimage.sum_labels(np.ones_like(roi), labels, index)
    keep = index[sizes >= MIN_PIXELS]
    centres = np.array(ndimage.center_of_mass(np.ones_like(roi), labels, keep)).reshape(-1, 2)
    dots = centres[:, ::-1] + 0.5 + [x0, y0]  # (row, col) -> (x, y), pixel centres at +0.5
    dots = dots[np.argsort(dots[:, 0])]
    expected = np.asarray(calibration.expected_px, float)
    if len(dots) != len(expected):
        hazard = True
    else:
        hazard = bool(np.any(np.abs(dots[:, 0] - expected[:, 0]) > calibration.delta_d_px))
    return {"hazard": hazard, "dots": dots.tolist()}
