# bumper_day_0p7m with every unknown at its assumed value, as before the fit to
# seed 000 Fig. 13 (README, "Field validation"): run it beside the fitted
# scene with `slsim fig13 --scenes scenes/assumed`.
extends: ../bumper_day_0p7m.yaml
description: bumper_day_0p7m, every unknown at its assumed value (before the fit to seed 000 Fig. 13).
projectors:
  - {name: laser, power_w: 0.05, waist_radius_x_mm: 1.5, waist_radius_y_mm: 1.5}
camera:
  psf: {aberration_sigma_um: 0.0}
world:
  terrain_mesh: {gravel: {albedo_log_sigma: 0.3}}
unknowns:
  - {name: laser_power, status: assumed, fitted_to: [], interval: null}
  - {name: beam_waist, status: assumed, fitted_to: [], interval: null}
  - {name: lens_blur, status: assumed, fitted_to: [], interval: null}
  - {name: gravel_albedo_spread, status: assumed, fitted_to: [], interval: null}
  - {name: label_miss_rate, status: assumed, fitted_to: [], interval: null}
  - {name: label_contact_height, status: assumed, fitted_to: [], interval: null}
# slsim's geometric label, as scored before the paper's labeller was modelled.
hazard: {hand_label: null}
protocol: {threshold_dn: f1_best}
