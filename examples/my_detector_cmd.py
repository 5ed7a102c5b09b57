"""An example detector *program* for `slsim score --detector-cmd`: any
language works; this one is Python so that it runs wherever slsim does.

    slsim score out/night_set --detector-cmd "{python} examples/my_detector_cmd.py {frame} {reference} {calibration}"

slsim calls it once per frame with the frame's PNG path, the laser-off
frame's path (an empty argument when the set has none) and a JSON file of
the calibration (expected_px, delta_d_px, rows_d, roi as [x0, y0, x1, y1],
crop_origin_px); it prints {"hazard": bool, "dots": [[x, y], ...]} as JSON.
"""

from __future__ import annotations

import json
import sys
from types import SimpleNamespace

import numpy as np
from PIL import Image

from my_detector import my_detector  # the Python example beside this file


def main(frame_path: str, reference_path: str, calibration_path: str) -> None:
    cal = json.loads(open(calibration_path, encoding="utf-8").read())
    calibration = SimpleNamespace(expected_px=np.asarray(cal["expected_px"], float),
                                  delta_d_px=float(cal["delta_d_px"]), roi=lambda: tuple(cal["roi"]))
    frame = np.array(Image.open(frame_path))
    reference = np.array(Image.open(reference_path)) if reference_path else None
    print(json.dumps(my_detector(frame, reference, calibration)))


if __name__ == "__main__":
    main(*sys.argv[1:4])
