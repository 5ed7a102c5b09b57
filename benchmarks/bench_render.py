"""Rendering: one full 1292x964 bumper frame at a new pose of a built scene.

slsim: ``render_passes`` (ray-cast truth, ambient frame passes, dot windows
of every pass, cos^4, pasting). Baseline: a bare script that makes the same
Mitsuba calls on the same built scene -- the same pose update, one
full-frame render per ambient pass and one batch render of the dot windows -- with
none of slsim's bookkeeping. The ratio is slsim's overhead.
All windows of a pass are one ``batch``-sensor render in both.
"""

from __future__ import annotations

import numpy as np

from benchmarks.harness import Result, best_of, case


def _new_poses(rs):
    from dataclasses import replace

    base = rs.pose
    step = [0]

    def next_pose():
        step[0] += 1
        return replace(base, camera_position_m=base.camera_position_m + [0, 0.01 * (step[0] % 7), 0],
                       projector_position_m=base.projector_position_m + [0, 0.01 * (step[0] % 7), 0])
    return next_pose


def _bare(rs, centres):
    """The same Mitsuba work, written directly."""
    import mitsuba as mi

    params, scene = rs.params, rs.scene
    sensors = rs._sensors
    falloff = rs.falloff

    def frame(pose):
        rs.set_pose(pose)  # identical traverse updates in both timings
        out = {}
        for group in rs.groups:
            for g in rs.groups:
                params[f"{g}.sampling_weight"] = 1.0 if g == group else 0.0
            params.update()
            integ = rs.integrators[("path" if rs.cfg.render.quality == "full" else "direct", group != "sky")]
            if rs.frame_sensor[group]:
                img = np.array(mi.render(scene, sensor=sensors[rs.frame_sensor[group]], integrator=integ,
                                         spp=rs.cfg.render.sun_spp))[..., 0] * rs.etendue * falloff
            else:
                img = np.zeros((rs.height, rs.width), np.float32)
            sid = rs.window_sensor[group]
            spp = rs.cfg.render.laser_spp if group.startswith("laser_") else rs.cfg.render.window_spp
            w, h = rs.window, rs.window_rows
            for k, (u, v) in enumerate(centres):
                x0, y0 = int(u) - w // 2, int(v) - w // 2
                params[f"{sid}.w{k}.principal_point_offset_x"] = (x0 + w / 2 - rs.width / 2) / w
                params[f"{sid}.w{k}.principal_point_offset_y"] = (y0 + h / 2 - rs.render_height / 2) / h
            params.update()
            tiles = np.array(mi.render(scene, sensor=sensors[sid], integrator=integ, spp=spp))[..., 0]
            for k, (u, v) in enumerate(centres):
                x0, y0 = int(u) - w // 2, int(v) - w // 2
                img[y0:y0 + w, x0:x0 + w] = tiles[:, k * w:(k + 1) * w] * rs.etendue
            out[group] = img
        return out
    return frame


def _frame_case(name: str, scene_file: str, quality: str) -> Result:
    from slsim.config import load_scene
    from slsim.render.passes import render_passes, window_centres
    from slsim.render.scene import RenderScene
    from slsim.world import build_world

    scene = load_scene(scene_file)
    raw = scene.model_dump()
    raw["render"]["quality"] = quality
    scene = type(scene).model_validate(raw)
    rs = RenderScene(scene, build_world(scene))
    poses = _new_poses(rs)
    first = render_passes(rs)  # compile kernels
    centres = window_centres(rs, first.dots)
    bare = _bare(rs, centres)
    bare(poses())

    def slsim_frame():
        rs.set_pose(poses())
        render_passes(rs)

    t_slsim = best_of(slsim_frame, repeat=5)
    t_bare = best_of(lambda: bare(poses()), repeat=5)
    groups = "+".join(rs.groups)
    return Result(name, f"{scene.camera.sensor.width_px}x{scene.camera.sensor.height_px} {quality} frame "
                  f"({groups}): {t_slsim:.3f} s", t_slsim, t_bare, "bare Mitsuba calls, same scene")


@case("render.frame_fast.lunar")
def frame_fast_lunar() -> Result:
    return _frame_case("render.frame_fast.lunar", "scenes/lunar_polar_day.yaml", "fast")


@case("render.frame_full.lunar")
def frame_full_lunar() -> Result:
    return _frame_case("render.frame_full.lunar", "scenes/lunar_polar_day.yaml", "full")


@case("render.frame_fast.earth")
def frame_fast_earth() -> Result:
    return _frame_case("render.frame_fast.earth", "scenes/bumper_day_1p2m.yaml", "fast")
