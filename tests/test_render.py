"""Rendered passes against independent radiometry and ray-cast geometry.

The expected rates are computed here and in ``reference.py``, not by
slsim's helpers: physical constants typed in, Planck's law, the scene's spectral curves read from
``spectra/*.csv`` with numpy (slsim's data, not its code), the SPECTRL2
sky straight from pvlib and the LED spectrum straight from colour-science,
the camera and the beams from the rig's definition (frames as documented
in :mod:`slsim.config.models`), the pixel etendue p_x p_y pi / (1 + 4 N^2)
and each pixel's own cos^4. Images are small but keep the real field of
view (``scene_kit.small``), so cos^4 and every off-axis term is tested.
Each tolerance says what limits it (sample count, resolution)."""

import math

import numpy as np
import pytest
from reference import (
    GRID_NM,
    MARS_A_AU,
    MARS_E,
    beam_hits_m,
    camera_pose,
    curve,
    direction,
    electrons_per_joule,
    ground_normal,
    pixel_etendue_m2_sr,
    pixel_mean,
    pixel_rays,
    sun_irradiance_w_per_m2_nm,
)

pytestmark = pytest.mark.render

# --------------------------------------------------------------------------- independent references
# The shared ones (constants, curves, Planck, etendue, camera pose, pixel
# rays, beam hits) are in reference.py; those only this file needs follow.
def _sun_irradiance(scene, wavelength_nm):
    """pi B(lambda, T) (R_sun / D)^2 [W m^-2 nm^-1] of the scene's blackbody
    Sun at its distance, or its body's mean distance (Mars: a (1 + e^2 / 2))."""
    sun = scene.environment.sun
    assert sun.spectrum == "blackbody"
    d_au = sun.distance_au or {"moon": 1.0, "earth": 1.0,
                               "mars": MARS_A_AU * (1 + MARS_E**2 / 2)}[scene.environment.body]
    return sun_irradiance_w_per_m2_nm(wavelength_nm, sun.temperature_k, d_au)


def _pupil_area_m2(scene) -> float:
    """The pupil area that etendue implies, G f^2 / (p_x p_y) = pi f^2 / (1 + 4 N^2)."""
    f, n = scene.camera.lens.focal_length_mm * 1e-3, scene.camera.lens.f_number
    return math.pi * f * f / (1 + 4 * n * n)


def _mcewen_lunar_lambert(cos_i, cos_e, phase_deg):
    """Seed 000 Eq. 4, R / R0 = (1 - L) cos i + 2 L cos i / (cos i + cos e),
    with McEwen's (1996) L(alpha) = 1 - 0.019 a + 2.42e-4 a^2 - 1.46e-6 a^3
    (clamped to [0, 1] where the cubic leaves its fitted range)."""
    a = phase_deg
    ll = np.clip(1 - 0.019 * a + 2.42e-4 * a**2 - 1.46e-6 * a**3, 0.0, 1.0)
    return (1 - ll) * cos_i + 2 * ll * cos_i / (cos_i + cos_e)


def _expected_sun(scene, material: str | None = None, sub: int = 4):
    """Sun pass [e-/s per pixel] on the scene's infinite ground plane:
    rho(lambda) R(i, e, alpha) E_sun(lambda) / pi through the camera
    response, times the etendue and cos^4, averaged over sub x sub points
    of each pixel (what a box-filtered pixel measures)."""
    material = material or scene.terrain.surface.material
    d, cos4 = pixel_rays(scene, sub)
    n, s = ground_normal(scene), direction(scene.environment.sun.elevation_deg, scene.environment.sun.azimuth_deg)
    assert np.all(d @ n < 0), "every pixel must see the ground plane"
    cos_i, cos_e = s @ n, -d @ n
    phase = np.degrees(np.arccos(np.clip(-d @ s, -1, 1)))
    factor = (np.full_like(cos_e, cos_i) if material == "lambertian" else _mcewen_lunar_lambert(cos_i, cos_e, phase))
    wl = GRID_NM
    spectral = np.trapezoid(curve(scene.terrain.surface.albedo, wl) * _sun_irradiance(scene, wl)
                            * electrons_per_joule(scene, wl), wl) / math.pi
    return spectral * pixel_etendue_m2_sr(scene) * pixel_mean(factor * cos4, scene, sub)


