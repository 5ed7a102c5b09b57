"""Spectral response of the camera chain: QE x filter x lens x lambda / (h c)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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


def chain_response(quantum_efficiency: float | str, filter: float | str, lens: float | str,
                   filter_shift_nm: float = 0.0) -> CameraResponse:
    """A camera chain from three curve references (a flat number or a
    spectrum name, :func:`slsim.spectral.resolve_curve`): the sensor's QE,
    the band-pass filter and the lens transmission. ``filter_shift_nm``
    moves the filter along the wavelength axis, keeping its shape (a
    filter made for a laser line that much longer)."""
    return CameraResponse(resolve_curve(quantum_efficiency),
                          shifted_curve(resolve_curve(filter), filter_shift_nm),
                          resolve_curve(lens))
