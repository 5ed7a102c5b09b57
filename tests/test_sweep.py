"""``slsim sweep``: seed 000 Eq. 1's contrast over laser power x wavelength,
closed form, against its own linearity, independent spectral arithmetic
and ``slsim design``."""

import csv
import json
import subprocess
import sys

import numpy as np
import pytest
from reference import curve
from support import ROOT, load

from slsim.design.sweep import SweepGrid, analytic_sweep, parse_axis


def test_contrast_is_linear_in_power_and_the_design_answer_reaches_the_threshold():
    """Eq. 1: C - 1 = L_laser / L_sun, and L_laser is proportional to P; so
    (C - 1) / P is the same at every power, and the reported power for the
    threshold gives exactly C = T."""
    scene = load("bumper_day_1p2m")
    rows = analytic_sweep(scene, SweepGrid((0.01, 0.05, 0.3), (660.0, 808.0)))
    for lam in (660.0, 808.0):
        sel = [r for r in rows if r["wavelength_nm"] == lam]
        k = [(r["contrast_ratio"] - 1) / r["laser_power_w"] for r in sel]
        assert np.allclose(k, k[0], rtol=1e-12)
        p_t = sel[0]["power_for_threshold_w"]
        at = analytic_sweep(scene, SweepGrid((p_t,), (lam,)))[0]
        assert at["contrast_ratio"] == pytest.approx(scene.hazard.contrast_threshold, rel=1e-9)


def test_the_scenes_own_point_is_slsim_designs():
    from slsim.design import design

    scene = load("bumper_day_1p2m")
    p = scene.projectors[0]
    row = analytic_sweep(scene, SweepGrid((p.power_w,), (p.wavelength_nm,)))[0]
    assert row["contrast_ratio"] == pytest.approx(design(scene).contrast_ratio, rel=1e-9)


def test_a_tracking_filter_scales_the_laser_by_qe_lens_albedo_and_photon_count():
    """With the filter moved along with the laser, the filter factor is the
    same at every wavelength, so the laser rate's ratio between 700 and
    900 nm is that of QE x lens x albedo x lambda (photons per joule) --
    read here from spectra/*.csv -- to 1 % (the 3 nm line averages them)."""
    scene = load("bumper_day_1p2m")
    cam = scene.camera
    a, b = analytic_sweep(scene, SweepGrid((0.1,), (700.0, 900.0)))

    def chain(lam):
        return (curve(cam.sensor.quantum_efficiency, lam) * curve(cam.lens.transmission, lam)
                * curve(scene.terrain.surface.albedo, lam) * lam)

    assert a["laser_rate_e_per_s"] / b["laser_rate_e_per_s"] == pytest.approx(chain(700.0) / chain(900.0), rel=0.01)
    # and a fixed 660 nm band-pass filter leaves almost nothing of a 900 nm laser
    fixed = analytic_sweep(scene, SweepGrid((0.1,), (900.0,), filter_mode="fixed"))[0]
    assert fixed["laser_rate_e_per_s"] < 0.2 * b["laser_rate_e_per_s"]


def test_axes_parse_and_refuse():
    assert parse_axis("0.01:1:10", "--x") == pytest.approx(tuple(np.linspace(0.01, 1, 10)))
    assert parse_axis("808", "--x") == (808.0,)
    assert parse_axis("0.001:1:4:log", "--x") == pytest.approx((0.001, 0.01, 0.1, 1.0))
    assert parse_axis("0.05,0.2,0.1", "--x") == (0.05, 0.2, 0.1)
    for bad in ("1:2", "a:b:3", "1:2:0", "", "0:1:3:log", "1:2:3:lin", "0.1,a", "0.1,0.2:3"):
        with pytest.raises(ValueError, match="--x"):
            parse_axis(bad, "--x")
    with pytest.raises(ValueError, match="--laser-power-w"):
        SweepGrid((0.0, 1.0), (660.0,)).check()
    with pytest.raises(ValueError, match="--sun-elevation-deg"):
        SweepGrid((1.0,), (660.0,), sun_elevations_deg=(0.0,)).check()


def _slsim(*args, cwd):
    return subprocess.run([sys.executable, "-m", "slsim.cli", *args], capture_output=True, text=True, cwd=cwd)


