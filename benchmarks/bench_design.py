"""Design tools: a full ``slsim budget`` of the PIXL sparse scene against a
bare numpy evaluation of the same per-pixel integrals on pre-sampled curves
(the floor: no config, no geometry, no spectral objects)."""

from __future__ import annotations

import math

import numpy as np

from benchmarks.harness import Result, best_of, case


@case("design.budget")
def budget_vs_numpy() -> Result:
    from slsim.config import load_scene
    from slsim.design import budget, design
    from slsim.physics import radiometry as rad
    from slsim.config.adapters import camera_model, camera_response, solar_spectra

    scene = load_scene("scenes/pixl_sparse.yaml")
    budget(scene)  # warm caches (curve files, colour import)

    wl = rad.BROADBAND_GRID_NM
    resp = camera_response(scene)
    e_sun = solar_spectra(scene).direct_normal(wl)
    srf = resp.electrons_per_joule(wl)
    albedo = 0.25
    etendue = camera_model(scene).etendue_m2_sr()
    lwl = rad.line_grid_nm(832.0, 3.0)
    g = rad.gaussian_line_shape_per_nm(lwl, 832.0, 3.0)
    lsrf = resp.electrons_per_joule(lwl)

    def bare():
        sun = etendue * np.trapezoid(albedo * e_sun / math.pi * srf, wl)
        laser = etendue * 545.7 * np.trapezoid(albedo * g / math.pi * lsrf, lwl)
        t = 1e5 / (sun + laser)
        return 1e5 / math.sqrt(1e5 + 19**2 + (1e5 / (256 * math.sqrt(12))) ** 2 + 2 * t)

    slsim_s = best_of(lambda: design(scene, budget(scene)), repeat=5)
    base_s = best_of(bare, repeat=5, number=200)
    return Result("design.budget", f"design + budget of pixl_sparse: {slsim_s * 1e3:.1f} ms",
                  slsim_s, base_s, "bare numpy integrals on pre-sampled curves")