def _line_response(scene, projector):
    """int g(lambda) QE F L lambda / (h c) dlambda over the Gaussian laser
    line g of the projector's FWHM, normalised to 1 / nm [e- J^-1]."""
    c, fwhm = projector.wavelength_nm, projector.line_width_nm
    sigma = fwhm / (2 * math.sqrt(2 * math.log(2)))
    wl = np.linspace(c - 6 * fwhm, c + 6 * fwhm, 4001)
    g = np.exp(-0.5 * ((wl - c) / sigma) ** 2) / (sigma * math.sqrt(2 * math.pi))
    return np.trapezoid(g * electrons_per_joule(scene, wl), wl)


def _collected_rate(scene, hit, power_w, albedo, line_response):
    """Summed rate of a dot [e-/s]: the spot's intensity rho W cos(e) / pi
    into the pupil's solid angle A_p cos(phi) / r^2 (see
    test_radiometry_reference.py for the derivation), times the line's
    electrons per joule."""
    cam, axes = camera_pose(scene)
    to_cam = cam - hit
    r = np.linalg.norm(to_cam)
    cos_e, cos_phi = to_cam @ ground_normal(scene) / r, -to_cam @ axes[:, 2] / r
    return power_w * albedo * cos_e / math.pi * _pupil_area_m2(scene) * cos_phi / r**2 * line_response


def _match(dots_hit_m, hits):
    """Index of the independent hit nearest each ray-cast dot, and the distance."""
    dist = np.linalg.norm(dots_hit_m[:, None, :] - hits[None, :, :], axis=-1)
    return dist.argmin(1), dist.min(1)


def _beam_powers(projector):
    """The projector's per-beam powers. The pattern (up to
    ``beam_nonuniformity`` below the brightest) is drawn by slsim from the
    instrument's seed, so it has to come from the library; what can be
    checked independently is checked: the total P eta_g eta_o, the
    brightest and the faintest beam."""
    from slsim.render.builder import beam_powers_w

    p = beam_powers_w(projector)
    total = projector.power_w * projector.grating_efficiency * projector.optics_efficiency
    assert p.sum() == pytest.approx(total, rel=1e-12)
    assert p.min() / p.max() == pytest.approx(1 - projector.beam_nonuniformity, rel=1e-12)
    return p


# --------------------------------------------------------------------------- flat planes under the Sun
@pytest.fixture(scope="module")
def lambert_plane(scene_kit, renderer):
    """PIXL's 0.25-albedo target under the mean-distance Mars Sun, on a
    48 x 36 sensor with PIXL's real 30 x 23 deg field of view."""
    scene = scene_kit.small(scene_kit.variant("pixl_sparse"), 48, 36)
    return scene, scene_kit.build(scene)


def test_flat_lambertian_plane_matches_planck_and_the_modelled_curves(lambert_plane):
    """Every pixel against Planck's law at Mars' mean distance through the
    CSV curves, the etendue and the pixel's cos^4 (Sun on the target's
    normal: cos i = 1). Noise-free pass (delta Sun, flat albedo), so
    5e-4 per pixel covers colour-science's Planck c2 (5e-5), the 1 nm SRF
    tabulation (2e-5), float32 and the pixel-centre cos^4 (3e-5), and
    still resolves the paraxial etendue, 1 / (4 N^2) = 1e-3 high at F/16.
    Measured: within 4e-5."""
    scene, rs = lambert_plane
    img = rs.render_group("sun", spp=4, seed=1)
    expected = _expected_sun(scene)
    assert expected.min() < 0.9 * expected.max()  # cos^4 over the field
    np.testing.assert_allclose(img, expected, rtol=5e-4, atol=0)


