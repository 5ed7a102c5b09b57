# Inside a permanently shadowed crater: the same regolith, no Sun.
extends: lunar_polar_day.yaml
name: lunar_polar_night
description: Virtual bumper in a permanently shadowed lunar crater (no direct Sun).
environment:
  sun: null
