"""The Cramér-Rao lower bound on a spot's position from its pixels.

Each pixel k of a spot at (x0, y0) collects a Poisson number of
photo-electrons of mean mu_k(x0, y0) on a background b_k (sky, dark
current), read with Gaussian noise sigma_r. With the usual Poisson plus
Gaussian approximation (variance mu_k + b_k + sigma_r^2), the Fisher
information about theta = (x0, y0) is

    F_ij = sum_k (d mu_k / d theta_i)(d mu_k / d theta_j) / (mu_k + b_k + sigma_r^2),

and no unbiased centroid can do better than sqrt((F^-1)_ii) [px] on each
axis [MORTENSEN2010, Eq. 4-5; OBER2004]. The spot's mean image comes
from any model of it -- a rendered noise-free pass shifted by sub-pixel
amounts, or :func:`gaussian_spot` -- so the bound includes the PSF and the
pixel size of the camera that saw it.

[MORTENSEN2010] Mortensen, Churchman, Spudich & Flyvbjerg (2010), Nature
Methods 7, 377: "Optimized localization analysis for single-molecule
tracking and super-resolution microscopy".
[OBER2004] Ober, Ram & Ward (2004), Biophys. J. 86, 1185.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from scipy.special import erf, ndtr


def gaussian_spot(shape: tuple[int, int], centre_px: tuple[float, float], sigma_px: float,
                  electrons: float) -> np.ndarray:
    """Mean electrons per pixel of a circular Gaussian spot of ``electrons``
    in total, integrated over each pixel exactly (erf differences); pixel
    (i, j) spans [j, j + 1) x [i, i + 1), centres at + 0.5."""
    rows, cols = shape
    x0, y0 = centre_px
    s = np.sqrt(2.0) * sigma_px
    ex = erf((np.arange(cols + 1) - x0) / s)
    ey = erf((np.arange(rows + 1) - y0) / s)
    return electrons * np.outer(np.diff(ey), np.diff(ex)) / 4.0


def quantised_information(mean_dn: np.ndarray, sigma_dn: np.ndarray) -> np.ndarray:
    """Fisher information per unit d(mean)^2 [1/DN^2] of a Gaussian
    reading of mean ``mean_dn`` and noise ``sigma_dn`` rounded to whole
    codes (the ADC): sum over codes d of (phi(a_d) - phi(a_d+1))^2 /
    (sigma^2 P_d), a_d = (d - 1/2 - mean) / sigma, P_d = Phi(a_d+1) -
    Phi(a_d). It tends to 1 / sigma^2 for sigma >> 1 DN; with little noise
    it vanishes between code edges (a reading that never changes says
    nothing) and grows at them."""
    m = np.asarray(mean_dn, float)
    s = np.maximum(np.asarray(sigma_dn, float), 1e-6)
    reach = int(np.ceil(6 * float(np.max(s)))) + 2
    base = np.floor(m)
    info = np.zeros(np.broadcast(m, s).shape)
    for k in range(-reach, reach + 1):
        d = base + k
        lo, hi = (d - 0.5 - m) / s, (d + 0.5 - m) / s
        p = ndtr(hi) - ndtr(lo)
        dphi = np.exp(-0.5 * lo**2) - np.exp(-0.5 * hi**2)
        info += np.where(p > 1e-300, dphi**2 / (2 * np.pi) / np.maximum(p, 1e-300), 0.0)
    return info / s**2


def position_crlb_px(mean_image: Callable[[float, float], np.ndarray], centre_px: tuple[float, float],
                     background_e=0.0, read_noise_e: float = 0.0, step_px: float = 1e-3,
                     gain_dn_per_e: float | None = None, offset_dn: float = 0.0) -> np.ndarray:
    """(sigma_x, sigma_y) [px]: the Cramér-Rao bound of the spot whose mean
    image (electrons per pixel, background excluded) ``mean_image(x0, y0)``
    returns, at ``centre_px``, with ``background_e`` (a number or an image)
    and ``read_noise_e`` (module doc). Derivatives by central differences
    of ``step_px``. Given the system gain K [DN/e-], the pixels are read
    as whole ADC codes (:func:`quantised_information`) above the black
    level ``offset_dn``."""
    x0, y0 = centre_px
    mu = mean_image(x0, y0)
    dx = (mean_image(x0 + step_px, y0) - mean_image(x0 - step_px, y0)) / (2 * step_px)
    dy = (mean_image(x0, y0 + step_px) - mean_image(x0, y0 - step_px)) / (2 * step_px)
    var = mu + np.asarray(background_e, float) + read_noise_e**2
    if gain_dn_per_e is None:
        w = 1.0 / np.maximum(var, 1e-300)
    else:
        k = gain_dn_per_e
        w = k**2 * quantised_information(k * (mu + np.asarray(background_e, float)) + offset_dn, k * np.sqrt(var))
    fisher = np.array([[np.sum(dx * dx * w), np.sum(dx * dy * w)], [np.sum(dx * dy * w), np.sum(dy * dy * w)]])
    return np.sqrt(np.diag(np.linalg.inv(fisher)))
