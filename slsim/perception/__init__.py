"""Perception: hazard and spot detectors that read camera frames (numpy,
scipy, OpenCV only -- no renderer, world or mesh code, so they run on real
frames too). Not to be confused with :mod:`slsim.camera`, the CCD chain."""
