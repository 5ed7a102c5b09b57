# PIXL structured light (seed 001). Shared by the dense and sparse scenes,
# which differ only in which laser is on (the two are never on together).
name: pixl
description: >
  Mars 2020 PIXL structured-light demonstration system (seed 001): microASC
  CCD behind a 12 mm F/16 lens and an 832 nm band-pass filter, two 832 nm
  lasers split into 15 (dense) and 35 (sparse) beams, 40-LED bank.

environment:
  body: mars
  sun:
    spectrum: blackbody
    orbit_position: mean
    # Seed 001 evaluates the full solar irradiance on the target: the Sun
    # stands on the target's normal (see terrain.slope_deg).
    elevation_deg: 52.96
    azimuth_deg: 90

camera:
  sensor:
    name: PIXL microASC CCD
    width_px: 752
    height_px: 580
    pixel_pitch_x_um: 8.6
    pixel_pitch_y_um: 8.3
    quantum_efficiency: qe_pixl_ccd
    full_well_e: 1.0e5
    read_noise_e: 19
    dark_current_e_per_s: 2
    dark_reference_temperature_c: 10
    temperature_c: 10
    adc_bits: 8
  lens:
    focal_length_mm: 12
    f_number: 16
    transmission: lens_pixl_nir_coated
  filter: filter_pixl_832nm

rig:
  # 40 mm of aluminium structure between camera and lasers (seed 001 Fig. 3).
  baseline_m: 0.040
  pitch_deg: 0
  # Nominal standoff 30 mm from the X-ray optics = 53 mm from the pinhole.
  slant_range_m: 0.053
  # Calibrated at room temperature, operated at -60 C on Mars (seed 001 Sec I).
  calibration_temperature_c: 20
  operating_temperature_c: -60

projectors:
  - name: dense
    wavelength_nm: 832
    line_width_nm: 3
    # 200 mW diode derated to 50 mW.
    power_w: 0.050
    grating_efficiency: 0.3
    optics_efficiency: 0.5
    beams: {layout: grid, rows: 3, columns: 5, pitch_x_deg: 2.0, pitch_y_deg: 2.0}
    # Gaussian 1/e^2 radius 0.5 mm: gives seed 001's 1273 / 546 W/m^2.
    waist_radius_x_mm: 0.5
    waist_radius_y_mm: 0.5
    divergence_mrad: 0
    beam_nonuniformity: 0.3
    # atan(40 mm / 53 mm): the centre beam meets the camera axis at 53 mm.
    toe_in_x_deg: 37.04
    enabled: true
  - name: sparse
    wavelength_nm: 832
    line_width_nm: 3
    power_w: 0.050
    grating_efficiency: 0.3
    optics_efficiency: 0.5
    beams: {layout: grid, rows: 5, columns: 7, pitch_x_deg: 4.0, pitch_y_deg: 4.0}
    waist_radius_x_mm: 0.5
    waist_radius_y_mm: 0.5
    divergence_mrad: 0
    beam_nonuniformity: 0.3
    toe_in_x_deg: 37.04
    enabled: false

leds:
  count: 40
  radiant_intensity_w_per_sr: 1.8e-3
  distance_m: 0.020
  beam_angle_deg: 120
  spectrum: cie:LED-B3
  enabled: false

terrain:
  surface:
    material: lambertian
    albedo: basalt_saddleback_25pct
  # The sample faces the lasers (seed 001 applies the full spot irradiance,
  # 546 / 1273 W/m^2, to it); the camera views it 37 deg off its normal.
  slope_deg: 37.04
  slope_azimuth_deg: 90

world:
  seed: 3
  target: {kind: abraded_basalt, size_m: 0.06, grid_spacing_m: 0.0002}

render:
  quality: fast
  # The grids' epipolar rows fill the image, so ambient light is sampled
  # uniformly (no refined bands): 16 spp keeps its MC noise at spot pixels
  # below 0.3 x shot noise on the abraded basalt (0.25 at the worst facet
  # pixel, median 0.001; 4 spp gave 0.75).
  sun_spp: 16
  # 256: MC noise at spot cores below 0.3 x shot noise of a 1e5 e- well
  # (0.08 measured; 64 spp gave 0.36).
  laser_spp: 256
  # Spots are ~26 px across (1/e^2): windows must hold their tails.
  window_px: 48
