"""End-to-end radiometry against first principles.

Each expected photo-electron rate is written out from physics, in this file
and the shared ``reference.py``: constants typed in, Planck's law integrated
here, the pixel etendue and cos^4 from the pixel's own geometry, the beams
from the grating equation. The scenes are spectrally flat (QE, filter,
lens and albedo given as numbers), so nothing of slsim's spectral machinery
enters the expected values; slsim is used only to build and render. Nothing
here imports
``slsim.physics``, ``slsim.design``, ``slsim.render.response`` or
``slsim.spectral`` (nor does ``reference.py``).
"""

import math

import numpy as np
import pytest
from reference import (
    AU_M,
    C_LIGHT_M_PER_S,
    H_PLANCK_J_S,
    R_SUN_M,
    T_SUN_K,
    beam_hits_m,
    camera_pose,
    pixel_etendue_m2_sr,
    pixel_mean_cos4,
    planck_w_per_m2_sr_nm,
)
from scipy.integrate import quad

pytestmark = pytest.mark.render

# --------------------------------------------------------------------------- a spectrally flat camera
QE, FILTER, LENS, ALBEDO = 0.6, 1.0, 0.9, 0.3
#: F/2.8: the exact pupil form p_x p_y pi / (1 + 4 N^2) and the paraxial
#: p_x p_y pi / (4 N^2) differ by 1 / (4 N^2) = 3.2 %, far above the
#: tolerances below, so these tests tell them apart.
F_NUMBER = 2.8
#: The pinhole passes (no PSF): these references check the renderer's
#: radiometry per pixel; the PSF's own checks (energy kept, Airy encircled
#: energy) are tests/test_psf.py.
FLAT_CAMERA = {"camera.sensor.quantum_efficiency": QE, "camera.filter": FILTER,
               "camera.lens.transmission": LENS, "camera.lens.f_number": F_NUMBER, "camera.psf": None,
               "terrain.surface.material": "lambertian", "terrain.surface.albedo": ALBEDO}


# --------------------------------------------------------------------------- the Sun
@pytest.fixture(scope="module")
def sun_scene(scene_kit, renderer):
    """Flat Lambertian ground (albedo 0.3) under a 5772 K blackbody Sun at
    1 AU, 35 deg up, on a 128 x 96 sensor with the bumper camera's real
    81 x 62 deg field of view (cos^4 falls to 0.22 in the corners)."""
    scene = scene_kit.small(scene_kit.variant("lunar_polar_day", **FLAT_CAMERA, **{
        "environment.sun.spectrum": "blackbody", "environment.sun.temperature_k": T_SUN_K,
        "environment.sun.distance_au": 1.0, "environment.sun.elevation_deg": 35.0,
        "environment.sun.azimuth_deg": 150.0}), 128, 96)
    return scene, scene_kit.build(scene)


def test_sun_pass_per_pixel_equals_planck_times_etendue_and_cos4(sun_scene):
    """Every pixel of the Sun pass, full frame and refined bands alike:

        rate = rho/pi sin(el) * QE F L * int pi B(lambda, T) (R_sun/D)^2 lambda/(h c) dlambda
               * p_x p_y pi / (1 + 4 N^2) * <cos^4 phi>_pixel.

    The integral runs over 300-1200 nm, the band on which slsim defines the
    camera response (silicon); with a flat QE the band edges are the model's.

    Tolerance 5e-4 per pixel. The pass is noise-free here (a delta Sun on
    flat ground of flat albedo: every sample, every wavelength, the same
    value), so what is left is: colour-science's Planck constant c2 =
    1.4388e-2 m K against CODATA's hc/k = 1.438777e-2 (+5e-5), the 1 nm
    piecewise-linear SRF (< 1e-5 on Planck's smooth curve), float32, and
    cos^4 taken at the pixel centre against its pixel average (< 1e-4 at
    0.6 deg pixels). Measured: within 8e-5 of Planck everywhere.
    """
    from slsim.render.passes import render_passes

    scene, rs = sun_scene
    assert rs.layout.bands.origins, "the refined ambient bands must be part of what is checked"
    sun = render_passes(rs, seed=1).images["sun"]
    photons, _ = quad(lambda lam: math.pi * planck_w_per_m2_sr_nm(lam, T_SUN_K) * (R_SUN_M / AU_M) ** 2
                      * lam * 1e-9 / (H_PLANCK_J_S * C_LIGHT_M_PER_S), 300.0, 1200.0, limit=200)
    radiance_e = ALBEDO / math.pi * math.sin(math.radians(35.0)) * photons * QE * FILTER * LENS
    expected = radiance_e * pixel_etendue_m2_sr(scene) * pixel_mean_cos4(scene)
    assert expected.min() < 0.25 * expected.max()  # the corners really are dimmer
    np.testing.assert_allclose(sun, expected, rtol=5e-4, atol=0)


