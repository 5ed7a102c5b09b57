"""Detector chain: exposing one 1292x964 frame (every stage on) against a
bare numpy baseline doing only Poisson + Gaussian + round on the same array,
with numpy's Generator and with keyed noise (``slsim.camera.noise``)."""

from __future__ import annotations

import itertools

import numpy as np

from benchmarks.harness import Result, best_of, case

BASELINE = "bare numpy Poisson + Gaussian + round"


def _setup():
    from slsim.camera import DetectorModel, fixed_pattern
    from slsim.config import load_scene

    scene = load_scene("scenes/bumper_day_1p2m.yaml")
    model = DetectorModel.from_scene(scene)
    rng = np.random.default_rng(0)
    # A day-like rate image: lit terrain with texture, e-/s.
    rate = (1.2e6 * (0.5 + rng.random((964, 1292)))).astype(np.float32)
    t = 2e-3
    pattern = fixed_pattern(model, rate.shape)
    gen = np.random.default_rng(1)

    def bare():
        q = gen.poisson(rate * t) + gen.normal(0.0, model.read_noise_e, rate.shape)
        return np.floor(q * model.gain_dn_per_e + 0.5)

    return model, rate, t, pattern, gen, bare


@case("camera.expose_frame")
def expose_frame() -> Result:
    from slsim.camera import expose

    model, rate, t, pattern, gen, bare = _setup()
    t_slsim = best_of(lambda: expose(rate, t, model, gen, pattern), repeat=7)
    t_bare = best_of(bare, repeat=7)
    return Result("camera.expose_frame", f"1292x964 frame, all stages: {1 / t_slsim:.1f} frames/s",
                  t_slsim, t_bare, BASELINE)


@case("camera.expose_frame_keyed")
def expose_frame_keyed() -> Result:
    """The whole chain with keyed shot and read noise, a new frame key per
    exposure (as ``expose_frames`` would give)."""
    from slsim.camera import expose
    from slsim.camera.noise import NoiseKey

    model, rate, t, pattern, gen, bare = _setup()
    frames = itertools.count()
    t_slsim = best_of(lambda: expose(rate, t, model, NoiseKey(1, next(frames)), pattern), repeat=7)
    t_bare = best_of(bare, repeat=7)
    return Result("camera.expose_frame_keyed", f"1292x964 frame, all stages, keyed noise: {1 / t_slsim:.1f} frames/s",
                  t_slsim, t_bare, BASELINE)


@case("camera.keyed_noise")
def keyed_noise() -> Result:
    """The keyed sampler alone doing the baseline's work: Poisson +
    Gaussian + round on the same array."""
    from slsim.camera import noise
    from slsim.camera.noise import NoiseKey

    model, rate, t, pattern, gen, bare = _setup()
    frames = itertools.count()

    def keyed():
        key = NoiseKey(1, next(frames))
        q = noise.poisson(rate * t, key)
        q += noise.normal(rate.shape, key, model.read_noise_e)
        return np.floor(q * model.gain_dn_per_e + 0.5)

    t_slsim = best_of(keyed, repeat=7)
    t_bare = best_of(bare, repeat=7)
    return Result("camera.keyed_noise", f"1292x964 keyed Poisson + Gaussian + round: {1 / t_slsim:.1f} frames/s",
                  t_slsim, t_bare, BASELINE)
