"""Heightfields: fractal roughness, craters, pits and gravel; to meshes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.interpolate import RegularGridInterpolator


@dataclass
class Heightfield:
    """Heights ``z[iy, ix]`` on a regular grid (x along columns, y along rows)."""

    x_m: np.ndarray
    y_m: np.ndarray
    z_m: np.ndarray
    #: Per-vertex albedo factor (variegation), same shape as z.
    albedo_scale: np.ndarray

    def height_at(self, x_m, y_m) -> np.ndarray:
        f = RegularGridInterpolator((self.y_m, self.x_m), self.z_m, bounds_error=False, fill_value=None)
        return f(np.column_stack([np.ravel(y_m), np.ravel(x_m)])).reshape(np.shape(x_m))

    def to_mesh(self) -> trimesh.Trimesh:
        return grid_mesh(*np.meshgrid(self.x_m, self.y_m), self.z_m)


def grid_mesh(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> trimesh.Trimesh:
    """Triangulate a (ny, nx) grid of points; faces wind counter-clockwise
    seen from +z, so normals point up."""
    ny, nx = z.shape
    vertices = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    idx = np.arange(ny * nx).reshape(ny, nx)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    faces = np.concatenate([np.column_stack([a, b, d]), np.column_stack([a, d, c])])
    return trimesh.Trimesh(vertices, faces, process=False)


def fbm_surface(shape: tuple[int, int], spacing_m: float, rms_m: float, hurst: float,
                rng: np.random.Generator) -> np.ndarray:
    """Fractional-Brownian roughness by spectral synthesis.

    White Gaussian noise is filtered to a power spectrum ~ k^-(2H + 2)
    (surface of Hurst exponent H) and scaled to the requested RMS height.
    """
    ny, nx = shape
    if rms_m == 0:
        return np.zeros(shape)
    kx = np.fft.rfftfreq(nx, spacing_m)
    ky = np.fft.fftfreq(ny, spacing_m)
    k = np.hypot(*np.meshgrid(kx, ky))
    k[0, 0] = np.inf
    amplitude = k ** -(hurst + 1.0)
    noise = np.fft.rfft2(rng.standard_normal(shape))
    z = np.fft.irfft2(noise * amplitude, s=shape)
    z -= z.mean()
    return z * (rms_m / z.std())


def power_law_sizes(rng: np.random.Generator, density_per_m2: float, area_m2: float, d_min: float,
                    d_max: float, exponent: float) -> np.ndarray:
    """Sizes from a truncated cumulative power law N(>D) = n (D / D_min)^-b.

    The count is Poisson with mean n A (1 - (D_max / D_min)^-b); sizes by
    inverse-CDF sampling of the truncated Pareto law.
    """
    frac = 1.0 - (d_max / d_min) ** -exponent
    count = rng.poisson(density_per_m2 * area_m2 * frac)
    u = rng.random(count)
    return d_min * (1.0 - u * frac) ** (-1.0 / exponent)


def add_craters(hf: Heightfield, centres: np.ndarray, diameters: np.ndarray, depth_ratio: float,
                rim_ratio: float) -> None:
    """Bowl craters of radius R, depth d and rim height h: inside,
    z += d ((r/R)^2 - 1) + h; outside, a rim tail h ((R/r)^3 - 1/27) /
    (26/27) that reaches zero at r = 3R (continuous at R)."""
    X, Y = np.meshgrid(hf.x_m, hf.y_m)
    for (cx, cy), dia in zip(centres, diameters):
        R = dia / 2
        sl = _window(hf, cx, cy, 3 * R)
        r = np.maximum(np.hypot(X[sl] - cx, Y[sl] - cy), 1e-12)
        d, h = depth_ratio * dia, rim_ratio * dia
        inside = d * ((r / R) ** 2 - 1.0) + h
        outside = h * ((R / r) ** 3 - 1.0 / 27.0) / (26.0 / 27.0)
        hf.z_m[sl] += np.where(r < R, inside, np.where(r < 3 * R, outside, 0.0))


def add_pit(hf: Heightfield, cx: float, cy: float, diameter_m: float, depth_m: float) -> None:
    """A steep-walled pit (negative obstacle), walls one grid cell wide."""
    X, Y = np.meshgrid(hf.x_m, hf.y_m)
    sl = _window(hf, cx, cy, diameter_m)
    r = np.hypot(X[sl] - cx, Y[sl] - cy)
    dx = hf.x_m[1] - hf.x_m[0]
    hf.z_m[sl] -= depth_m * np.clip((diameter_m / 2 - r) / dx + 0.5, 0.0, 1.0)


def add_gravel(hf: Heightfield, rng: np.random.Generator, per_m2: float, diameter_m: float, height_m: float,
               albedo_log_sigma: float) -> None:
    """Pebbles as hemispheroidal bumps, each with its own albedo factor
    exp(sigma N(0,1) - sigma^2/2) (mean 1): [SEED000]'s occluders and
    variegation."""
    area = np.ptp(hf.x_m) * np.ptp(hf.y_m)
    n = rng.poisson(per_m2 * area)
    if n == 0:
        return
    cx = rng.uniform(hf.x_m[0], hf.x_m[-1], n)
    cy = rng.uniform(hf.y_m[0], hf.y_m[-1], n)
    size = diameter_m * rng.uniform(0.7, 1.3, n)
    factor = np.exp(albedo_log_sigma * rng.standard_normal(n) - albedo_log_sigma**2 / 2)
    dx = hf.x_m[1] - hf.x_m[0]
    half = int(np.ceil(size.max() / 2 / dx)) + 1
    ix0 = np.searchsorted(hf.x_m, cx)
    iy0 = np.searchsorted(hf.y_m, cy)
    bump = np.zeros_like(hf.z_m)
    owner_scale = np.ones_like(hf.z_m)
    ny, nx = hf.z_m.shape
    for oy in range(-half, half + 1):
        for ox in range(-half, half + 1):
            ix, iy = ix0 + ox, iy0 + oy
            ok = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
            ixs, iys = ix[ok], iy[ok]
            r = np.hypot(hf.x_m[ixs] - cx[ok], hf.y_m[iys] - cy[ok]) / (size[ok] / 2)
            h = height_m * (size[ok] / diameter_m) * np.sqrt(np.clip(1.0 - r**2, 0.0, None))
            higher = h > bump[iys, ixs]
            bump[iys[higher], ixs[higher]] = h[higher]
            owner_scale[iys[higher], ixs[higher]] = factor[ok][higher]
    hf.z_m += bump
    hf.albedo_scale *= owner_scale


def _window(hf: Heightfield, cx: float, cy: float, reach: float):
    x0, x1 = np.searchsorted(hf.x_m, [cx - reach, cx + reach])
    y0, y1 = np.searchsorted(hf.y_m, [cy - reach, cy + reach])
    return slice(y0, y1 + 1), slice(x0, x1 + 1)