def test_flat_lunar_lambert_plane_matches_eq4_per_pixel(scene_kit, renderer):
    """Lunar-Lambert regolith (modelled 67641 albedo) under a 25 deg lunar
    Sun: each pixel's own i, e and alpha in seed 000 Eq. 4 with McEwen's
    L(alpha), against the rendered Sun pass.

    The albedo is red-sloped, so each sample carries spectral noise: 1.3 %
    per sample (measured), 0.16 % per pixel at 64 spp. Tolerance: 1 % per
    pixel (6 sigma over 1200 pixels), and the mean over the image within
    0.05 % (10 sigma of the mean; pixel-centre against pixel-average
    geometry is 1e-4). Measured: max 0.6 %, mean 1e-4."""
    scene = scene_kit.small(scene_kit.variant("lunar_polar_day", **{
        "environment.sun.elevation_deg": 25.0, "environment.sun.azimuth_deg": 150.0,
        "terrain.surface.material": "lunar_lambert", "terrain.surface.albedo": "lunar_soil_67641"}), 40, 30)
    rs = scene_kit.build(scene)
    img = rs.render_group("sun", spp=64, seed=2)
    ratio = img / _expected_sun(scene)
    assert np.max(np.abs(ratio - 1)) < 0.01
    assert ratio.mean() == pytest.approx(1.0, abs=5e-4)
    # ... and it is not Lambert: the same plane as a Lambertian differs.
    assert np.median(np.abs(img / _expected_sun(scene, "lambertian") - 1)) > 0.1


# --------------------------------------------------------------------------- laser dots
@pytest.fixture(scope="module")
def night_dots(scene_kit, renderer):
    from slsim.render.passes import render_passes

    scene = scene_kit.variant("bumper_night_1p2m")
    rs = scene_kit.build(scene)
    return scene, rs, render_passes(rs, seed=3)


def _dot_tiles(rs, passes, group="laser_laser"):
    """Each visible dot's own light (its window through the PSF), on the
    pinhole grid: (k, tile, x0, y0)."""
    dots = passes.dots[group]
    for k, x0, y0, tile in passes.dot_tiles[group]:
        if dots.visible[k]:
            yield k, tile, x0, y0


def _centroid(tile, x0, y0):
    yy, xx = np.mgrid[0:tile.shape[0], 0:tile.shape[1]] + 0.5
    return (tile * xx).sum() / tile.sum() + x0, (tile * yy).sum() / tile.sum() + y0


def test_laser_pass_has_eleven_separate_dots_at_the_raycast_positions(night_dots):
    scene, rs, passes = night_dots
    dots = passes.dots["laser_laser"]
    assert dots.visible.sum() == 11
    # The ray cast lands where the grating equation says (1 um).
    _, dist = _match(dots.hit_m, beam_hits_m(scene, scene.projectors[0]))
    assert dist.max() < 1e-6
    # Separate: spacing well above the window and a dark gap between dots.
    assert np.min(np.diff(np.sort(dots.pixel_uv[:, 0]))) > 15
    row = passes.images["laser_laser"][int(dots.pixel_uv[0, 1])]
    mid = ((dots.pixel_uv[:-1, 0] + dots.pixel_uv[1:, 0]) / 2).astype(int)
    assert np.all(row[mid] < 1e-3 * row.max())
    for k, tile, x0, y0 in _dot_tiles(rs, passes):
        cu, cv = _centroid(tile, x0, y0)
        assert math.hypot(cu - dots.pinhole_uv[k, 0], cv - dots.pinhole_uv[k, 1]) < 0.3


