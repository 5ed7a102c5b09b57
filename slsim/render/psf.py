"""The optics' PSF on rendered passes (the physics: :mod:`slsim.physics.psf`).

Every pass is convolved with its own PSF: the Airy pattern of the lens at
the pass's spectral band (the film's SRF x light spectrum), the Gaussian
blurs of ``camera.psf``, and the pixel aperture. Where it happens:

* laser windows are rendered ``supersample`` (k) times finer in each axis
  on the square render grid; each window keeps only the fine pixels it
  owns (those nearer its centre than any other window's, so overlapping
  windows count their light once), is convolved with the kernel at the
  fine pitch and binned k x k. A 1-2 px dot is integrated over the pixel
  exactly this way; a render at the pixel pitch would already have
  averaged the dot's structure inside each pixel;
* ambient passes and full-frame laser passes are convolved at the pixel
  pitch with the pixel-integrated kernel (exact for light that is
  constant over each pixel: ambient light is smooth at that scale);
* with ``camera.speckle``, laser windows are imaged coherently instead
  (:mod:`slsim.physics.speckle`: the Airy part comes from the pupil's
  amplitude transfer), then the Gaussian blurs, then binned.
  Ambient frames are padded by reflection (the scene beyond the frame
  sends light in as the frame sends it out); laser frames by zeros.

Kernels sum to one, so a pass's energy is unchanged except for light the
PSF spreads off the sensor. The PSF precedes the lens distortion (applied
to the pinhole passes after it), which is how a locally shift-invariant
PSF behaves in the distorted image.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from scipy.signal import fftconvolve

from slsim.config.models import Scene
from slsim.physics.optics import CameraModel
from slsim.physics.psf import OpticalPsf
from slsim.physics.speckle import speckle_image
from slsim.products.passes import projector_pass_name


@lru_cache(maxsize=64)
def _kernel(psf: OpticalPsf, pitch_x_m: float, pitch_y_m: float, tolerance: float,
            radius_px: tuple[int, int] | None):
    return psf.pixel_kernel(pitch_x_m, pitch_y_m, tolerance, radius_px=radius_px)


@dataclass
class PsfStage:
    """The PSF of each pass of one scene (see module doc)."""

    camera: CameraModel
    psfs: dict[str, OpticalPsf]
    supersample: int
    tolerance: float
    #: Laser groups imaged coherently (speckle): their wavelength [nm], and
    #: the Gaussian-only PSF that follows the coherent image.
    speckle_wavelength_nm: dict[str, float] = field(default_factory=dict)
    speckle_psfs: dict[str, OpticalPsf] = field(default_factory=dict)
    speckle_contrast: float = 1.0

    @classmethod
    def for_scene(cls, scene: Scene, camera: CameraModel, film_band: dict,
                  retuned: dict | None = None) -> "PsfStage | None":
        """The stage of ``scene`` (None when ``camera.psf`` is off);
        ``retuned`` maps retuned laser groups to their projectors."""
        cfg = scene.camera.psf
        if cfg is None or not cfg.active:
            return None
        psfs = {g: OpticalPsf.for_band(camera.f_number, wl, srf, cfg.diffraction, cfg.gaussian_sigma_m)
                for g, (wl, srf) in film_band.items()}
        stage = cls(camera, psfs, cfg.supersample, cfg.energy_tolerance)
        if scene.camera.speckle is not None:
            stage.speckle_contrast = scene.camera.speckle.contrast
            for g, p in [(projector_pass_name(p), p) for p in scene.projectors] + list((retuned or {}).items()):
                stage.speckle_wavelength_nm[g] = p.wavelength_nm
                stage.speckle_psfs[g] = OpticalPsf(camera.f_number, (), (), cfg.gaussian_sigma_m)
        return stage

    def reach_px(self, group: str) -> int:
        """Radius of ``group``'s kernel [px of p_x]: how far a dot's light spreads."""
        return int(math.ceil(self.psfs[group].radius_m(self.tolerance) / self.camera.pixel_pitch_x_m))

    def pixel_kernel(self, group: str) -> np.ndarray:
        """``group``'s kernel on the output pixel grid (pitches p_x, p_y)."""
        cam = self.camera  # the kernel's own radius for the tolerance
        return _kernel(self.psfs[group], cam.pixel_pitch_x_m, cam.pixel_pitch_y_m, self.tolerance, None)

    def fine_kernel(self, group: str) -> np.ndarray:
        """``group``'s kernel on the supersampled square render grid (pitch
        p_x / k), its radius a whole number of render pixels."""
        k, pitch = self.supersample, self.camera.pixel_pitch_x_m / self.supersample
        r = max(self.reach_px(group), 1) * k
        return _kernel(self.psfs[group], pitch, pitch, self.tolerance, (r, r))

    def blur_frame(self, group: str, image: np.ndarray, ambient: bool) -> np.ndarray:
        """A full frame at the pixel pitch through ``group``'s PSF (module doc)."""
        kernel = self.pixel_kernel(group)
        ry, rx = kernel.shape[0] // 2, kernel.shape[1] // 2
        mode = "reflect" if ambient else "constant"
        if ambient and (ry >= image.shape[0] or rx >= image.shape[1]):
            mode = "symmetric"
        padded = np.pad(image, ((ry, ry), (rx, rx)), mode=mode)
        # FFT round-off leaves ~1e-7 of the peak, of either sign, where the image is dark.
        return np.clip(fftconvolve(padded, kernel, mode="valid"), 0.0, None).astype(np.float32)

    def blur_window(self, group: str, fine_tile: np.ndarray) -> tuple[np.ndarray, int]:
        """A fine window tile (render rows x columns, k x finer) through the
        PSF, binned to the render grid: ``(tile, margin)`` with the tile
        ``margin`` render pixels larger than the window on every side."""
        kernel, k = self.fine_kernel(group), self.supersample
        margin = kernel.shape[0] // 2 // k
        out = np.clip(fftconvolve(fine_tile, kernel, mode="full"), 0.0, None)
        return bin_pixels(out, k), margin

    def speckle_window(self, group: str, fine_tile: np.ndarray, phases: np.ndarray) -> tuple[np.ndarray, int]:
        """A fine laser window imaged coherently (:func:`slsim.physics.speckle.speckle_image`)
        with surface ``phases``, then the Gaussian blurs, binned: ``(tile,
        margin)`` as :meth:`blur_window`."""
        k, pitch = self.supersample, self.camera.pixel_pitch_x_m / self.supersample
        margin = max(self.reach_px(group), 1)
        out = speckle_image(fine_tile, phases, pitch, self.speckle_wavelength_nm[group], self.camera.f_number,
                            self.speckle_contrast, pad=margin * k)
        gauss = self.speckle_psfs[group]
        if not gauss.is_identity:
            r = max(int(math.ceil(gauss.radius_m(self.tolerance) / pitch)), 1)
            kernel = _kernel(gauss, pitch, pitch, self.tolerance, (r, r))
            out = fftconvolve(out, kernel, mode="same")
        return bin_pixels(np.clip(out, 0.0, None), k), margin