def test_cli_sweep_writes_the_grid_and_refuses_bad_axes(tmp_path):
    """The acceptance grid: 10 powers x 5 wavelengths on the lunar polar
    day scene, a CSV of 50 rows and the heat map; a bad axis is one line,
    exit 2, nothing written."""
    scene = str(ROOT / "scenes" / "lunar_polar_day.yaml")
    r = _slsim("sweep", scene, "--laser-power-w", "0.01:1:10", "--wavelength-nm", "600:1000:5", "-o", "out",
               "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader((tmp_path / "out" / "sweep.csv").open()))
    assert len(rows) == 50 and {float(x["wavelength_nm"]) for x in rows} == {600, 700, 800, 900, 1000}
    assert (tmp_path / "out" / "sweep.png").stat().st_size > 10_000
    assert json.loads(r.stdout)["points"] == 50
    bad = _slsim("sweep", scene, "--laser-power-w", "1:2", "--wavelength-nm", "600:1000:5", "-o", "bad",
                 cwd=tmp_path)
    assert bad.returncode == 2 and bad.stderr.startswith("slsim: error: --laser-power-w")
    assert "Traceback" not in bad.stderr and not (tmp_path / "bad").exists()


def test_two_laser_powers_give_identical_frames_where_the_laser_adds_no_light():
    """Common random numbers along the power axis: the keyed noise draws
    each pixel from (seed, frame, pixel) alone, so a frame at 10x the
    laser power is byte-identical wherever the laser pass is 0, and
    brighter where it is not. (The laser stays below the full well here:
    a saturated pixel rightly blooms along its column.)"""
    from slsim.camera.frames import expose_frames
    from slsim.products.passes import projector_pass_name, scene_pass_names

    scene = load("bumper_day_1p2m")
    h, w = scene.camera.sensor.height_px, scene.camera.sensor.width_px
    rng = np.random.default_rng(4)
    passes = {name: np.zeros((h, w), np.float32) for name in scene_pass_names(scene)}
    passes["sun"] = rng.uniform(2e3, 2e4, (h, w)).astype(np.float32)
    laser = passes[projector_pass_name(scene.projectors[0])]
    laser[400:420, 300:900:60] = 5e4  # below the full well at 10x (no blooming)
    lo = expose_frames(scene, passes, seed=7, exposure_s=2e-3, laser_scale=1.0).laser_on.dn
    hi = expose_frames(scene, passes, seed=7, exposure_s=2e-3, laser_scale=10.0).laser_on.dn
    dark = laser == 0
    assert np.array_equal(lo[dark], hi[dark])
    assert (hi[~dark].astype(int) >= lo[~dark]).all() and (hi[~dark] > lo[~dark]).mean() > 0.9


def test_the_bumpers_centre_dot_contrast_is_eq1_typed_out():
    """Seed 000 Eq. 1 for bumper_day_1p2m's centre dot, every term written
    out here (as test_budget.py does for PIXL):

    * geometry: camera r cos(theta) = 1.2 cos 28 deg above flat ground, the
      projector 0.26 m to its right; the centre beam, parallel to the
      optical axis, meets the ground 1.2 m from the projector at 28 deg
      incidence, at (0.26, r sin theta), seen from range |camera - dot|;
    * laser: 50 mW x 0.7 x 0.9 / 11 beams, a Gaussian of 1/e^2 radius
      sqrt(w0^2 + (theta_div z)^2) averaged over the pixel's footprint
      p r_c / f (erf per axis), reflected by the 8 % Lambertian gravel
      (rho cos i / pi), through the 1 nm (FWHM) Gaussian line;
    * Sun: pvlib's SPECTRL2 at 40 deg zenith, direct normal times
      cos 40 deg plus the diffuse horizontal, times rho / pi;
    * both through QE x filter x lens x lambda / hc and the etendue.

    Both sides agree to 1e-6; the tolerance is 1e-3, so scaling the Earth
    Sun by 0.7 or 1.15 fails it."""
    import math

    import pvlib
    from reference import electrons_per_joule, pixel_etendue_m2_sr
    from scipy.special import erf

    scene = load("bumper_day_1p2m")
    th = math.radians(28.0)
    cam = np.array([0.0, 0.0, 1.2 * math.cos(th)])
    dot = np.array([0.26, 1.2 * math.sin(th), 0.0])
    r_cam = float(np.linalg.norm(cam - dot))
    g = pixel_etendue_m2_sr(scene)
    rho = 0.08

    p_beam = 0.050 * 0.7 * 0.9 / 11
    w = math.hypot(0.75e-3, 1.0e-3 * 1.2)  # the fitted waist (scenes/_bumper.yaml)
    box = 4.65e-6 * r_cam / 3.5e-3
    e_pixel = p_beam * erf(box / (math.sqrt(2) * w)) ** 2 / box**2
    sigma = 1.0 / (2 * math.sqrt(2 * math.log(2)))
    lw = np.linspace(660.0 - 8, 660.0 + 8, 3201)
    line = np.exp(-0.5 * ((lw - 660.0) / sigma) ** 2) / (sigma * math.sqrt(2 * math.pi))
    laser = g * e_pixel * rho * math.cos(th) / math.pi * np.trapezoid(line * electrons_per_joule(scene, lw), lw)

    atm = scene.environment.sun.atmosphere
    out = pvlib.spectrum.spectrl2(
        apparent_zenith=40.0, aoi=40.0, surface_tilt=0.0, ground_albedo=atm.ground_albedo,
        surface_pressure=atm.surface_pressure_pa, relative_airmass=pvlib.atmosphere.get_relative_airmass(40.0),
        precipitable_water=atm.precipitable_water_cm, ozone=atm.ozone_atm_cm,
        aerosol_turbidity_500nm=atm.aerosol_turbidity_500nm, dayofyear=atm.day_of_year)
    wl = np.arange(300.0, 1200.0, 0.1)
    spec_nm = np.asarray(out["wavelength"], float)
    dni = np.interp(wl, spec_nm, np.ravel(out["dni"]), left=0.0, right=0.0)
    dhi = np.interp(wl, spec_nm, np.ravel(out["dhi"]), left=0.0, right=0.0)
    sun = g * np.trapezoid(rho / math.pi * (math.cos(math.radians(40.0)) * dni + dhi)
                           * electrons_per_joule(scene, wl), wl)

    row = analytic_sweep(scene, SweepGrid((0.050,), (660.0,)))[0]
    assert row["laser_rate_e_per_s"] == pytest.approx(laser, rel=1e-3)
    assert row["sun_rate_e_per_s"] == pytest.approx(sun, rel=1e-3)
    assert row["contrast_ratio"] == pytest.approx(1 + laser / sun, rel=1e-3)
