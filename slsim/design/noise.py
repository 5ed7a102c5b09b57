"""Detector noise budget ([SEED001] Sec II, after [JANESICK2001]).

All quantities in electrons (e-) unless the name says otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from slsim.physics.sensor import quantisation_noise_e


def exposure_to_full_well_s(full_well_e: float, total_rate_e_per_s: float) -> float:
    """Exposure that fills the well: FW / sum of rates ([SEED001]: 11.5 ms)."""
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
        """S / sqrt(shot^2 + read^2 + quantisation^2 + dark^2) ([SEED001]: 297)."""
        return self.signal_e / self.total_e if self.total_e > 0 else math.inf


def noise_budget(signal_rate_e_per_s: float, exposure_s: float, read_noise_e: float, full_well_e: float,
                 gain_dn_per_e: float, dark_rate_e_per_s: float) -> NoiseBudget:
    """Shot, read, quantisation and dark noise of a pixel collecting
    ``signal_rate_e_per_s`` for ``exposure_s``; the signal clips at full well.

    Shot noise is Poisson, sqrt(S); dark noise is the shot noise of the
    dark charge, sqrt(D t); quantisation noise is one code step 1/K over
    sqrt(12) at the system gain ``gain_dn_per_e``.
    """
    signal = min(signal_rate_e_per_s * exposure_s, full_well_e)
    return NoiseBudget(
        signal_e=signal,
        shot_e=math.sqrt(signal),
        read_e=read_noise_e,
        quantisation_e=quantisation_noise_e(gain_dn_per_e),
        dark_e=math.sqrt(dark_rate_e_per_s * exposure_s),
    )
