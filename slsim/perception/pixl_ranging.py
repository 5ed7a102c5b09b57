"""One PIXL frame to distances: detect, identify, centroid, triangulate
([SEED001] Sec III-V).

Every beam of the calibration gets a row: its centroid (raw and
undistorted pixels), the triangulated point (Eq. 11-12, camera frame [m])
and whether it can be trusted. A beam whose spot is missing, cut by the
image's border, run together with a neighbour's, or whose identification
is ambiguous, has NaN for its point and ``trusted`` False:
no distance is ever reported for a spot that may belong to another beam.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slsim.perception.pixl_identify import Identification, LocationMaps, identify, merged_centroids
from slsim.perception.pixl_instrument import PixlCalibration
from slsim.perception.pixl_spots import Spot, detect_spots
from slsim.physics.optics import CameraModel


@dataclass(frozen=True)
class Measurement:
    """A frame's spots, their identification, and per beam (in the
    calibration's order): the centroid [px] (raw and undistorted), the
    triangulated point [m] and whether it is trusted (module doc)."""

    spots: list[Spot]
    identification: Identification
    centroid_px: np.ndarray
    undistorted_px: np.ndarray
    points_m: np.ndarray
    trusted: np.ndarray
    status: tuple[str, ...]

    @property
    def depth_m(self) -> np.ndarray:
        """Distance along the boresight from the pinhole of each beam's spot [m]."""
        return self.points_m[:, 2]

    def flags(self) -> list[str]:
        """What a user must know before using the distances."""
        out = []
        if self.identification.missing_beams:
            out.append(f"no spot for beam(s) {', '.join(map(str, self.identification.missing_beams))}")
        for what in ("ambiguous", "clipped", "blended"):
            beams = [str(b) for b, s in enumerate(self.status) if s == what]
            if beams:
                out.append(f"beam(s) {', '.join(beams)} {what}: not ranged")
        for what, words in (("outside", "outside every location map"), ("stray", "left out (a spot too many)")):
            k = sum(1 for s in self.identification.status if s == what)
            if k:
                out.append(f"{k} spot(s) {words}")
        return out


def measure(diff_dn: np.ndarray, camera: CameraModel, calibration: PixlCalibration, maps: LocationMaps,
            method: str = "moments", gain_dn_per_e: float | None = None, threshold_sigma: float = 6.0) -> Measurement:
    """Detect and centroid the spots of a difference image
    (:func:`~slsim.perception.pixl_spots.detect_spots`), give them their
    beams (:func:`~slsim.perception.pixl_identify.identify`) and
    triangulate each trusted one on its beam."""
    spots = detect_spots(diff_dn, camera, threshold_sigma=threshold_sigma, method=method,
                         gain_dn_per_e=gain_dn_per_e)
    ident = identify(spots, maps, calibration)
    n = len(calibration.beams)
    raw, und = np.full((n, 2), np.nan), np.full((n, 2), np.nan)
    points = np.full((n, 3), np.nan)
    trusted = np.zeros(n, bool)
    status = ["missing"] * n
    for j, pair in (ident.blends or {}).items():
        for b in pair:
            raw[b], und[b], status[b] = spots[j].centroid_px, spots[j].undistorted_px, "blended"
    blended = set(ident.blends or {})
    for b in range(n):
        js = [j for j in np.flatnonzero(ident.beam_of_spot == b) if j not in blended]
        if not len(js):
            continue
        # Pieces whose beam is in doubt are left out; the beam is ranged
        # from the sure ones.
        sure = [j for j in js if ident.trusted[j]]
        use = sure or list(js)
        raw[b] = merged_centroids(spots, use)
        und[b] = merged_centroids(spots, use, undistorted=True)
        status[b] = ident.status[use[0]]
        if any(spots[j].clipped for j in js):
            status[b] = "clipped"
        elif sure:
            trusted[b] = True
            points[b] = calibration.triangulate(b, und[b])[0]
    return Measurement(spots, ident, raw, und, points, trusted, tuple(status))
