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
