"""Closed-form radiometry of dot projectors, the Sun and LEDs.

[SEED001] Sec II, Eq. 1-8 (the Sun by Stefan-Boltzmann, Gaussian spots,
Lambertian radiance, power at the aperture, photo-electrons) and [SEED000]
Eq. 1-3 (laser-to-Sun contrast). Units: W, m, sr, nm, electrons.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import erf

from slsim.constants import PLANCK_J_S, SPEED_OF_LIGHT_M_PER_S

#: Broadband integration grid [nm]: silicon detectors respond 300-1150 nm.
BROADBAND_GRID_NM = np.arange(300.0, 1200.0 + 0.25, 0.5)


def photon_energy_j(wavelength_nm):
    """[SEED001] Eq. 8: E_photon = h c / lambda."""
    return PLANCK_J_S * SPEED_OF_LIGHT_M_PER_S / (np.asarray(wavelength_nm, float) * 1e-9)


def aperture_area_m2(focal_length_m: float, f_number: float) -> float:
    """Entrance-pupil area A_a = pi (f / 2N)^2."""
    return math.pi * (focal_length_m / (2.0 * f_number)) ** 2


def pixel_etendue_m2_sr(pixel_pitch_x_m: float, pixel_pitch_y_m: float,
                        focal_length_m: float, f_number: float) -> float:
    """Etendue of one on-axis pixel, p_x p_y A_a / f^2 [m^2 sr].

    Multiplying a scene radiance [W m^-2 sr^-1] by it gives the power on
    the pixel: [SEED001] Eq. 5-6 with L = E alpha / pi. No cos^4 falloff.
    """
    return pixel_pitch_x_m * pixel_pitch_y_m * aperture_area_m2(focal_length_m, f_number) / focal_length_m**2


def aperture_power_w(irradiance_w_per_m2, albedo, pixel_pitch_x_m: float, pixel_pitch_y_m: float,
                     focal_length_m: float, f_number: float):
    """[SEED001] Eq. 6: P_a = E alpha p^2 A_a / (pi f^2), power from one
    pixel's footprint on a Lambertian target reaching the aperture."""
    return (np.asarray(irradiance_w_per_m2) * np.asarray(albedo) / math.pi
            * pixel_etendue_m2_sr(pixel_pitch_x_m, pixel_pitch_y_m, focal_length_m, f_number))


def electrons_per_joule(wavelength_nm, quantum_efficiency, filter_transmission, lens_transmission):
    """[SEED001] Eq. 7 per unit power: QE BBP BL / E_photon [e- J^-1]."""
    return (np.asarray(quantum_efficiency) * np.asarray(filter_transmission)
            * np.asarray(lens_transmission) / photon_energy_j(wavelength_nm))


def gaussian_line_shape_per_nm(wavelength_nm, centre_nm: float, fwhm_nm: float):
    """Normalised Gaussian laser line g(lambda) [nm^-1], integral 1."""
    sigma = fwhm_nm / (2.0 * math.sqrt(2.0 * math.log(2.0)))
    x = (np.asarray(wavelength_nm, float) - centre_nm) / sigma
    return np.exp(-0.5 * x**2) / (sigma * math.sqrt(2.0 * math.pi))


def line_grid_nm(centre_nm: float, fwhm_nm: float, samples: int = 401) -> np.ndarray:
    """Wavelength grid covering +/- 4 FWHM of a laser line."""
    return np.linspace(centre_nm - 4 * fwhm_nm, centre_nm + 4 * fwhm_nm, samples)


def beam_power_w(power_w: float, grating_efficiency: float, optics_efficiency: float, beam_count: int) -> float:
    """Power of one of N equal beams: P eta_grating eta_optics / N ([SEED001] Sec II)."""
    return power_w * grating_efficiency * optics_efficiency / beam_count


def beam_radius_m(waist_radius_m: float, divergence_rad: float, distance_m: float) -> float:
    """1/e^2 radius of a Gaussian beam, w(z) = sqrt(w0^2 + (theta z)^2)
    (far-field form with half-angle divergence theta)."""
    return math.hypot(waist_radius_m, divergence_rad * distance_m)


def gaussian_peak_irradiance_w_per_m2(power_w: float, radius_x_m: float, radius_y_m: float) -> float:
    """Peak irradiance of an elliptical Gaussian spot, I0 = 2 P / (pi w_x w_y).

    With w = 0.5 mm this gives [SEED001]'s 546 W/m^2 (35 beams) and
    1273 W/m^2 (15 beams).
    """
    return 2.0 * power_w / (math.pi * radius_x_m * radius_y_m)


def gaussian_box_average_irradiance_w_per_m2(power_w: float, radius_x_m: float, radius_y_m: float,
                                             box_x_m: float, box_y_m: float) -> float:
    """Mean irradiance of a centred Gaussian spot over a box (one pixel's
    footprint): P erf(a/(sqrt2 w_x)) erf(b/(sqrt2 w_y)) / (4 a b), a, b
    half-sides. Tends to the peak for small boxes and to P / area for
    spots smaller than the box."""
    ax, ay = box_x_m / 2.0, box_y_m / 2.0
    # Intensity ~ exp(-2 x^2 / w^2): sigma = w / 2.
    fx = erf(ax * math.sqrt(2.0) / radius_x_m)
    fy = erf(ay * math.sqrt(2.0) / radius_y_m)
    return power_w * fx * fy / (box_x_m * box_y_m)


def led_irradiance_w_per_m2(count: int, radiant_intensity_w_per_sr: float, distance_m: float) -> float:
    """On-axis irradiance of an LED bank, E = n I / d^2 ([SEED001] Sec II)."""
    return count * radiant_intensity_w_per_sr / distance_m**2


def contrast_ratio(laser_rate_e_per_s: float, sun_rate_e_per_s: float) -> float:
    """[SEED000] Eq. 1: (L_laser + L_sun) / L_sun, with both pixel signals
    from Eq. 2-3 as photo-electron rates; infinite with no Sun."""
    if sun_rate_e_per_s <= 0:
        return math.inf
    return (laser_rate_e_per_s + sun_rate_e_per_s) / sun_rate_e_per_s


def integrate(values, wavelength_nm) -> float:
    """Trapezoidal integral over wavelength [nm]."""
    return float(np.trapezoid(values, wavelength_nm))