def test_dot_energy_equals_the_power_the_pupil_collects(night_dots):
    """Sum over each dot of the shipped bumper (ICX267 QE, 660 nm Gaussian
    filter, multi-coated lens, 8 % gravel, 1 nm line) against
    P_k rho/pi cos(e) A_p cos(phi) / r^2 int(g QE F L lambda/hc), the
    geometry from the grating equation. Tolerance 0.3 % per dot: the
    Gaussian edge at 256 low-discrepancy spp spreads the sums by 0.06 %
    rms (5 sigma), the 12 px window holds the spot (w ~ 1.3 px) whole, and
    the albedo is flat (no spectral noise). Measured: within 0.12 %."""
    scene, rs, passes = night_dots
    proj = scene.projectors[0]
    powers = _beam_powers(proj)
    dots = passes.dots["laser_laser"]
    hits = beam_hits_m(scene, proj)
    line = _line_response(scene, proj)
    rho = float(curve(scene.terrain.surface.albedo, proj.wavelength_nm))
    for k, tile, _, _ in _dot_tiles(rs, passes):
        j, _ = _match(dots.hit_m[k:k + 1], hits)
        expected = _collected_rate(scene, hits[j[0]], powers[k], rho, line)
        assert tile.sum() == pytest.approx(expected, rel=3e-3)


def test_same_seed_same_bytes_and_noise_below_shot_noise(night_dots):
    """Same seed -> identical bytes. Across seeds, the MC noise in dot-core
    pixels stays below 0.3 x the photon shot noise at the nominal exposure
    (full well in the brightest pixel), at the scene's 256 spp (ldsampler)."""
    from slsim.render.passes import render_passes

    scene, rs, passes = night_dots
    again = render_passes(rs, seed=3)
    assert again.images["laser_laser"].tobytes() == passes.images["laser_laser"].tobytes()
    stack = np.stack([render_passes(rs, seed=s).images["laser_laser"] for s in range(8)])
    mean, std = stack.mean(0), stack.std(0, ddof=1)
    exposure = scene.camera.sensor.full_well_e / mean.max()
    core = mean > 0.5 * mean.max()
    shot = np.sqrt(mean[core] * exposure) / exposure
    assert np.all(std[core] < 0.3 * shot)


def test_cast_shadow_falls_where_geometry_says(scene_kit, renderer):
    """A rock under a 15 deg Sun: ground pixels inside the projected shadow
    polygon are dark, those outside are lit to the Planck reference
    (direct light only)."""
    from matplotlib.path import Path as Polygon
    from scipy.spatial import ConvexHull

    from slsim.world import build_world

    scene = scene_kit.small(scene_kit.variant("lunar_polar_day", **{
        "environment.sun.elevation_deg": 15.0, "environment.sun.azimuth_deg": 120.0,
        "terrain.surface.material": "lambertian", "terrain.surface.albedo": "lunar_soil_67641",
        "world.rocks": [{"rock_class": "ejecta_block", "position_m": [0.0, 0.55], "size_m": 0.25,
                         "albedo": 0.3, "yaw_deg": 30, "burial": 0.0}]}), 96, 72)
    world = build_world(scene)
    from slsim.render.scene import RenderScene

    rs = RenderScene(scene, world)
    img = rs.render_group("sun", spp=16, seed=0)
    rock = next(b.mesh for b in world.bodies if b.name == "rock_0")
    sun = direction(15.0, 120.0)
    v = np.asarray(rock.vertices)
    shadow_pts = v[:, :2] - (v[:, 2:3] / sun[2]) * sun[:2]  # along -sun onto z = 0
    pts2 = np.vstack([shadow_pts, v[:, :2]])
    shadow = Polygon(pts2[ConvexHull(pts2).vertices])
    # Ground point of every pixel centre, and whether the ray sees the rock first.
    d, _ = pixel_rays(scene, 1)
    d = d.reshape(-1, 3)
    o, axes = camera_pose(scene)
    ground = o + (-o[2] / d[:, 2])[:, None] * d
    s, f = scene.camera.sensor, scene.camera.lens.focal_length_mm * 1e-3
    vv, uu = np.mgrid[0:s.height_px, 0:s.width_px] + 0.5
    # The (convex) rock's silhouette: hull of its projected vertices.
    p = (v - o) @ axes
    uv_rock = np.column_stack([f * p[:, 0] / p[:, 2] / (s.pixel_pitch_x_um * 1e-6) + s.width_px / 2,
                               f * p[:, 1] / p[:, 2] / (s.pixel_pitch_y_um * 1e-6) + s.height_px / 2])
    silhouette = Polygon(uv_rock[ConvexHull(uv_rock).vertices])
    pix = np.column_stack([uu.ravel(), vv.ravel()])
    on_rock = silhouette.contains_points(pix, radius=-3.0) | silhouette.contains_points(pix, radius=3.0)
    # Exclude ground within ~2 pixel footprints of the shadow's outline.
    margin = 2.0 * np.linalg.norm(rock.centroid - o) * s.pixel_pitch_x_um * 1e-6 / f / math.cos(math.radians(45))
    inside = shadow.contains_points(ground[:, :2])
    near_edge = (shadow.contains_points(ground[:, :2], radius=margin)
                 != shadow.contains_points(ground[:, :2], radius=-margin))
    ratio = (img / _expected_sun(scene)).ravel()
    dark = inside & ~on_rock & ~near_edge
    lit = ~inside & ~on_rock & ~near_edge
    assert dark.sum() > 50 and lit.sum() > 500
    assert np.all(ratio[dark] < 0.01)  # measured: exactly 0
    # Lit ground: the lunar-soil albedo is red-sloped, so 16 spp leave 0.3 %
    # of spectral noise per pixel; 1.5 % is 5 sigma over ~6500 pixels.
    assert np.all(np.abs(ratio[lit] - 1) < 0.015)


