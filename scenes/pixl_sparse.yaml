# PIXL sparse grid (35 spots), used for hazard detection on approach.
extends: _pixl.yaml
name: pixl_sparse
description: PIXL structured light, sparse 35-spot laser on, Mars mean-distance Sun.
projectors:
  - {name: dense, enabled: false}
  - {name: sparse, enabled: true}
