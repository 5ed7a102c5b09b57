"""Rendered laser power x wavelength sweeps (``slsim sweep --rendered``)
against one render of the same frame.

Both cases score one frame of the lunar polar day scene (1292x964) on a
built scene, warm (kernels compiled); the baseline is ``render_passes`` of
that frame in a scene built without the sweep's retuned lines -- one full
render, as ``slsim render`` makes it: every pass, the ray-cast truth,
bands and dot windows.

* ``sweep.power100``: 100 laser powers at one line. Power costs no render
  (passes are linear in it): each power is an exposure of the detector's
  rows and a detection. Target: <= 1.1x one render.
* ``sweep.wavelength10``: 10 lines at one power. Each new line re-renders
  only the retuned laser windows; the ambient passes are refolded.
  Target: <= 3x one render.
"""

from __future__ import annotations

import gc

import numpy as np

from benchmarks.harness import Result, best_of, case


def _time_frame(scene, powers, wavelengths, render_only: bool) -> float:
    """Best time of scoring frame 1 of a sweep (or of rendering its passes
    alone), warm; the scene is freed on return."""
    from slsim.design.sweep import SweepGrid
    from slsim.pipeline.rendered_sweep import RenderedSweep, RenderedSweepRequest
    from slsim.render.passes import render_passes

    sweep = RenderedSweep(scene, SweepGrid(tuple(powers), tuple(wavelengths)), RenderedSweepRequest(frames=2))
    sweep.score_frame(1)  # builds the world and scene, compiles every kernel, poses frame 1
    if render_only:
        return best_of(lambda: render_passes(sweep.maker.rs, seed=1, only_lit=True), repeat=3)
    return best_of(lambda: sweep.score_frame(1), repeat=3)


def _sweep_case(name: str, powers, wavelengths, figure: str) -> Result:
    from slsim.config import load_scene

    scene = load_scene("scenes/lunar_polar_day.yaml")
    # The baseline first, alone: Dr.Jit traces a batch sensor's calls over
    # every sensor alive in the process, so another scene's would slow it.
    baseline = _time_frame(scene, (0.05,), (scene.projectors[0].wavelength_nm,), render_only=True)
    gc.collect()
    slsim = _time_frame(scene, powers, wavelengths, render_only=False)
    gc.collect()
    return Result(name, figure, slsim, baseline, "render_passes of the same frame, no sweep lines")


@case("sweep.power100")
def power_100() -> Result:
    return _sweep_case("sweep.power100", np.geomspace(1e-3, 1.0, 100).tolist(), [660.0],
                       "100 powers x 1 line, one frame (target <= 1.1x)")


@case("sweep.wavelength10")
def wavelength_10() -> Result:
    return _sweep_case("sweep.wavelength10", [0.05], np.linspace(600.0, 1000.0, 10).tolist(),
                       "1 power x 10 lines, one frame (target <= 3x)")