def bin_pixels(fine: np.ndarray, k: int) -> np.ndarray:
    """The mean of each k x k block (the rate of a pixel k x k fine ones tile)."""
    if k == 1:
        return fine.astype(np.float32)
    h, w = fine.shape
    return fine.reshape(h // k, k, w // k, k).mean(axis=(1, 3)).astype(np.float32)


def ownership_masks(origins: list[tuple[float, float]], size: tuple[float, float],
                    shape: tuple[int, int]) -> list[np.ndarray]:
    """For windows of ``size`` (width, height) at ``origins`` (x0, y0) in a
    common frame, each sampled at ``shape`` (rows, columns) points at the
    centres of a regular grid over it: which of its points it owns -- the
    points inside it that are nearer its centre (Chebyshev distance) than
    any other window's that holds them, ties to the earlier window. The
    masks partition the union of the windows."""
    (width, height), (rows, cols) = size, shape
    sx, sy = (np.arange(cols) + 0.5) * width / cols, (np.arange(rows) + 0.5) * height / rows
    masks = []
    for k, (x0, y0) in enumerate(origins):
        xs, ys = x0 + sx, y0 + sy
        own = np.maximum(np.abs(xs - (x0 + width / 2))[None, :], np.abs(ys - (y0 + height / 2))[:, None])
        mask = np.ones((rows, cols), bool)
        for m, (xm, ym) in enumerate(origins):
            if m == k or abs(xm - x0) >= width or abs(ym - y0) >= height:
                continue
            inside = ((xs >= xm) & (xs < xm + width))[None, :] & ((ys >= ym) & (ys < ym + height))[:, None]
            other = np.maximum(np.abs(xs - (xm + width / 2))[None, :], np.abs(ys - (ym + height / 2))[:, None])
            mask &= ~(inside & ((other < own) | ((other == own) & (m < k))))
        masks.append(mask)
    return masks
