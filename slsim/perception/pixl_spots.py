"""PIXL laser-spot detection and centroiding ([SEED001] Sec IV).

Works on the difference of a laser-on and a laser-off frame (DN), which
leaves only the laser's light (Sec IV). Spots are found as connected
regions above a noise threshold; each is centroided by

* the intensity-weighted centroid of Eq. 9-10, x_c = M10 / M00,
  y_c = M01 / M00 with M_pq = sum x^p y^q W(x, y), W the subtracted image
  over the spot's pixels (its region dilated by ``grow_px`` to hold the
  tails), negative pixels clipped to 0; or
* optionally a noise-weighted fit of an elliptical Gaussian (Sec IV's
  first option, which the paper sets aside for rough surfaces), weighted
  by each pixel's variance in the difference of two frames.

Pixel coordinates follow :mod:`slsim.physics.optics`: origin at the
image's top-left corner, pixel centres at integer + 0.5. Centroids are
then corrected for lens distortion (:meth:`CameraModel.undistort`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.optimize import least_squares

from slsim.physics.optics import CameraModel

CENTROID_METHODS = ("moments", "gaussian")


@dataclass(frozen=True)
class Spot:
    """One detected spot: its centroid on the raw image [px], the same
    corrected for lens distortion, its summed signal [DN], peak [DN],
    pixel count and bounding box (y0, y1, x0, x1); ``clipped`` when it
    touches the image's border (its centroid is pulled inwards)."""

    centroid_px: np.ndarray
    undistorted_px: np.ndarray
    signal_dn: float
    peak_dn: float
    pixels: int
    box: tuple[int, int, int, int]
    clipped: bool = False


def difference_image(laser_on_dn: np.ndarray, laser_off_dn: np.ndarray) -> np.ndarray:
    """Laser-on minus laser-off [DN], as float (Sec IV)."""
    return np.asarray(laser_on_dn, np.float64) - np.asarray(laser_off_dn, np.float64)


def noise_sigma_dn(diff_dn: np.ndarray) -> float:
    """Robust noise of a difference image: 1.4826 x the median absolute
    deviation (the spots cover a few percent of the frame). At least the
    quantisation of one DN step in each frame, sqrt(2/12)."""
    d = np.asarray(diff_dn, float)
    mad = float(np.median(np.abs(d - np.median(d))))
    return max(1.4826 * mad, np.sqrt(2.0 / 12.0))


def detect_spots(diff_dn: np.ndarray, camera: CameraModel, threshold_sigma: float = 6.0,
                 min_pixels: int = 12, grow_px: int = 3, method: str = "moments",
                 gain_dn_per_e: float | None = None) -> list[Spot]:
    """Every spot of a difference image, brightest first (module doc).

    A region is pixels above ``threshold_sigma`` x the frame's noise
    (:func:`noise_sigma_dn`), grown by ``grow_px`` (regions that then touch
    are one spot), with at least ``min_pixels`` above the threshold; it is
    centroided by ``method`` (``moments``: Eq. 9-10;
    ``gaussian``: the fit, weighted by each pixel's variance: the frame's
    noise squared plus, given the system gain K [DN/e-], the shot noise
    K x signal). Two spots closer than their own radius cannot be told
    apart.
    """
    if method not in CENTROID_METHODS:
        raise ValueError(f"centroid method must be one of {', '.join(CENTROID_METHODS)} (got {method!r})")
    d = np.asarray(diff_dn, float)
    sigma = noise_sigma_dn(d)
    above = d > threshold_sigma * sigma
    # Grown before labelling: the pieces of one spot split by a shadow or a
    # step (Fig. 15) stay one spot when less than 2 grow_px apart.
    disk = np.hypot(*np.mgrid[-grow_px:grow_px + 1, -grow_px:grow_px + 1]) <= grow_px
    grown, n = ndimage.label(ndimage.binary_dilation(above, disk) if grow_px > 0 else above)
    if n == 0:
        return []
    sizes = np.bincount(grown[above], minlength=n + 1)
    keep = [k for k in range(1, n + 1) if sizes[k] >= min_pixels]
    var = sigma**2 + (0.0 if gain_dn_per_e is None else gain_dn_per_e * np.clip(d, 0, None))
    spots = []
    boxes = ndimage.find_objects(grown)
    for k in keep:
        sl = boxes[k - 1]
        y0, x0 = sl[0].start, sl[1].start
        mask = grown[sl] == k
        box = (y0, sl[0].stop, x0, sl[1].stop)
        sub = d[sl]
        if method == "moments":
            c = moment_centroid(sub, mask)
        else:
            c = gaussian_centroid(sub, mask, var if np.ndim(var) == 0 else var[sl])
        c = c + [x0, y0]
        w = np.clip(sub[mask], 0, None)
        clipped = box[0] == 0 or box[2] == 0 or box[1] == d.shape[0] or box[3] == d.shape[1]
        spots.append(Spot(c, camera.undistort(c[None])[0], float(w.sum()), float(sub[mask].max()),
                          int(mask.sum()), box, clipped))
    spots.sort(key=lambda s: -s.signal_dn)
    return spots


def moment_centroid(image: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """[SEED001] Eq. 9-10 over ``mask``: (M10 / M00, M01 / M00) [px], W the
    image clipped at 0, pixel centres at integer + 0.5."""
    ys, xs = np.nonzero(mask)
    w = np.clip(np.asarray(image, float)[ys, xs], 0, None)
    m00 = w.sum()
    if m00 <= 0:
        return np.array([np.nan, np.nan])
    return np.array([(w @ (xs + 0.5)) / m00, (w @ (ys + 0.5)) / m00])


def gaussian_centroid(image: np.ndarray, mask: np.ndarray, variance) -> np.ndarray:
    """Centre [px] of an elliptical Gaussian A exp(-(dx^2/2sx^2 + dy^2/2sy^2))
    fitted over ``mask`` by least squares weighted by 1 / ``variance``
    (per pixel or one number), started from the moments' centroid; the
    moments' centroid itself if the fit fails or ends more than a spot
    width from it."""
    ys, xs = np.nonzero(mask)
    z = np.asarray(image, float)[ys, xs]
    v = np.broadcast_to(np.asarray(variance, float), np.shape(image))[ys, xs]
    inv_sd = 1.0 / np.sqrt(np.maximum(v, 1e-12))
    x, y = xs + 0.5, ys + 0.5
    c0 = moment_centroid(image, mask)
    w = np.clip(z, 0, None)
    sx0 = max(np.sqrt(w @ (x - c0[0]) ** 2 / max(w.sum(), 1e-12)), 0.5)
    sy0 = max(np.sqrt(w @ (y - c0[1]) ** 2 / max(w.sum(), 1e-12)), 0.5)

    def residuals(p):
        a, cx, cy, sx, sy = p
        return (a * np.exp(-0.5 * (((x - cx) / sx) ** 2 + ((y - cy) / sy) ** 2)) - z) * inv_sd

    try:
        fit = least_squares(residuals, [max(z.max(), 1e-9), c0[0], c0[1], sx0, sy0], method="lm")
    except ValueError:
        return c0
    cx, cy = fit.x[1:3]
    # A fit that wandered off its spot (a faint or misshapen one) falls back to the moments.
    inside = xs.min() <= cx <= xs.max() + 1 and ys.min() <= cy <= ys.max() + 1
    return fit.x[1:3] if fit.success and inside and np.hypot(cx - c0[0], cy - c0[1]) < max(sx0, sy0) else c0
