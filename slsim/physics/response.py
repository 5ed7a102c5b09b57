"""Spectral response of the camera chain: QE x filter x lens x lambda / (h c)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slsim.config.models import Scene
from slsim.physics import radiometry as rad
from slsim.spectral import Curve, resolve_curve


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


def camera_response(scene: Scene) -> CameraResponse:
    cam = scene.camera
    return CameraResponse(resolve_curve(cam.sensor.quantum_efficiency), resolve_curve(cam.filter),
                          resolve_curve(cam.lens.transmission))
