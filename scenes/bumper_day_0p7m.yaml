# Seed 000 day test, second (0.7 m) mechanical configuration.
extends: bumper_day_1p2m.yaml
name: bumper_day_0p7m
description: Virtual bumper by day, slant range 0.7 m (seed 000's closer configuration).
rig:
  slant_range_m: 0.7
# The blind prediction: this condition shapes no fit, and its threshold is
# fixed before its set is scored -- the day 1.2 m F1-best T at the fitted
# values (the protocol puts the dots at 230 DN at either range).
protocol:
  threshold_dn: 110
