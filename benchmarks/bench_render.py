"""Rendering: one full 1292x964 bumper frame at a new pose of a built scene.

slsim: ``set_pose`` + ``render_passes`` (ray-cast truth, every pass over
the frame, ambient bands, laser dot windows, cos^4, pasting).

Baseline: a bare script written against Mitsuba's own API on the same
loaded Mitsuba scene -- ``mi.traverse`` to move the sensors, the plugin's
``set_beams`` to move the beams, the same emitter switches, one
``mi.render`` per sensor, numpy for the etendue -- with none of slsim's
bookkeeping (no ray casts, no cos^4, no pasting). The ratio is slsim's
overhead over the Mitsuba work it asks for.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from benchmarks.harness import Result, best_of, case


def _new_poses(base):
    step = [0]

    def next_pose():
        step[0] += 1
        dy = np.array([0.0, 0.01 * (step[0] % 7), 0.0])
        return replace(base, camera_position_m=base.camera_position_m + dy,
                       projector_position_m=base.projector_position_m + dy)
    return next_pose


def _bare_frame(mitsuba_scene, quality: str, max_depth: int, spp: dict[str, int], etendue: float,
                window_px: int, centres: np.ndarray, beam_states):
    """A frame written directly against Mitsuba (see module doc)."""
    import mitsuba as mi

    params = mi.traverse(mitsuba_scene)
    sensors = {s.id(): s for s in mitsuba_scene.sensors()}
    emitters = {e.id(): e for e in mitsuba_scene.emitters()}
    groups = list(emitters)
    kind = {"type": "path", "max_depth": max_depth} if quality == "full" else {"type": "direct", "emitter_samples": 1,
                                                                        "bsdf_samples": 0}
    integrators = {hide: mi.load_dict(dict(kind, hide_emitters=hide)) for hide in (True, False)}
    to_world_keys = [k for k in params.keys() if k.startswith("sensor_") and k.endswith("to_world")]
    strength = {g: k for g in groups for k in (f"{g}.irradiance.value", f"{g}.radiance.value") if k in params}

    frame_sensor = next(s for sid, s in sensors.items() if sid.endswith("_frame"))
    cx, cy = (v / 2 for v in frame_sensor.film().size())  # the full frame's centre [px]

    def frame(to_world):
        for k in to_world_keys:
            params[k] = to_world
        for name, st in beam_states().items():
            emitters[name].set_beams(st.origins_m, st.directions, st.axis_u, st.powers_w)
        params.update()
        out = {}
        for group in groups:
            for g in groups:
                params[f"{g}.sampling_weight"] = 1.0 if g == group else 0.0
            for g, k in strength.items():
                params[k] = 1.0 if g == group else 0.0
            params.update()
            integ = integrators[group != "sky"]
            laser = group.startswith("laser_")
            imgs = []
            for sid, sensor in sensors.items():
                if not sid.startswith(f"sensor_{group}_") and not (laser and "line_" in sid):
                    continue
                if sid.endswith("_frame"):
                    imgs.append(np.array(mi.render(mitsuba_scene, sensor=sensor, integrator=integ,
                                                   spp=spp["frame"]))[..., 0] * etendue)
                elif sid.endswith("_bands"):
                    imgs.append(np.array(mi.render(mitsuba_scene, sensor=sensor, integrator=integ,
                                                   spp=spp["window"]))[..., 0] * etendue)
                else:  # dot windows, moved by principal-point offsets
                    w = window_px
                    for k, (u, v) in enumerate(centres):
                        params[f"{sid}.w{k}.principal_point_offset_x"] = (round(u) - cx) / w
                        params[f"{sid}.w{k}.principal_point_offset_y"] = (round(v) - cy) / w
                    params.update()
                    imgs.append(np.array(mi.render(mitsuba_scene, sensor=sensor, integrator=integ,
                                                   spp=spp["laser"]))[..., 0] * etendue)
            out[group] = imgs
        return out
    return frame


def _frame_case(name: str, scene_file: str, quality: str) -> Result:
    from slsim.config import load_scene
    from slsim.render.builder import beam_state, sensor_to_world
    from slsim.render.passes import render_passes, window_centres
    from slsim.render.scene import RenderScene
    from slsim.world import build_world

    scene = load_scene(scene_file)
    raw = scene.model_dump()
    raw["render"]["quality"] = quality
    scene = type(scene).model_validate(raw)
    rs = RenderScene(scene, build_world(scene))
    poses = _new_poses(rs.pose)
    first = render_passes(rs)  # compile kernels
    centres = np.concatenate([window_centres(rs, {g: d}) for g, d in first.dots.items()])
    r = scene.render
    current = [rs.pose]

    def beam_states():
        return {n: beam_state(p, current[0]) for n, p in rs.projectors.items()}

    bare = _bare_frame(rs.scene, quality, r.max_depth, {"frame": r.sun_spp if quality == "fast" else r.full_spp,
                                           "window": r.window_spp, "laser": r.laser_spp},
                       np.float32(rs.etendue), r.window_px, centres, beam_states)

    def bare_frame():
        current[0] = poses()
        bare(sensor_to_world(current[0]))

    def slsim_frame():
        rs.set_pose(poses())
        render_passes(rs)

    bare_frame()
    t_slsim = best_of(slsim_frame, repeat=5)
    t_bare = best_of(bare_frame, repeat=5)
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


@case("render.one_bounce.lunar")
def one_bounce_lunar() -> Result:
    """What indirect light adds under the 4 deg polar Sun, and what it
    costs: the Sun pass at ``quality: full`` (path, one camera sample) against
    the fast preset (direct light), both over the full frame; the gains from
    16-spp renders of both, on lit ground (above half the median), rocks, and
    ground in full shadow (black in the fast preset)."""
    from slsim.config import load_scene
    from slsim.render.raycast import cast_pixels
    from slsim.render.scene import RenderScene
    from slsim.world import build_world

    scene = load_scene("scenes/lunar_polar_day.yaml")
    rs = RenderScene(scene, build_world(scene))
    t_fast = best_of(lambda: rs.render_group("sun", spp=1, quality="fast", seed=1), repeat=3)
    t_full = best_of(lambda: rs.render_group("sun", spp=1, quality="full", seed=1), repeat=3)
    fast = rs.render_group("sun", spp=16, quality="fast", seed=1)
    full = rs.render_group("sun", spp=16, quality="full", seed=1)
    _, names = cast_pixels(rs)
    category = {n: o.category for n, o in rs.objects.items()}
    kind = np.vectorize(lambda n: category.get(n, ""))(names)
    ground, rock = kind == "terrain", kind == "rock"
    lit = ground & (fast > 0.5 * np.median(fast[ground & (fast > 0)]))
    shadow = ground & (fast == 0)
    figure = (f"full/fast: lit ground x{full[lit].mean() / fast[lit].mean():.3f}, rocks "
              f"x{full[rock].mean() / fast[rock].mean():.3f}, shadowed ground "
              f"{100 * full[shadow].mean() / fast[lit].mean():.1f} % of lit (0 in fast); "
              f"max_depth {scene.render.max_depth}")
    return Result("render.one_bounce.lunar", figure, t_full, t_fast, "the fast preset's Sun pass (direct, 1 spp)")
