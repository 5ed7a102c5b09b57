"""PIXL's structured-light calibration ([SEED001] Sec VI, Eq. 13-16).

The instrument steps along a translation stage, ``step_m`` at a time,
towards a flat target; each spot's centroid is logged at every step. The
model (Eq. 15-16): at step i the spot lies at Z_i = Z_0 + i dZ along the
boresight, dZ = step / cos(gamma) (gamma: the stage's angle to the
boresight), X_i = B_x - Z_i tan(beta_x), Y_i = B_y - Z_i tan(beta_y), and
images at p_i = f (X_i / Z_i, Y_i / Z_i) (undistorted pixels from the
principal point, f in pixels). The fit minimises sum |p_i - q_i|^2
(Eq. 13-14) over (B_x, B_y, beta_x, beta_y, Z_0, gamma), by Nelder-Mead
as the paper does, or by Levenberg-Marquardt with parameter sigmas from
the Jacobian.

**Observability.** The data depend on (B, Z_0, dZ) only through B / dZ
and Z_0 / dZ, so with the stage step known, gamma moves (B_x, B_y, Z_0)
together by 1 / cos(gamma) and the residuals cannot tell: the six
parameters span five observable combinations. The Levenberg-Marquardt
fit reports the Jacobian's rank and the unobservable direction, and
holds gamma at its starting value (``fix_gamma``) unless told otherwise.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares, minimize

from slsim.physics.triangulation import closest_point_on_laser, laser_direction

#: The parameters, in fit order: baselines [m], angles [rad], first-step distance [m], stage angle [rad].
NAMES = ("baseline_x_m", "baseline_y_m", "beta_x_rad", "beta_y_rad", "z0_m", "gamma_rad")


@dataclass(frozen=True)
class CalibrationFit:
    """A calibration: the parameters (:data:`NAMES` order), their 1-sigma
    uncertainties (NaN where unobservable or not fitted), the rms centroid
    residual [px], the Jacobian's rank and its unobservable directions
    (unit vectors in parameter space, scaled units), the solver and its time."""

    parameters: np.ndarray
    sigmas: np.ndarray
    residual_px: float
    rank: int
    unobservable: np.ndarray
    method: str
    seconds: float

    def as_dict(self) -> dict:
        return {"method": self.method, "residual_px": self.residual_px, "rank": self.rank,
                "parameters": dict(zip(NAMES, self.parameters.tolist())),
                "sigmas": dict(zip(NAMES, self.sigmas.tolist())),
                "unobservable": self.unobservable.tolist(), "seconds": self.seconds}


def model_centroids(parameters, steps: np.ndarray, step_m: float, focal_px) -> np.ndarray:
    """[SEED001] Eq. 15-16: the modelled centroids (N, 2) [px] at stage
    steps ``steps``; ``focal_px`` is f in pixels, one number or (f_x, f_y)
    for non-square pixels."""
    bx, by, beta_x, beta_y, z0, gamma = parameters
    fx, fy = np.broadcast_to(np.asarray(focal_px, float), (2,))
    z = z0 + np.asarray(steps, float) * step_m / math.cos(gamma)
    x = bx - z * math.tan(beta_x)
    y = by - z * math.tan(beta_y)
    return np.column_stack([fx * x / z, fy * y / z])


def _residuals(parameters, steps, step_m, focal_px, measured):
    return (model_centroids(parameters, steps, step_m, focal_px) - measured).ravel()


def fit_nelder_mead(measured_px: np.ndarray, steps: np.ndarray, step_m: float, focal_px,
                    initial) -> CalibrationFit:
    """The paper's fit: six-dimensional Nelder-Mead on Eq. 13."""
    t0 = time.perf_counter()
    scale = _scales(initial)
    cost = lambda u: float(np.sum(_residuals(u * scale, steps, step_m, focal_px, measured_px) ** 2))  # noqa: E731
    result = minimize(cost, np.asarray(initial, float) / scale, method="Nelder-Mead",
                      options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 40000, "maxfev": 40000})
    p = result.x * scale
    n = len(steps)
    rms = math.sqrt(np.sum(_residuals(p, steps, step_m, focal_px, measured_px) ** 2) / n)
    return CalibrationFit(p, np.full(6, np.nan), rms, -1, np.zeros((0, 6)), "nelder-mead", time.perf_counter() - t0)


