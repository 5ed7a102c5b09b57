"""Solar spectral irradiance at the surface of a body [W m^-2 nm^-1].

Three sources, chosen per scene:

* ``blackbody`` -- Planck radiator at the solar effective temperature,
  scaled by the solid angle of the solar disc at the body's distance
  ([SEED001] Eq. 1-3; [SEED000] Sec III for the airless Moon).
* ``astm_g173_extraterrestrial`` / ``astm_g173_direct`` /
  ``astm_g173_global`` -- the ASTM G173-03 reference spectra (AM0, AM1.5
  direct+circumsolar, AM1.5 global tilted 37 deg) as shipped by pvlib.
* ``spectrl2`` -- Bird & Riordan (1986) SPECTRL2 clear-sky model [BIRD1986] (pvlib [PVLIB]),
  giving a terrestrial direct beam and diffuse sky at any Sun elevation.

All spectra are returned as :class:`~slsim.spectral.Curve` objects whose
values are irradiance on a plane normal to the Sun (direct) or on the
horizontal (diffuse sky), in W m^-2 nm^-1.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from slsim import constants as k
from slsim.spectral.registry import Curve, make_sd

ORBIT_POSITIONS = ("mean", "perihelion", "aphelion")


@dataclass(frozen=True)
class Spectrl2Atmosphere:
    """SPECTRL2's clear-sky inputs [BIRD1986]. The defaults are ASTM
    G173-03's reference atmosphere [ASTMG173]: sea-level pressure, 1.42 cm
    of precipitable water, 0.344 atm-cm of ozone, aerosol optical depth
    0.084 at 500 nm and a ground albedo of 0.2 (day 172: the June solstice)."""

    surface_pressure_pa: float = 101325.0
    precipitable_water_cm: float = 1.42
    ozone_atm_cm: float = 0.344
    aerosol_turbidity_500nm: float = 0.084
    ground_albedo: float = 0.2
    day_of_year: int = 172


def mars_sun_distance_au(orbit_position: str = "mean") -> float:
    """Sun--Mars distance [AU] at perihelion a(1-e), aphelion a(1+e), or mean.

    "mean" is the distance averaged over the mean anomaly ([SEED001] Sec II),
    which for a Kepler orbit is <r>_M = a (1 + e^2/2).
    """
    a, e = k.MARS_SEMI_MAJOR_AXIS_AU, k.MARS_ECCENTRICITY
    table = {"mean": a * (1 + e**2 / 2), "perihelion": a * (1 - e), "aphelion": a * (1 + e)}
    if orbit_position not in table:
        raise ValueError(f"orbit_position must be one of {ORBIT_POSITIONS}, got {orbit_position!r}")
    return table[orbit_position]


def sun_distance_au(body: str, orbit_position: str = "mean") -> float:
    """Heliocentric distance [AU] of ``body`` ('earth', 'moon' or 'mars')."""
    if body in ("earth", "moon"):
        return 1.0
    if body == "mars":
        return mars_sun_distance_au(orbit_position)
    raise ValueError(f"unknown body {body!r}")


def solar_total_irradiance_w_per_m2(distance_au: float,
                                    temperature_k: float = k.SOLAR_EFFECTIVE_TEMPERATURE_K) -> float:
    """Total solar irradiance from the Stefan--Boltzmann law [W m^-2].

    [SEED001] Eq. 1--3: M = eps sigma T^4 (eps = 1), E = M R_sun^2 / D^2.
    """
    exitance = k.STEFAN_BOLTZMANN_W_PER_M2_K4 * temperature_k**4
    d_m = distance_au * k.ASTRONOMICAL_UNIT_M
    return exitance * (k.SOLAR_RADIUS_M / d_m) ** 2


@functools.lru_cache(maxsize=32)
def sd_sun_blackbody(distance_au: float, temperature_k: float = k.SOLAR_EFFECTIVE_TEMPERATURE_K,
                     wavelength_range_nm: tuple[float, float] = (100.0, 30000.0),
                     step_nm: float = 1.0) -> Curve:
    """Blackbody solar spectral irradiance at ``distance_au`` [W m^-2 nm^-1].

    E(lambda) = pi B(lambda, T) (R_sun / D)^2, with Planck's B from
    colour-science (:func:`colour.sd_blackbody`, W sr^-1 m^-2 nm^-1).
    Over the default 100 nm -- 30 um it integrates to [SEED001] Eq. 3
    within 0.1 %.
    """
    import colour

    shape = colour.SpectralShape(*wavelength_range_nm, step_nm)
    radiance = colour.sd_blackbody(temperature_k, shape)
    solid_angle_factor = math.pi * (k.SOLAR_RADIUS_M / (distance_au * k.ASTRONOMICAL_UNIT_M)) ** 2
    name = f"blackbody {temperature_k:g} K at {distance_au:.4f} AU"
    sd = make_sd(radiance.wavelengths, radiance.values * solid_angle_factor, name, "zero")
    return Curve(name, sd, {"source": "Planck's law (colour-science), IAU 2015 nominal Sun",
                            "units": "W m^-2 nm^-1", "method": "pi B(T) (R_sun/D)^2",
                            "extrapolation": "zero"})


ASTM_G173_COLUMNS = {
    "astm_g173_extraterrestrial": "extraterrestrial",
    "astm_g173_direct": "direct",
    "astm_g173_global": "global",
}


@functools.lru_cache(maxsize=None)
def sd_astm_g173(name: str) -> Curve:
    """An ASTM G173-03 reference spectrum, via pvlib [W m^-2 nm^-1]."""
    from pvlib.spectrum import get_reference_spectra

    table = get_reference_spectra()
    column = ASTM_G173_COLUMNS[name]
    sd = make_sd(table.index.to_numpy(), table[column].to_numpy(), name, "zero")
    return Curve(name, sd, {"source": "ASTM G173-03 via pvlib.spectrum.get_reference_spectra",
                            "units": "W m^-2 nm^-1", "method": "tabulated", "extrapolation": "zero"})


@functools.lru_cache(maxsize=32)
def spectrl2_irradiance(elevation_deg: float, atmosphere: Spectrl2Atmosphere | None = None
                        ) -> tuple[Curve, Curve]:
    """Direct-normal and diffuse-horizontal spectra from SPECTRL2 (pvlib).

    Returns ``(direct_normal, diffuse_horizontal)`` in W m^-2 nm^-1 for a
    Sun ``elevation_deg`` above the horizon [BIRD1986], under
    ``atmosphere`` (:class:`Spectrl2Atmosphere`'s defaults when omitted).
    """
    import pvlib

    atm = atmosphere or Spectrl2Atmosphere()
    zenith = 90.0 - elevation_deg
    airmass = pvlib.atmosphere.get_relative_airmass(zenith)
    out = pvlib.spectrum.spectrl2(
        apparent_zenith=zenith, aoi=zenith, surface_tilt=0.0, ground_albedo=atm.ground_albedo,
        surface_pressure=atm.surface_pressure_pa, relative_airmass=airmass,
        precipitable_water=atm.precipitable_water_cm, ozone=atm.ozone_atm_cm,
        aerosol_turbidity_500nm=atm.aerosol_turbidity_500nm, dayofyear=atm.day_of_year)
    wl = np.asarray(out["wavelength"], float)
    meta = {"source": "SPECTRL2 (Bird & Riordan 1986) via pvlib.spectrum.spectrl2",
            "units": "W m^-2 nm^-1", "method": f"clear sky, Sun elevation {elevation_deg:g} deg",
            "extrapolation": "zero"}
    direct = Curve("spectrl2 direct normal", make_sd(wl, np.ravel(out["dni"]), "dni", "zero"), meta)
    diffuse = Curve("spectrl2 diffuse horizontal", make_sd(wl, np.ravel(out["dhi"]), "dhi", "zero"), meta)
    return direct, diffuse
