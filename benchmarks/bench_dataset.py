"""Labelled frames: a dataset frame (rover pose, truth, hazard label,
render, laser-on/off frames, PNGs and record written) against the bare
pipeline it builds on (the same pose, ``render_passes`` and
``expose_frames``, nothing labelled or written); and 2 Dask workers
against 1 process on the same night set (scaling efficiency)."""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path

from benchmarks.harness import Result, best_of, case


def _frame_case(name: str, scene_file: str) -> Result:
    from slsim.camera.frames import expose_frames
    from slsim.config import load_scene
    from slsim.pipeline.dataset import DatasetRequest, FrameMaker, frame_seeds, posed_rig, write_frame
    from slsim.render.passes import render_passes

    scene = load_scene(scene_file)
    request = DatasetRequest(frames=1, seed=1, reference_frames=True)
    maker = FrameMaker(scene, request)
    out = Path(tempfile.mkdtemp())
    index = [0]

    def labelled():
        index[0] += 1
        record, payload = maker.make(index[0])
        write_frame(out, index[0], record, payload, request)

    def bare():
        index[0] += 1
        rover = maker.rover(index[0])
        maker.rs.set_pose(posed_rig(maker.body_pose, rover))
        render_seed, noise_seed = frame_seeds(1, index[0])
        passes = render_passes(maker.rs, seed=render_seed)
        expose_frames(scene, passes.images, seed=noise_seed)

    labelled()  # compile kernels
    try:
        t_slsim = best_of(labelled, repeat=4)
        t_bare = best_of(bare, repeat=4)
    finally:
        shutil.rmtree(out, ignore_errors=True)
    return Result(name, f"{1 / t_slsim:.2f} labelled frames/s (1292x964, one process)", t_slsim, t_bare,
                  "bare render_passes + expose_frames at the same poses")


@case("dataset.frame.night")
def frame_night() -> Result:
    return _frame_case("dataset.frame.night", "scenes/bumper_night_1p2m.yaml")


@case("dataset.frame.lunar")
def frame_lunar() -> Result:
    return _frame_case("dataset.frame.lunar", "scenes/lunar_polar_day.yaml")


@case("dataset.frame.earth")
def frame_earth() -> Result:
    return _frame_case("dataset.frame.earth", "scenes/bumper_day_1p2m.yaml")


@case("dataset.workers.night")
def workers_night() -> Result:
    """24 night frames: 2 local Dask workers (1 thread each) against one
    process (2 threads); start-up included."""
    from slsim.config import load_scene
    from slsim.pipeline.dataset import DatasetRequest, run_dataset

    scene = load_scene("scenes/bumper_night_1p2m.yaml")
    times = {}
    for workers in (1, 2):
        out = Path(tempfile.mkdtemp())
        t0 = time.perf_counter()
        run_dataset(scene, out / "set", DatasetRequest(frames=24, seed=2), workers=workers)
        times[workers] = time.perf_counter() - t0
        shutil.rmtree(out, ignore_errors=True)
    efficiency = times[1] / (2 * times[2])
    return Result("dataset.workers.night", f"24 frames: {times[2]:.1f} s on 2 workers, scaling efficiency "
                  f"{efficiency:.2f}", times[2], times[1], "one process, 2 Mitsuba threads")
