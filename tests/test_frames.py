"""Frames from rendered passes: exposure control, laser-on/off, motion blur,
and the ``slsim expose`` contract."""

import math
import subprocess
import sys

import numpy as np
import pytest

from conftest import SCENES, load

pytest.importorskip("mitsuba")


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    out = {}
    for name in ("bumper_night_1p2m", "bumper_day_1p2m"):
        d = tmp_path_factory.mktemp(name)
        proc = subprocess.run([sys.executable, "-m", "slsim.cli", "render", str(SCENES / f"{name}.yaml"),
                               "-o", str(d)], capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        out[name] = d
    return out


def _expose(*args):
    return subprocess.run([sys.executable, "-m", "slsim.cli", "expose", *map(str, args)], capture_output=True,
                          text=True)


def _dot_stats(frame_png, reference_png, scene_json):
    import json

    from slsim.products.io import read_dn_frame as read_dn_png

    f, r = read_dn_png(frame_png).astype(float), read_dn_png(reference_png).astype(float)
    dots = json.loads(scene_json.read_text())["dots"]["laser_laser"]
    peaks, backgrounds = [], []
    for (u, v), vis in zip(dots["pixel_uv"], dots["visible"]):
        if vis:
            u, v = int(u), int(v)
            peaks.append(f[v - 2:v + 3, u - 2:u + 3].max())
            backgrounds.append(r[v - 2:v + 3, u - 2:u + 3].mean())
    return f, np.array(peaks), np.array(backgrounds)


def test_night_auto_exposure_puts_the_brightest_dots_near_230(rendered, tmp_path):
    d = rendered["bumper_night_1p2m"]
    scene = SCENES / "bumper_night_1p2m.yaml"
    assert _expose(d / "passes.exr", "--scene", scene, "-o", tmp_path / "night.png", "--auto-exposure").returncode == 0
    assert _expose(d / "passes.exr", "--scene", scene, "-o", tmp_path / "ref.png", "--auto-exposure",
                   "--reference").returncode == 0
    frame, peaks, bg = _dot_stats(tmp_path / "night.png", tmp_path / "ref.png", d / "scene.json")
    # A 12-bit variant of the scene writes a 16-bit TIFF with the same exposure logic.
    twelve = tmp_path / "twelve.yaml"
    twelve.write_text(f"extends: {scene}\ncamera: {{sensor: {{adc_bits: 12}}, detector: "
                      f"{{auto_exposure: {{target_dn: 3686}}}}}}\n")
    assert _expose(d / "passes.exr", "--scene", twelve, "-o", tmp_path / "n12.tif", "--auto-exposure").returncode == 0
    from slsim.products.io import read_dn_frame as read_dn_png

    deep = read_dn_png(tmp_path / "n12.tif")
    assert deep.dtype == np.uint16 and 3550 <= deep.max() <= 3830
    assert 222 <= frame.max() <= 238  # shot noise at 90 % of an 1e4 e- well: ~1 %
    assert 222 <= peaks.max() <= 238
    assert np.all(bg < 2)  # no ambient light at night


def test_day_dots_have_weaker_contrast(rendered, tmp_path):
    stats = {}
    for name in ("bumper_night_1p2m", "bumper_day_1p2m"):
        d, scene = rendered[name], SCENES / f"{name}.yaml"
        for ref, png in (("", "f.png"), ("--reference", "r.png")):
            args = [d / "passes.exr", "--scene", scene, "-o", tmp_path / f"{name}{png}", "--auto-exposure"]
            assert _expose(*args, *([ref] if ref else [])).returncode == 0
        stats[name] = _dot_stats(tmp_path / f"{name}f.png", tmp_path / f"{name}r.png", d / "scene.json")
    _, night_peaks, night_bg = stats["bumper_night_1p2m"]
    _, day_peaks, day_bg = stats["bumper_day_1p2m"]
    night_contrast = np.median(night_peaks / np.maximum(night_bg, 0.5))
    day_contrast = np.median(day_peaks / day_bg)
    assert day_bg.min() > 10 and day_contrast < 6 < night_contrast


def test_laser_scale_and_sun_off_recombine_passes(rendered, tmp_path):
    from slsim.camera.frames import expose_frames
    from slsim.products.io import read_passes_exr

    scene = load("bumper_day_1p2m")
    passes = read_passes_exr(rendered["bumper_day_1p2m"] / "passes.exr")
    a = expose_frames(scene, passes, seed=1, exposure_s=1e-3)
    b = expose_frames(scene, passes, seed=1, exposure_s=1e-3, laser_scale=0.0)
    c = expose_frames(scene, passes, seed=1, exposure_s=1e-3, sun=False)
    # Laser scale 0: the laser-on frame is the reference (same mean, own noise).
    assert abs(b.laser_on.electrons.mean() - a.laser_off.electrons.mean()) < 0.01 * a.laser_off.electrons.mean()
    assert c.laser_off.electrons.mean() < 0.01 * a.laser_off.electrons.mean()
    assert not np.array_equal(a.laser_on.dn, a.laser_off.dn)


@pytest.mark.parametrize("case", ["missing_pass", "negative_exposure", "bad_bits", "bad_format"])
def test_expose_bad_input_exits_2_and_writes_nothing(rendered, tmp_path, case):
    d = rendered["bumper_night_1p2m"]
    scene = SCENES / "bumper_night_1p2m.yaml"
    out = tmp_path / "frame.png"
    if case == "missing_pass":
        proc = _expose(d / "passes.exr", "--scene", SCENES / "bumper_day_1p2m.yaml", "-o", out)
        problem = "missing pass"
    elif case == "negative_exposure":
        proc = _expose(d / "passes.exr", "--scene", scene, "-o", out, "--exposure-s", "-0.1")
        problem = "--exposure-s"
    elif case == "bad_format":
        out = tmp_path / "frame.jpg"
        proc = _expose(d / "passes.exr", "--scene", scene, "-o", out)
        problem = ".png"
    else:
        bad = tmp_path / "bits.yaml"
        bad.write_text(f"extends: {scene}\ncamera: {{sensor: {{adc_bits: 20}}}}\n")
        proc = _expose(d / "passes.exr", "--scene", bad, "-o", out)
        problem = "camera.sensor.adc_bits"
    assert proc.returncode == 2 and problem in proc.stderr and "Traceback" not in proc.stderr
    assert not out.exists()


def test_image_space_blur_agrees_with_subframe_integration():
    """Night, 2 s exposure at 10 cm/s towards ground rising 12 deg: the dots
    slide ~3 px along the epipolar line. Image-space smear vs 8 sub-frames:
    centroids within 0.3 px, dot energy within 2 %."""
    from scipy import ndimage

    from slsim.config.models import Scene
    from slsim.render.motion import render_subframes, smear_image_space, translated_pose
    from slsim.render.passes import render_passes
    from slsim.render.scene import RenderScene
    from slsim.world import build_world

    raw = load("bumper_night_1p2m").model_dump()
    raw["world"] = {"seed": 0}
    raw["terrain"].update(slope_deg=12.0, slope_azimuth_deg=180.0)
    scene = Scene.model_validate(raw)
    rs = RenderScene(scene, build_world(scene))
    exposure, speed = 2.0, 0.10
    start = rs.pose
    sub = render_subframes(rs, exposure, speed, subframes=8, seed=1).images["laser_laser"]
    rs.set_pose(translated_pose(start, exposure * speed / 2))
    smeared = smear_image_space(rs, render_passes(rs, seed=1), exposure, speed).images["laser_laser"]
    rs.set_pose(start)
    from slsim.render.raycast import cast_dots

    d0 = cast_dots(rs, rs.projectors["laser_laser"])
    rs.set_pose(translated_pose(start, exposure * speed))
    d1 = cast_dots(rs, rs.projectors["laser_laser"])
    rs.set_pose(start)
    assert np.median(np.abs(d1.pixel_uv[:, 0] - d0.pixel_uv[:, 0])) > 2.0  # the dots really move
    labels, n = ndimage.label(ndimage.binary_dilation(sub > 1e-3 * sub.max(), iterations=2))
    assert n == 11
    for i in range(1, n + 1):
        reg = labels == i
        ca = ndimage.center_of_mass(sub * reg)
        cb = ndimage.center_of_mass(smeared * reg)
        assert math.dist(ca, cb) < 0.3
        assert (smeared * reg).sum() == pytest.approx((sub * reg).sum(), rel=0.02)


@pytest.mark.parametrize("name", ["bumper_night_1p2m", "bumper_day_1p2m"])
def test_shipped_bumper_scene_shows_eleven_dots_where_the_raycast_puts_them(rendered, name):
    """Issue acceptance: the rendered laser pass of the shipped scene (gravel,
    craters, rocks) shows 11 separate dots at the ray-cast positions."""
    import json

    from slsim.products.io import read_passes_exr

    d = rendered[name]
    dots = json.loads((d / "scene.json").read_text())["dots"]["laser_laser"]
    laser = read_passes_exr(d / "passes.exr")["laser_laser"]
    assert sum(dots["visible"]) == 11
    yy, xx = np.mgrid[0:12, 0:12] + 0.5
    for u, v in dots["pixel_uv"]:
        x0, y0 = int(u) - 6, int(v) - 6
        tile = laser[y0:y0 + 12, x0:x0 + 12]
        cu, cv = (tile * xx).sum() / tile.sum() + x0, (tile * yy).sum() / tile.sum() + y0
        assert math.hypot(cu - u, cv - v) < 0.3
    us = np.sort(np.array(dots["pixel_uv"])[:, 0])
    assert np.all(np.diff(us) > 12)
