"""Rendered passes against analytic radiometry and ray-cast geometry.

Images are small (tens of pixels) and sample counts low; tolerances are
those the issue sets (2 % per pixel, 3 % per dot, 0.3 px centroids)."""

import math

import numpy as np
import pytest

from conftest import SCENES
from slsim.config import load_scene
from slsim.config.models import Scene

mi = pytest.importorskip("mitsuba")


def _variant_ok():
    from slsim.render.variant import ensure_variant

    return ensure_variant()


def _scene(name: str, **overrides) -> Scene:
    """A shipped scene with a small sensor and flat ground, plus overrides."""
    raw = load_scene(SCENES / f"{name}.yaml").model_dump()
    raw["world"] = {"seed": 0}
    for path, value in overrides.items():
        node = raw
        keys = path.split(".")
        for k in keys[:-1]:
            node = node[int(k)] if k.isdigit() else node[k]
        node[int(keys[-1]) if keys[-1].isdigit() else keys[-1]] = value
    return Scene.model_validate(raw)


def _small(scene: Scene, width: int, height: int, focal_mm: float | None = None) -> Scene:
    raw = scene.model_dump()
    raw["camera"]["sensor"]["width_px"], raw["camera"]["sensor"]["height_px"] = width, height
    if focal_mm:
        raw["camera"]["lens"]["focal_length_mm"] = focal_mm
    return Scene.model_validate(raw)


def _build(scene):
    from slsim.render.scene import RenderScene
    from slsim.world import build_world

    return RenderScene(scene, build_world(scene))


def _analytic_sun(scene: Scene, rs) -> np.ndarray:
    """Per-pixel analytic Sun rate (seed 001 Eq. 4-7 / seed 000 Eq. 3-5) on
    the flat ground, evaluated at each pixel centre's ground point."""
    from slsim.physics import radiometry as rad
    from slsim.design import sources
    from slsim.physics.optics import CameraModel
    from slsim.physics.response import camera_response
    from slsim.physics.sunlight import solar_spectra, sun_direction
    from slsim.photometry import radiance_factor
    from slsim.rig import central_ground_point, intersect_plane
    from slsim.spectral import resolve_curve

    s, f = scene.camera.sensor, scene.camera.lens.focal_length_mm * 1e-3
    v, u = np.mgrid[0:s.height_px, 0:s.width_px] + 0.5
    cam_dirs = np.stack([(u - s.width_px / 2) * s.pixel_pitch_x_um * 1e-6 / f,
                         (v - s.height_px / 2) * s.pixel_pitch_y_um * 1e-6 / f, np.ones_like(u)], -1)
    dirs = cam_dirs.reshape(-1, 3) @ rs.pose.camera_to_rover.T
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    n = scene.terrain.normal
    pts = intersect_plane(rs.pose.camera_position_m, dirs, central_ground_point(scene.rig), n)
    sun = sun_direction(scene.environment.sun)
    to_cam = -dirs
    cos = lambda a, b: np.clip((a * b).sum(-1), -1, 1)  # noqa: E731
    i = np.degrees(np.arccos(cos(np.broadcast_to(n, dirs.shape), np.broadcast_to(sun, dirs.shape))))
    e = np.degrees(np.arccos(cos(np.broadcast_to(n, dirs.shape), to_cam)))
    a = np.degrees(np.arccos(cos(np.broadcast_to(sun, dirs.shape), to_cam)))
    factor = radiance_factor(scene.terrain.surface.material, i, e, a)
    wl = rad.BROADBAND_GRID_NM
    spec = (resolve_curve(scene.terrain.surface.albedo)(wl) * solar_spectra(scene).direct_normal(wl)
            * camera_response(scene).electrons_per_joule(wl) / math.pi)
    per_factor = CameraModel.from_scene(scene).etendue_m2_sr() * rad.integrate(spec, wl)
    out = (factor * per_factor).reshape(s.height_px, s.width_px)
    cos_phi = 1.0 / np.linalg.norm(cam_dirs, axis=-1)
    return np.where(np.isfinite(pts[:, 0]).reshape(out.shape), out * cos_phi**4, 0.0)