def test_pixl_grid_centroids_and_energy_on_the_calibration_plane(scene_kit, renderer):
    """15 spots on PIXL's flat 0.25-albedo plane (non-square 8.6 x 8.3 um
    pixels, toed-in lasers): hits where the grating equation and toe-in
    put them (1 um), centroids within 0.3 px of the ray cast, each spot's
    sum within 0.3 % of P_k rho/pi cos(e) A_p cos(phi) / r^2 int(g QE F L
    lambda/hc) (the 48 px window holds the 13 px spot radius to 2e-4 along
    y; 256 spp over ~500 spot pixels, flat albedo). Measured: -0.02 % to
    -0.11 %."""
    from slsim.render.passes import render_passes

    scene = scene_kit.variant("pixl_dense", **{"world.target": {"kind": "plane"}})
    rs = scene_kit.build(scene)
    passes = render_passes(rs, seed=5)
    dots = passes.dots["laser_dense"]
    assert dots.visible.sum() == 15
    proj = scene.projectors[0]
    powers = _beam_powers(proj)
    hits = beam_hits_m(scene, proj)
    j, dist = _match(dots.hit_m, hits)
    assert dist.max() < 1e-6 and len(set(j)) == 15
    line = _line_response(scene, proj)
    rho = float(curve(scene.terrain.surface.albedo, proj.wavelength_nm))
    for k, tile, x0, y0 in _dot_tiles(rs, passes, "laser_dense"):
        cu, cv = _centroid(tile, x0, y0)
        assert math.hypot(cu - dots.pinhole_uv[k, 0], cv - dots.pinhole_uv[k, 1]) < 0.3
        expected = _collected_rate(scene, hits[j[k]], powers[k], rho, line)
        assert tile.sum() == pytest.approx(expected, rel=3e-3)


def test_distortion_round_trip_and_dots_follow_it(scene_kit, renderer):
    """Brown-Conrady: undistort(distort(x)) = x; a distorted laser pass puts
    each dot's centroid where the distorted ray-cast position says."""
    from slsim.config.adapters import camera_model
    from slsim.render.passes import render_passes

    scene = scene_kit.variant("bumper_night_1p2m", **{"render.distortion": {"k1": -0.25, "k2": 0.05, "p1": 1e-3,
                                                                            "p2": -5e-4}})
    uv = np.array([[10.0, 20.0], [646.0, 482.0], [1200.0, 900.0]])
    camera = camera_model(scene)
    np.testing.assert_allclose(camera.undistort(camera.distort(uv)), uv, atol=1e-4)
    passes = render_passes(scene_kit.build(scene), seed=1)
    dots = passes.dots["laser_laser"]
    img = passes.images["laser_laser"]
    for k in np.flatnonzero(dots.visible):
        u, v = dots.pixel_uv[k]
        x0, y0 = int(u) - 8, int(v) - 8
        tile = img[y0:y0 + 16, x0:x0 + 16]
        yy, xx = np.mgrid[0:16, 0:16] + 0.5
        cu, cv = (tile * xx).sum() / tile.sum() + x0, (tile * yy).sum() / tile.sum() + y0
        assert math.hypot(cu - u, cv - v) < 0.3


