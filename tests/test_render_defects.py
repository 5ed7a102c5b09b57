"""Render-stage defects found in review, each held to an independent number.

Each test failed before its fix (figures in the docstrings are the
measured failures) and states its tolerance against the Monte Carlo noise
of its sample counts.
"""

import math

import numpy as np
import pytest

pytestmark = pytest.mark.render


def _flat_day(scene_kit, width=160, height=120):
    """bumper_day_1p2m on flat ground: no gravel, rocks or roughness (the
    flat-world route, ``terrain_mesh: null``), so nothing can interreflect."""
    return scene_kit.small(scene_kit.variant("bumper_day_1p2m"), width, height)


def test_quality_full_equals_fast_on_flat_ground(renderer, scene_kit):
    """A plane cannot light itself, so path tracing (full) must give what
    direct light (fast) gives, pass by pass. Before the fix the sky leaked
    into every pass through escaping BSDF rays: sun median x5.1, laser sum
    x9.7. Tolerance: the Sun pass is noise-free on a flat grey plane (1 %
    on the median ratio); dot sums at 256 ldsampler spp, 1 %."""
    from slsim.render.passes import render_passes

    scene = _flat_day(scene_kit)
    rs = scene_kit.build(scene)
    fast = render_passes(rs, spp=16, seed=1, quality="fast")
    full = render_passes(rs, spp=16, seed=1, quality="full")
    sun = full.images["sun"] / np.maximum(fast.images["sun"], 1e-30)
    assert np.median(sun[fast.images["sun"] > 0]) == pytest.approx(1.0, abs=0.01)
    assert full.images["laser_laser"].sum() == pytest.approx(fast.images["laser_laser"].sum(), rel=0.01)
    # The sky pass itself: means, as its per-pixel noise is skewed at 16 spp
    # (~30 % per pixel, so 0.3 % for the mean of 19 200 pixels).
    assert full.images["sky"].mean() == pytest.approx(fast.images["sky"].mean(), rel=0.01)


def test_beam_pattern_belongs_to_the_projector_not_the_world(scene_kit):
    """seed 001 Sec II: beams vary up to 30 % relative to the brightest.
    The pattern must not change with the world seed, two projectors with the
    same beam count must not share it, and total power is conserved."""
    from slsim.render.builder import beam_powers_w

    a = scene_kit.load("pixl_sparse")
    proj = next(p for p in a.projectors if p.beam_count == 35)
    other_world = scene_kit.variant("pixl_sparse", **{"world.seed": 7})
    same = next(p for p in other_world.projectors if p.name == proj.name)
    np.testing.assert_array_equal(beam_powers_w(proj), beam_powers_w(same))
    twin = proj.model_copy(update={"name": proj.name + "_twin"})
    assert not np.allclose(beam_powers_w(proj), beam_powers_w(twin))
    p = beam_powers_w(proj)
    total = proj.power_w * proj.grating_efficiency * proj.optics_efficiency
    assert p.sum() == pytest.approx(total, rel=1e-12)
    assert p.min() / p.max() == pytest.approx(1 - proj.beam_nonuniformity, rel=1e-12)


def test_distortion_conserves_each_dots_energy(renderer, scene_kit):
    """Strong barrel distortion (k1 = -0.25) moves and squeezes the dots but
    cannot create or destroy light: each dot's summed rate equals the
    undistorted one. Before the fix the sums scaled with the local
    magnification (the outermost dot +3 %). Splatting conserves exactly:
    tolerance 1e-4 (float32 sums)."""
    from slsim.render.passes import render_passes

    # Pinhole passes: with the PSF, dots 20 px apart share Airy tails that
    # a 20 px box cannot split the same way before and after distortion.
    plain = scene_kit.variant("bumper_night_1p2m", **{"camera.psf": None})
    bent = scene_kit.variant("bumper_night_1p2m", **{"render.distortion": {"k1": -0.25, "k2": 0.05},
                                                     "camera.psf": None})
    p0 = render_passes(scene_kit.build(plain), seed=2)
    p1 = render_passes(scene_kit.build(bent), seed=2)
    d0, d1 = p0.dots["laser_laser"], p1.dots["laser_laser"]
    img0, img1 = p0.images["laser_laser"], p1.images["laser_laser"]
    r = 10
    checked = 0
    for k in np.flatnonzero(d0.visible & d1.visible):
        (u0, v0), (u1, v1) = d0.pixel_uv[k].astype(int), d1.pixel_uv[k].astype(int)
        s0 = img0[v0 - r:v0 + r, u0 - r:u0 + r].sum()
        s1 = img1[v1 - r:v1 + r, u1 - r:u1 + r].sum()
        assert s1 == pytest.approx(s0, rel=1e-4), k
        checked += 1
    assert checked == 11
    # The distortion really is strong there: the outer dots moved inwards.
    assert np.abs(d1.pixel_uv[:, 0] - d0.pixel_uv[:, 0]).max() > 5