@pytest.fixture(scope="module")
def lambert_plane():
    _variant_ok()
    sc = _small(_scene("pixl_sparse"), 48, 36)
    return sc, _build(sc)


def test_flat_lambertian_plane_matches_analytic_rate(lambert_plane):
    scene, rs = lambert_plane
    img = rs.render_group("sun", spp=4, seed=1)
    ref = _analytic_sun(scene, rs)
    assert np.all(ref > 0)
    assert np.max(np.abs(img / ref - 1)) < 0.02
    # Seed 001 Table 4 flavour: the closed-form budget agrees too.
    from slsim.design import budget

    assert np.median(img) == pytest.approx(budget(scene).electron_rate_e_per_s["sun"], rel=0.02)


def test_flat_lunar_lambert_plane_matches_analytic_rate():
    _variant_ok()
    scene = _small(_scene("lunar_polar_day", **{"environment.sun.elevation_deg": 25.0,
                                               "environment.sun.azimuth_deg": 150.0}), 40, 30)
    rs = _build(scene)
    img = rs.render_group("sun", spp=16, seed=2)  # albedo is red-sloped: spectral noise
    ref = _analytic_sun(scene, rs)
    assert np.all(ref > 0)
    assert np.max(np.abs(img / ref - 1)) < 0.02
    # ... and it is not Lambert: the same plane as a Lambertian differs.
    raw = scene.model_dump()
    raw["terrain"]["surface"]["material"] = "lambertian"
    lambert = _analytic_sun(Scene.model_validate(raw), rs)
    assert np.median(np.abs(img / lambert - 1)) > 0.1


@pytest.fixture(scope="module")
def night_dots():
    _variant_ok()
    from slsim.render.passes import render_passes

    sc = _scene("bumper_night_1p2m")
    rs = _build(sc)
    passes = render_passes(rs, seed=3)
    return sc, rs, passes


def _dot_tiles(rs, passes, group="laser_laser"):
    img, dots = passes.images[group], passes.dots[group]
    w = rs.window
    for k in np.flatnonzero(dots.visible):
        x0, y0 = rs.window_origin(dots.pixel_uv[k])
        yield k, img[y0:y0 + w, x0:x0 + w], x0, y0


def test_laser_pass_has_eleven_separate_dots_at_the_raycast_positions(night_dots):
    scene, rs, passes = night_dots
    dots = passes.dots["laser_laser"]
    assert dots.visible.sum() == 11
    # Separate: spacing well above the window and a dark gap between dots.
    assert np.min(np.diff(np.sort(dots.pixel_uv[:, 0]))) > 15
    row = passes.images["laser_laser"][int(dots.pixel_uv[0, 1])]
    mid = ((dots.pixel_uv[:-1, 0] + dots.pixel_uv[1:, 0]) / 2).astype(int)
    assert np.all(row[mid] < 1e-3 * row.max())
    w = rs.window
    for k, tile, x0, y0 in _dot_tiles(rs, passes):
        yy, xx = np.mgrid[0:w, 0:w] + 0.5
        cu, cv = (tile * xx).sum() / tile.sum() + x0, (tile * yy).sum() / tile.sum() + y0
        assert math.hypot(cu - dots.pixel_uv[k, 0], cv - dots.pixel_uv[k, 1]) < 0.3


