"""PIXL's triangulation (seed 001 Eq. 11-12) on exact rays, and its
calibration (Eq. 13-16) recovering known parameters from synthetic
centroids, with the unobservable combination flagged."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slsim.perception.pixl_calibration import NAMES, fit_levenberg_marquardt, fit_nelder_mead
from slsim.physics.triangulation import closest_point_on_laser, laser_direction

#: A PIXL-like rig: 40 mm baseline, laser toed in to cross the axis near
#: 30 mm, f = 12 mm / 8.6 um; the stage 2 deg off the boresight.
TRUE = np.array([0.040, 0.004, math.atan(0.040 / 0.030), math.atan(0.004 / 0.030), 0.020, math.radians(2.0)])
FOCAL_PX = 12e-3 / 8.6e-6
STEP_M = 0.5e-3
STEPS = np.arange(41)  # 20-40 mm


def test_closest_point_on_exact_rays_is_the_lit_point():
    """A laser ray from (B_x, B_y, 0) meets the surface at Q; the sight
    line through Q's image gives back Q to 1e-12 m for every distance."""
    b = np.array([0.04, 0.004, 0.0])
    v = laser_direction(*TRUE[2:4])
    q = b + np.outer(np.linspace(0.02, 0.05, 7), v)
    np.testing.assert_allclose(closest_point_on_laser(b, v, q / q[:, 2:3]), q, atol=1e-12)


def test_a_sight_error_across_the_laser_costs_only_second_order():
    """Eq. 12 keeps only the centroid error along the laser's image: tilting
    the sight line by 1e-4 rad out of the plane of camera and laser moves Q
    by ~1e-8 of its range (second order), in that plane by ~1e-4 x range
    over the disparity angle (first order)."""
    b = np.array([0.04, 0.0, 0.0])
    v = laser_direction(math.atan(0.04 / 0.03), 0.0)
    q = b + 0.035 * v
    sight = q / np.linalg.norm(q)
    across = np.cross(b, v) / np.linalg.norm(np.cross(b, v))  # normal to the camera-laser plane
    along = np.cross(across, sight)
    out_of_plane = closest_point_on_laser(b, v, sight + 1e-4 * across)[0]
    in_plane = closest_point_on_laser(b, v, sight + 1e-4 * along)[0]
    assert np.linalg.norm(out_of_plane - q) < 1e-8 * np.linalg.norm(q)
    assert np.linalg.norm(in_plane - q) > 1e-6


def _ray_cast_centroids(parameters, steps, step_m: float, focal_px: float) -> np.ndarray:
    """The calibration's data made here, not by the model the fit uses: a
    laser from (B_x, B_y, 0) aimed along (-tan beta_x, -tan beta_y, 1), a
    flat target normal to the boresight whose distance grows by
    step / cos(gamma) per stage step (seed 001 Sec VI), the lit point by
    ray-plane intersection, then the pinhole through the camera at the origin."""
    bx, by, beta_x, beta_y, z0, gamma = parameters
    origin = np.array([bx, by, 0.0])
    d = np.array([-math.tan(beta_x), -math.tan(beta_y), 1.0])
    d /= np.linalg.norm(d)
    normal = np.array([0.0, 0.0, 1.0])
    out = []
    for i in steps:
        plane_z = z0 + i * step_m / math.cos(gamma)
        t = (plane_z - origin @ normal) / (d @ normal)
        q = origin + t * d
        out.append(focal_px * q[:2] / q[2])
    return np.array(out)


def test_levenberg_marquardt_recovers_the_parameters_and_flags_gamma():
    """Ray-cast centroids (not the fit's own model) with 0.2 px noise (the
    paper's 0.22 px residual):
    LM with gamma held at its true value recovers the other five within
    4 sigma of their reported sigmas, the rms residual is ~0.2 px, and the
    six-parameter Jacobian has rank 5 with its null direction in (B_x,
    B_y, Z_0, gamma) -- the stage angle trades against scale. Noise-free
    data are fitted to 1e-9; a sign flipped in Eq. 16 fails it."""
    rng = np.random.default_rng(3)
    exact = _ray_cast_centroids(TRUE, STEPS, STEP_M, FOCAL_PX)
    start = TRUE * np.array([1.05, 0.9, 1.03, 0.95, 1.05, 1.0])
    clean = fit_levenberg_marquardt(exact, STEPS, STEP_M, FOCAL_PX, start)
    np.testing.assert_allclose(clean.parameters, TRUE, rtol=1e-9, atol=1e-12)
    noisy = exact + rng.normal(0.0, 0.2, exact.shape)
    fit = fit_levenberg_marquardt(noisy, STEPS, STEP_M, FOCAL_PX, start)
    assert fit.residual_px == pytest.approx(0.2 * math.sqrt(2), rel=0.2)
    for k in range(5):
        assert abs(fit.parameters[k] - TRUE[k]) < 4 * fit.sigmas[k], NAMES[k]
    assert np.isnan(fit.sigmas[5])
    assert fit.rank == 5 and fit.unobservable.shape == (1, 6)
    null = np.abs(fit.unobservable[0])
    assert null[[0, 1, 4, 5]].sum() > 0.99 * null.sum()


def test_nelder_mead_agrees_with_levenberg_marquardt():
    """The paper's solver (all six free) on the same noisy data reaches the
    same residual (within 1e-3 px, never below LM's) and the same baseline
    (within 1 um: near gamma = 2 deg the free stage angle barely moves it)."""
    rng = np.random.default_rng(4)
    noisy = _ray_cast_centroids(TRUE, STEPS, STEP_M, FOCAL_PX) + rng.normal(0.0, 0.2, (len(STEPS), 2))
    start = TRUE * np.array([1.02, 0.95, 1.01, 0.97, 1.02, 1.0])
    lm = fit_levenberg_marquardt(noisy, STEPS, STEP_M, FOCAL_PX, start)
    nm = fit_nelder_mead(noisy, STEPS, STEP_M, FOCAL_PX, start)
    assert nm.residual_px == pytest.approx(lm.residual_px, abs=1e-3)
    assert nm.residual_px >= lm.residual_px - 1e-9
    assert abs(nm.parameters[0] - lm.parameters[0]) < 1e-6
