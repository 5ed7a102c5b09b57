"""Labelled traverse sets: render -> expose -> label, frame after frame.

Frame i depends only on the scene, the set's seed and i: the rover's pose
at t_i = i / ``traverse.frame_rate_hz`` on its path over the world
(:mod:`slsim.pipeline.traverse`), render and noise seeds hashed from (seed,
i), truth from ray casts in the same Mitsuba scene. So a set can be
stopped at any point and finished later, and any frame can be made alone:
the files are the same bytes as an uninterrupted run. Layout and label
schema: :mod:`slsim.products.dataset`.

The world is defined over the whole plane (:mod:`slsim.world`), so a
traverse may run as far as it likes: frames on the same ``SEGMENT_M`` (8 m) of
path share one built region of it (the terrain tiles under the carried
terrain rectangle along the segment, their rocks, the obstacles placed on
the path), swapped into the one Mitsuba scene of the process without
recompiling. A region depends only on its segment, and every tile only on
its own indices, so frame i is the same bytes whichever process makes it
and in whatever order. Beyond the region the backstop plane shows flat
ground.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from slsim.config.models import Scene
from slsim.pipeline.drive import Drive
from slsim.pipeline.hazard import (TRANSITION_M, HazardLabel, PaperLabel, dots_on_obstacles, frame_swath,
                                   hazard_label)
from slsim.pipeline.lit_region import beams_only, lit_region
# What a set is, its seeds and its files (re-exported: they were born here).
from slsim.pipeline.sets import (DatasetRequest, check_dataset_dir, finish_set, frame_seeds, identity,  # noqa: F401
                                 request_crop, write_frame)
from slsim.pipeline.traverse import RoverPose, frame_time_s, posed_rig
from slsim.products import dataset as layout
from slsim.products.atomic import committed_files
from slsim.products.io import to_json, write_dn_frame, write_passes_exr


# ---------------------------------------------------------------------- segments
#: Frames whose rover lies on the same SEGMENT_M of path share one built
#: region of the world: the terrain tiles under the carried terrain
#: rectangle at stations every STATION_STEP_M along the segment. Longer
#: segments swap less often but build more triangles per swap. Measured on
#: the bumper night scene (80 frames, one process): 3.71 frames/s at 4 m,
#: 4.18 at 8 m, 4.37 at 12 m, 3.96 at 16 m, with peak memory 1.71, 1.90,
#: 2.18 and 2.59 GiB; 8 m stays under 2 GiB.
SEGMENT_M = 8.0
STATION_STEP_M = 0.25
#: Segments per Dask task at most: a worker walks consecutive segments
#: (reusing its tiles) and reports after each task.
SEGMENTS_PER_TASK = 2


def segment_of(traverse, index: int) -> int:
    """The segment of path frame ``index`` lies on (0 for a rover at rest)."""
    if traverse.speed_m_per_s == 0:
        return 0
    return int(math.floor(traverse.speed_m_per_s * frame_time_s(traverse, index) / SEGMENT_M))


def segment_stations(traverse, k: int) -> list[tuple[float, float, float]]:
    """(x, y, heading_deg) of the rover at the stations of segment ``k``."""
    from slsim.world.path import path_point

    steps = [0.0] if traverse.speed_m_per_s == 0 else np.arange(0.0, SEGMENT_M + 1e-9, STATION_STEP_M)
    out = []
    for d in steps:
        xy, heading = path_point(traverse, k * SEGMENT_M + float(d))
        out.append((float(xy[0]), float(xy[1]), float(heading)))
    return out


def segment_frames(traverse, k: int) -> list[int]:
    """The frames on segment ``k`` and the frame either side of them (whose
    labels mark the transitions of its end frames); [] if none lies on it."""
    if traverse.speed_m_per_s == 0:
        return [0, 1] if k == 0 else []
    length = traverse.speed_m_per_s / traverse.frame_rate_hz
    first, last = math.floor(k * SEGMENT_M / length) - 2, math.ceil((k + 1) * SEGMENT_M / length) + 2
    mine = [i for i in range(max(0, first), last + 1) if segment_of(traverse, i) == k]
    return list(range(max(0, mine[0] - 1), mine[-1] + 2)) if mine else []


def frame_chunks(segment, todo: list[int], workers: int) -> list[list[int]]:
    """Frames (``segment(i)``: frame i's segment) in runs of consecutive
    segments (a worker builds each region
    once and reuses the tiles the next one shares): at most
    :data:`SEGMENTS_PER_TASK` segments per run, and split further while
    there are fewer than two runs per worker."""
    groups: dict[int, list[int]] = {}
    for i in todo:
        groups.setdefault(segment(i), []).append(i)
    segments = sorted(groups)
    per_task = max(1, min(SEGMENTS_PER_TASK, len(segments) // (2 * workers)))
    chunks = [sum((groups[k] for k in segments[a:a + per_task]), [])
              for a in range(0, len(segments), per_task)]
    while len(chunks) < 2 * workers and max(map(len, chunks), default=0) > 1:
        big = max(range(len(chunks)), key=lambda c: len(chunks[c]))
        half = len(chunks[big]) // 2
        chunks[big:big + 1] = [chunks[big][:half], chunks[big][half:]]
    return chunks


class FrameMaker:
    """Everything a frame needs, built once per process: the world builder
    (terrain and obstacle fields with their caches), one Mitsuba scene whose
    geometry is swapped per segment, the rig. ``retuned``: extra laser
    lines the Mitsuba scene holds (:class:`~slsim.render.builder.RetunedLaser`,
    for wavelength sweeps)."""

    def __init__(self, scene: Scene, request: DatasetRequest, retuned: tuple = ()):
        from slsim.rig import rig_pose
        from slsim.config.adapters import rig_mount
        from slsim.world import WorldBuilder

        self.scene, self.request, self.retuned = scene, request, tuple(retuned)
        #: The sensor window every pass and frame is (None: whole frames).
        self.crop = request_crop(scene, request)
        self.builder = WorldBuilder(scene)
        self.ground = self.builder.ground()
        self.rs = None
        self.segment: int | None = None
        self._labels: dict[tuple[int | None, int], HazardLabel] = {}
        self.body_pose = rig_pose(rig_mount(scene.rig))
        #: Where the rover is at each frame (:mod:`slsim.pipeline.drive`).
        self.drive = Drive(scene)
        #: Night frames lit by the beams alone build only the ground their
        #: light reaches (:mod:`slsim.pipeline.lit_region`): the same frames.
        self.lit_regions = beams_only(scene, request.truth_images)

    def enter(self, segment: int) -> None:
        """Build (or swap in) the world region of ``segment``."""
        from slsim.render.scene import RenderScene

        if segment == self.segment:
            return
        lit = None
        if self.lit_regions:
            frames = self.segment_frames(segment)
            lit = lit_region(self.scene, self.body_pose,
                             [(self.rover(i), self.drive.state(i).velocity_m_per_s) for i in frames],
                             self.request.motion_blur_s)
        world = self.builder.build(self.segment_stations(segment), lit)
        if self.rs is None:
            self.rs = RenderScene(self.scene, world, self.retuned, self.crop)
        else:
            self.rs.set_world(world)
        self.segment = segment

    def rover(self, index: int) -> RoverPose:
        return self.drive.rover(index, self.ground)

    def segment_of(self, index: int) -> int:
        """The segment of path frame ``index`` lies on."""
        if self.scene.traverse.drive == "steady":
            return segment_of(self.scene.traverse, index)
        return int(math.floor(self.drive.state(index).distance_m / SEGMENT_M))

    def segment_frames(self, segment: int) -> list[int]:
        """The set's frames on ``segment`` and the frame either side of each
        (whose labels mark the transitions of its end frames)."""
        if self.scene.traverse.drive == "steady":
            return segment_frames(self.scene.traverse, segment)
        mine = [i for i in range(self.request.frames) if self.segment_of(i) == segment]
        return sorted({j for i in mine for j in (i - 1, i, i + 1) if 0 <= j < self.request.frames})

    def segment_stations(self, segment: int) -> list[tuple[float, float, float]]:
        """Stations of ``segment``'s region: along the path, and beside it
        where a hand drive weaves."""
        stations = segment_stations(self.scene.traverse, segment)
        if self.scene.traverse.drive == "steady":
            return stations
        aside = [i for i in self.segment_frames(segment) if self.drive.state(i).lateral_m]
        extra = [(r.x_m, r.y_m, r.heading_deg) for r in map(self.rover, aside)]
        return stations + extra

    def label(self, index: int) -> HazardLabel:
        """The geometric hazard label of frame ``index`` (see
        :mod:`slsim.pipeline.hazard`) in the current region; needs no render
        (kept per region: neighbours' labels mark transitions)."""
        key = (self.segment, index)
        if key not in self._labels:
            if len(self._labels) > 64:
                self._labels.clear()
            self._labels[key] = self._label(index)
        return self._labels[key]

    def _label(self, index: int) -> HazardLabel:
        from slsim.render.raycast import cast_down

        rover = self.rover(index)
        up = rover.rotation()[:, 2]
        step_m = self.drive.speed_m_per_s(index) / self.scene.traverse.frame_rate_hz
        points = frame_swath(self.scene, self.body_pose, rover, step_m)
        heights, surfaces = cast_down(self.rs, points, up)
        h = self.scene.hazard.min_obstacle_height_m if self.scene.hazard else math.inf
        surface_points = points + np.nan_to_num(heights)[:, None] * up
        return hazard_label(heights, surfaces, surface_points, h,
                            lambda p, n: self.rs.world.classify(p, n, reach=True))

    def paper_label(self, rover: RoverPose) -> tuple[PaperLabel, bool]:
        """The paper's label of the rover at ``rover`` and whether it is a
        transition (:mod:`slsim.pipeline.hazard`): the beams cast at its
        pose and :data:`~slsim.pipeline.hazard.TRANSITION_M` ahead and back."""
        from slsim.render.motion import translated_pose
        from slsim.render.raycast import cast_beams

        h = self.scene.hazard.min_obstacle_height_m if self.scene.hazard else math.inf
        pose = posed_rig(self.body_pose, rover)
        plane = (rover.position_m, rover.rotation()[:, 2])

        def at(p) -> PaperLabel:
            return dots_on_obstacles(*cast_beams(self.rs, p), self.rs.world, h, plane)

        mine = at(pose)
        moved = [at(translated_pose(pose, s * TRANSITION_M, rover.heading_deg, rover.pitch_deg)).hazard
                 for s in (-1.0, 1.0)]
        return mine, any(m != mine.hazard for m in moved)

    def _motion(self, index: int, rover: RoverPose) -> tuple[float, float]:
        """(speed [m/s], direction of motion [deg]) during frame ``index``."""
        return self.drive.speed_m_per_s(index), rover.heading_deg + self.drive.heading_offset_deg(index)

    def _passes(self, index: int, rover: RoverPose, render_seed: int):
        from slsim.render.motion import motion_blurred_passes
        from slsim.render.passes import render_passes

        plane = (rover.position_m, rover.rotation()[:, 2])
        (speed, direction), blur = self._motion(index, rover), self.request.motion_blur_s
        if blur and speed > 0:
            return motion_blurred_passes(self.rs, blur, speed, self.request.motion_method, render_seed,
                                         heading_deg=direction, ground_plane=plane, pitch_deg=rover.pitch_deg)
        return render_passes(self.rs, seed=render_seed, ground_plane=plane)

    def _mid_exposure_truth(self, index: int, rover: RoverPose) -> tuple[dict, dict]:
        """:meth:`truth_images` where the dots' truth is taken: at
        mid-exposure when the frame is motion-blurred."""
        from slsim.render.motion import translated_pose

        blur, (speed, direction) = self.request.motion_blur_s, self._motion(index, rover)
        if not (blur and speed > 0):
            return self.truth_images()
        start = self.rs.pose
        try:
            self.rs.set_pose(translated_pose(start, speed * blur / 2, direction, rover.pitch_deg))
            return self.truth_images()
        finally:
            self.rs.set_pose(start)

    def truth_images(self) -> tuple[dict, dict]:
        """Per-pixel depth and object id at the current pose, and the ids'
        objects."""
        from slsim.render.raycast import cast_pixels

        depth, names = cast_pixels(self.rs)
        found = sorted(set(names.ravel().tolist()) - {""})
        ids = np.zeros(names.shape, np.float32)
        for k, name in enumerate(found, start=1):
            ids[names == name] = k
        objects = {str(k): {"name": n, "category": self.rs.objects[n].category,
                            "class": self.rs.objects[n].rock_class} for k, n in enumerate(found, start=1)}
        return {"depth_m": depth, "object_id": ids}, objects

    def make(self, index: int) -> tuple[dict, dict]:
        """Render, expose and label frame ``index``: (record without files,
        {role: (writer, payload)})."""
        return self.expose(self.render(index))

    def render(self, index: int) -> RenderedFrame:
        """Everything of frame ``index`` that needs the Mitsuba scene: its
        passes, dot truth, labels and truth images (the scene is the
        process's own, so this runs on one thread)."""
        self.enter(self.segment_of(index))
        rover = self.rover(index)
        self.rs.set_pose(posed_rig(self.body_pose, rover))
        render_seed, noise_seed = frame_seeds(self.request.seed, index)
        passes = self._passes(index, rover, render_seed)
        swath = self.label(index)
        # The swath label's edge: the previous or the next frame is labelled otherwise.
        swath_edge = any(self.label(j).hazard != swath.hazard for j in (index - 1, index + 1) if j >= 0)
        paper, transition = self.paper_label(rover)
        sun = self.scene.environment.sun
        dots = {}
        for name, t in passes.dots.items():
            objects, classes = self.rs.world.classify(t.hit_m, t.surface)
            dots[name] = {"keypoints": layout.keypoints(t), "beams": layout.beam_records(t, objects, classes)}
        record = {
            "frame": index, "time_s": frame_time_s(self.scene.traverse, index),
            "rover": {"x_m": rover.x_m, "y_m": rover.y_m, "z_m": rover.z_m, "heading_deg": rover.heading_deg,
                      "pitch_deg": rover.pitch_deg, "roll_deg": rover.roll_deg},
            "sun": None if sun is None else {"elevation_deg": sun.elevation_deg, "azimuth_deg": sun.azimuth_deg},
            "exposure_s": None,  # set by expose()
            "hazard": paper.to_record(transition, swath.to_record(swath_edge)),
            "dots": dots,
        }
        if self.crop is not None:
            record["crop"] = self.crop.to_record()
        truth = None
        if self.request.truth_images:
            truth, record["truth_objects"] = self._mid_exposure_truth(index, rover)
        return RenderedFrame(index, record, passes.images, noise_seed, truth)

    def expose(self, frame: RenderedFrame) -> tuple[dict, dict]:
        """The laser-on/off frames of a rendered frame and what to write
        (numpy only: may run beside the next frame's render)."""
        from slsim.camera.frames import expose_frames

        pair = expose_frames(self.scene, frame.passes, seed=frame.noise_seed, crop=self.crop,
                             laser_off=self.request.reference_frames)
        record = dict(frame.record, exposure_s=pair.exposure_s)
        bits = self.scene.camera.sensor.adc_bits
        payload = {"frame": (write_dn_frame, (pair.laser_on.dn, bits, "PNG"))}
        if self.request.reference_frames:
            payload["reference"] = (write_dn_frame, (pair.laser_off.dn, bits, "PNG"))
        if self.request.exr:
            payload["passes"] = (write_passes_exr, (frame.passes,))
        if frame.truth is not None:
            payload["truth"] = (write_passes_exr, (frame.truth,))
        return record, payload


@dataclass(frozen=True)
class RenderedFrame:
    """A frame whose Mitsuba work is done (:meth:`FrameMaker.render`)."""

    index: int
    #: The label record, but for its exposure and files.
    record: dict
    #: Passes by name, e-/s per pixel.
    passes: dict
    noise_seed: int
    #: Per-pixel truth images by name, or None.
    truth: dict | None


#: Measured on this 2-core machine, full frames, 1 process x 2 Mitsuba
#: threads against 2 Dask workers x 1 thread (frames/s): night 3.45 vs
#: 3.0 (200 frames), lunar day 1.12 vs 1.05, Earth day 0.65 vs 0.61 (60
#: frames). Mitsuba's own threads use both cores well, and each worker
#: builds its own world and kernels, so one process is the default; extra
#: workers pay where there are spare cores or machines.
DEFAULT_WORKERS = 1


_MAKERS: dict[str, FrameMaker] = {}


def make_frame_files(scene_json: str, out: str, request: DatasetRequest, indices: list[int],
                     threads: int | None = None) -> list[int]:
    """Make and write frames ``indices`` (what a worker runs; everything it
    takes is plain data, so it can run in any process), skipping frames
    already done (a retried task). The world builder and the Mitsuba scene
    are built once per process and kept. ``threads`` sets Mitsuba's (and
    the noise sampler's) thread count; on a Dask worker of a cluster started
    by hand it defaults to the worker's own thread count, so workers
    sharing a machine do not oversubscribe its cores."""
    if threads is None:
        threads = _dask_worker_threads()
    if threads:
        import drjit as dr

        from slsim.camera import noise

        dr.set_thread_count(threads)
        noise.THREADS = threads  # the keyed sampler's threads, too
    for _ in written_frames(scene_json, out, request, indices):
        pass
    return list(indices)


def written_frames(scene_json: str, out: str, request: DatasetRequest, indices: list[int]):
    """Make and write frames ``indices`` not done yet, yielding each index
    once its files are in place (all of them, done or skipped). Frame i is
    exposed and written on a second thread while frame i + 1 renders
    (numpy, zlib and file writes release the GIL); an interrupt waits for
    the frame being written, whose files are atomic anyway."""
    from concurrent.futures import ThreadPoolExecutor

    maker = _MAKERS.get(scene_json)
    if maker is None or maker.request != request:
        _MAKERS.clear()
        maker = _MAKERS[scene_json] = FrameMaker(Scene.model_validate_json(scene_json), request)
    out = Path(out)

    def expose_and_write(frame: RenderedFrame) -> int:
        record, payload = maker.expose(frame)
        write_frame(out, frame.index, record, payload, request)
        return frame.index

    with ThreadPoolExecutor(1, thread_name_prefix="slsim-write") as pool:
        pending = None
        for index in indices:
            if layout.frame_done(out, index):
                yield index
                continue
            frame = maker.render(index)
            if pending is not None:
                yield pending.result()
            pending = pool.submit(expose_and_write, frame)
        if pending is not None:
            yield pending.result()


def _dask_worker_threads() -> int | None:
    """Threads of the Dask worker running this task, or None outside one
    (without importing Dask into a run that does not use it)."""
    import sys

    if "distributed" not in sys.modules:
        return None
    try:
        from distributed import get_worker

        return int(get_worker().state.nthreads)
    except (ImportError, ValueError, AttributeError):
        return None


def _in_process(scene_json, out, request, todo):
    for i in written_frames(scene_json, str(out), request, todo):
        yield [i]


def _on_dask(scene_json, out, request, chunks, workers, scheduler):
    """Chunks of frames as Dask tasks, on a local cluster of ``workers``
    processes (cores / ``workers`` Mitsuba threads each) or on the
    ``distributed`` scheduler at ``scheduler`` (each worker its own thread
    count). A task
    whose worker dies is rerun elsewhere; its files are written
    atomically, so nothing is lost or half-written."""
    import os

    from distributed import Client, LocalCluster, as_completed

    if scheduler:
        client, cluster, threads = Client(scheduler), None, None
    else:
        threads = max(1, (os.cpu_count() or 1) // workers)
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    try:
        futures = [client.submit(make_frame_files, scene_json, str(out), request, chunk, threads,
                                 key=f"frames-{chunk[0]}-{chunk[-1]}", retries=2, pure=False) for chunk in chunks]
        for future in as_completed(futures):
            yield future.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_dataset(scene: Scene, out: Path, request: DatasetRequest,
                progress: Callable[[int, int], None] | None = None, workers: int = 1,
                scheduler: str | None = None) -> dict:
    """Make (or finish) the set in ``out``; returns its ``dataset.json``.

    Frames already done (record present, files intact) are kept; the rest
    are made in this process (``workers=1``, no scheduler) or as Dask tasks
    (``workers`` > 1 local processes, or an existing ``scheduler``
    address). ``progress(done, total)`` is called after each frame.
    """
    from slsim.render.variant import ensure_variant, versions

    request.check()
    out = check_dataset_dir(Path(out), scene, request)
    ident = identity(scene, request)
    manifest = {"identity": ident, "complete": False}
    with committed_files(out / layout.MANIFEST) as (tmp,):
        tmp.write_text(to_json(manifest) + "\n")
    todo = [i for i in range(request.frames) if not layout.frame_done(out, i)]
    done = request.frames - len(todo)
    if progress:
        progress(done, request.frames)
    scene_json = scene.model_dump_json()
    if workers > 1 or scheduler:
        drive = Drive(scene)

        def segment(i: int) -> int:
            if scene.traverse.drive == "steady":
                return segment_of(scene.traverse, i)
            return int(math.floor(drive.state(i).distance_m / SEGMENT_M))

        chunks = frame_chunks(segment, todo, max(workers, 2))
        frames = _on_dask(scene_json, out, request, chunks, workers, scheduler)
    else:
        frames = _in_process(scene_json, out, request, todo)
    for finished in frames:
        done += len(finished)
        if progress:
            progress(done, request.frames)
    crop = request_crop(scene, request)
    return finish_set(out, request.frames, ident, None if crop is None else crop.to_record(), ensure_variant(),
                      versions())
