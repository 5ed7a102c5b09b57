"""Load spectral curves by name, with their provenance.

Curves live in ``spectra/<name>.csv`` at the project root (or in the
directory named by the ``SLSIM_SPECTRA_DIR`` environment variable). Each
file starts with ``#``-comment header lines ``key: value`` -- at least
``source``, ``units``, ``method`` and ``extrapolation`` (``zero`` or
``constant``) -- followed by a ``wavelength_nm,value`` table with strictly
increasing, positive wavelengths and finite, non-negative values. Files
must be UTF-8; every fault is a :class:`SpectrumError` naming the file and
its line. An unknown name says so when the spectra directory itself is
missing or empty (a wrong ``SLSIM_SPECTRA_DIR``).

Names of the form ``cie:<illuminant>`` resolve to colour-science's CIE
datasets (e.g. ``cie:LED-B3``, the CIE 15:2018 phosphor-converted white
LED), returned as relative spectra.
"""

from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

REQUIRED_HEADER_KEYS = ("source", "units", "method", "extrapolation")


class SpectrumError(ValueError):
    """A spectral curve is missing or malformed."""


def spectra_dir() -> Path:
    """Directory holding the project's spectral CSV files."""
    override = os.environ.get("SLSIM_SPECTRA_DIR")
    if override:
        return Path(override)
    return Path(__file__).resolve().parents[2] / "spectra"


@dataclass(frozen=True)
class Curve:
    """A named spectral curve: ``value(wavelength_nm)`` plus provenance.

    ``sd`` is the colour-science spectral distribution backing the curve;
    calling the curve evaluates it (linear interpolation, the declared
    out-of-range rule) at any wavelengths in nm.
    """

    name: str
    sd: object = field(repr=False)
    metadata: Mapping[str, str] = field(default_factory=dict)

    @property
    def wavelengths_nm(self) -> np.ndarray:
        return np.asarray(self.sd.wavelengths, dtype=float)

    @property
    def values(self) -> np.ndarray:
        return np.asarray(self.sd.values, dtype=float)

    @property
    def units(self) -> str:
        return self.metadata.get("units", "")

    def __call__(self, wavelength_nm) -> np.ndarray:
        wl = np.atleast_1d(np.asarray(wavelength_nm, dtype=float))
        out = np.asarray(self.sd[wl], dtype=float)
        return out if np.ndim(wavelength_nm) else out.reshape(())


def make_sd(wavelengths_nm, values, name: str, extrapolation: str):
    """A colour-science spectral distribution with linear interpolation and
    the out-of-range rule ``extrapolation`` (``zero`` or ``constant``)."""
    import colour

    if extrapolation == "zero":
        ext = {"method": "Constant", "left": 0.0, "right": 0.0}
    elif extrapolation == "constant":
        ext = {"method": "Constant", "left": None, "right": None}
    else:
        raise SpectrumError(f"{name}: extrapolation must be 'zero' or 'constant', got {extrapolation!r}")
    return colour.SpectralDistribution(
        np.asarray(values, float),
        np.asarray(wavelengths_nm, float),
        name=name,
        interpolator=colour.LinearInterpolator,
        extrapolator=colour.Extrapolator,
        extrapolator_kwargs=ext,
    )


def shifted_curve(curve: Curve, shift_nm: float) -> Curve:
    """``curve`` moved by ``shift_nm`` along the wavelength axis, same
    shape (a band-pass filter bought for another laser line)."""
    if not shift_nm:
        return curve
    extrapolation = curve.metadata.get("extrapolation", "zero")
    sd = make_sd(curve.wavelengths_nm + shift_nm, curve.values, f"{curve.name}+{shift_nm:g}nm",
                 "zero" if extrapolation == "zero" else "constant")
    return Curve(sd.name, sd, {**curve.metadata, "method": f"{curve.name} moved by {shift_nm:g} nm"})


def constant_curve(value: float, name: str | None = None, units: str = "1") -> Curve:
    """A spectrally flat curve (e.g. a grey albedo given as a number)."""
    name = name or f"constant {value:g}"
    sd = make_sd([1.0, 1e5], [value, value], name, "constant")
    return Curve(name, sd, {"source": "scene file", "units": units,
                            "method": "spectrally flat", "extrapolation": "constant"})