def test_thin_lens_in_focus_matches_pinhole_dot_energy(scene_kit, renderer):
    """F/5.6 at the slant range: the aperture changes where light lands by a
    fraction of a pixel, not how much arrives (1 %: 64 spp over the
    full-frame laser pass of each)."""
    from slsim.render.passes import render_passes

    # Thin-lens laser passes render full frames: keep the image small.
    def small(**extra):
        return scene_kit.small(scene_kit.variant("bumper_night_1p2m", **{"render.laser_spp": 64}, **extra),
                               323, 241)

    pin = render_passes(scene_kit.build(small(**{"render.laser_full_frame": True})), seed=2)
    thin = render_passes(scene_kit.build(small(**{"render.thin_lens": True})), seed=2)
    a, b = pin.images["laser_laser"], thin.images["laser_laser"]
    assert b.sum() == pytest.approx(a.sum(), rel=0.01)


@pytest.mark.slow
def test_noise_bar_by_day_on_gravel_under_a_low_sun(scene_kit, renderer):
    """lunar_polar_day as shipped (gravel, rocks, 4 deg Sun): across 6
    seeds, the MC noise of sun + laser at dot-core pixels stays below 0.3 x
    the shot noise of the exposure that fills the brightest dot pixel
    (sun_spp 1 over the frame, 256 spp in the dot windows)."""
    from scipy import ndimage

    from slsim.render.passes import render_passes

    scene = scene_kit.load("lunar_polar_day")
    rs = scene_kit.build(scene)
    runs = [render_passes(rs, seed=s) for s in range(6)]
    total = np.stack([sum(p.images.values()) for p in runs])
    laser = np.stack([p.images["laser_laser"] for p in runs]).mean(0)
    labels, n = ndimage.label(laser > 0.05 * laser.max())
    core = np.zeros(laser.shape, bool)
    for i in range(1, n + 1):
        region = labels == i
        core |= region & (laser > 0.5 * laser[region].max())
    mean, std = total.mean(0), total.std(0, ddof=1)
    exposure = scene.camera.sensor.full_well_e / mean[core].max()
    shot = np.sqrt(mean[core] * exposure) / exposure
    assert n >= 9 and np.all(std[core] < 0.3 * shot)


