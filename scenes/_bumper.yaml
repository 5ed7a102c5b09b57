# Shared rig of the rover "virtual bumper" (seed 000 Sec V). Not a scene on
# its own: day/night/lunar variants extend it and add `environment`.
name: bumper
description: >
  Seed 000 virtual bumper: Allied Vision Manta (Sony ICX267) camera and an
  11-dot 660 nm laser projector, baseline 26 cm, pitch 28 deg.

camera:
  sensor:
    name: Sony ICX267 (Allied Vision Manta)
    width_px: 1292
    height_px: 964
    pixel_pitch_x_um: 4.65
    pixel_pitch_y_um: 4.65
    quantum_efficiency: qe_icx267
    # ICX267-class interline CCD; no EMVA 1288 report was at hand, these are
    # typical values for 4.65 um interline CCDs (assumption).
    full_well_e: 10000
    read_noise_e: 12
    dark_current_e_per_s: 5
    dark_reference_temperature_c: 25
    temperature_c: 25
    adc_bits: 8
  lens:
    focal_length_mm: 3.5
    f_number: 5.6
    transmission: lens_multicoated
  filter: filter_bumper_660nm
  # Lens blur (Gaussian sigma): left unconstrained by the first fit, held at
  # its value there since (unknowns below).
  psf: {aberration_sigma_um: 3.0}
  # Laser speckle on the dots (seed 000 Sec VI: "dots speckling", its main
  # night false-positive source). The contrast is an unknown (below).
  speckle:
    contrast: 0.55

rig:
  baseline_m: 0.26
  pitch_deg: 28
  slant_range_m: 1.2

projectors:
  - name: laser
    wavelength_nm: 660
    line_width_nm: 1.0
    # Seed 000 gives no laser power: inferred from its Fig. 13 counts (night
    # and day 1.2 m, jointly with the beam waist and the gravel spread; the
    # unknowns below). The assumed 50 mW is in scenes/assumed/.
    power_w: 0.1265
    grating_efficiency: 0.7
    optics_efficiency: 0.9
    beams:
      layout: row
      count: 11
      # 20 px neutral dot spacing (seed 000 Sec V): atan(20 * 4.65 um / 3.5 mm)
      inter_beam_angle_deg: 1.522
    # Inferred with the power (unknowns below); the assumed 1.5 mm is in
    # scenes/assumed/.
    waist_radius_x_mm: 0.75
    waist_radius_y_mm: 0.75
    divergence_mrad: 1.0
    beam_nonuniformity: 0.1

terrain:
  surface:
    material: lambertian
    albedo: terrain_pea_gravel

traverse:
  speed_m_per_s: 0.10
  frame_rate_hz: 0.5
  processing_latency_s: 0.5
  braking_distance_m: 0.02

hazard:
  min_obstacle_height_m: 0.10
  # Swath the 11 dots span at 1.2 m (10 x 1.522 deg); seed 000 gives no w.
  swath_width_m: 0.30
  contrast_threshold: 2.0
  # Seed 000's obstacles were "hand labeled in images" (Sec V), its labels
  # at the transitions "have great uncertainty" (Sec VI): scoring against
  # the paper models that labeller on slsim's geometric label
  # (slsim.scoring.labelling). Both values: unknowns below, fitted by
  # `slsim fit-labels` to the night and day 1.2 m counts of the paper-size
  # run (seed 0); neither changes a frame, so a finished run is refitted
  # and scored again without a render.
  hand_label: {miss_rate_per_end: 0.075, min_contact_m: 0.058}

world:
  seed: 2
  terrain_mesh:
    # Covers the camera's whole view at 1.2 m (corners reach 2.6 m ahead).
    size_x_m: 3.6
    size_y_m: 3.0
    centre_y_m: 1.3
    grid_spacing_m: 0.004
    rms_height_m: 0.006
    hurst: 0.8
    # Seed 000 tested rocks only: no craters in the Fig. 13 world (a density
    # > 0 brings them back, e.g. 0.4 per m^2 of 0.15-0.8 m).
    craters: {density_per_m2: 0, min_diameter_m: 0.15, max_diameter_m: 0.8, sfd_exponent: 2.0}
    # Roverscape pea gravel: ~9 mm pebbles, each its own shade.
    gravel: {pebbles_per_m2: 5000, diameter_m: 0.009, height_m: 0.003, albedo_log_sigma: 0.1}
  rocks:
    - {rock_class: large_angular, position_m: [0.25, 0.75], size_m: 0.30, albedo: 0.18, yaw_deg: 20}
    - {rock_class: ejecta_block, position_m: [-0.55, 1.1], size_m: 0.25, albedo: rock_bright_33pct, yaw_deg: 65}
    - {rock_class: small_angular, position_m: [0.7, 0.45], size_m: 0.12, albedo: rock_dark_10pct}
    - {rock_class: aggregate, position_m: [-0.2, 1.5], size_m: 0.35, albedo: 0.22}
  rock_field: {density_per_m2: 0.6, min_size_m: 0.04, max_size_m: 0.2, sfd_exponent: 2.5}
  # Hazards on the path for labelled traverses: seed 000 Sec VI drove a
  # course where 30-40 % of the frames saw one, among positive obstacles
  # only (its four rock classes, albedo < 10 % to 33 %; holes and craters
  # are kinds too, off here).
  obstacles:
    share: 0.35
    height_range_m: [0.12, 0.30]
    kinds: [large_angular, ejecta_block, small_angular, aggregate]

