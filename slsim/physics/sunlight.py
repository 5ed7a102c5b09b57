"""The Sun at a body's surface: direction and spectra [W m^-2 nm^-1].

Plain inputs (:class:`SunSource`); :mod:`slsim.config.adapters` builds them
from a scene's ``environment``.

Angles: ``elevation_deg`` above the local horizontal, ``azimuth_deg``
from the rover's forward axis (+y), **clockwise** seen from above (towards
+x, the rover's right) -- the compass convention. Note that the rig's
``yaw_deg`` turns the other way (counter-clockwise, the mathematical
convention about +z): a Sun at azimuth +30 deg and a rig yawed by -30 deg
look the same way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from slsim.physics import radiometry as rad
from slsim.spectral import Curve
from slsim.spectral.registry import make_sd
from slsim import constants as k
from slsim.spectral.solar import (Spectrl2Atmosphere, sd_astm_g173, sd_sun_blackbody, spectrl2_irradiance,
                                  sun_distance_au)

#: Spectra computed for the Earth's surface under its atmosphere: refused
#: on airless bodies and on Mars.
TERRESTRIAL_SPECTRA = ("astm_g173_direct", "astm_g173_global", "spectrl2")

#: ASTM G173-03 geometry: Sun at air mass 1.5 (zenith 48.19 deg), receiver
#: tilted 37 deg towards the Sun (angle of incidence 11.19 deg).
G173_SUN_ZENITH_DEG = 48.19
G173_TILT_DEG = 37.0
G173_INCIDENCE_DEG = G173_SUN_ZENITH_DEG - G173_TILT_DEG

#: Ground albedo assumed for G173's ground-reflected share on the tilted
#: receiver (the standard uses a light-soil spectrum; a flat 0.2 here).
G173_GROUND_ALBEDO = 0.2


#: Spectra :func:`surface_spectra` can give.
SPECTRA = ("blackbody", "astm_g173_extraterrestrial") + TERRESTRIAL_SPECTRA


def sun_direction_rover(elevation_deg: float, azimuth_deg: float) -> np.ndarray:
    """Unit vector towards the Sun in the rover frame (conventions above)."""
    el, az = math.radians(elevation_deg), math.radians(azimuth_deg)
    return np.array([math.cos(el) * math.sin(az), math.cos(el) * math.cos(az), math.sin(el)])


@dataclass(frozen=True)
class SunSource:
    """The Sun as a source at a body's surface.

    ``spectrum`` is one of :data:`SPECTRA`; ``body`` 'earth', 'moon' or
    'mars'. ``distance_au`` overrides the body's heliocentric distance at
    ``orbit_position``; ``atmosphere`` is used only by ``spectrl2``.
    """

    body: str
    elevation_deg: float
    spectrum: str = "blackbody"
    temperature_k: float = k.SOLAR_EFFECTIVE_TEMPERATURE_K
    distance_au: float | None = None
    orbit_position: str = "mean"
    atmosphere: Spectrl2Atmosphere = Spectrl2Atmosphere()


@dataclass(frozen=True)
class SolarSpectra:
    """Direct beam on a plane normal to the Sun, and the diffuse sky on the
    horizontal (``None`` on airless bodies and for direct-only spectra)."""

    direct_normal: Curve
    diffuse_horizontal: Curve | None


def g173_diffuse_horizontal(direct_normal: np.ndarray, global_tilted: np.ndarray) -> np.ndarray:
    """Diffuse horizontal irradiance implied by ASTM G173's global spectrum
    on its 37 deg tilt [ASTMG173].

    On the tilt, G = DNI cos(AOI) + E_dh (1 + cos b)/2 + rho (DNI cos z +
    E_dh)(1 - cos b)/2 for an isotropic sky and a ground of albedo rho;
    solved for E_dh (and clipped at 0).
    """
    b, z, aoi = (math.radians(a) for a in (G173_TILT_DEG, G173_SUN_ZENITH_DEG, G173_INCIDENCE_DEG))
    rho = G173_GROUND_ALBEDO
    diffuse_tilted = global_tilted - direct_normal * math.cos(aoi)
    ground = rho * direct_normal * math.cos(z) * (1 - math.cos(b)) / 2
    return np.clip((diffuse_tilted - ground) / ((1 + math.cos(b)) / 2 + rho * (1 - math.cos(b)) / 2), 0.0, None)


def surface_spectra(sun: SunSource) -> SolarSpectra:
    """The Sun as direct-normal and diffuse-horizontal spectra.

    ``blackbody`` and ``astm_g173_extraterrestrial`` scale with the inverse
    square of the body's heliocentric distance; the terrestrial spectra
    (ASTM G173 direct/global, SPECTRL2) hold only on Earth and are refused
    elsewhere.
    """
    body = sun.body
    if sun.spectrum not in SPECTRA:
        raise ValueError(f"Sun spectrum {sun.spectrum!r} is not one of {SPECTRA}")
    if sun.spectrum in TERRESTRIAL_SPECTRA and body != "earth":
        raise ValueError(f"Sun spectrum {sun.spectrum!r} is a spectrum under the Earth's "
                         f"atmosphere; on the {body} use blackbody or astm_g173_extraterrestrial")
    distance = sun.distance_au or sun_distance_au(body, sun.orbit_position)
    if sun.spectrum == "blackbody":
        return SolarSpectra(sd_sun_blackbody(distance, sun.temperature_k), None)
    if sun.spectrum == "spectrl2":
        return SolarSpectra(*spectrl2_irradiance(sun.elevation_deg, sun.atmosphere))
    if sun.spectrum == "astm_g173_extraterrestrial":
        am0 = sd_astm_g173(sun.spectrum)
        return SolarSpectra(Curve(am0.name, am0.sd.copy() / distance**2, dict(am0.metadata)), None)
    direct = sd_astm_g173("astm_g173_direct")
    if sun.spectrum == "astm_g173_direct":
        return SolarSpectra(direct, None)
    glob = sd_astm_g173("astm_g173_global")
    sky = g173_diffuse_horizontal(direct.values, glob.values)
    meta = dict(glob.metadata, method=f"diffuse horizontal from G173 global (37 deg tilt) minus direct, "
                f"isotropic sky, ground albedo {G173_GROUND_ALBEDO}")
    return SolarSpectra(direct, Curve("astm_g173 diffuse horizontal",
                                      make_sd(glob.wavelengths_nm, sky, "g173_dhi", "zero"), meta))


def total_irradiance_w_per_m2(curve: Curve) -> float:
    return rad.integrate(curve.values, curve.wavelengths_nm)