# --------------------------------------------------------------------------- laser dots
@pytest.fixture(scope="module")
def night_dots(scene_kit, renderer):
    """Seed 000's rig at night on flat Lambertian ground, full ICX267 sensor
    (1292 x 964: the 1/e^2 dot radius is ~1.3 px, so the 12 px windows hold
    whole dots and 256 low-discrepancy samples per pixel integrate them;
    on a smaller sensor with the same field of view the dots shrink below
    a pixel and their windows overlap). Equal beams, a 0.1 nm line."""
    from slsim.render.passes import render_passes

    scene = scene_kit.variant("bumper_night_1p2m", **FLAT_CAMERA, **{
        "projectors.0.line_width_nm": 0.1, "projectors.0.beam_nonuniformity": 0.0})
    rs = scene_kit.build(scene)
    return scene, rs, render_passes(rs, seed=3)


def test_dots_land_where_the_grating_equation_says(night_dots):
    """The ray-cast truth against the beams of ``reference.beam_hits_m``:
    hit points to 1 um, pinhole pixel positions to 1e-3 px (float32 in the
    ray cast)."""
    scene, rs, passes = night_dots
    dots = passes.dots["laser_laser"]
    hits = beam_hits_m(scene, scene.projectors[0])
    assert dots.visible.all()
    np.testing.assert_allclose(dots.hit_m, hits, atol=1e-6)
    cam, axes = camera_pose(scene)
    s, f = scene.camera.sensor, scene.camera.lens.focal_length_mm * 1e-3
    p = (hits - cam) @ axes
    uv = np.column_stack([f * p[:, 0] / p[:, 2] / (s.pixel_pitch_x_um * 1e-6) + s.width_px / 2,
                          f * p[:, 1] / p[:, 2] / (s.pixel_pitch_y_um * 1e-6) + s.height_px / 2])
    np.testing.assert_allclose(dots.pixel_uv, uv, atol=1e-3)


def test_dot_sum_equals_the_power_the_pupil_collects(night_dots):
    """Sum of a dot's pixels [e-/s], from first principles:

    * beam k carries W = P eta_g eta_o / N (equal beams); whatever its
      incidence, all of W lands on the ground, so int E dA = W;
    * a Lambertian surface sends radiance L = rho E / pi, so the spot's
      radiant intensity towards the camera is I = int L cos(e) dA =
      rho W cos(e) / pi (the spot, ~2 mm, is tiny against r ~ 1.3 m);
    * the pupil, seen from r at phi off the optical axis, subtends
      Omega = A_p cos(phi) / r^2. With the exact pupil form the etendue of
      a pixel of solid angle p_x p_y / f^2 is p_x p_y pi / (1 + 4 N^2), so
      A_p = pi f^2 / (1 + 4 N^2) (the paraxial pi (f / 2N)^2 is 3.2 %
      more at F/2.8);
    * power to electrons: QE F L lambda / (h c); the line is symmetric and
      lambda linear, so its mean wavelength is exactly 660 nm.

    Tolerance 0.3 % per dot: the dot's hard-to-sample Gaussian edge at 256
    low-discrepancy samples per pixel spreads the sums by 0.06 % rms
    (0.4 % at 64 spp); e, phi and r vary across the spot by (w / r)^2 ~
    1e-6; the 12 px window holds the Gaussian to 1e-18. The mean of the
    11 dots within 0.1 %. Measured: every dot within 0.12 %.
    """
    scene, rs, passes = night_dots
    img, dots = passes.images["laser_laser"], passes.dots["laser_laser"]
    proj = scene.projectors[0]
    assert (proj.power_w, proj.grating_efficiency, proj.optics_efficiency) == (0.1265, 0.7, 0.9)
    beam_w = 0.1265 * 0.7 * 0.9 / 11
    f = scene.camera.lens.focal_length_mm * 1e-3
    pupil_m2 = math.pi * f * f / (1 + 4 * F_NUMBER**2)
    e_per_j = QE * FILTER * LENS * 660e-9 / (H_PLANCK_J_S * C_LIGHT_M_PER_S)
    cam, axes = camera_pose(scene)
    ratios = []
    for k, hit in enumerate(beam_hits_m(scene, scene.projectors[0])):
        to_cam = cam - hit
        r = np.linalg.norm(to_cam)
        cos_e, cos_phi = to_cam[2] / r, -to_cam @ axes[:, 2] / r
        expected = beam_w * ALBEDO * cos_e / math.pi * pupil_m2 * cos_phi / r**2 * e_per_j
        x0, y0 = rs.window_origin(dots.pixel_uv[k])
        ratios.append(img[y0:y0 + rs.window, x0:x0 + rs.window].sum() / expected)
    ratios = np.array(ratios)
    np.testing.assert_allclose(ratios, 1.0, rtol=3e-3)
    assert ratios.mean() == pytest.approx(1.0, abs=1e-3)