def test_led_bank_falls_off_like_a_lambertian_led(renderer, scene_kit):
    """A 120 deg LED is a generalised Lambertian source, I = I0 cos(theta)
    (half intensity at 60 deg). On the tilted PIXL target every pixel sees
    E = N I0 cos(theta) cos(i) / d^2 from the bank on the camera axis, with
    theta, i and d computed here from the geometry. Before the fix the bank
    was a uniform spot and the target's edges came out ~1.8x too bright.
    Tolerance 3 %: 64 spp on a 32 x 24 grid at the real field of view."""
    from slsim.render.builder import led_frame
    from slsim.rig import intersect_plane, rig_pose
    from slsim.config.adapters import rig_mount

    scene = scene_kit.small(scene_kit.variant("pixl_dense", **{"world.target": {"kind": "plane", "size_m": 0.2},
                                                               "leds.enabled": True}), 32, 24)
    rs = scene_kit.build(scene)
    img = rs.render_group("leds", spp=64, seed=0)
    pose = rig_pose(rig_mount(scene.rig))
    led_pos, axis = led_frame(scene, pose)
    n = scene.terrain.normal
    rays = rs.camera.pixel_rays().reshape(-1, 3) @ pose.camera_to_rover.T
    ground = pose.camera_position_m + scene.rig.slant_range_m * pose.camera_to_rover[:, 2]
    pts = intersect_plane(pose.camera_position_m, rays, ground, n)
    to_led = led_pos - pts
    d = np.linalg.norm(to_led, axis=1)
    cos_theta = (-to_led / d[:, None]) @ axis
    cos_i = (to_led / d[:, None]) @ n
    e = scene.leds.count * scene.leds.radiant_intensity_w_per_sr * cos_theta * cos_i / d**2
    cos_phi = 1 / np.linalg.norm(rs.camera.pixel_rays().reshape(-1, 3), axis=1)  # off the optical axis
    ratio = img.ravel() / (e * cos_phi**4)
    # Shape: the image follows E up to one constant (the SRF and etendue,
    # held elsewhere); corners are ~20 deg off the LED axis.
    shape = ratio / np.median(ratio)
    assert np.all(np.abs(shape - 1) < 0.03)
    assert cos_theta.min() < 0.97  # the test sees the fall-off


def test_terrestrial_spectra_are_refused_off_earth():
    """ASTM G173 direct/global and SPECTRL2 hold under the Earth's air only."""
    from slsim.physics.sunlight import SunSource, surface_spectra

    for spectrum in ("astm_g173_direct", "astm_g173_global", "spectrl2"):
        assert surface_spectra(SunSource("earth", 40.0, spectrum)).direct_normal is not None
        for body in ("moon", "mars"):
            with pytest.raises(ValueError, match="Earth's atmosphere"):
                surface_spectra(SunSource(body, 40.0, spectrum))


def test_g173_sky_rebuilds_the_tilted_global():
    """ASTM G173's global spectrum is on a 37 deg tilt facing a Sun at
    zenith 48.19 deg. The diffuse horizontal slsim derives must, put back
    through the isotropic-sky tilt model (with the same ground albedo),
    give the tabulated global again; and broadband it is a clear sky's
    diffuse share, 10-20 % of the global horizontal."""
    from slsim.physics.radiometry import integrate
    from slsim.physics.sunlight import G173_GROUND_ALBEDO, g173_diffuse_horizontal
    from slsim.spectral.solar import sd_astm_g173

    dni, glob = sd_astm_g173("astm_g173_direct"), sd_astm_g173("astm_g173_global")
    wl = dni.wavelengths_nm
    dhi = g173_diffuse_horizontal(dni.values, glob.values)
    b, z = math.radians(37.0), math.radians(48.19)
    aoi = math.acos(math.cos(z) * math.cos(b) + math.sin(z) * math.sin(b))  # receiver faces the Sun
    ghi = dni.values * math.cos(z) + dhi
    rebuilt = dni.values * math.cos(aoi) + dhi * (1 + math.cos(b)) / 2 + G173_GROUND_ALBEDO * ghi * (1 - math.cos(b)) / 2
    lit = (wl > 300) & (wl < 1200) & (dhi > 0)  # where silicon sees, and G173 is self-consistent
    np.testing.assert_allclose(rebuilt[lit], glob.values[lit], rtol=1e-3)
    share = integrate(dhi, wl) / integrate(ghi, wl)
    assert 0.10 < share < 0.20


