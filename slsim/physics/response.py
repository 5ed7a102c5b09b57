"""Spectral response of the camera chain: QE x filter x lens x lambda / (h c)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slsim.config.models import Scene
from slsim.physics import radiometry as rad
from slsim.spectral import Curve, resolve_curve, shifted_curve


@dataclass(frozen=True)
class CameraResponse:
    """Spectral response of the camera chain, QE x filter x lens x lambda/hc."""

    quantum_efficiency: Curve
    filter: Curve
    lens: Curve

    def electrons_per_joule(self, wavelength_nm) -> np.ndarray:
        """[SEED001] Eq. 7-8 per watt: [e- J^-1]."""
        wl = np.asarray(wavelength_nm, float)
        return rad.electrons_per_joule(wl, self.quantum_efficiency(wl), self.filter(wl), self.lens(wl))


def camera_response(scene: Scene, filter_shift_nm: float = 0.0) -> CameraResponse:
    """The scene's camera chain; ``filter_shift_nm`` moves its band-pass
    filter along the wavelength axis, keeping its shape (a filter made
    for a laser line that much longer)."""
    cam = scene.camera
    return CameraResponse(resolve_curve(cam.sensor.quantum_efficiency),
                          shifted_curve(resolve_curve(cam.filter), filter_shift_nm),
                          resolve_curve(cam.lens.transmission))
