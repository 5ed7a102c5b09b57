# PIXL dense grid (15 spots), used for the distance to the sample.
extends: _pixl.yaml
name: pixl_dense
description: PIXL structured light, dense 15-spot laser on, Mars mean-distance Sun.
