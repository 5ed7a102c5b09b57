"""Laser speckle: the pixel-integrated contrast against Goodman's integral,
exponential statistics, mean energy, and decorrelation with the rig's motion."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slsim.physics.speckle import integrated_cells, pixel_contrast, speckle_image

LAM, N = 660.0, 5.6
LAM_N = LAM * 1e-9 * N


def test_cells_per_pixel_limits():
    """M -> 1 for a pixel much smaller than a grain; M -> d^2 / A_c with the
    Airy correlation area A_c = (4/pi)(lambda N)^2 for a much larger one
    (the edge term falls as 1/d: within 6 % at d = 40 lambda N)."""
    assert integrated_cells(0.02 * LAM_N, LAM, N) == pytest.approx(1.0, abs=1e-3)
    d = 40 * LAM_N
    assert integrated_cells(d, LAM, N) == pytest.approx(d * d / (4 / math.pi * LAM_N**2), rel=0.06)
    m = [integrated_cells(r * LAM_N, LAM, N) for r in (0.25, 0.5, 1, 2, 4)]
    assert np.all(np.diff(m) > 0)


def _flat_speckle(ratio: float, k: int = 8, n: int = 512, seed: int = 1, contrast: float = 1.0):
    d = ratio * LAM_N
    rng = np.random.default_rng(seed)
    fine = speckle_image(np.ones((n, n)), rng.uniform(0, 2 * np.pi, (n, n)), d / k, LAM, N, contrast)
    core = fine[64:-64, 64:-64]
    pixels = core.reshape(core.shape[0] // k, k, core.shape[1] // k, k).mean(axis=(1, 3))
    return fine, pixels


@pytest.mark.parametrize("ratio", [0.5, 1.0, 2.0])
def test_flat_patch_contrast_falls_as_one_over_root_m(ratio):
    """A uniform coherent patch imaged at F/5.6, 660 nm, on pixels of d =
    0.5, 1 and 2 lambda N (8 x 8 sub-pixels each): the measured pixel
    contrast against 1/sqrt(M) of Goodman's integral (0.906, 0.711,
    0.440), within 4 % (~2,300 pixels, a few hundred independent grains)."""
    _, pixels = _flat_speckle(ratio)
    assert pixels.std() / pixels.mean() == pytest.approx(pixel_contrast(ratio * LAM_N, LAM, N), rel=0.04)


def test_fully_developed_speckle_is_exponential_and_keeps_the_mean():
    """Point statistics of the unintegrated field: P(I < <I>) = 1 - 1/e
    (exponential intensity), contrast 1, mean 1 (the incoherent image of a
    unit patch) within 2 %; with contrast 0.5 the point contrast is 0.5."""
    fine, _ = _flat_speckle(2.0)
    core = fine[64:-64, 64:-64]
    assert core.mean() == pytest.approx(1.0, abs=0.02)
    assert core.std() / core.mean() == pytest.approx(1.0, abs=0.03)
    assert (core < core.mean()).mean() == pytest.approx(1 - math.exp(-1), abs=0.015)
    half, _ = _flat_speckle(2.0, contrast=0.5)
    core = half[64:-64, 64:-64]
    assert core.std() / core.mean() == pytest.approx(0.5, abs=0.02)


def _patch_scene(scene_kit, speckle, shift_m: float = 0.0):
    """One wide beam (35 mm waist) on flat ground at night, F/7.05: pixels of
    exactly lambda N = 4.65 um."""
    return scene_kit.small(scene_kit.variant("bumper_night_1p2m", **{
        "camera.lens.f_number": 4.65 / 0.66, "camera.speckle": speckle, "render.window_px": 128,
        "camera.psf.aberration_sigma_um": 0.0,  # the lens blur would average the grains: not this test's subject
        "projectors.0.waist_radius_x_mm": 35.0, "projectors.0.waist_radius_y_mm": 35.0,
        "projectors.0.divergence_mrad": 0.0,
        "projectors.0.beams": {"layout": "row", "count": 1, "inter_beam_angle_deg": 1.0},
        "rig.baseline_m": 0.26 + shift_m}), 400, 300, keep_fov=False)


@pytest.mark.render
def test_rendered_flat_laser_patch_has_the_models_contrast(scene_kit, renderer):
    """The acceptance check: a rendered flat laser patch, speckled over
    smooth (the same render without speckle), inside 60 % of its peak
    (~390 px): contrast against 1/sqrt(M) = 0.711 at d = lambda N, averaged
    over 4 speckle seeds, within 8 % (each seed scatters ~6 %); its summed
    energy against the incoherent one within 3 % on average (one seed
    scatters ~2.5 %)."""
    from slsim.render.passes import render_passes

    smooth = render_passes(scene_kit.build(_patch_scene(scene_kit, None)), seed=1).images["laser_laser"]
    core = smooth > 0.6 * smooth.max()
    contrasts, energies = [], []
    for s in range(4):
        img = render_passes(scene_kit.build(_patch_scene(scene_kit, {"seed": s})), seed=1).images["laser_laser"]
        r = img[core] / smooth[core]
        contrasts.append(r.std() / r.mean())
        energies.append(img.sum() / smooth.sum())
    assert core.sum() > 300
    assert np.mean(contrasts) == pytest.approx(pixel_contrast(4.65e-6, 660.0, 4.65 / 0.66), rel=0.08)
    assert np.mean(energies) == pytest.approx(1.0, abs=0.03)


@pytest.mark.render
def test_speckle_moves_with_the_ground_and_decorrelates(scene_kit, renderer):
    """The surface's phases are fixed to it and the path phases follow the
    geometry: the same pose gives the same pattern; moving the laser
    0.02 mm changes the path differences across a resolution cell by
    ~0.01 wavelength and keeps the pattern (correlation > 0.9); moving it
    20 mm changes them by ~10 wavelengths and gives a new one
    (|correlation| < 0.2)."""
    from slsim.render.passes import render_passes

    def ratio(shift):
        a = render_passes(scene_kit.build(_patch_scene(scene_kit, None, shift)), seed=1).images["laser_laser"]
        b = render_passes(scene_kit.build(_patch_scene(scene_kit, {"seed": 2}, shift)), seed=1).images["laser_laser"]
        core = a > 0.6 * a.max()
        return np.where(core, b / np.where(core, a, 1.0), np.nan), core

    r0, core = ratio(0.0)
    again, _ = ratio(0.0)
    assert np.array_equal(np.nan_to_num(r0), np.nan_to_num(again))

    def corr(other):
        both = core & np.isfinite(other)
        x, y = r0[both] - r0[both].mean(), other[both] - other[both].mean()
        return (x * y).sum() / math.sqrt((x * x).sum() * (y * y).sum())

    near, _ = ratio(2e-5)
    far, _ = ratio(0.02)
    assert corr(near) > 0.9
    assert abs(corr(far)) < 0.2
