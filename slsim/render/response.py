"""Film spectral responses (SRFs) of the render passes.

A pass's film integrates SRF(lambda) L(lambda) over wavelength. With
SRF = QE x filter x lens x lambda / (h c) [e- J^-1] the film outputs
photo-electrons s^-1 m^-2 sr^-1; times the pixel etendue (the exact
on-axis p_x p_y pi / (1 + 4 N^2) of :class:`slsim.physics.optics.CameraModel`)
that is e-/s per pixel ([SEED001] Eq. 6-8).

Every pass folds its light's spectrum into the SRF and uses an emitter
that is flat in wavelength (value 1): the laser's normalised line shape
g(lambda) [nm^-1], the Sun's direct-normal irradiance, the sky's radiance,
the LED bank's normalised spectrum. A pass holds a single light, so by
linearity the result is exact, every wavelength sample lands where the
light is, and the only spectral variance left is the surface albedo's.
"""

from __future__ import annotations

import numpy as np

from slsim.config.models import Projector, Scene
from slsim.physics import radiometry as rad
from slsim.physics.response import CameraResponse
from slsim.config.adapters import camera_response

#: Broadband SRF grid [nm] (silicon responds 300-1150 nm).
BROADBAND_NM = np.arange(300.0, 1200.0 + 0.5, 1.0)


def broadband_srf(scene: Scene, light_spectrum: np.ndarray | None = None,
                  response: CameraResponse | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(wavelengths_nm, SRF x light spectrum) on :data:`BROADBAND_NM` for
    the Sun, sky and LED passes; ``light_spectrum`` is sampled on that grid.
    ``response`` replaces the scene's camera chain (a moved filter)."""
    srf = (response or camera_response(scene)).electrons_per_joule(BROADBAND_NM)
    return BROADBAND_NM, srf if light_spectrum is None else srf * light_spectrum


def laser_srf(scene: Scene, projector: Projector, response: CameraResponse | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
    """(wavelengths_nm, SRF x g(lambda) [e- J^-1 nm^-1]) for a laser pass;
    ``response`` as in :func:`broadband_srf`."""
    wl = rad.line_grid_nm(projector.wavelength_nm, projector.line_width_nm, samples=161)
    g = rad.gaussian_line_shape_per_nm(wl, projector.wavelength_nm, projector.line_width_nm)
    return wl, (response or camera_response(scene)).electrons_per_joule(wl) * g
