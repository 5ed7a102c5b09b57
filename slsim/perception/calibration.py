"""What the virtual-bumper detector knows of its rig ([SEED000] Sec IV).

A calibrated bumper knows where each of its N dots lands on flat ground
(the *expected* dots), the disparity dd an obstacle of the minimum height
produces (Eq. 8), and from these its region of interest: ROW_INDEX, the
image row of the dots, LEFT_COL and RIGHT_COL, the columns of the leftmost
and rightmost expected dots, and the ROI from (LEFT_COL - dd, ROW_INDEX - D)
to (RIGHT_COL + dd, ROW_INDEX + D), D a fixed number of rows.

Image coordinates are those of the dataset labels: x right, y down, in
pixels, the origin at the image's top-left corner, so pixel (column c,
row r) has its centre at (c + 0.5, r + 0.5). ROI corners are pixel indices.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from slsim.config.models import Scene

#: Half-height D of the ROI in rows when a caller gives none: the dots stay
#: on their row whatever the terrain (the epipolar property), so D only
#: needs to hold a dot's blur and the rig's alignment error.
DEFAULT_ROWS_D = 8


@dataclass(frozen=True)
class BumperCalibration:
    """The rig as the detector sees it (module doc)."""

    #: Flat-ground dot positions (N, 2) as (x, y) [px], left to right.
    expected_px: np.ndarray
    #: [SEED000] Eq. 8: disparity of an obstacle ``min_obstacle_height_m`` high [px].
    delta_d_px: float
    #: ROI half-height D [rows].
    rows_d: int
    width_px: int
    height_px: int

    def __post_init__(self):
        e = np.asarray(self.expected_px, float).reshape(-1, 2)
        object.__setattr__(self, "expected_px", e[np.argsort(e[:, 0])])
        if len(e) == 0 or not np.all(np.isfinite(e)):
            raise ValueError("calibration: expected dots must be finite and at least one")
        if not (math.isfinite(self.delta_d_px) and self.delta_d_px > 0):
            raise ValueError(f"calibration: delta_d_px must be > 0 (got {self.delta_d_px})")
        if self.rows_d < 0:
            raise ValueError(f"calibration: rows_d must be >= 0 (got {self.rows_d})")
        dd = int(math.ceil(self.delta_d_px))
        row = int(round(float(np.mean(self.expected_px[:, 1]))))
        left, right = int(math.floor(self.expected_px[0, 0])), int(math.ceil(self.expected_px[-1, 0]))
        object.__setattr__(self, "_roi", (max(left - dd, 0), max(row - self.rows_d, 0),
                                          min(right + dd, self.width_px - 1), min(row + self.rows_d, self.height_px - 1)))
        object.__setattr__(self, "_row_left_right", (row, left, right))
        #: The ROI's top-left pixel (x0, y0) as floats, to carry ROI positions into the image.
        object.__setattr__(self, "roi_origin_px", np.array(self._roi[:2], float))

    @property
    def beams(self) -> int:
        return len(self.expected_px)

    @property
    def row_index(self) -> int:
        """ROW_INDEX: the row of the expected dots' mean y."""
        return self._row_left_right[0]

    @property
    def left_col(self) -> int:
        """LEFT_COL: the column holding the leftmost expected dot."""
        return self._row_left_right[1]

    @property
    def right_col(self) -> int:
        """RIGHT_COL: the column right of the rightmost expected dot's position (its ceiling)."""
        return self._row_left_right[2]

    def roi(self) -> tuple[int, int, int, int]:
        """(x0, y0, x1, y1), inclusive corners, clipped to the image."""
        return self._roi

    def in_window(self, x0_px: int, y0_px: int, width_px: int, height_px: int) -> "BumperCalibration":
        """The calibration of a frame that is the window of this sensor from
        pixel (x0, y0), ``width_px`` x ``height_px`` (a cropped frame): the
        expected dots in the window's coordinates, the same dd and D, and
        so the same ROI pixels (ROW_INDEX rounds half to even, so ``y0_px``
        must be even; crops are). A window that does not hold the ROI is a
        ``ValueError``."""
        if y0_px % 2:
            raise ValueError(f"calibration: a window's first row must be even (got {y0_px}), so that "
                             f"ROW_INDEX, rounded half to even, moves with it")
        x0, y0, x1, y1 = self.roi()
        if not (x0_px <= x0 and y0_px <= y0 and x1 < x0_px + width_px and y1 < y0_px + height_px):
            raise ValueError(f"calibration: the window {width_px} x {height_px} px at ({x0_px}, {y0_px}) does "
                             f"not hold the detector's ROI {self.roi()}")
        return BumperCalibration(self.expected_px - np.array([x0_px, y0_px], float), self.delta_d_px, self.rows_d,
                                 width_px, height_px)

    def to_dict(self) -> dict:
        x0, y0, x1, y1 = self.roi()
        return {"expected_px": self.expected_px.tolist(), "delta_d_px": self.delta_d_px, "rows_d": self.rows_d,
                "width_px": self.width_px, "height_px": self.height_px, "row_index": self.row_index,
                "left_col": self.left_col, "right_col": self.right_col, "roi": [x0, y0, x1, y1]}

    @classmethod
    def from_dict(cls, d: dict) -> "BumperCalibration":
        return cls(np.asarray(d["expected_px"], float), float(d["delta_d_px"]), int(d["rows_d"]),
                   int(d["width_px"]), int(d["height_px"]))

    def write(self, path: Path, crop_origin_px=None) -> None:
        """The calibration as JSON; ``crop_origin_px`` (x0, y0): the frames
        it goes with are a crop from that sensor pixel (written as
        ``crop_origin_px``, [0, 0] for whole frames)."""
        origin = [0, 0] if crop_origin_px is None else [int(v) for v in crop_origin_px]
        Path(path).write_text(json.dumps({**self.to_dict(), "crop_origin_px": origin}, indent=1) + "\n")


def calibration_from_scene(scene: Scene, rows_d: int = DEFAULT_ROWS_D) -> BumperCalibration:
    """The calibration of ``scene``'s rig on its flat terrain plane: every
    projector's dots where they meet the plane, through the lens model; dd
    from Eq. 8 at the rig's slant range for ``hazard.min_obstacle_height_m``."""
    from slsim.config.adapters import beam_fan, camera_model, rig_mount, terrain_plane
    from slsim.physics.triangulation import min_disparity_px
    from slsim.rig import beam_directions_rover, intersect_plane, rig_pose

    if scene.hazard is None:
        raise ValueError(f"{scene.name}: no hazard section (min_obstacle_height_m sets the detector's dd)")
    camera, pose = camera_model(scene), rig_pose(rig_mount(scene.rig))
    p0, normal = terrain_plane(scene)
    dots = []
    for projector in scene.projectors:
        flat = intersect_plane(pose.projector_position_m, beam_directions_rover(beam_fan(projector), pose), p0, normal)
        dots.append(camera.distort(camera.project(pose.to_camera(flat))))
    expected = np.vstack(dots)
    expected = expected[np.all(np.isfinite(expected), axis=1)]
    rig = scene.rig
    dd = min_disparity_px(scene.hazard.min_obstacle_height_m, rig.slant_range_m, rig.baseline_m,
                          camera.fx_px, rig.pitch_deg)
    return BumperCalibration(expected, dd, rows_d, camera.width_px, camera.height_px)
