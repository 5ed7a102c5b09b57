"""Seed 001's speckle contrast inferred from a centroid figure
(slsim.pipeline.pixl_field): the crossing arithmetic, and a contrast
recovered from a figure slsim made itself on other speckle patterns."""

import math

import numpy as np
import pytest

from slsim.pipeline.pixl_field import _crossing, infer_speckle_contrast, spot_errors


def test_the_crossing_is_linear_between_grid_points_and_none_off_the_curve():
    c, rms = np.array([0.2, 0.5, 1.0]), np.array([0.1, 0.25, 0.5])
    assert _crossing(c, rms, 0.29) == pytest.approx(0.5 + 0.04 / 0.25 * 0.5)
    assert _crossing(c, rms, 0.6) is None and _crossing(c, rms, 0.05) is None


@pytest.mark.render
@pytest.mark.slow
def test_a_known_contrast_is_recovered_from_the_centroid_figure_it_gives(scene_kit):
    """The "paper": the centroid error at contrast 0.5 on two surface
    patches of its own (speckle seeds 10-11). Inferred on other patches
    (seeds 0-1) over 0.2-1.0, its interval, widened for the "paper"'s own
    sampling, holds 0.5; the figure rises
    with the contrast, from near the speckle-free 0.013 px."""
    scene = scene_kit.load("pixl_dense")
    field = float(np.sqrt(np.nanmean(spot_errors(scene, 0.5, renders=2, frames=4, seed=10))))
    fit = infer_speckle_contrast(scene, (0.2, 0.5, 1.0), renders=2, frames=4, seed=0, target_px=field)
    assert np.all(np.diff(fit.rms_px) > 0) and fit.rms_px[0] < 0.5 * fit.rms_px[-1]
    assert fit.low is not None and fit.high - fit.low < 0.4
    # The interval bootstraps the fit's spots alone, but the "paper" figure is
    # a sample of as many spots of its own: for two independent samples of
    # equal size the error of the inferred contrast is sqrt(2) times the
    # fit's own, on the side the truth lies. (Here 0.5 fell 0.002 below the
    # fit's own interval on one machine and inside it on another.)
    side = fit.contrast - fit.low if fit.contrast >= 0.5 else fit.high - fit.contrast
    assert abs(fit.contrast - 0.5) <= math.sqrt(2) * side
