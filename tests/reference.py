"""Independent reference formulas for the tests: written from first
principles and the papers, never from slsim's helpers.

Physical constants are typed in, Planck's law is written out, the scene's
spectral curves are read from ``spectra/*.csv`` with numpy (slsim's data,
not its code), and the camera and beams follow the rig's definition (frames
as documented in :mod:`slsim.config.models`). This module is the
independent side of those tests, so it must not import ``slsim.physics``,
``slsim.design``, ``slsim.render.response`` or ``slsim.spectral``; it reads
scenes only through their documented fields (``slsim.config.models``,
imported here for type hints only).

Shared by ``test_render.py``, ``test_radiometry_reference.py`` and
``test_budget.py``; helpers only one of them needs stay in that file.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from slsim.config.models import Projector, Scene

# --------------------------------------------------------------------------- constants (SI)
H_PLANCK_J_S = 6.62607015e-34  # exact (SI 2019)
C_LIGHT_M_PER_S = 299792458.0  # exact
K_BOLTZMANN_J_PER_K = 1.380649e-23  # exact (SI 2019)
STEFAN_BOLTZMANN_W_PER_M2_K4 = 5.670374419e-8  # CODATA 2018 (exact from h, c, k)
R_SUN_M = 6.957e8  # IAU 2015 B3 nominal solar radius
AU_M = 1.495978707e11  # IAU 2012 B2
T_SUN_K = 5772.0  # IAU 2015 B3 nominal effective temperature
#: Mars orbit (JPL approximate Keplerian elements, J2000): semi-major axis
#: [AU] and eccentricity. The mean distance over the mean anomaly is
#: a (1 + e^2 / 2), perihelion a (1 - e), aphelion a (1 + e).
MARS_A_AU, MARS_E = 1.52371034, 0.0933941
#: Spectral integration grid [nm]: 0.1 nm, fine against every curve's
#: tabulation (0.5 nm at the finest) and the 1 nm laser line.
GRID_NM = np.arange(300.0, 1200.0 + 0.05, 0.1)

#: The scene spectra, ``spectra/<name>.csv`` at the repository root.
SPECTRA_DIR = Path(__file__).resolve().parents[1] / "spectra"


# --------------------------------------------------------------------------- spectra and camera response
def curve(ref: float | str, wavelength_nm) -> np.ndarray:
    """A scene spectrum at ``wavelength_nm`` [nm]: a number (flat), or
    ``spectra/<name>.csv`` read here, linear between rows, outside them as
    its header's ``# extrapolation`` (``zero`` or the end values)."""
    wl = np.asarray(wavelength_nm, float)
    if isinstance(ref, (int, float)):
        return np.full_like(wl, float(ref))
    lines = (SPECTRA_DIR / f"{ref}.csv").read_text().splitlines()
    extrapolation = next(x.split(":", 1)[1].strip() for x in lines if x.startswith("# extrapolation"))
    table = np.array([[float(v) for v in x.split(",")] for x in lines if x[:1].isdigit()])
    edge = (0.0, 0.0) if extrapolation == "zero" else (table[0, 1], table[-1, 1])
    return np.interp(wl, table[:, 0], table[:, 1], left=edge[0], right=edge[1])


def electrons_per_joule(scene: Scene, wavelength_nm) -> np.ndarray:
    """The camera's response QE x filter x lens x lambda / (h c) [e- J^-1]
    at ``wavelength_nm`` [nm], from the scene's curves."""
    cam = scene.camera
    wl = np.asarray(wavelength_nm, float)
    return (curve(cam.sensor.quantum_efficiency, wl) * curve(cam.filter, wl) * curve(cam.lens.transmission, wl)
            * wl * 1e-9 / (H_PLANCK_J_S * C_LIGHT_M_PER_S))


# --------------------------------------------------------------------------- blackbody and Sun
def planck_w_per_m2_sr_nm(wavelength_nm, temperature_k: float):
    """Planck's law, spectral radiance B(lambda, T) [W m^-2 sr^-1 nm^-1];
    ``wavelength_nm`` a number or an array [nm]."""
    lam = np.asarray(wavelength_nm, float) * 1e-9
    x = H_PLANCK_J_S * C_LIGHT_M_PER_S / (lam * K_BOLTZMANN_J_PER_K * temperature_k)
    return 2 * H_PLANCK_J_S * C_LIGHT_M_PER_S**2 / lam**5 / np.expm1(x) * 1e-9


def sun_irradiance_w_per_m2_nm(wavelength_nm, temperature_k: float, distance_au: float):
    """Spectral irradiance of a blackbody Sun of radius R_sun at D:
    pi B(lambda, T) (R_sun / D)^2 [W m^-2 nm^-1]."""
    return math.pi * planck_w_per_m2_sr_nm(wavelength_nm, temperature_k) * (R_SUN_M / (distance_au * AU_M)) ** 2


# --------------------------------------------------------------------------- pixel geometry
def pixel_etendue_m2_sr(scene: Scene) -> float:
    """One pixel behind a circular pupil of f-number N: p_x p_y pi / (1 + 4 N^2)
    [m^2 sr] (pi sin^2 of the cone's half-angle, sin = 1 / sqrt(1 + 4 N^2))."""
    s, n = scene.camera.sensor, scene.camera.lens.f_number
    return s.pixel_pitch_x_um * s.pixel_pitch_y_um * 1e-12 * math.pi / (1 + 4 * n * n)