render:
  quality: fast
  sun_spp: 1
  laser_spp: 256
  # Sun and sky in the dot windows: the low polar Sun casts pebble shadows
  # inside dot pixels; 256 keeps them under the noise bar.
  window_spp: 256
  window_px: 12

# Inputs seed 000 does not give (README, "Field validation"): each value
# above is an assumption inside its prior, or (status: inferred) fitted to
# seed 000 Fig. 13's night and day 1.2 m counts (`slsim fit`, 300 frames
# per condition and point, seed 0; the interval is the profile's 95 %, the
# grid's ends where it runs off, the prior's where the grid was cut at it).
# The lens blur is from the first fit (4-frame metering, 1.5 mm waist), the
# others from the second. `slsim unknowns SCENE` lists them. The second
# fit's maximum is shared by 126 and 160 mW (the same simulated counts at
# both); the first in grid order is shipped (docs/field-validation.md,
# "The blind prediction with the fit's uncertainty").
unknowns:
  - name: laser_power
    fields: [projectors.laser.power_w]
    unit: W
    prior: [0.01, 0.2]
    log_scale: true
    source: seed 000 gives no power; 650-660 nm diffractive dot-line modules are sold from 5 to 200 mW (IEC 60825-1 classes 3R to 3B)
    status: inferred
    fitted_to: [bumper_night_1p2m, bumper_day_1p2m]
    interval: [0.1033, 0.2]
  - name: beam_waist
    fields: [projectors.laser.waist_radius_x_mm, projectors.laser.waist_radius_y_mm]
    unit: mm
    prior: [0.5, 3.0]
    source: collimated laser-diode modules emit beams of 1-6 mm diameter (typical datasheet values)
    status: inferred
    fitted_to: [bumper_night_1p2m, bumper_day_1p2m]
    interval: [0.75, 1.988]
  - name: beam_divergence
    fields: [projectors.laser.divergence_mrad]
    unit: mrad
    prior: [0.1, 1.0]
    source: half-angle, the model's convention; collimated laser-diode modules' datasheets give 0.3-1.5 mrad full angle (0.15-0.75 mrad half), widened to 0.1-1
  - name: beam_nonuniformity
    fields: [projectors.laser.beam_nonuniformity]
    prior: [0.0, 0.3]
    source: dot-to-dot power spread of diffractive dot generators, 5-25 % in vendors' uniformity specifications
  - name: lens_blur
    fields: [camera.psf.aberration_sigma_um]
    unit: um
    prior: [0.0, 6.0]
    source: a 3.5 mm F/5.6 machine-vision lens blurs by up to about one 4.65 um pixel (Gaussian sigma) from aberrations and defocus over a 0.7-1.2 m working range (typical MTF data)
    status: inferred
    fitted_to: [bumper_night_1p2m, bumper_day_1p2m]
    interval: [0.0, 3.0]
  - name: gravel_albedo_spread
    fields: [world.terrain_mesh.gravel.albedo_log_sigma]
    prior: [0.1, 0.5]
    source: seed 000 gives the Roverscape's 8 % mean albedo only; mixed-lithology pea gravel varies pebble to pebble by a factor of 1.1-1.6 (log sigma)
    status: inferred
    fitted_to: [bumper_night_1p2m, bumper_day_1p2m]
    interval: [0.1, 0.2]
  - name: pebble_size
    fields: [world.terrain_mesh.gravel.diameter_m]
    unit: m
    prior: [0.006, 0.013]
    source: pea gravel is graded 1/4-1/2 in (6-13 mm) by the landscape trade
  - name: speckle_contrast
    fields: [camera.speckle.contrast]
    prior: [0.1, 1.0]
    source: Goodman (2007) Speckle Phenomena in Optics, Ch. 4-5 -- 1 for fully developed polarised speckle, 0.71 depolarised, less where the surface is smooth at the wavelength scale or the line is broad
  - name: label_miss_rate
    fields: [hazard.hand_label.miss_rate_per_end]
    prior: [0.0, 0.4]
    source: seed 000 Sec VI -- "many false negative errors stemmed from labeling at the transition between clear ground terrain and rock obstacles. These labels have great uncertainty"; a frame early or late per end, from never (0) to four ends in ten
    status: inferred
    fitted_to: [bumper_night_1p2m, bumper_day_1p2m]
    interval: [0.030, 0.1298]
  - name: label_contact_height
    fields: [hazard.hand_label.min_contact_m]
    unit: m
    prior: [0.0, 0.06]
    source: seed 000 labelled in the images (Sec V), where a dot a few mm up a rock bedded in 6-13 mm pea gravel sits where it would on the ground; from the rock's foot (0, the geometric label) to 6 cm, where Eq. 8 has moved the dot 9 px at 1.2 m, half the 20 px spacing
    status: inferred
    fitted_to: [bumper_night_1p2m, bumper_day_1p2m]
    interval: [0.0135, 0.06]
