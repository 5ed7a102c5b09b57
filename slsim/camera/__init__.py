"""Detector chain: photo-electron rates [e-/s] -> the DN frames a camera gives.

An ordered chain of named physical stages (after Pyxel), each switchable
in the scene's ``camera.detector.stages`` and named as EMVA 1288 does
[EMVA1288]:

    exposure -> PRNU -> dark current (DSNU, hot pixels; doubling
    temperature) -> shot noise (photo and dark charge in one Poisson draw)
    -> full well and blooming along columns -> read noise -> system gain K
    and black offset -> N-bit ADC (rounding, saturation)

Pure numpy: every random draw comes from a ``numpy.random.Generator``
passed in; each of the sensor's fixed patterns comes from its own stream
of the sensor's seed.
"""

from slsim.camera.chain import DetectorModel, FixedPattern, Frame, expose, fixed_pattern
from slsim.camera.exposure import PassError, auto_exposure_s, combine_passes

__all__ = ["DetectorModel", "FixedPattern", "Frame", "PassError", "auto_exposure_s", "combine_passes", "expose",
           "fixed_pattern"]
