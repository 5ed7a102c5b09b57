# Seed 000 day test, 1.2 m configuration: clear-sky terrestrial Sun.
extends: _bumper.yaml
name: bumper_day_1p2m
description: Virtual bumper by day (clear sky, SPECTRL2 Sun at 50 deg), slant range 1.2 m.
environment:
  body: earth
  sun:
    spectrum: spectrl2
    elevation_deg: 50
    azimuth_deg: 90
# Seed 000 Sec V-VI as run: one fixed shutter per condition, set so the dots
# on clear ground reach 230 DN; T from the Fig. 11 sweep; the rover's motion
# during the shutter.
protocol:
  shutter: dots_at_target
  target_dn: 230
  # 32 clear frames, 352 dots over about 6 m of gravel: 4 frames (44 dots)
  # left the shutter 3-6 % off the condition's own level (README).
  metering_frames: 32
# Seed 000 Sec VI drove the rover by hand: 0-20 cm/s (mostly 10), stopping
# at obstacles, reversing and weaving past them (slsim.pipeline.drive).
traverse:
  drive: hand
# Seed 000 Fig. 13's day 1.2 m test saw an obstacle in 147 of its 629
# frames (23 %). Under the hand drive a share of 0.27 of the path puts the
# dots on one in 149 of 629 frames (seed 0; the night's 0.35 gives 451 of
# 1,544, its 444).
world:
  obstacles: {share: 0.27}
# Each day test's Sun is an unknown: seed 000 gives neither date nor time.
unknowns:
  - name: sun_elevation
    fields: [environment.sun.elevation_deg]
    unit: deg
    prior: [15, 76]
    source: NASA Ames Roverscape (37.41 N) by day -- the noon Sun stands 29 deg (December) to 76 deg (June) high; mornings and afternoons lower; seed 000 gives no date or time
  - name: sun_azimuth
    fields: [environment.sun.azimuth_deg]
    unit: deg
    prior: [-180, 180]
    source: the hand-driven rover weaved between obstacles, so its heading to the Sun is not given and varied
