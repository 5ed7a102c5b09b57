# The bumper rig on lunar polar regolith: no atmosphere, blackbody Sun at
# 1 AU skimming the horizon (polar elevations stay within a few degrees).
extends: _bumper.yaml
name: lunar_polar_day
description: Virtual bumper on lunar highland regolith (Lunar-Lambert) under a 4 deg polar Sun.
environment:
  body: moon
  sun:
    spectrum: blackbody
    elevation_deg: 4
    azimuth_deg: 90
terrain:
  surface:
    material: lunar_lambert
    albedo: lunar_soil_67641