def test_dot_energy_equals_beam_power_times_brdf_etendue_and_srf(night_dots):
    """Sum over a dot = P_k rho/pi * A_a cos(e) cos(phi) / r^2 * integral(SRF g),
    phi the dot's angle off the optical axis (within 3 %)."""
    from slsim.physics import radiometry as rad
    from slsim.render.response import laser_srf
    from slsim.render.builder import beam_powers_w

    scene, rs, passes = night_dots
    proj = scene.projectors[0]
    powers = beam_powers_w(proj)
    dots = passes.dots["laser_laser"]
    wl, srf = laser_srf(scene, proj)
    rho = 0.08
    a_a = rad.aperture_area_m2(scene.camera.lens.focal_length_mm * 1e-3, scene.camera.lens.f_number)
    for k, tile, _, _ in _dot_tiles(rs, passes):
        p = dots.hit_m[k]
        to_cam = rs.pose.camera_position_m - p
        r = np.linalg.norm(to_cam)
        cos_e = to_cam[2] / r
        cos_phi = -to_cam @ rs.pose.camera_to_rover[:, 2] / r
        expected = powers[k] * rho / math.pi * a_a * cos_e * cos_phi / r**2 * rad.integrate(srf, wl)
        assert tile.sum() == pytest.approx(expected, rel=0.03)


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


def test_cast_shadow_falls_where_geometry_says():
    """A rock under a 15 deg Sun: ground pixels inside the projected shadow
    polygon are dark, those outside are lit (direct light only)."""
    from matplotlib.path import Path as Polygon
    from scipy.spatial import ConvexHull

    _variant_ok()
    from slsim.world import build_world

    scene = _small(_scene("lunar_polar_day", **{
        "environment.sun.elevation_deg": 15.0, "environment.sun.azimuth_deg": 120.0,
        "terrain.surface.material": "lambertian",
        "world.rocks": [{"rock_class": "ejecta_block", "position_m": [0.0, 0.55], "size_m": 0.25,
                         "albedo": 0.3, "yaw_deg": 30, "burial": 0.0}]}), 96, 72, focal_mm=3.5 * 96 / 1292)
    world = build_world(scene)
    from slsim.render.scene import RenderScene

    rs = RenderScene(scene, world)
    img = rs.render_group("sun", spp=4, seed=0)
    rock = next(b.mesh for b in world.bodies if b.name.startswith("rock"))
    sun = np.array([math.cos(math.radians(15)) * math.sin(math.radians(120)),
                    math.cos(math.radians(15)) * math.cos(math.radians(120)), math.sin(math.radians(15))])
    v = np.asarray(rock.vertices)
    shadow_pts = v[:, :2] - (v[:, 2:3] / sun[2]) * sun[:2]  # along -sun onto z = 0
    pts2 = np.vstack([shadow_pts, v[:, :2]])
    shadow = Polygon(pts2[ConvexHull(pts2).vertices])
    # Ground point of every pixel centre, and whether the ray sees the rock first.
    s, f = scene.camera.sensor, scene.camera.lens.focal_length_mm * 1e-3
    vv, uu = np.mgrid[0:s.height_px, 0:s.width_px] + 0.5
    d = np.stack([(uu - s.width_px / 2) * s.pixel_pitch_x_um * 1e-6 / f,
                  (vv - s.height_px / 2) * s.pixel_pitch_y_um * 1e-6 / f, np.ones_like(uu)], -1).reshape(-1, 3)
    d = d @ rs.pose.camera_to_rover.T
    o = rs.pose.camera_position_m
    t = -o[2] / d[:, 2]
    ground = o + t[:, None] * d
    # The (convex) rock's silhouette: hull of its projected vertices.
    uv_rock = rs.camera.project((v - o) @ rs.pose.camera_to_rover)
    silhouette = Polygon(uv_rock[ConvexHull(uv_rock).vertices])
    pix = np.column_stack([uu.ravel(), vv.ravel()])
    on_rock = silhouette.contains_points(pix, radius=-3.0) | silhouette.contains_points(pix, radius=3.0)
    # Exclude ground within ~2 pixel footprints of the shadow's outline.
    margin = 2.0 * np.linalg.norm(rock.centroid - o) * s.pixel_pitch_x_um * 1e-6 / f / math.cos(math.radians(45))
    inside = shadow.contains_points(ground[:, :2])
    near_edge = (shadow.contains_points(ground[:, :2], radius=margin)
                 != shadow.contains_points(ground[:, :2], radius=-margin))
    ratio = (img / _analytic_sun(scene, rs)).ravel()
    dark = inside & ~on_rock & ~near_edge
    lit = ~inside & ~on_rock & ~near_edge
    assert dark.sum() > 50 and lit.sum() > 500
    assert np.mean(ratio[dark] < 0.01) > 0.99
    assert np.mean(np.abs(ratio[lit] - 1) < 0.02) > 0.99


