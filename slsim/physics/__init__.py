"""Physics shared by design, render and camera: optics, radiometry, sensor
response, sunlight. It works on plain numbers and dataclasses of its own
(:class:`~slsim.physics.optics.CameraModel`,
:class:`~slsim.physics.sunlight.SunSource`, ...) and imports no other room:
:mod:`slsim.config.adapters` builds its inputs from a scene."""