def test_named_edge_albedo_is_kept(scene_kit):
    """A PIXL edge target whose bright half names a spectrum keeps it (it
    was silently replaced by 0.25)."""
    from slsim.world import build_world

    scene = scene_kit.variant("pixl_dense", **{"world.target": {"kind": "edge"},
                                               "terrain.surface.albedo": "rock_bright_33pct"})
    albedos = sorted(str(b.albedo) for b in build_world(scene).bodies)
    assert "rock_bright_33pct" in albedos


def test_backstop_lies_below_a_sloped_terrain_everywhere(scene_kit):
    """The backstop plane must never cut through the terrain: every terrain
    vertex is at least BACKSTOP_DEPTH_M above it, measured along z, also on
    a 25 deg slope with roughness (it cut through before the fix)."""
    from slsim.world import build_world
    from slsim.world.build import BACKSTOP_DEPTH_M

    scene = scene_kit.load("bumper_night_1p2m")
    raw = scene.model_dump()
    raw["terrain"]["slope_deg"] = 25.0
    raw["terrain"]["slope_azimuth_deg"] = 30.0
    raw["world"]["terrain_mesh"]["gravel"]["pebbles_per_m2"] = 0
    raw["world"]["terrain_mesh"]["rms_height_m"] = 0.02
    raw["world"]["rocks"] = []
    raw["world"]["rock_field"]["density_per_m2"] = 0
    world = build_world(type(scene).model_validate(raw))
    terrain = next(b.mesh for b in world.bodies if b.name == "terrain")
    back = next(b.mesh for b in world.bodies if b.name == "backstop")
    p0 = back.vertices[0]
    normal = np.cross(back.vertices[1] - p0, back.vertices[2] - p0)
    normal /= normal[2]
    v = terrain.vertices
    plane_z = p0[2] - (normal[0] * (v[:, 0] - p0[0]) + normal[1] * (v[:, 1] - p0[1]))
    assert np.min(v[:, 2] - plane_z) == pytest.approx(BACKSTOP_DEPTH_M, rel=1e-6)


def test_every_dot_stays_in_the_fixed_ambient_bands(renderer, scene_kit):
    """The ambient bands follow from epipolar geometry alone: whatever the
    terrain (gravel, craters, rocks), every dot's pinhole row lies inside a
    band, well away from its edges."""
    from slsim.render.passes import render_passes

    scene = scene_kit.load("bumper_night_1p2m")
    rs = scene_kit.build(scene)
    dots = render_passes(rs, spp=4, seed=0).dots["laser_laser"]
    bands = rs.layout.bands
    rows = np.array([y0 for _, y0 in bands.origins])
    for k in np.flatnonzero(dots.visible):
        u, v = dots.pinhole_uv[k]
        inside = (rows + 2 <= v) & (v <= rows + bands.height - 2)
        assert inside.any(), (k, v, rows)
        x0 = bands.origins[0][0]
        assert x0 + 2 <= u <= x0 + bands.width - 2