def test_pixl_grid_centroids_and_energy_on_the_calibration_plane():
    """15 spots on PIXL's flat 0.25-albedo plane (non-square 8.6 x 8.3 um
    pixels, toed-in lasers): centroids within 0.3 px of the ray cast, each
    spot's sum within 3 % of P_k rho/pi A_a cos(e) cos(phi) / r^2 int(SRF g)."""
    _variant_ok()
    from slsim.physics import radiometry as rad
    from slsim.render.passes import render_passes
    from slsim.render.response import laser_srf
    from slsim.render.builder import beam_powers_w

    scene = _scene("pixl_dense", **{"world.target": {"kind": "plane"}})
    rs = _build(scene)
    passes = render_passes(rs, seed=5)
    dots = passes.dots["laser_dense"]
    assert dots.visible.sum() == 15
    proj = scene.projectors[0]
    powers = beam_powers_w(proj)
    wl, srf = laser_srf(scene, proj)
    a_a = rad.aperture_area_m2(12e-3, 16)
    w = rs.window
    yy, xx = np.mgrid[0:w, 0:w] + 0.5
    n = scene.terrain.normal
    for k, tile, x0, y0 in _dot_tiles(rs, passes, "laser_dense"):
        cu, cv = (tile * xx).sum() / tile.sum() + x0, (tile * yy).sum() / tile.sum() + y0
        assert math.hypot(cu - dots.pixel_uv[k, 0], cv - dots.pixel_uv[k, 1]) < 0.3
        to_cam = rs.pose.camera_position_m - dots.hit_m[k]
        r = np.linalg.norm(to_cam)
        cos_e, cos_phi = to_cam @ n / r, -to_cam @ rs.pose.camera_to_rover[:, 2] / r
        expected = powers[k] * 0.25 / math.pi * a_a * cos_e * cos_phi / r**2 * rad.integrate(srf, wl)
        assert tile.sum() == pytest.approx(expected, rel=0.03)


def test_distortion_round_trip_and_dots_follow_it():
    """Brown-Conrady: undistort(distort(x)) = x; a distorted laser pass puts
    each dot's centroid where the distorted ray-cast position says."""
    from slsim.physics.optics import CameraModel

    _variant_ok()
    scene = _scene("bumper_night_1p2m", **{"render.distortion": {"k1": -0.25, "k2": 0.05, "p1": 1e-3,
                                                                 "p2": -5e-4}})
    uv = np.array([[10.0, 20.0], [646.0, 482.0], [1200.0, 900.0]])
    camera = CameraModel.from_scene(scene)
    np.testing.assert_allclose(camera.undistort(camera.distort(uv)), uv, atol=1e-4)
    from slsim.render.passes import render_passes

    rs = _build(scene)
    passes = render_passes(rs, seed=1)
    dots = passes.dots["laser_laser"]
    img = passes.images["laser_laser"]
    for k in np.flatnonzero(dots.visible):
        u, v = dots.pixel_uv[k]
        x0, y0 = int(u) - 8, int(v) - 8
        tile = img[y0:y0 + 16, x0:x0 + 16]
        yy, xx = np.mgrid[0:16, 0:16] + 0.5
        cu, cv = (tile * xx).sum() / tile.sum() + x0, (tile * yy).sum() / tile.sum() + y0
        assert math.hypot(cu - u, cv - v) < 0.3


