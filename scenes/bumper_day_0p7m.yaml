# Seed 000 day test, second (0.7 m) mechanical configuration.
extends: bumper_day_1p2m.yaml
name: bumper_day_0p7m
description: Virtual bumper by day, slant range 0.7 m (seed 000's closer configuration).
rig:
  slant_range_m: 0.7
# Seed 000 Fig. 13's day 0.7 m test saw an obstacle in 119 of its 529
# frames (22 %), a figure of the experiment's design like its frame count;
# a share of 0.25 of the path gives 118 of 529 under the hand drive
# (seed 0). No result of this condition is used.
world:
  obstacles: {share: 0.25}
# The blind prediction: this condition shapes no fit, and its threshold is
# fixed before its set is scored -- the day 1.2 m F1-best T at the fitted
# values (the protocol puts the dots at 230 DN at either range).
protocol:
  threshold_dn: 100
