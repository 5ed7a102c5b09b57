"""Spectral data: curves with provenance, solar spectra and line shapes.

Every curve is a colour-science :class:`~colour.SpectralDistribution` with
linear interpolation and an explicit out-of-range rule, loaded by name from
``spectra/`` (see :func:`load_curve`). Wavelengths are in nm throughout.
"""

from slsim.spectral.registry import (
    Curve,
    SpectrumError,
    available_curves,
    constant_curve,
    load_curve,
    resolve_curve,
    shifted_curve,
    spectra_dir,
)

__all__ = [
    "Curve",
    "SpectrumError",
    "available_curves",
    "constant_curve",
    "load_curve",
    "resolve_curve",
    "shifted_curve",
    "spectra_dir",
]