def test_ambient_noise_does_not_change_at_the_dots(renderer, scene_kit):
    """No seam where the labels are: the Monte Carlo noise of an ambient
    pass (the difference of two seeds) is the same at dot pixels as at
    other pixels of the refined band they sit in. Before the fix dot windows
    were 256 spp in a 1 spp frame: the typical noise 4-5x lower exactly at
    the dots. Statistic: the median absolute relative noise (robust to the
    heavy tails of pebble-shadow edges), dot pixels over the rest of the
    band, within [0.5, 2] (~90 lit dot pixels; measured 1.03-1.08 over
    three seed pairs, against 4.2-4.4 for unrefined pixels of the rows)."""
    from slsim.render.passes import render_passes

    scene = scene_kit.load("lunar_polar_day")
    rs = scene_kit.build(scene)
    a = render_passes(rs, seed=1)
    b = render_passes(rs, seed=2)
    noise = (a.images["sun"] - b.images["sun"]) / np.maximum(a.images["sun"] + b.images["sun"], 1e-30)
    dots = a.dots["laser_laser"]
    at_dots = np.zeros(noise.shape, bool)
    for k in np.flatnonzero(dots.visible):
        u, v = dots.pinhole_uv[k].astype(int)
        at_dots[v - 2:v + 2, u - 2:u + 2] = True
    same_rows = np.zeros_like(at_dots)
    for x0, y0 in rs.layout.bands.origins:
        same_rows[y0:y0 + rs.layout.bands.height, x0:x0 + rs.layout.bands.width] = True
    lit = (a.images["sun"] > 0) & (b.images["sun"] > 0)
    mad = lambda m: float(np.median(np.abs(noise[m & lit])))  # noqa: E731
    ratio = mad(at_dots) / mad(same_rows & ~at_dots)
    assert 0.5 < ratio < 2.0


def test_image_space_blur_under_strong_distortion(renderer, scene_kit):
    """The image-space smear moves dot tiles by their pinhole positions, so it
    must run on pinhole passes and be distorted after (it used to cut its
    tiles at pinhole positions out of distorted passes, where the outer dots
    sit ~8 px away: their light was cut off). Against 8 distorted sub-frames: centroids
    within 0.3 px and energy within 2 % (the undistorted test's bar)."""
    import math

    from scipy import ndimage

    from slsim.render.motion import render_subframes, smear_image_space, translated_pose
    from slsim.render.passes import render_passes

    scene = scene_kit.variant("bumper_night_1p2m", **{"terrain.slope_deg": 12.0, "terrain.slope_azimuth_deg": 180.0,
                                                      "render.distortion": {"k1": -0.25, "k2": 0.05}})
    rs = scene_kit.build(scene)
    exposure, speed = 2.0, 0.10
    start = rs.pose
    sub = render_subframes(rs, exposure, speed, subframes=8, seed=1).images["laser_laser"]
    rs.set_pose(translated_pose(start, exposure * speed / 2))
    pinhole = render_passes(rs, seed=1, distort=False)
    smeared = smear_image_space(rs, pinhole, exposure, speed).images["laser_laser"]
    rs.set_pose(start)
    # 1e-2 of the peak: the dots 20 px apart share an Airy floor of ~3e-4.
    labels, n = ndimage.label(ndimage.binary_dilation(sub > 1e-2 * sub.max(), iterations=2))
    assert n == 11
    for i in range(1, n + 1):
        reg = labels == i
        assert math.dist(ndimage.center_of_mass(sub * reg), ndimage.center_of_mass(smeared * reg)) < 0.3
        assert (smeared * reg).sum() == pytest.approx((sub * reg).sum(), rel=0.02)