def test_thin_lens_in_focus_matches_pinhole_dot_energy():
    _variant_ok()
    from slsim.render.passes import render_passes

    # Thin-lens laser passes render full frames: keep the image small.
    small = {"camera.sensor.width_px": 323, "camera.sensor.height_px": 241,
             "camera.lens.focal_length_mm": 3.5 / 4, "render.laser_spp": 64}
    pin = render_passes(_build(_scene("bumper_night_1p2m", **small, **{"render.laser_full_frame": True})), seed=2)
    thin = render_passes(_build(_scene("bumper_night_1p2m", **small, **{"render.thin_lens": True})), seed=2)
    a, b = pin.images["laser_laser"], thin.images["laser_laser"]
    # F/5.6 at 3.5 mm focused at the slant range: the aperture changes where
    # light lands by a fraction of a pixel, not how much arrives.
    assert b.sum() == pytest.approx(a.sum(), rel=0.01)


def test_noise_bar_by_day_on_gravel_under_a_low_sun():
    """lunar_polar_day as shipped (gravel, rocks, 4 deg Sun): across 6
    seeds, the MC noise of sun + laser at dot-core pixels stays below 0.3 x
    the shot noise of the exposure that fills the brightest dot pixel
    (sun_spp 1 over the frame, 256 spp in the dot windows)."""
    _variant_ok()
    from scipy import ndimage

    from slsim.render.passes import render_passes

    scene = load_scene(SCENES / "lunar_polar_day.yaml")
    rs = _build(scene)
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


def _srf_integral(scene, spectrum_nm_values):
    from slsim.physics import radiometry as rad
    from slsim.render.response import BROADBAND_NM, broadband_srf

    wl, srf = broadband_srf(scene, spectrum_nm_values)
    return rad.integrate(srf, wl)


def test_led_pass_on_axis_matches_inverse_square_law():
    """PIXL LED bank (40 x 1.8 mW/sr, 20 mm): the centre pixel of a flat
    0.25-albedo target sees E = N I cos(i) / d^2 (i = 37 deg, the target's
    tilt from the bank's axis), times rho/pi, etendue and the LED SRF."""
    _variant_ok()
    from slsim.physics import radiometry as rad
    from slsim.render.response import BROADBAND_NM
    from slsim.spectral import load_curve

    scene = _small(_scene("pixl_dense", **{"world.target": {"kind": "plane"}, "leds.enabled": True}), 64, 48,
                   focal_mm=12.0 * 64 / 752)
    rs = _build(scene)
    img = rs.render_group("leds", spp=64, seed=0)
    leds = scene.leds
    rel = load_curve(leds.spectrum)(BROADBAND_NM)
    cos_i = math.cos(math.radians(scene.terrain.slope_deg))
    e = leds.count * leds.radiant_intensity_w_per_sr * cos_i / leds.distance_m**2
    expected = rs.etendue * 0.25 / math.pi * e * _srf_integral(scene, rel / rad.integrate(rel, BROADBAND_NM))
    centre = img[23:25, 31:33].mean()
    assert centre == pytest.approx(expected, rel=0.03)


def test_sky_pass_on_flat_ground_is_the_diffuse_irradiance():
    """An isotropic sky of radiance E_dh / pi lights flat Lambertian ground
    with E_dh: every pixel sees rho E_dh / pi (x etendue, SRF, cos^4)."""
    _variant_ok()
    from slsim.design import sources
    from slsim.physics.optics import CameraModel
    from slsim.physics.response import camera_response
    from slsim.physics.sunlight import solar_spectra, sun_direction
    from slsim.render.response import BROADBAND_NM

    scene = _small(_scene("bumper_day_1p2m"), 48, 36)
    rs = _build(scene)
    img = rs.render_group("sky", spp=256, seed=0)
    e_dh = solar_spectra(scene).diffuse_horizontal(BROADBAND_NM)
    expected = rs.etendue * 0.08 / math.pi * _srf_integral(scene, e_dh) * rs.falloff
    assert np.median(img / expected) == pytest.approx(1.0, rel=0.02)
