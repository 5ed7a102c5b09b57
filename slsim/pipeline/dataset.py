"""Labelled traverse sets: render -> expose -> label, frame after frame.

Frame i depends only on the scene, the set's seed and i: the rover's pose
at t_i = i / ``traverse.frame_rate_hz`` on its path over the world
(:mod:`slsim.pipeline.traverse`), render and noise seeds hashed from (seed,
i), truth from ray casts in the same Mitsuba scene. So a set can be
stopped at any point and finished later, and any frame can be made alone:
the files are the same bytes as an uninterrupted run. Layout and label
schema: :mod:`slsim.products.dataset`.

The world is the scene's own world (its terrain mesh, rocks and holes, in
the world frame of frame 0); beyond the terrain patch the backstop plane
shows flat ground.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from slsim.config.models import Scene
from slsim.pipeline.hazard import HazardLabel, hazard_label, swath_points
from slsim.pipeline.traverse import RoverPose, frame_time_s, posed_rig, rover_pose
from slsim.products import dataset as layout
from slsim.products.atomic import OutputError, check_output_dir, committed_files
from slsim.products.io import to_json, write_dn_frame, write_passes_exr


@dataclass(frozen=True)
class DatasetRequest:
    """What ``slsim dataset`` was asked for (checked before any work)."""

    frames: int
    seed: int = 0
    reference_frames: bool = False
    exr: bool = False

    def check(self) -> None:
        if self.frames < 1:
            raise ValueError(f"--frames: must be >= 1 (got {self.frames})")
        if not 0 <= self.seed < 2**63:
            raise ValueError(f"--seed: must be in [0, 2^63) (got {self.seed})")


def identity(scene: Scene, request: DatasetRequest) -> dict:
    """What makes two runs the same set (the frame count may grow)."""
    from slsim import __version__

    return {"schema_version": layout.SCHEMA_VERSION, "slsim": __version__, "seed": request.seed,
            "reference_frames": request.reference_frames, "exr": request.exr,
            "scene": scene.model_dump(mode="json")}


def frame_seeds(seed: int, index: int) -> tuple[int, int]:
    """(render seed, noise seed) of frame ``index`` of a set."""
    a, b = np.random.SeedSequence([seed, index]).generate_state(2, np.uint32)
    return int(a), int(b)


def check_dataset_dir(out: Path, scene: Scene, request: DatasetRequest) -> Path:
    """A new or empty folder, or one holding this very set (to resume)."""
    manifest = Path(out) / layout.MANIFEST
    if str(out).strip() not in ("", ".") and manifest.is_file():
        try:
            found = json.loads(manifest.read_text(encoding="utf-8"))["identity"]
        except (OSError, ValueError, KeyError, TypeError):
            raise OutputError(f"-o {out}: {layout.MANIFEST} is not readable; not a set slsim can resume") from None
        if found != json.loads(to_json(identity(scene, request))):
            raise OutputError(f"-o {out}: holds a set made with another scene, seed or options "
                              f"({layout.MANIFEST}); choose a new folder")
        return Path(out)
    return check_output_dir(Path(out), manifest=layout.MANIFEST)


class FrameMaker:
    """Everything a frame needs, built once: world, Mitsuba scene, rig."""

    def __init__(self, scene: Scene, request: DatasetRequest):
        from slsim.render.scene import RenderScene
        from slsim.rig import rig_pose
        from slsim.world import build_world, ground_height

        self.scene, self.request = scene, request
        world = build_world(scene)
        self.ground = ground_height(scene, world)
        self.rs = RenderScene(scene, world)
        self.body_pose = rig_pose(scene.rig)
        tr = scene.traverse
        self.step_m = tr.speed_m_per_s / tr.frame_rate_hz

    def rover(self, index: int) -> RoverPose:
        return rover_pose(self.scene.traverse, frame_time_s(self.scene.traverse, index), self.ground)

    def label(self, index: int) -> HazardLabel:
        """The geometric hazard label of frame ``index`` (see
        :mod:`slsim.pipeline.hazard`); needs no render."""
        from slsim.render.builder import beam_state
        from slsim.render.raycast import cast_down
        from slsim.rig import intersect_plane

        rover = self.rover(index)
        pose, up = posed_rig(self.body_pose, rover), rover.rotation()[:, 2]
        flat = np.vstack([intersect_plane(st.origins_m[0], st.directions, rover.position_m, up)
                          for st in (beam_state(p, pose) for p in self.scene.projectors)])
        heights, surfaces = cast_down(self.rs, swath_points(flat, rover, self.step_m), up)
        h = self.scene.hazard.min_obstacle_height_m if self.scene.hazard else math.inf
        return hazard_label(heights, surfaces, h, self.rs.bodies)

    def make(self, index: int) -> tuple[dict, dict]:
        """Render, expose and label frame ``index``: (record without files,
        {role: (writer, payload)})."""
        from slsim.camera.frames import expose_frames
        from slsim.render.passes import render_passes

        rover = self.rover(index)
        self.rs.set_pose(posed_rig(self.body_pose, rover))
        up = rover.rotation()[:, 2]
        render_seed, noise_seed = frame_seeds(self.request.seed, index)
        passes = render_passes(self.rs, seed=render_seed, ground_plane=(rover.position_m, up))
        pair = expose_frames(self.scene, passes.images, seed=noise_seed)
        mine = self.label(index)
        # An obstacle's edge: the previous or the next frame is labelled otherwise.
        transition = any(self.label(j).hazard != mine.hazard for j in (index - 1, index + 1) if j >= 0)
        sun = self.scene.environment.sun
        record = {
            "frame": index, "time_s": frame_time_s(self.scene.traverse, index),
            "rover": {"x_m": rover.x_m, "y_m": rover.y_m, "z_m": rover.z_m, "heading_deg": rover.heading_deg,
                      "pitch_deg": rover.pitch_deg, "roll_deg": rover.roll_deg},
            "sun": None if sun is None else {"elevation_deg": sun.elevation_deg, "azimuth_deg": sun.azimuth_deg},
            "exposure_s": pair.exposure_s,
            "hazard": mine.to_record(transition),
            "dots": {name: {"keypoints": layout.keypoints(t), "beams": layout.beam_records(t)}
                     for name, t in passes.dots.items()},
        }
        bits = self.scene.camera.sensor.adc_bits
        payload = {"frame": (write_dn_frame, (pair.laser_on.dn, bits, "PNG"))}
        if self.request.reference_frames:
            payload["reference"] = (write_dn_frame, (pair.laser_off.dn, bits, "PNG"))
        if self.request.exr:
            payload["passes"] = (write_passes_exr, (passes.images,))
        return record, payload


def write_frame(out: Path, index: int, record: dict, payload: dict, request: DatasetRequest) -> None:
    """Write one frame's files, then its record (which lists their
    checksums): all through temporary names, the record renamed last."""
    paths = layout.frame_files(index, request.reference_frames, request.exr)
    targets = [out / paths[role] for role in payload]
    with committed_files(*targets) as temps:
        for tmp, (writer, args) in zip(temps, payload.values()):
            writer(tmp, *args)
    record = dict(record, files={role: {"path": paths[role], "sha256": layout.sha256(out / paths[role])}
                                 for role in payload})
    with committed_files(layout.record_path(out, index)) as (tmp,):
        layout.write_record(tmp, record)


#: Below this many frames a set is made in-process: starting Dask workers
#: (~3 s, each building its own world and kernels) costs more than the two
#: processes save. Measured on 2 cores, full frames: 2 workers x 1 thread
#: against 1 process x 2 threads, night 8.3 vs 7.4 frames/s, lunar day 2.9
#: vs 2.3, Earth day 2.0 vs 1.5 (the Python and numpy stages overlap).
AUTO_WORKERS_MIN_FRAMES = 50


def default_workers(frames: int) -> int:
    """One worker per core for sets large enough to repay starting them."""
    import os

    return (os.cpu_count() or 1) if frames >= AUTO_WORKERS_MIN_FRAMES else 1


_MAKERS: dict[str, FrameMaker] = {}


def make_frame_files(scene_json: str, out: str, request: DatasetRequest, index: int,
                     threads: int | None = None) -> int:
    """Make and write frame ``index`` (what a worker runs; everything it
    takes is plain data, so it can run in any process). The world and the
    Mitsuba scene are built once per process and kept."""
    if threads:
        import drjit as dr

        from slsim.camera import noise

        dr.set_thread_count(threads)
        noise.THREADS = threads  # the keyed sampler's threads, too
    maker = _MAKERS.get(scene_json)
    if maker is None or maker.request != request:
        _MAKERS.clear()
        maker = _MAKERS[scene_json] = FrameMaker(Scene.model_validate_json(scene_json), request)
    record, payload = maker.make(index)
    write_frame(Path(out), index, record, payload, request)
    return index


def _in_process(scene_json, out, request, todo):
    for i in todo:
        yield make_frame_files(scene_json, str(out), request, i)


def _on_dask(scene_json, out, request, todo, workers, scheduler):
    """Frames as Dask tasks, on a local cluster of ``workers`` processes (one
    Mitsuba thread each when they share this machine's cores) or on the
    ``distributed`` scheduler at ``scheduler``. A task whose worker dies is
    rerun elsewhere; its files are written atomically, so nothing is lost or
    half-written."""
    import os

    from distributed import Client, LocalCluster, as_completed

    if scheduler:
        client, cluster, threads = Client(scheduler), None, None
    else:
        threads = max(1, (os.cpu_count() or 1) // workers)
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    try:
        futures = [client.submit(make_frame_files, scene_json, str(out), request, i, threads, key=f"frame-{i}",
                                 retries=2, pure=False) for i in todo]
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
    frames = _on_dask(scene_json, out, request, todo, workers, scheduler) if (workers > 1 or scheduler) else \
        _in_process(scene_json, out, request, todo)
    for _ in frames:
        done += 1
        if progress:
            progress(done, request.frames)
    records = [json.loads(layout.record_path(out, i).read_text(encoding="utf-8")) for i in range(request.frames)]
    manifest.update(complete=True, frames=request.frames, variant=ensure_variant(), versions=versions(),
                    counts={"hazard": sum(r["hazard"]["hazard"] for r in records),
                            "clear": sum(not r["hazard"]["hazard"] for r in records),
                            "transition": sum(r["hazard"]["transition"] for r in records)})
    with committed_files(out / "labels.jsonl", out / "README.md", out / layout.MANIFEST) as temps:
        temps[0].write_text(layout.assemble_labels(out, request.frames))
        temps[1].write_text(layout.README)
        temps[2].write_text(to_json(manifest) + "\n")
    return manifest
