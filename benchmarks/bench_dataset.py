"""Labelled frames per condition (night, lunar day, Earth day), full
1292x964 frames on this machine:

* ``dataset.frame.*``: 40 consecutive labelled frames in one process (one
  8 m world segment of the bumper's traverse, the swap into the next included) --
  rover pose, world segments swapped in as the rover drives, truth, hazard
  label, render, laser-on/off frames, PNGs and records written -- against
  the bare pipeline of the same frames (``render_passes`` then
  ``expose_frames`` at the same poses in the same world regions, the
  swaps untimed: nothing built, labelled or written).
* ``dataset.night_region``: entering a night segment (world built and
  swapped in) on the ground its beams can light against the whole region.
* ``dataset.workers.*``: a whole set on 2 local Dask workers (1 thread
  each) against one process (2 threads), start-up included: the frame rate
  the CLI gives, the scaling efficiency, the peak memory of a worker, and
  for the night and Earth-day cases the time the seed 000 Fig. 13 set
  (1,544 night + 1,158 Earth-day frames) would take at these rates.
"""

from __future__ import annotations

import resource
import shutil
import tempfile
import time
from pathlib import Path

from benchmarks.harness import Result, case

SCENES = {"night": "scenes/bumper_night_1p2m.yaml", "lunar": "scenes/lunar_polar_day.yaml",
          "earth": "scenes/bumper_day_1p2m.yaml"}
#: Frames of the seed 000 Fig. 13 set.
PAPER_NIGHT, PAPER_DAY = 1544, 1158
RATES: dict[str, float] = {}


def _frame_case(condition: str, frames: int = 40) -> Result:
    from slsim.camera.frames import expose_frames
    from slsim.config import load_scene
    from slsim.pipeline import dataset
    from slsim.pipeline.dataset import DatasetRequest, frame_seeds, posed_rig, segment_of, written_frames
    from slsim.render.passes import render_passes

    scene = load_scene(SCENES[condition])
    request = DatasetRequest(frames=frames + 1, seed=1, reference_frames=True)
    scene_json = scene.model_dump_json()
    out = Path(tempfile.mkdtemp())
    try:
        list(written_frames(scene_json, out, request, [0]))  # build the world, compile kernels
        maker = dataset._MAKERS[scene_json]
        t0 = time.perf_counter()
        for _ in written_frames(scene_json, out, request, list(range(1, frames + 1))):
            pass
        t_slsim = (time.perf_counter() - t0) / frames
        t_bare = 0.0
        for i in range(1, frames + 1):
            maker.enter(segment_of(scene.traverse, i))  # the frame's world, not timed
            t0 = time.perf_counter()
            rover = maker.rover(i)
            maker.rs.set_pose(posed_rig(maker.body_pose, rover))
            render_seed, noise_seed = frame_seeds(1, i)
            passes = render_passes(maker.rs, seed=render_seed, ground_plane=(rover.position_m, rover.rotation()[:, 2]))
            expose_frames(scene, passes.images, seed=noise_seed)
            t_bare += (time.perf_counter() - t0) / frames
    finally:
        shutil.rmtree(out, ignore_errors=True)
    return Result(f"dataset.frame.{condition}", f"{1 / t_slsim:.2f} labelled frames/s in one process "
                  f"({frames} frames, world swaps included)", t_slsim, t_bare,
                  "bare render_passes + expose_frames, same poses and world")


def _workers_case(condition: str, frames: int) -> Result:
    from slsim.config import load_scene
    from slsim.pipeline.dataset import DatasetRequest, run_dataset

    scene = load_scene(SCENES[condition])
    times = {}
    for workers in (1, 2):
        out = Path(tempfile.mkdtemp())
        t0 = time.perf_counter()
        run_dataset(scene, out / "set", DatasetRequest(frames=frames, seed=2), workers=workers)
        times[workers] = time.perf_counter() - t0
        shutil.rmtree(out, ignore_errors=True)
    peak_gib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 2**20
    RATES[condition] = frames / min(times.values())  # the faster configuration
    figure = (f"{frames / times[2]:.2f} frames/s on 2 workers ({frames} frames), scaling efficiency "
              f"{times[1] / (2 * times[2]):.2f}, worker peak RSS {peak_gib:.2f} GiB")
    if condition == "earth" and "night" in RATES:
        minutes = (PAPER_NIGHT / RATES["night"] + PAPER_DAY / RATES["earth"]) / 60
        figure += f"; Fig. 13 set (1544 night + 1158 day) in {minutes:.1f} min at the faster configuration"
    return Result(f"dataset.workers.{condition}", figure, times[2] / frames, times[1] / frames,
                  "one process, 2 Mitsuba threads (per frame)")


def _region_case() -> Result:
    """Entering night segments 1 and 2 (build + swap) on the beams' lit
    region against the whole region, in fresh processes' worth of state."""
    from slsim.config import load_scene
    from slsim.pipeline.dataset import DatasetRequest, FrameMaker

    scene = load_scene(SCENES["night"])
    times, triangles = {}, {}
    for lit in (True, False):
        maker = FrameMaker(scene, DatasetRequest(frames=200, seed=1))
        maker.lit_regions = lit
        maker.enter(0)  # kernels compiled, first patches made
        t0 = time.perf_counter()
        for k in (1, 2):
            maker.enter(k)
        times[lit] = (time.perf_counter() - t0) / 2
        triangles[lit] = sum(s.primitive_count() for s in maker.rs.scene.shapes())
        del maker
    return Result("dataset.night_region", f"{times[True]:.2f} s per night segment swap "
                  f"({triangles[True] / 1e6:.2f} M triangles) against {times[False]:.2f} s "
                  f"({triangles[False] / 1e6:.2f} M) for the whole region", times[True], times[False],
                  "the whole region's world")


@case("dataset.night_region")
def night_region() -> Result:
    return _region_case()


@case("dataset.frame.night")
def frame_night() -> Result:
    return _frame_case("night")


@case("dataset.frame.lunar")
def frame_lunar() -> Result:
    return _frame_case("lunar")


@case("dataset.frame.earth")
def frame_earth() -> Result:
    return _frame_case("earth")


@case("dataset.workers.night")
def workers_night() -> Result:
    return _workers_case("night", 100)


@case("dataset.workers.lunar")
def workers_lunar() -> Result:
    return _workers_case("lunar", 40)


@case("dataset.workers.earth")
def workers_earth() -> Result:
    return _workers_case("earth", 40)
