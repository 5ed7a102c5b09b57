"""What the camera refuses: passes the scene does not know, passes of the
wrong size, bad pixels and bad exposures -- and the laser-off frame that
must hold no laser light. Scenes are shrunk to a 32 x 24 sensor."""

import math

import numpy as np
import pytest

from support import load
from slsim.camera import DetectorModel, PassError, combine_passes, expose
from slsim.camera.frames import expose_frames, frame_weights
from slsim.config.models import Scene

H, W = 24, 32


def _scene(name: str, **detector) -> Scene:
    raw = load(name).model_dump()
    raw["camera"]["sensor"].update(width_px=W, height_px=H)
    raw["camera"]["detector"].update(detector)
    return Scene.model_validate(raw)


def _passes(names, value=100.0, shape=(H, W)) -> dict[str, np.ndarray]:
    return {n: np.full(shape, value, np.float32) for n in names}


# --------------------------------------------------------------------------- pass names and weights
def test_a_pass_the_scene_does_not_know_is_refused():
    scene = _scene("bumper_day_1p2m")  # renders sun, sky, laser_laser
    passes = _passes(["sun", "sky", "laser_laser", "laser_extra"])
    for call in (lambda: frame_weights(scene, passes, lasers=False),
                 lambda: expose_frames(scene, passes, exposure_s=1e-3)):
        with pytest.raises(PassError, match=r"laser_extra .*expects sun, sky, laser_laser"):
            call()


def test_every_pass_needs_a_weight():
    passes = _passes(["sun", "laser_a"])
    with pytest.raises(PassError, match="no weight for pass.* laser_a"):
        combine_passes(passes, {"sun": 1.0})
    with pytest.raises(PassError, match="weighted pass.* leds not among"):
        combine_passes(passes, {"sun": 1.0, "laser_a": 0.0, "leds": 1.0})
    # Weighted sums are exact for these small integers.
    mixed = combine_passes({"sun": np.full((2, 2), 3.0), "laser_a": np.full((2, 2), 5.0)},
                           {"sun": 2.0, "laser_a": 0.0})
    assert np.all(mixed == 6.0)


def test_laser_off_frame_holds_no_laser_light():
    """Seed 001 has two projectors (one disabled); however bright their
    passes, the laser-off frame is the one of the Sun and LEDs alone, noise
    draw for noise draw."""
    scene = _scene("pixl_sparse")
    names = ["sun", "laser_dense", "laser_sparse", "leds"]
    dark = {**_passes(names, 0.0), "sun": np.full((H, W), 1e3, np.float32)}
    lit = {**dark, "laser_dense": np.full((H, W), 1e9, np.float32), "laser_sparse": np.full((H, W), 1e9, np.float32)}
    a, b = expose_frames(scene, dark, seed=3, exposure_s=1e-2), expose_frames(scene, lit, seed=3, exposure_s=1e-2)
    assert np.array_equal(a.laser_off.electrons, b.laser_off.electrons)
    assert np.array_equal(a.laser_off.dn, b.laser_off.dn)
    # ...while the enabled projector does light the laser-on frame (1e7 e-,
    # far over the 1e5 e- well).
    assert np.all(b.laser_on.electrons == 1e5) and a.laser_on.electrons.max() < 1e5
    weights = frame_weights(scene, lit, lasers=False)
    assert weights["laser_dense"] == weights["laser_sparse"] == 0.0 and set(weights) == set(names)


# --------------------------------------------------------------------------- shapes and pixels
def test_a_pass_of_the_wrong_size_is_refused():
    scene = _scene("bumper_day_1p2m")
    passes = _passes(["sun", "sky", "laser_laser"], shape=(H // 2, W))
    with pytest.raises(PassError, match=r"pass sun has shape \(12, 32\); the scene's sensor is "
                                        r"\(24, 32\) \(height_px, width_px\)"):
        expose_frames(scene, passes, exposure_s=1e-3)


def test_passes_of_different_shapes_are_refused():
    scene = _scene("bumper_day_1p2m")
    passes = {**_passes(["sun", "sky"]), "laser_laser": np.zeros((H, W + 1), np.float32)}
    with pytest.raises(PassError, match=r"passes of different shapes: laser_laser \(24, 33\), sky \(24, 32\), "
                                        r"sun \(24, 32\)"):
        expose_frames(scene, passes, exposure_s=1e-3)


@pytest.mark.parametrize("bad, kind", [(np.nan, "3 NaN, 0 inf, 0 negative"), (np.inf, "0 NaN, 3 inf, 0 negative"),
                                       (-np.inf, "0 NaN, 3 inf, 3 negative"), (-1.0, "0 NaN, 0 inf, 3 negative")])
def test_bad_pixels_are_refused_and_counted(bad, kind):
    scene = _scene("bumper_day_1p2m")
    passes = _passes(["sun", "sky", "laser_laser"])
    passes["sky"][[0, 5, 23], [0, 7, 31]] = bad
    with pytest.raises(PassError, match=rf"pass sky: 3 pixel\(s\) not a finite rate >= 0 \({kind}\)"):
        expose_frames(scene, passes, exposure_s=1e-3)


# --------------------------------------------------------------------------- exposure
@pytest.mark.parametrize("t", [math.nan, math.inf, -1.0])
def test_an_exposure_that_is_not_a_finite_time_is_refused(t):
    scene = _scene("bumper_night_1p2m")
    with pytest.raises(ValueError, match=r"exposure_s must be a finite number of seconds >= 0"):
        expose_frames(scene, _passes(["laser_laser"]), exposure_s=t)
    model = DetectorModel.from_scene(scene)
    with pytest.raises(ValueError, match=r"exposure_s must be a finite number of seconds >= 0"):
        expose(np.ones((H, W)), t, model, np.random.default_rng(0))
