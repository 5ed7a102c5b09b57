"""Ray-cast truth of where every dot lands (the ``dots`` of ``scene.json``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Visibility classes of a beam, in the order of their codes.
VISIBILITY = ("seen", "hidden", "off_image", "no_hit")


@dataclass(frozen=True)
class DotTruth:
    """Truth of one projector's beams at one pose, beam by beam.

    ``range_m`` is measured **from the projector** along the beam (not from
    the camera). Pixel positions follow :mod:`slsim.physics.optics`: origin
    at the image's top-left corner, pixel centres at integer + 0.5.
    """

    hit_m: np.ndarray        # (N, 3) world-frame hit points (NaN if no hit)
    hit: np.ndarray          # (N,) bool: the beam meets the scene
    range_m: np.ndarray      # (N,) projector-to-hit distance [m]
    pixel_uv: np.ndarray     # (N, 2) image position [px], after lens distortion
    pinhole_uv: np.ndarray   # (N, 2) the same before lens distortion (where passes are rendered)
    visible: np.ndarray      # (N,) bool: visibility == "seen"
    #: (N, 2) where the dot would be on the local flat ground (the
    #: [SEED000] Sec IV reference position), after lens distortion.
    expected_uv: np.ndarray
    #: (N,) one of :data:`VISIBILITY` per beam.
    visibility: np.ndarray
    #: (N,) camera-to-hit distance [m] (NaN if no hit).
    camera_range_m: np.ndarray
    #: (N,) height of the hit above the local ground plane [m] (negative
    #: below it: in a hole or a crater).
    height_m: np.ndarray
    #: (N,) name of the body hit (``terrain``, ``rock_3``, ``target_0`` ...), "" for none.
    surface: np.ndarray

    def to_record(self) -> dict:
        return {"pixel_uv": self.pixel_uv, "pinhole_uv": self.pinhole_uv, "expected_uv": self.expected_uv,
                "visible": self.visible, "visibility": self.visibility, "hit": self.hit, "range_m": self.range_m,
                "camera_range_m": self.camera_range_m, "hit_m": self.hit_m, "height_m": self.height_m,
                "surface": self.surface}
