# The bumper rig on lunar polar regolith: no atmosphere, blackbody Sun at
# 1 AU skimming the horizon (polar elevations stay within a few degrees).
extends: _bumper.yaml
name: lunar_polar_day
description: Virtual bumper on lunar highland regolith (Hapke, Sato et al. 2014 Apollo 14 fit) under a 4 deg polar Sun.
environment:
  body: moon
  sun:
    spectrum: blackbody
    elevation_deg: 4
    azimuth_deg: 90
terrain:
  surface:
    # Hapke (2012) with shadow hiding, as fitted to LROC WAC images by Sato
    # et al. (2014, JGR Planets 119, 1775): the Apollo 14 (Fra Mauro) site
    # average at 643 nm, the closest shipped fit to polar highlands; w is
    # the single-scattering albedo spectrum of the same map.
    material: hapke
    albedo: hapke_w_apollo14_sato2014
    hapke: apollo14_fra_mauro_sato2014
world:
  terrain_mesh:
    # Regolith micro-relief instead of the Roverscape's pea gravel: fBm of
    # Hurst exponent 0.75 (Chang'E-4's 5 mm terrain model: H = 0.6-0.85)
    # whose RMS height in 125 mm windows (the heights' standard deviation
    # about their mean) has a median of 4 mm, as measured there (Guo, Fa,
    # Wu, Li & Liu 2021, GRL 48, e2021GL094931); the pointwise RMS over the
    # field's 2 m patches below is what gives that on this 4 mm grid.
    rms_height_m: 0.026
    hurst: 0.75
    gravel: {pebbles_per_m2: 0}
    # Small craters at the lunar steady state, N(>=D) = 10^-1.1 D^-2 per m^2
    # (Trask 1966), fresh profiles of Fassett & Thomson (2014) at d/D = 0.2
    # (fresh sub-km lunar craters: d/D ~ 0.1-0.2, Sun, Yue & Di 2018,
    # Icarus 309, 61), each aged by topographic diffusion to kappa t / R^2
    # uniform in [0, 0.2]: half reach d/D < 0.083, Basilevsky's (1976)
    # most degraded class C, which he found holds half of small craters.
    craters:
      density_per_m2: 0
      sfd: trask_1966
      min_diameter_m: 0.1
      max_diameter_m: 2.0
      profile: fassett_thomson_2014
      depth_to_diameter: 0.2
      degradation_max: 0.2
  # The bumper's four placed rocks, as lunar boulders (albedos as below).
  rocks:
    - {rock_class: large_angular, position_m: [0.25, 0.75], size_m: 0.30, albedo: 0.14, yaw_deg: 20}
    - {rock_class: rounded, position_m: [-0.55, 1.1], size_m: 0.25, albedo: 0.18, yaw_deg: 65, burial: 0.3}
    - {rock_class: small_angular, position_m: [0.7, 0.45], size_m: 0.12, albedo: 0.12}
    - {rock_class: aggregate, position_m: [-0.2, 1.5], size_m: 0.35, albedo: 0.16}
  # Rocks from the VIPER environment specification's cumulative law,
  # N(>=D) = 0.0003 D^-2.482 per m^2 for D = 0.1-2 m (VIPER-MSE-SPEC-001,
  # 2021, as used by NASA Ames' synthterrain), rounded and angular, partly
  # buried.
  rock_field:
    density_per_m2: 0
    sfd: viper_env_spec_2021
    min_size_m: 0.1
    max_size_m: 2.0
    classes: [rounded, rounded, large_angular, small_angular, ejecta_block]
    burial_range: [0.05, 0.35]
    # Lunar-Lambert normal albedos a little above the soil's (Hapke w 0.32
    # gives ~0.1): boulders are less space-weathered than the soil around them.
    albedo_range: [0.10, 0.20]
  # Hazards of every kind on the lunar path: rocks, holes and craters.
  obstacles:
    kinds: [large_angular, ejecta_block, small_angular, aggregate, hole, crater]
# No field data exist for the lunar scenes: their assumptions are in the
# comments above, and the bumper's Roverscape unknowns do not apply.
unknowns: []