# --------------------------------------------------------------------------- dot truth (issue 8, first step)
def test_truth_on_flat_ground_is_its_own_reference(renderer, scene_kit):
    """On the flat reference ground every dot is seen, at its expected
    position, at height 0, on the terrain; where it lands, its camera range
    and its pixel follow from the rig's geometry, typed out here.

    bumper: baseline b = 0.26 m, pitch theta = 28 deg, slant range r = 1.2 m,
    so the camera sits h = r cos(theta) above the ground. Beam m (m = -5..5)
    leaves the grating at sin(phi_m) = m sin(1.522 deg) in the camera's
    x-z plane from the projector, b along camera +x. Its component along the
    optical axis is cos(phi_m), and the axis falls h over r, so it meets the
    ground after r / cos(phi_m), at
    x = b + r tan(phi_m), y = r sin(theta); seen from the camera that point
    is r along the optical axis and b + r tan(phi_m) across it, so its range
    is sqrt(r^2 + (b + r tan phi_m)^2) = h / sin(depression), and it images on
    the centre row, u = W/2 + (f/p)(b/r + tan phi_m) (f = 3.5 mm,
    p = 4.65 um, W = 1292, H = 964)."""
    from slsim.render.raycast import cast_dots

    scene = scene_kit.variant("bumper_night_1p2m")
    rs = scene_kit.build(scene)
    d = cast_dots(rs, rs.projectors["laser_laser"])
    assert list(d.visibility) == ["seen"] * 11 and set(d.surface) == {"terrain"}
    np.testing.assert_allclose(d.expected_uv, d.pixel_uv, atol=1e-4)
    np.testing.assert_allclose(d.height_m, 0.0, atol=1e-6)

    b, theta, r = 0.26, math.radians(28.0), 1.2
    h = r * math.cos(theta)
    m = np.arange(-5, 6)
    phi = np.arcsin(m * math.sin(math.radians(1.522)))
    across = b + r * np.tan(phi)
    hits = np.column_stack([across, np.full(11, r * math.sin(theta)), np.zeros(11)])
    np.testing.assert_allclose(d.hit_m, hits, rtol=0, atol=2e-6)
    # The central beam: sqrt(1.2^2 + 0.26^2) = 1.22784 m.
    assert d.camera_range_m[5] == pytest.approx(1.227843, abs=1e-6)
    np.testing.assert_allclose(d.camera_range_m, np.sqrt(r**2 + across**2), rtol=1e-6)
    # The same range from the depression angle of the line of sight below the
    # horizontal: its horizontal run is sqrt(across^2 + (r sin theta)^2).
    depression = np.arctan2(h, np.hypot(across, r * math.sin(theta)))
    np.testing.assert_allclose(d.camera_range_m, h / np.sin(depression), rtol=1e-6)
    f_px = 3.5e-3 / 4.65e-6
    np.testing.assert_allclose(d.pixel_uv[:, 0], 1292 / 2 + f_px * across / r, rtol=0, atol=1e-3)
    np.testing.assert_allclose(d.pixel_uv[:, 1], 964 / 2, rtol=0, atol=1e-3)
    # 20 px neutral spacing of seed 000 Sec V at the centre: tan(1.522 deg) f / p.
    assert d.pixel_uv[6, 0] - d.pixel_uv[5, 0] == pytest.approx(20.0, abs=0.05)


def test_truth_names_the_rock_a_beam_hits_and_its_height(renderer, scene_kit):
    """A 0.2 m block placed on the central beam's ground point takes the
    central dots: they report the rock, a height between 0 and the block's
    top, and an image position shifted from the flat-ground reference along
    the epipolar row only ([SEED000] Sec IV)."""
    from slsim.render.raycast import cast_dots

    flat = scene_kit.build(scene_kit.variant("bumper_night_1p2m"))
    x, y, _ = cast_dots(flat, flat.projectors["laser_laser"]).hit_m[5]
    scene = scene_kit.variant("bumper_night_1p2m", **{"world.rocks": [
        {"rock_class": "ejecta_block", "position_m": (float(x), float(y)), "size_m": 0.2, "burial": 0.0}]})
    rs = scene_kit.build(scene)
    d = cast_dots(rs, rs.projectors["laser_laser"])
    on_rock = d.surface == "rock_0"
    assert on_rock[5] and 0 < on_rock.sum() < 11
    assert np.all((d.height_m[on_rock] > 0.01) & (d.height_m[on_rock] < 0.2))
    np.testing.assert_allclose(d.height_m[~on_rock], 0.0, atol=1e-6)
    shift = d.pixel_uv[on_rock] - d.expected_uv[on_rock]
    assert np.all(np.abs(shift[:, 0]) > 2) and np.allclose(shift[:, 1], 0, atol=1e-3)


def test_truth_classes_for_dots_off_the_image_and_beams_that_miss(renderer, scene_kit):
    from slsim.render.raycast import cast_dots, visibility_class

    narrow = scene_kit.build(scene_kit.small(scene_kit.variant("bumper_night_1p2m"), 400, 48, keep_fov=False))
    d = cast_dots(narrow, narrow.projectors["laser_laser"])
    assert d.visibility[5] == "seen" and "off_image" in set(d.visibility)
    tiny = scene_kit.variant("pixl_dense", **{"world.target": {"kind": "plane", "size_m": 0.004}})
    rs = scene_kit.build(tiny)
    d = cast_dots(rs, next(p for p in rs.projectors.values() if p.beam_count == 15))
    assert "no_hit" in set(d.visibility) and not d.hit[d.visibility == "no_hit"].any()
    # The classes from their three conditions (a truth table).
    hit = np.array([1, 1, 1, 0], bool)
    assert list(visibility_class(hit, np.array([1, 1, 0, 1], bool), np.array([1, 0, 1, 1], bool))) == [
        "seen", "hidden", "off_image", "no_hit"]
