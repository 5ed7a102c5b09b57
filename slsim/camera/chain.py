"""The detector chain's stages and their composition (see package doc)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slsim.config.models import Scene, Stages
from slsim.physics.sensor import scene_dark_current_e_per_s, system_gain_dn_per_e


@dataclass(frozen=True)
class DetectorModel:
    """Resolved detector numbers (SI, electrons, DN)."""

    full_well_e: float
    read_noise_e: float
    dark_current_e_per_s: float
    gain_dn_per_e: float
    black_offset_dn: float
    adc_bits: int
    prnu: float
    dsnu: float
    hot_pixel_fraction: float
    hot_pixel_dark_current_e_per_s: float
    fixed_pattern_seed: int
    stages: Stages

    @property
    def max_dn(self) -> int:
        return 2**self.adc_bits - 1

    @classmethod
    def from_scene(cls, scene: Scene) -> "DetectorModel":
        s, det = scene.camera.sensor, scene.camera.detector
        return cls(s.full_well_e, s.read_noise_e, scene_dark_current_e_per_s(scene), system_gain_dn_per_e(scene),
                   det.black_offset_dn, s.adc_bits,
                   det.prnu, det.dsnu, det.hot_pixel_fraction, det.hot_pixel_dark_current_e_per_s,
                   det.fixed_pattern_seed, det.stages)


@dataclass(frozen=True)
class FixedPattern:
    """Per-pixel fixed patterns of one sensor: gain (PRNU), dark current
    (DSNU) and the hot-pixel mask."""

    gain: np.ndarray
    dark_e_per_s: np.ndarray
    hot: np.ndarray


def fixed_pattern(model: DetectorModel, shape: tuple[int, int]) -> FixedPattern:
    """The sensor's PRNU gain map (mean 1, std ``prnu``) and dark-current
    map (mean D(T), std ``dsnu`` D(T), hot pixels at their own rate), drawn
    from ``fixed_pattern_seed`` so every frame of a sensor shares them."""
    rng = np.random.default_rng([model.fixed_pattern_seed, 0x5EED])
    gain = 1.0 + model.prnu * rng.standard_normal(shape) if model.prnu else np.ones(shape)
    dark = model.dark_current_e_per_s * (1.0 + model.dsnu * rng.standard_normal(shape)) if model.dsnu else \
        np.full(shape, model.dark_current_e_per_s)
    hot = rng.random(shape) < model.hot_pixel_fraction if model.hot_pixel_fraction else np.zeros(shape, bool)
    return FixedPattern(np.clip(gain, 0.0, None), np.clip(dark, 0.0, None), hot)


def dark_current_map(model: DetectorModel, pattern: FixedPattern, hot_pixels: bool):
    """Dark current per pixel [e-/s]: DSNU map, hot pixels at their own
    rate when that stage is on; a scalar when the sensor is uniform."""
    with_hot = hot_pixels and pattern.hot.any()
    if not model.dsnu and not with_hot:
        return model.dark_current_e_per_s
    dark = pattern.dark_e_per_s
    return np.where(pattern.hot, model.hot_pixel_dark_current_e_per_s, dark) if with_hot else dark


# --------------------------------------------------------------------------- stages
def photo_electrons_mean(rate_e_per_s: np.ndarray, exposure_s: float, gain_map: np.ndarray | None) -> np.ndarray:
    """Exposure and PRNU: mean photo-electrons, rate x t x per-pixel gain."""
    mean = np.asarray(rate_e_per_s, np.float64) * exposure_s
    return mean * gain_map if gain_map is not None else mean


def dark_charge_mean(dark_e_per_s: np.ndarray, exposure_s: float) -> np.ndarray:
    """Mean dark charge over the exposure, D(T) x t per pixel (DSNU, hot pixels)."""
    return dark_e_per_s * exposure_s


def shot_noise(mean_e: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Shot noise: Poisson with the mean charge. Photo-electrons and dark
    electrons are drawn together -- a sum of independent Poisson variables
    is Poisson with the summed mean -- one draw per pixel."""
    return rng.poisson(mean_e)


def bloom_columns(charge_e: np.ndarray, full_well_e: float, max_iterations: int = 10_000) -> tuple[np.ndarray, float]:
    """Full-well clipping with blooming along CCD columns.

    Charge above the full well spills half up and half down the column,
    repeatedly, until no pixel holds more than the full well. Charge is
    conserved except what spills off the top or bottom of the array,
    which is returned as the second value [e-]."""
    cols = np.flatnonzero((charge_e > full_well_e).any(axis=0))
    if cols.size == 0:
        return charge_e, 0.0
    q = np.array(charge_e, np.float64)
    lost = 0.0
    sub = q[:, cols]
    for _ in range(max_iterations):
        excess = np.clip(sub - full_well_e, 0.0, None)
        if not excess.any():
            break
        sub -= excess
        half = excess / 2
        lost += half[0].sum() + half[-1].sum()
        sub[1:] += half[:-1]
        sub[:-1] += half[1:]
    q[:, cols] = sub
    return q, lost


def read_noise(charge_e: np.ndarray, sigma_e: float, rng: np.random.Generator) -> np.ndarray:
    """Gaussian read noise of ``sigma_e`` electrons (EMVA sigma_d)."""
    return charge_e + rng.normal(0.0, sigma_e, charge_e.shape)


def to_dn(charge_e: np.ndarray, gain_dn_per_e: float, offset_dn: float) -> np.ndarray:
    """System gain K and black offset: y = K q + offset [DN, continuous]."""
    return gain_dn_per_e * charge_e + offset_dn


def adc(signal_dn: np.ndarray, bits: int) -> np.ndarray:
    """N-bit ADC: round to the nearest code, saturate to [0, 2^N - 1]."""
    return np.clip(np.floor(signal_dn + 0.5), 0, 2**bits - 1).astype(np.uint16)


# --------------------------------------------------------------------------- chain
@dataclass(frozen=True)
class Frame:
    """One exposed frame: DN codes and the charge read out [e-]."""

    dn: np.ndarray
    electrons: np.ndarray
    exposure_s: float
    charge_lost_e: float


def expose(rate_e_per_s: np.ndarray, exposure_s: float, model: DetectorModel, rng: np.random.Generator,
           pattern: FixedPattern | None = None) -> Frame:
    """Run the detector chain on a photo-electron-rate image."""
    if exposure_s < 0:
        raise ValueError(f"exposure_s must be >= 0 (got {exposure_s})")
    st = model.stages
    pattern = pattern or fixed_pattern(model, np.shape(rate_e_per_s))
    q = photo_electrons_mean(rate_e_per_s, exposure_s, pattern.gain if (st.prnu and model.prnu) else None)
    if st.dark_current:
        q += dark_charge_mean(dark_current_map(model, pattern, st.hot_pixels), exposure_s)
    if st.photon_shot_noise:
        q = shot_noise(q, rng)
    lost = 0.0
    if st.full_well:
        if st.blooming:
            q, lost = bloom_columns(q, model.full_well_e)
        else:
            lost = float(np.clip(q - model.full_well_e, 0, None).sum())
            q = np.minimum(q, model.full_well_e)
    electrons = q
    if st.read_noise:
        q = read_noise(q, model.read_noise_e, rng)  # a new array: ``electrons`` keeps the charge
    y = to_dn(q, model.gain_dn_per_e, model.black_offset_dn)
    dn = adc(y, model.adc_bits) if st.adc else y
    return Frame(dn, electrons, exposure_s, lost)
