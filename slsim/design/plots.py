"""Budget plots: what lights the target, and what the camera sees of it
(after [SEED001] Fig. 4 and Fig. 5)."""

from __future__ import annotations

from pathlib import Path

from slsim.config.models import Scene
from slsim.design import sources
from slsim.physics import radiometry as rad
from slsim.config.adapters import camera_response, solar_spectra
from slsim.products.atomic import committed_files
from slsim.spectral import load_curve


def plot_budget(scene: Scene, path: Path) -> None:
    """Two panels: spectral irradiance of the Sun, each enabled laser and the
    LED bank on the target [W m^-2 nm^-1] (log scale), and the camera chain
    (QE, filter, lens and their product)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    wl = rad.BROADBAND_GRID_NM
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 7), sharex=True, constrained_layout=True)
    spectra = solar_spectra(scene)
    if spectra is not None:
        top.plot(wl, spectra.direct_normal(wl), label="Sun (direct, normal)")
        if spectra.diffuse_horizontal is not None:
            top.plot(wl, spectra.diffuse_horizontal(wl), label="sky (diffuse, horizontal)")
    for proj in scene.projectors:
        if not proj.enabled:
            continue
        g = sources.central_dot_geometry(scene, proj)
        spot = sources.laser_spot(scene, proj, g)
        lw = rad.line_grid_nm(proj.wavelength_nm, proj.line_width_nm)
        top.plot(lw, spot.peak_irradiance_w_per_m2 * rad.gaussian_line_shape_per_nm(lw, proj.wavelength_nm,
                                                                                     proj.line_width_nm),
                 label=f"laser '{proj.name}' (spot peak)")
    if scene.leds is not None and scene.leds.enabled:
        rel = load_curve(scene.leds.spectrum)(wl)
        top.plot(wl, rel / rad.integrate(rel, wl) * sources.led_irradiance_w_per_m2(scene), label="LED bank")
    top.set_yscale("log")
    peak = max((line.get_ydata().max() for line in top.get_lines()), default=1.0)
    top.set_ylim(1e-4 * peak, 3 * peak)  # four decades: line wings are not news
    top.set_ylabel("irradiance [W m$^{-2}$ nm$^{-1}$]")
    top.set_title(f"{scene.name}: light on the target")
    top.legend(loc="best", fontsize="small")
    resp = camera_response(scene)
    qe, flt, lens = resp.quantum_efficiency(wl), resp.filter(wl), resp.lens(wl)
    for values, label in ((qe, "QE"), (flt, "filter"), (lens, "lens"), (qe * flt * lens, "QE x filter x lens")):
        bottom.plot(wl, values, label=label)
    bottom.set_xlabel("wavelength [nm]")
    bottom.set_ylabel("fraction")
    bottom.set_ylim(0, 1.05)
    bottom.legend(loc="best", fontsize="small")
    bottom.set_title("camera response")
    with committed_files(Path(path)) as (tmp,):
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
