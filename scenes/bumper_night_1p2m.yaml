# Seed 000 night test: Roverscape at night, no Sun, 1.2 m target distance.
extends: _bumper.yaml
name: bumper_night_1p2m
description: Virtual bumper at night (no ambient light), slant range 1.2 m.
environment:
  body: earth
  sun: null