# --------------------------------------------------------------------------- LEDs and sky
def test_led_pass_follows_the_point_source_law_per_pixel(scene_kit, renderer):
    """PIXL LED bank (40 x 1.8 mW/sr, 120 deg, 20 mm short of the target on
    the camera axis) on the flat 0.25-albedo target tilted 37 deg: every
    pixel against E = N I0 cos^m(theta) cos(i) / d^2, m = ln(1/2) /
    ln(cos 60 deg) = 1 (half intensity at half the beam angle), at each
    pixel's own target point, times rho/pi, the etendue, cos^4 and the
    response to CIE LED-B3 (from colour-science, normalised).

    A delta light on a flat-albedo plane: the only noise is the light's
    variation within a pixel (up to ~5 %: the bank is 20 mm from 0.45 mm
    footprints), sampled at 256 independent spp: 0.08 % per pixel. So
    0.6 % per pixel (7 sigma over 3072 pixels) and the image mean within
    0.05 %. Measured: max 0.39 %, mean -1.4e-4."""
    import colour

    scene = scene_kit.small(scene_kit.variant("pixl_dense", **{"world.target": {"kind": "plane"},
                                                               "leds.enabled": True}), 64, 48)
    rs = scene_kit.build(scene)
    img = rs.render_group("leds", spp=256, seed=0)
    leds = scene.leds
    assert (leds.count, leds.radiant_intensity_w_per_sr, leds.beam_angle_deg) == (40, 1.8e-3, 120)
    sub = 4
    d, cos4 = pixel_rays(scene, sub)
    cam, axes = camera_pose(scene)
    n = ground_normal(scene)
    p0 = cam + scene.rig.slant_range_m * axes[:, 2]
    hit = cam + (((p0 - cam) @ n) / (d @ n))[..., None] * d
    led = p0 - leds.distance_m * axes[:, 2]
    to_led = led - hit
    dist = np.linalg.norm(to_led, axis=-1)
    cos_theta = -(to_led @ axes[:, 2]) / dist
    cos_i = (to_led @ n) / dist
    m = math.log(0.5) / math.log(math.cos(math.radians(60.0)))
    irradiance = 40 * 1.8e-3 * cos_theta**m * cos_i / dist**2
    sd = colour.SDS_ILLUMINANTS["LED-B3"]
    shape = np.interp(GRID_NM, sd.wavelengths, sd.values, left=0.0, right=0.0)
    response = np.trapezoid(shape * electrons_per_joule(scene, GRID_NM), GRID_NM) / np.trapezoid(shape, GRID_NM)
    rho = float(curve(scene.terrain.surface.albedo, 550.0))
    expected = rho / math.pi * response * pixel_etendue_m2_sr(scene) * pixel_mean(irradiance * cos4, scene, sub)
    assert expected.min() < 0.1 * expected.max()  # the falloff over the field is tested
    ratio = img / expected
    assert np.max(np.abs(ratio - 1)) < 6e-3
    assert ratio.mean() == pytest.approx(1.0, abs=5e-4)


def test_sky_pass_on_flat_ground_is_the_diffuse_irradiance(scene_kit, renderer):
    """An isotropic sky of radiance E_dh / pi lights flat Lambertian ground
    with E_dh: every pixel sees rho E_dh / pi (x etendue, response, cos^4),
    E_dh straight from pvlib's SPECTRL2 for the scene's Sun and atmosphere.

    The sky is sampled by direction: ~8 % noise per pixel at 256 spp, so
    the image mean of rendered / expected is held to 5 standard errors of
    that mean (about 1 %)."""
    import pvlib

    scene = scene_kit.small(scene_kit.variant("bumper_day_1p2m"), 48, 36)
    rs = scene_kit.build(scene)
    img = rs.render_group("sky", spp=256, seed=0)
    sun, atm = scene.environment.sun, scene.environment.sun.atmosphere
    zenith = 90.0 - sun.elevation_deg
    out = pvlib.spectrum.spectrl2(
        apparent_zenith=zenith, aoi=zenith, surface_tilt=0.0, ground_albedo=atm.ground_albedo,
        surface_pressure=atm.surface_pressure_pa, relative_airmass=pvlib.atmosphere.get_relative_airmass(zenith),
        precipitable_water=atm.precipitable_water_cm, ozone=atm.ozone_atm_cm,
        aerosol_turbidity_500nm=atm.aerosol_turbidity_500nm, dayofyear=atm.day_of_year)
    e_dh = np.interp(GRID_NM, np.asarray(out["wavelength"], float), np.ravel(out["dhi"]), left=0.0, right=0.0)
    rho = curve(scene.terrain.surface.albedo, GRID_NM)
    radiance_e = np.trapezoid(rho * e_dh / math.pi * electrons_per_joule(scene, GRID_NM), GRID_NM)
    _, cos4 = pixel_rays(scene, 4)
    ratio = img / (radiance_e * pixel_etendue_m2_sr(scene) * pixel_mean(cos4, scene, 4))
    stderr = ratio.std(ddof=1) / math.sqrt(ratio.size)
    assert 0.03 < ratio.std() < 0.15  # the noise is what the tolerance assumes
    assert ratio.mean() == pytest.approx(1.0, abs=5 * stderr)
