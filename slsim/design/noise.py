"""Detector noise budget (seed 001 Sec II, after Janesick [35]).

All quantities in electrons (e-) unless the name says otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


def dark_current_e_per_s(reference_e_per_s: float, temperature_c: float, reference_temperature_c: float,
                         doubling_temperature_c: float) -> float:
    """Dark current at ``temperature_c``: D_ref 2^((T - T_ref) / T_double)."""
    return reference_e_per_s * 2.0 ** ((temperature_c - reference_temperature_c) / doubling_temperature_c)


def quantisation_noise_e(full_well_e: float, adc_bits: int) -> float:
    """ADC quantisation noise with full well mapped to full scale,
    FW / (2^N sqrt(12)) (seed 001: 1e5 / (2^8 sqrt 12) = 113 e-)."""
    return full_well_e / (2**adc_bits * math.sqrt(12.0))


def exposure_to_full_well_s(full_well_e: float, total_rate_e_per_s: float) -> float:
    """Exposure that fills the well: FW / sum of rates (seed 001: 11.5 ms)."""
    return math.inf if total_rate_e_per_s <= 0 else full_well_e / total_rate_e_per_s


@dataclass(frozen=True)
class NoiseBudget:
    """Noise terms for one pixel at one exposure [e-]."""

    signal_e: float
    shot_e: float
    read_e: float
    quantisation_e: float
    dark_e: float

    @property
    def total_e(self) -> float:
        return math.sqrt(self.shot_e**2 + self.read_e**2 + self.quantisation_e**2 + self.dark_e**2)

    @property
    def snr(self) -> float:
        """S / sqrt(shot^2 + read^2 + quantisation^2 + dark^2) (seed 001: 297)."""
        return self.signal_e / self.total_e if self.total_e > 0 else math.inf


def noise_budget(signal_rate_e_per_s: float, exposure_s: float, read_noise_e: float, full_well_e: float,
                 adc_bits: int, dark_rate_e_per_s: float) -> NoiseBudget:
    """Shot, read, quantisation and dark noise of a pixel collecting
    ``signal_rate_e_per_s`` for ``exposure_s``; the signal clips at full well.

    Shot noise is Poisson, sqrt(S); dark noise is the shot noise of the
    dark charge, sqrt(D t).
    """
    signal = min(signal_rate_e_per_s * exposure_s, full_well_e)
    return NoiseBudget(
        signal_e=signal,
        shot_e=math.sqrt(signal),
        read_e=read_noise_e,
        quantisation_e=quantisation_noise_e(full_well_e, adc_bits),
        dark_e=math.sqrt(dark_rate_e_per_s * exposure_s),
    )