def _read_text(path: Path) -> str:
    """The file's text as UTF-8; a read or decoding failure is a
    :class:`SpectrumError` naming the file (and the line of a bad byte)."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise SpectrumError(f"{path}: cannot read: {exc.strerror or exc}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise SpectrumError(f"{path}:{line}: not UTF-8 text (byte 0x{data[exc.start]:02x}); "
                            f"save the file as UTF-8") from None


def read_curve_csv(path: Path) -> Curve:
    """Read one ``spectra/*.csv`` file, checking its header and table.

    Every number must be finite, wavelengths positive and strictly
    increasing, values non-negative; a fault names the file and its line.
    """
    path = Path(path)
    meta: dict[str, str] = {}
    rows: list[tuple[float, float]] = []
    seen_columns = False
    prev_wl = None
    for lineno, raw in enumerate(_read_text(path).splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            key, sep, value = line[1:].partition(":")
            if sep:
                meta[key.strip()] = value.strip()
            continue
        if not seen_columns:
            if line.replace(" ", "") != "wavelength_nm,value":
                raise SpectrumError(f"{path}:{lineno}: expected column line 'wavelength_nm,value'")
            seen_columns = True
            continue
        try:
            wl, val = (float(x) for x in line.split(","))
        except ValueError:
            raise SpectrumError(f"{path}:{lineno}: expected two numbers, got {line!r}") from None
        if not (math.isfinite(wl) and math.isfinite(val)):
            raise SpectrumError(f"{path}:{lineno}: numbers must be finite (no NaN or inf), got {line!r}")
        if wl <= 0:
            raise SpectrumError(f"{path}:{lineno}: wavelength must be positive, got {wl:g} nm")
        if val < 0:
            raise SpectrumError(f"{path}:{lineno}: value must not be negative, got {val:g}")
        if prev_wl is not None and wl <= prev_wl:
            raise SpectrumError(f"{path}:{lineno}: wavelengths must increase strictly "
                                f"({wl:g} nm after {prev_wl:g} nm)")
        prev_wl = wl
        rows.append((wl, val))
    missing = [k for k in REQUIRED_HEADER_KEYS if k not in meta]
    if missing:
        raise SpectrumError(f"{path}: header lacks {', '.join(missing)}")
    if len(rows) < 2:
        raise SpectrumError(f"{path}: needs at least two rows")
    table = np.array(rows)
    sd = make_sd(table[:, 0], table[:, 1], path.stem, meta["extrapolation"])
    return Curve(path.stem, sd, meta)


def available_curves() -> list[str]:
    """Names :func:`load_curve` accepts: CSV stems plus ``cie:`` datasets."""
    names = sorted(p.stem for p in spectra_dir().glob("*.csv"))
    return names + [f"cie:{k}" for k in _cie_names()]


def _cie_names() -> list[str]:
    # The CIE 15:2018 LED illuminants are the ones slsim scenes use; listing
    # them without importing colour keeps error messages cheap.
    return ["LED-B1", "LED-B2", "LED-B3", "LED-B4", "LED-B5", "LED-BH1", "LED-RGB1", "LED-V1", "LED-V2"]


@functools.lru_cache(maxsize=None)
def load_curve(name: str) -> Curve:
    """Load a curve by name; a wrong name lists the valid ones."""
    if name.startswith("cie:"):
        import colour

        key = name[4:]
        if key not in colour.SDS_ILLUMINANTS:
            raise SpectrumError(f"unknown CIE dataset {key!r}; known: {', '.join(_cie_names())}")
        src = colour.SDS_ILLUMINANTS[key]
        sd = make_sd(src.wavelengths, src.values, name, "zero")
        return Curve(name, sd, {"source": f"CIE 15:2018 illuminant {key}, via colour-science",
                                "units": "relative spectral power", "method": "tabulated",
                                "extrapolation": "zero"})
    path = spectra_dir() / f"{name}.csv"
    if not path.is_file():
        known = ", ".join(available_curves())
        raise SpectrumError(f"unknown spectrum {name!r}{_spectra_dir_fault()}; known: {known}")
    return read_curve_csv(path)


def _spectra_dir_fault() -> str:
    """Why the spectra directory itself may be the cause of an unknown
    name ('' when it exists and holds CSV files)."""
    folder = spectra_dir()
    where = (f"SLSIM_SPECTRA_DIR={os.environ['SLSIM_SPECTRA_DIR']}" if os.environ.get("SLSIM_SPECTRA_DIR")
             else f"the spectra directory {folder}")
    if not folder.is_dir():
        problem = "does not exist"
    elif not any(folder.glob("*.csv")):
        problem = "holds no .csv files"
    else:
        return ""
    hint = " (unset it to use the shipped spectra/)" if os.environ.get("SLSIM_SPECTRA_DIR") else ""
    return f" ({where} {problem}{hint})"


def resolve_curve(ref: float | str, units: str = "1") -> Curve:
    """A curve from a scene-file reference: a number (flat) or a name."""
    if isinstance(ref, (int, float)):
        return constant_curve(float(ref), units=units)
    return load_curve(ref)
