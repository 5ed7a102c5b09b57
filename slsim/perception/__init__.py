"""Perception: hazard and spot detectors that read camera frames (numpy,
scipy, OpenCV only -- no renderer, world or mesh code, so they run on real
frames too). Not to be confused with :mod:`slsim.camera`, the CCD chain.

:mod:`slsim.perception.bumper` is seed 000's virtual-bumper detector;
:mod:`slsim.perception.calibration` what it knows of its rig."""

from slsim.perception.bumper import BACKGROUNDS, Detection, DetectorParams, detect
from slsim.perception.calibration import BumperCalibration, calibration_from_scene

__all__ = ["BACKGROUNDS", "BumperCalibration", "Detection", "DetectorParams", "calibration_from_scene", "detect"]
