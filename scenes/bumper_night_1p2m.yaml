# Seed 000 night test: Roverscape at night, no Sun, 1.2 m target distance.
extends: _bumper.yaml
name: bumper_night_1p2m
description: Virtual bumper at night (no ambient light), slant range 1.2 m.
environment:
  body: earth
  sun: null
# Seed 000 Sec V-VI as run: one fixed shutter per condition, set so the dots
# on clear ground reach 230 DN; T from the Fig. 11 sweep; the rover's motion
# during the shutter (the night test's false-negative source).
protocol:
  shutter: dots_at_target
  target_dn: 230
  # 32 clear frames, 352 dots over about 6 m of gravel: 4 frames (44 dots)
  # left the shutter 3-6 % off the condition's own level (README).
  metering_frames: 32
  # Longer than the day rule (an unknown, below): 3x puts ~1.4 mm of travel
  # into each night frame at 10 cm/s.
  shutter_scale: 3
# Seed 000 Sec VI drove the rover by hand: 0-20 cm/s (mostly 10), stopping
# at obstacles, reversing and weaving past them (slsim.pipeline.drive).
traverse:
  drive: hand
unknowns:
  - name: night_shutter_scale
    fields: [protocol.shutter_scale]
    prior: [1, 10]
    log_scale: true
    source: seed 000 Sec VI blames night false negatives on motion blur, so the night shutter was longer than the day rule's (dots at 230 DN); how much longer is not given
