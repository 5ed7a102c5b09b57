"""Sensor figures that the closed-form budget and the detector chain share
(EMVA 1288 names [EMVA1288]; [SEED001] Sec II)."""

from __future__ import annotations

import math


def dark_current_e_per_s(reference_e_per_s: float, temperature_c: float, reference_temperature_c: float,
                         doubling_temperature_c: float) -> float:
    """Dark current at ``temperature_c``: D_ref 2^((T - T_ref) / T_double) [JANESICK2001]."""
    return reference_e_per_s * 2.0 ** ((temperature_c - reference_temperature_c) / doubling_temperature_c)


def adc_max_code(adc_bits: int) -> int:
    """The top code of an N-bit ADC, 2^N - 1 [DN]; codes are one DN apart."""
    return 2**adc_bits - 1


def full_scale_gain_dn_per_e(full_well_e: float, adc_bits: int) -> float:
    """System gain K that maps the full well onto the ADC's top code,
    K = (2^N - 1) / full well [DN/e-]: one code step is 1/K electrons."""
    return adc_max_code(adc_bits) / full_well_e


def quantisation_noise_e(gain_dn_per_e: float) -> float:
    """ADC quantisation noise in electrons: one code step 1/K, uniform,
    sigma_q = 1 / (K sqrt(12)) [EMVA1288].

    At the full-scale gain of [SEED001] (1e5 e- into 8 bits, K = 255 / 1e5)
    this is 1e5 / (255 sqrt 12) = 113.2 e- ([SEED001]: 113 e-).
    """
    return 1.0 / (gain_dn_per_e * math.sqrt(12.0))


def system_gain_dn_per_e(scene) -> float:
    """The scene's system gain K [DN/e-]: ``detector.system_gain_dn_per_e``
    or the full-scale gain, times ``detector.iso_gain``."""
    s, det = scene.camera.sensor, scene.camera.detector
    return (det.system_gain_dn_per_e or full_scale_gain_dn_per_e(s.full_well_e, s.adc_bits)) * det.iso_gain


def scene_dark_current_e_per_s(scene) -> float:
    """The scene sensor's mean dark current at its operating temperature."""
    s = scene.camera.sensor
    return dark_current_e_per_s(s.dark_current_e_per_s, s.temperature_c, s.dark_reference_temperature_c,
                                s.dark_doubling_temperature_c)
