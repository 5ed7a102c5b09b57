"""How every modelled curve in ``spectra/`` is made (run to regenerate).

No public tabulation was found for the Apollo soils of [SEED000] Fig. 1, for
the Sony ICX267 QE curve, or for the PIXL filter, lens and CCD of [SEED001]
Fig. 5. Each is modelled here from published anchor values, and the CSV
header says so. ``python -m slsim.spectral.modelled [DIR]`` rewrites the
files; the test suite checks that the committed files equal this output.

Shapes between anchors are monotone cubic (PCHIP, :mod:`scipy`), so no
curve overshoots its anchors.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
from scipy.interpolate import PchipInterpolator


@dataclass(frozen=True)
class ModelledCurve:
    name: str
    source: str
    units: str
    method: str
    extrapolation: str
    wavelengths_nm: np.ndarray
    make: Callable[[np.ndarray], np.ndarray]

    def render(self) -> str:
        values = self.make(self.wavelengths_nm)
        lines = [f"# name: {self.name}", f"# source: {self.source}", f"# units: {self.units}",
                 f"# method: {self.method}", f"# extrapolation: {self.extrapolation}",
                 "wavelength_nm,value"]
        lines += [f"{w:g},{v:.6g}" for w, v in zip(self.wavelengths_nm, values)]
        return "\n".join(lines) + "\n"


def _pchip(anchors: dict[float, float], scale: float = 1.0) -> Callable[[np.ndarray], np.ndarray]:
    x = np.array(sorted(anchors))
    y = np.array([anchors[v] for v in x]) * scale
    f = PchipInterpolator(x, y, extrapolate=False)
    return lambda wl: np.clip(np.nan_to_num(f(wl), nan=0.0), 0.0, None)


def _flat(value: float) -> Callable[[np.ndarray], np.ndarray]:
    return lambda wl: np.full_like(wl, value, dtype=float)


def _gaussian_bandpass(centre_nm: float, fwhm_nm: float, peak: float, floor: float = 0.0):
    sigma = fwhm_nm / (2 * np.sqrt(2 * np.log(2)))
    return lambda wl: floor + (peak - floor) * np.exp(-0.5 * ((wl - centre_nm) / sigma) ** 2)


def _flat_top_bandpass(lo_nm: float, hi_nm: float, peak: float, out_of_band: float, edge_nm: float):
    """Top hat with raised-cosine edges of width ``edge_nm`` centred on lo/hi."""
    def f(wl):
        t = np.full_like(wl, out_of_band, dtype=float)
        for edge, rising in ((lo_nm, True), (hi_nm, False)):
            u = np.clip((wl - (edge - edge_nm / 2)) / edge_nm, 0.0, 1.0)
            ramp = 0.5 - 0.5 * np.cos(np.pi * u)
            ramp = ramp if rising else 1.0 - ramp
            t = np.where(np.abs(wl - edge) <= edge_nm / 2, out_of_band + (peak - out_of_band) * ramp, t)
        inside = (wl > lo_nm + edge_nm / 2) & (wl < hi_nm - edge_nm / 2)
        return np.where(inside, peak, t)
    return f


VIS_NIR = np.arange(300.0, 1201.0, 5.0)
LUNAR = np.arange(300.0, 3001.0, 10.0)
FINE = np.arange(300.0, 1200.5, 0.5)

# Relative response of an ICX267-class interline CCD (Sony ICX267AL data
# sheet, "spectral sensitivity characteristics" figure, read at 50 nm).
_ICX267_RELATIVE = {300: 0.0, 350: 0.10, 400: 0.45, 450: 0.80, 500: 0.97, 530: 1.00, 550: 0.98,
                    600: 0.88, 650: 0.74, 700: 0.58, 750: 0.44, 800: 0.32, 850: 0.22, 900: 0.14,
                    950: 0.08, 1000: 0.04, 1050: 0.015, 1100: 0.0, 1200: 0.0}
# PIXL microASC CCD: [SEED001] Fig. 5 (bottom) and text, "QE of 65% at the
# peak around 500 nm", shape read from the figure.
_PIXL_QE = {300: 0.0, 350: 0.15, 400: 0.42, 450: 0.60, 500: 0.65, 550: 0.63, 600: 0.58, 650: 0.51,
            700: 0.44, 750: 0.37, 800: 0.30, 850: 0.23, 900: 0.16, 950: 0.09, 1000: 0.045,
            1050: 0.015, 1100: 0.0, 1200: 0.0}
# Multi-coated glass lens: ~92 % across the visible, UV cut-off of the glass
# and coatings below 400 nm, slow decline of the AR coating in the NIR.
_LENS = {300: 0.0, 340: 0.10, 370: 0.55, 400: 0.85, 450: 0.92, 700: 0.92, 900: 0.88,
         1000: 0.85, 1100: 0.80, 1200: 0.76}
# PIXL lens: a miniature F/16 lens whose AR coatings are optimised for the
# 832 nm laser band (assumed): ~92 % at the laser, lower across the visible
# where NIR-centred coatings reflect more. [SEED001] Fig. 5 (top) shows lens
# and filter together; no separate lens curve is published.
_LENS_PIXL = {300: 0.0, 350: 0.15, 400: 0.55, 500: 0.65, 600: 0.72, 700: 0.82, 800: 0.90, 832: 0.92,
              900: 0.91, 1000: 0.87, 1100: 0.82, 1200: 0.78}
# Lunar soils: reflectance factor anchors read from published laboratory
# spectra (Pieters et al., Lunar Soil Characterization Consortium; RELAB)
# as reproduced in [SEED000] Fig. 1. 12001: Apollo 12 mare soil; 14163:
# Apollo 14 Fra Mauro soil; 67641: Apollo 16 immature highland soil (North
# Ray crater). Red-sloped, with the weak 1 um pyroxene/glass band.
_SOIL_12001 = {300: 0.045, 400: 0.065, 500: 0.080, 600: 0.093, 750: 0.110, 900: 0.121, 1000: 0.125,
               1100: 0.131, 1300: 0.146, 1500: 0.160, 2000: 0.190, 2500: 0.215, 3000: 0.230}
_SOIL_14163 = {300: 0.070, 400: 0.100, 500: 0.122, 600: 0.138, 750: 0.160, 900: 0.175, 1000: 0.180,
               1100: 0.188, 1300: 0.207, 1500: 0.225, 2000: 0.262, 2500: 0.292, 3000: 0.310}
_SOIL_67641 = {300: 0.150, 400: 0.215, 500: 0.262, 600: 0.292, 750: 0.330, 900: 0.345, 1000: 0.340,
               1100: 0.350, 1300: 0.372, 1500: 0.390, 2000: 0.420, 2500: 0.440, 3000: 0.450}

_MODELLED_SOIL = ("modelled: PCHIP through reflectance anchors read from published laboratory "
                  "spectra; not a measurement (no public tabulation was found)")

CURVES: tuple[ModelledCurve, ...] = (
    ModelledCurve("qe_icx267", "Sony ICX267AL data sheet relative response (figure, read at 50 nm) "
                  "scaled to an assumed 45 % peak QE (typical of 4.65 um interline CCDs)",
                  "electrons per photon", "modelled: PCHIP through anchors", "zero", VIS_NIR,
                  _pchip(_ICX267_RELATIVE, 0.45)),
    ModelledCurve("qe_pixl_ccd", "seed 001 Sec II and Fig. 5: PIXL microASC CCD, 65 % peak near 500 nm",
                  "electrons per photon", "modelled: PCHIP through anchors read from the figure",
                  "zero", VIS_NIR, _pchip(_PIXL_QE)),
    ModelledCurve("lens_multicoated", "generic multi-coated machine-vision lens (glass UV cut-off, "
                  "visible AR coating); seed 001 Fig. 5 top for the PIXL lens",
                  "transmittance", "modelled: PCHIP through anchors", "zero", VIS_NIR, _pchip(_LENS)),
    ModelledCurve("lens_pixl_nir_coated", "assumed NIR-optimised miniature lens for the 832 nm "
                  "PIXL laser band; seed 001 Fig. 5 top shows lens and filter together",
                  "transmittance", "modelled: PCHIP through anchors", "zero", VIS_NIR, _pchip(_LENS_PIXL)),
    ModelledCurve("filter_bumper_660nm", "seed 000 Sec III: Gaussian-shaped pass band ~100 nm wide "
                  "centred on the 660 nm laser; 90 % peak transmission assumed",
                  "transmittance", "modelled: Gaussian, FWHM 100 nm, peak 0.90", "zero", FINE,
                  _gaussian_bandpass(660.0, 100.0, 0.90)),
    ModelledCurve("filter_pixl_832nm", "seed 001 Sec II: pass band +/-10 nm around 832 nm, other "
                  "wavelengths attenuated to 10 %; 90 % in-band transmission assumed",
                  "transmittance", "modelled: flat top 822-842 nm, raised-cosine 2 nm edges, "
                  "0.10 out of band", "constant", FINE,
                  _flat_top_bandpass(822.0, 842.0, 0.90, 0.10, 2.0)),
    ModelledCurve("lunar_soil_12001", "Apollo 12 soil 12001 (mare); seed 000 Fig. 1", "reflectance",
                  _MODELLED_SOIL, "constant", LUNAR, _pchip(_SOIL_12001)),
    ModelledCurve("lunar_soil_14163", "Apollo 14 soil 14163 (Fra Mauro); seed 000 Fig. 1", "reflectance",
                  _MODELLED_SOIL, "constant", LUNAR, _pchip(_SOIL_14163)),
    ModelledCurve("lunar_soil_67641", "Apollo 16 soil 67641 (immature highland); seed 000 Fig. 1",
                  "reflectance", _MODELLED_SOIL, "constant", LUNAR, _pchip(_SOIL_67641)),
    ModelledCurve("terrain_pea_gravel", "seed 000 Sec V: NASA Ames Roverscape, average surface albedo 8 %",
                  "reflectance", "modelled: spectrally flat 0.08 (no spectrum published)", "constant",
                  np.array([300.0, 3000.0]), _flat(0.08)),
    ModelledCurve("rock_dark_10pct", "seed 000 Sec V: obstacle albedos from <10 % to 33 %", "reflectance",
                  "modelled: spectrally flat 0.10", "constant", np.array([300.0, 3000.0]), _flat(0.10)),
    ModelledCurve("rock_grey_20pct", "seed 000 Sec V: obstacle albedos from <10 % to 33 %", "reflectance",
                  "modelled: spectrally flat 0.20", "constant", np.array([300.0, 3000.0]), _flat(0.20)),
    ModelledCurve("rock_bright_33pct", "seed 000 Sec V: obstacle albedos from <10 % to 33 %", "reflectance",
                  "modelled: spectrally flat 0.33", "constant", np.array([300.0, 3000.0]), _flat(0.33)),
    ModelledCurve("basalt_saddleback_25pct", "seed 001 Sec II: average target albedo 0.25 [34]",
                  "reflectance", "modelled: spectrally flat 0.25", "constant",
                  np.array([300.0, 3000.0]), _flat(0.25)),
)


def write_all(directory: Path) -> list[Path]:
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for curve in CURVES:
        path = directory / f"{curve.name}.csv"
        path.write_text(curve.render())
        paths.append(path)
    return paths


if __name__ == "__main__":  # pragma: no cover - maintenance entry point
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parents[2] / "spectra"
    for p in write_all(target):
        print(p)
