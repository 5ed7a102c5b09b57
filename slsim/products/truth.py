"""Ray-cast truth of where every dot lands (the ``dots`` of ``scene.json``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DotTruth:
    """Truth of one projector's beams at one pose, beam by beam.

    ``range_m`` is measured **from the projector** along the beam (not from
    the camera). Pixel positions follow :mod:`slsim.physics.optics`: origin
    at the image's top-left corner, pixel centres at integer + 0.5.
    """

    hit_m: np.ndarray        # (N, 3) rover-frame hit points (NaN if no hit)
    hit: np.ndarray          # (N,) bool: the beam meets the scene
    range_m: np.ndarray      # (N,) projector-to-hit distance [m]
    pixel_uv: np.ndarray     # (N, 2) image position [px], after lens distortion
    pinhole_uv: np.ndarray   # (N, 2) the same before lens distortion (where passes are rendered)
    visible: np.ndarray      # (N,) bool: hit, in the image and not occluded from the camera

    def to_record(self) -> dict:
        return {"pixel_uv": self.pixel_uv, "pinhole_uv": self.pinhole_uv, "visible": self.visible,
                "hit": self.hit, "range_m": self.range_m, "hit_m": self.hit_m}
