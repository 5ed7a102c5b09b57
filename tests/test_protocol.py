"""Seed 000's protocol (slsim.pipeline.protocol): one fixed shutter per
condition that puts the dots on clear ground at 230 DN, the clear world it
is metered on, and the motion blur it implies."""

import math

import numpy as np
import pytest

from slsim.pipeline.protocol import MIN_BLUR_TRAVEL_M, Metering, apply_protocol, clear_scene, protocol_request
from slsim.pipeline.sets import DatasetRequest


def test_the_shutter_rule_is_the_arithmetic_of_seed_000(scene_kit):
    """ICX267 stand-in: 8 bits over a 10,000 e- well, K = 255 / 1e4 DN/e-,
    no offset, 5 e-/s dark current. Dots of 1, 2 and 3 Me-/s over 0.5 Me-/s
    of daylight: the median dot peaks at 2.5 Me-/s, so
    t = 230 / (0.0255 (2.5e6 + 5)) = 3.6078 ms; at twice the laser power
    the median is 4.5 Me-/s; a night shutter scale of 3 triples it."""
    scene = scene_kit.load("bumper_day_1p2m")
    m = Metering(np.array([[1e6], [2e6], [3e6]]), np.array([[5e5], [5e5], [5e5]]))
    assert m.shutter_s(scene) == pytest.approx(230 / (0.0255 * (2.5e6 + 5)), rel=1e-9)
    assert m.shutter_s(scene, laser_scale=2.0) == pytest.approx(230 / (0.0255 * (4.5e6 + 5)), rel=1e-9)
    raw = scene.model_dump()
    raw["protocol"]["shutter_scale"] = 3.0
    tripled = type(scene).model_validate(raw)
    assert m.shutter_s(tripled) == pytest.approx(3 * m.shutter_s(scene), rel=1e-12)


def test_the_brightest_pixel_is_found_anew_at_every_laser_power(scene_kit):
    """By day a sunlit pebble in a dot's box can outshine a faint dot. Box
    pixels (laser, ambient) in Me-/s: dot A (1, 0.5) beside a pebble
    (0, 2), dot B (3, 0.5) and dot C (2, 0.5), with pixels off the image.
    Peaks at 1x: 2 (the pebble), 3.5, 2.5 -> median 2.5; at 3x: 3.5 (dot A
    now), 9.5, 6.5 -> median 6.5; at 0.5x: 2, 2, 1.5 -> median 2. A peak
    chosen once at 1x and scaled gives 1.75 at 0.5x."""
    scene = scene_kit.load("bumper_day_1p2m")
    nan = np.nan
    m = Metering(np.array([[1e6, 0.0], [3e6, nan], [2e6, nan]]), np.array([[5e5, 2e6], [5e5, nan], [5e5, nan]]))
    k = 0.0255
    assert m.level_e_per_s() == pytest.approx(2.5e6)
    assert m.level_e_per_s(3.0) == pytest.approx(6.5e6)
    assert m.level_e_per_s(0.5) == pytest.approx(2.0e6)
    assert m.shutter_s(scene, laser_scale=0.5) == pytest.approx(230 / (k * (2.0e6 + 5)), rel=1e-9)
    assert m.to_record() == {"dots": 3, "median_laser_e_per_s": 2e6, "median_ambient_e_per_s": 5e5}


@pytest.mark.parametrize("dots", [100, 900])
def test_the_meterings_error_is_the_medians_standard_error(dots):
    """Peaks drawn from a normal law of relative sd 0.2: the median of n of
    them has the standard error sqrt(pi / 2) 0.2 / sqrt(n) (Laplace's
    asymptotic law of the sample median), 2.5 % at 100 dots and 0.84 % at
    900. One sample's bootstrap estimates it to 21 % (100 dots) and 14 %
    (900) rms, measured over 40 samples; the mean over 20 samples is held
    to 15 %, over 3 of its standard errors."""
    expected = math.sqrt(math.pi / 2) * 0.2 / math.sqrt(dots)
    ratios = []
    for sample in range(20):
        peaks = 1e6 * (1 + 0.2 * np.random.default_rng(sample).standard_normal(dots))
        m = Metering(peaks[:, None], np.zeros((dots, 1)))
        ratios.append(m.level_relative_error() / expected)
    assert np.mean(ratios) == pytest.approx(1.0, abs=0.15)
    assert m.level_relative_error() == m.level_relative_error()  # seeded


def test_the_clear_world_keeps_the_ground_and_drops_every_obstacle(scene_kit):
    scene = scene_kit.load("bumper_day_1p2m")
    clear = clear_scene(scene)
    assert clear.world.obstacles is None and clear.world.rocks == [] and clear.world.holes == []
    assert clear.world.rock_field.density_per_m2 == 0 and clear.world.terrain_mesh.craters.density_per_m2 == 0
    assert clear.world.terrain_mesh.gravel == scene.world.terrain_mesh.gravel
    assert clear.environment == scene.environment and clear.projectors == scene.projectors


def test_motion_blur_follows_the_shutter_and_skips_what_no_pixel_sees(scene_kit):
    scene = scene_kit.load("bumper_night_1p2m")
    raw = scene.model_dump()
    raw["camera"]["detector"]["exposure_s"] = 0.04  # 4 mm of travel at 10 cm/s
    long = type(scene).model_validate(raw)
    req = protocol_request(long, DatasetRequest(frames=2))
    assert req.motion_blur_s == 0.04 and req.motion_method == "image"
    raw["camera"]["detector"]["exposure_s"] = 0.9 * MIN_BLUR_TRAVEL_M / scene.traverse.speed_m_per_s
    assert protocol_request(type(scene).model_validate(raw), DatasetRequest(frames=2)).motion_blur_s is None
    own = DatasetRequest(frames=2, motion_blur_s=0.0)
    assert protocol_request(long, own) is own


@pytest.mark.render
def test_the_protocol_shutter_puts_the_dots_of_a_clear_flat_frame_at_230_dn(renderer, scene_kit):
    """By day on flat ground (so Sun and sky add to every dot): the shutter
    metered on the first poses, applied to a frame further on, gives dot
    peaks whose median is 230 +- 5 DN in the exposed 8-bit frames (mean of
    8 noise draws: shot noise is 2.4 DN at 230 DN). Metering the laser
    alone, or a gain off by 1/255, fails it."""
    from slsim.camera.frames import expose_frames
    from slsim.pipeline.dataset import FrameMaker

    scene = scene_kit.variant("bumper_day_1p2m")
    request = DatasetRequest(frames=12, crop="detector")
    fixed, request = apply_protocol(scene, request)
    t = fixed.camera.detector.exposure_s
    assert t is not None and request.motion_blur_s is None  # 0.3 mm of travel in ~3 ms
    maker = FrameMaker(fixed, request)
    frame = maker.render(9)
    dn = np.mean([expose_frames(fixed, frame.passes, seed=s, crop=maker.crop, laser_off=False).laser_on.dn
                  for s in range(8)], axis=0)
    assert np.all([expose_frames(fixed, frame.passes, seed=0, crop=maker.crop).exposure_s == t])
    crop, peaks = maker.crop, []
    for x, y, v in next(iter(frame.record["dots"].values()))["keypoints"]:
        if v == 2:
            c, r = int(x) - crop.x0_px, int(y) - crop.y0_px
            peaks.append(dn[r - 3:r + 4, c - 3:c + 4].max())
    assert len(peaks) == 11
    assert np.median(peaks) == pytest.approx(230, abs=5)