def _sensor_tangents(scene: Scene, sub: int):
    """x / f and y / f (dimensionless) at sub x sub points of every pixel,
    (H sub, W sub), (x, y) the position on the sensor from its centre."""
    s, f = scene.camera.sensor, scene.camera.lens.focal_length_mm * 1e-3
    offsets = (np.arange(sub) + 0.5) / sub
    u = (np.arange(s.width_px)[:, None] + offsets).ravel() - s.width_px / 2
    v = (np.arange(s.height_px)[:, None] + offsets).ravel() - s.height_px / 2
    return np.meshgrid(u * s.pixel_pitch_x_um * 1e-6 / f, v * s.pixel_pitch_y_um * 1e-6 / f)


def pixel_mean(a: np.ndarray, scene: Scene, sub: int) -> np.ndarray:
    """Average a (H sub, W sub) array of per-sample values over each
    pixel's sub x sub samples: (H, W)."""
    s = scene.camera.sensor
    return a.reshape(s.height_px, sub, s.width_px, sub).mean(axis=(1, 3))


def pixel_mean_cos4(scene: Scene, sub: int = 8) -> np.ndarray:
    """cos^4 of the angle phi off the optical axis, averaged over each
    pixel's area (sub x sub samples): tan^2 phi = (x^2 + y^2) / f^2 with
    (x, y) the position on the sensor from its centre. (H, W), dimensionless."""
    x, y = _sensor_tangents(scene, sub)
    return pixel_mean(1.0 / (1.0 + x * x + y * y) ** 2, scene, sub)


# --------------------------------------------------------------------------- rig geometry
# The rover frame: x right, y forward, z up.
def direction(elevation_deg: float, azimuth_deg: float) -> np.ndarray:
    """Unit vector, elevation above the horizontal, azimuth from +y
    clockwise seen from above [deg]."""
    el, az = math.radians(elevation_deg), math.radians(azimuth_deg)
    return np.array([math.cos(el) * math.sin(az), math.cos(el) * math.cos(az), math.sin(el)])


def ground_normal(scene: Scene) -> np.ndarray:
    """Unit normal of the scene's ground plane, tilted ``slope_deg`` from
    +z towards ``slope_azimuth_deg``."""
    t = scene.terrain
    return direction(90.0 - t.slope_deg, t.slope_azimuth_deg)


def camera_pose(scene: Scene):
    """Camera centre [m] and axes (columns: x right, y down, z optical
    axis) in the rover frame, for a rig pitched theta from the downward
    vertical whose axis meets the ground at the slant range (no yaw, no roll)."""
    assert scene.rig.yaw_deg == 0 and scene.rig.roll_deg == 0
    th, r = math.radians(scene.rig.pitch_deg), scene.rig.slant_range_m
    z = np.array([0.0, math.sin(th), -math.cos(th)])
    x = np.array([1.0, 0.0, 0.0])
    return np.array([0.0, 0.0, r * math.cos(th)]), np.column_stack([x, np.cross(z, x), z])


def pixel_rays(scene: Scene, sub: int):
    """Unit rover-frame ray directions through sub x sub points of every
    pixel, (H sub, W sub, 3), and the cos^4 of their angle off the axis
    (H sub, W sub)."""
    x, y = _sensor_tangents(scene, sub)
    _, axes = camera_pose(scene)
    d = np.stack([x, y, np.ones_like(x)], -1) @ axes.T
    return d / np.linalg.norm(d, axis=-1, keepdims=True), 1.0 / (1.0 + x * x + y * y) ** 2


def beam_hits_m(scene: Scene, projector: Projector) -> np.ndarray:
    """Where each beam meets the ground plane [m], from the grating
    equation: direction cosines (m_x sin gamma_x, m_y sin gamma_y) in the
    projector frame (the periods put order 1 at the configured angles),
    the pattern toed in about camera y towards the camera; the projector
    one baseline along camera x. Rows of (N, 3), in order of the beams'
    diffraction orders: a row from -(N - 1)/2 up, a grid row by row."""
    b = projector.beams
    assert projector.toe_in_y_deg == 0
    if b.layout == "row":
        mx, my, gx, gy = np.arange(b.count) - (b.count - 1) / 2, np.zeros(b.count), b.inter_beam_angle_deg, 0.0
    else:
        my, mx = (m.ravel() for m in np.meshgrid(np.arange(b.rows) - (b.rows - 1) / 2,
                                                 np.arange(b.columns) - (b.columns - 1) / 2, indexing="ij"))
        gx, gy = b.pitch_x_deg, b.pitch_y_deg
    u, v = mx * math.sin(math.radians(gx)), my * math.sin(math.radians(gy))
    d = np.column_stack([u, v, np.sqrt(1 - u * u - v * v)])
    t = math.radians(projector.toe_in_x_deg)
    d = d @ np.array([[math.cos(t), 0, math.sin(t)], [0, 1, 0], [-math.sin(t), 0, math.cos(t)]])
    cam, axes = camera_pose(scene)
    d = d @ axes.T
    origin = cam + scene.rig.baseline_m * axes[:, 0]
    n, p0 = ground_normal(scene), cam + scene.rig.slant_range_m * axes[:, 2]
    return origin + (((p0 - origin) @ n) / (d @ n))[:, None] * d