def fit_levenberg_marquardt(measured_px: np.ndarray, steps: np.ndarray, step_m: float, focal_px,
                            initial, fix_gamma: bool = True, rank_tolerance: float = 1e-8) -> CalibrationFit:
    """Levenberg-Marquardt (``scipy.optimize.least_squares``) on Eq. 14's
    residuals, gamma held at ``initial`` when ``fix_gamma`` (module doc).
    Sigmas from (J^T J)^-1 scaled by the residual variance; the rank of
    the full six-parameter Jacobian (singular values below
    ``rank_tolerance`` of the largest count as zero) and its null space
    are reported either way."""
    t0 = time.perf_counter()
    initial = np.asarray(initial, float)
    scale = _scales(initial)
    free = np.arange(6) if not fix_gamma else np.arange(5)

    def unpack(u):
        p = initial.copy()
        p[free] = u * scale[free]
        return p

    result = least_squares(lambda u: _residuals(unpack(u), steps, step_m, focal_px, measured_px),
                           initial[free] / scale[free], method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
    p = unpack(result.x)
    r = _residuals(p, steps, step_m, focal_px, measured_px)
    dof = max(r.size - free.size, 1)
    sigma2 = float(r @ r) / dof
    jac_free = result.jac / scale[free]  # d r / d p
    sigmas = np.full(6, np.nan)
    sigmas[free] = np.sqrt(np.diag(np.linalg.pinv(jac_free.T @ jac_free)) * sigma2)
    full = _jacobian(p, steps, step_m, focal_px, scale)
    s, vt = np.linalg.svd(full, full_matrices=False)[1:]
    rank = int(np.sum(s > rank_tolerance * s[0]))
    rms = math.sqrt(float(r @ r) / len(steps))
    return CalibrationFit(p, sigmas, rms, rank, vt[rank:], "levenberg-marquardt", time.perf_counter() - t0)


def _scales(parameters) -> np.ndarray:
    """Typical magnitudes for well-conditioned steps: metres at the values
    given (at least 1 mm), angles in radians (at least 0.01)."""
    p = np.abs(np.asarray(parameters, float))
    return np.array([max(p[0], 1e-3), max(p[1], 1e-3), max(p[2], 1e-2), max(p[3], 1e-2), max(p[4], 1e-3), 1e-2])


def _jacobian(parameters, steps, step_m, focal_px, scale, h: float = 1e-6) -> np.ndarray:
    """Central-difference Jacobian of the residuals in scaled parameters."""
    cols = []
    for k in range(6):
        d = np.zeros(6)
        d[k] = h * scale[k]
        cols.append((model_centroids(parameters + d, steps, step_m, focal_px)
                     - model_centroids(parameters - d, steps, step_m, focal_px)).ravel() / (2 * h))
    return np.column_stack(cols)


# --------------------------------------------------------------------------- a whole grid
METHODS = {"levenberg-marquardt": fit_levenberg_marquardt, "nelder-mead": fit_nelder_mead}


@dataclass(frozen=True)
class GridCalibration:
    """Each beam's fit over a sweep, and the residuals the paper reports
    (Fig. 18): the centroid residual [px] and the distance residual [m] of
    every logged spot -- the depth triangulated from its measured centroid
    with its beam's fitted line (Eq. 11-12) minus the fitted Z_i -- (steps,
    beams), NaN where a spot was not logged."""

    fits: tuple[CalibrationFit, ...]
    centroid_residual_px: np.ndarray
    distance_residual_m: np.ndarray

    @property
    def centroid_rms_px(self) -> float:
        r = self.centroid_residual_px
        return float(np.sqrt(np.nanmean(np.sum(r**2, axis=-1))))

    @property
    def distance_rms_m(self) -> float:
        return float(np.sqrt(np.nanmean(self.distance_residual_m**2)))


def calibrate_grid(measured_px: np.ndarray, steps: np.ndarray, step_m: float, focal_px, initial: np.ndarray,
                   method: str = "levenberg-marquardt", min_steps: int = 6) -> GridCalibration:
    """Fit every beam of a sweep by ``method`` (:data:`METHODS`).

    ``measured_px`` (steps, beams, 2): undistorted centroids relative to
    the principal point, NaN where a spot was not found; ``initial``
    (beams, 6) the starting parameters (the design). A beam logged at
    fewer than ``min_steps`` steps cannot be calibrated: ValueError."""
    if method not in METHODS:
        raise ValueError(f"calibration method must be one of {', '.join(METHODS)} (got {method!r})")
    measured_px = np.asarray(measured_px, float)
    steps = np.asarray(steps, float)
    fits, cres, dres = [], np.full(measured_px.shape, np.nan), np.full(measured_px.shape[:2], np.nan)
    fx, fy = np.broadcast_to(np.asarray(focal_px, float), (2,))
    for k in range(measured_px.shape[1]):
        ok = np.all(np.isfinite(measured_px[:, k]), axis=1)
        if ok.sum() < min_steps:
            raise ValueError(f"beam {k}: found at {int(ok.sum())} of {len(steps)} steps; "
                             f"a calibration needs at least {min_steps}")
        fit = METHODS[method](measured_px[ok, k], steps[ok], step_m, (fx, fy), initial[k])
        fits.append(fit)
        model = model_centroids(fit.parameters, steps[ok], step_m, (fx, fy))
        cres[ok, k] = measured_px[ok, k] - model
        bx, by, beta_x, beta_y, z0, gamma = fit.parameters
        sight = np.column_stack([measured_px[ok, k, 0] / fx, measured_px[ok, k, 1] / fy, np.ones(ok.sum())])
        q = closest_point_on_laser([bx, by, 0.0], laser_direction(beta_x, beta_y), sight)
        dres[ok, k] = q[:, 2] - (z0 + steps[ok] * step_m / math.cos(gamma))
    return GridCalibration(tuple(fits), cres, dres)
