"""``slsim render``: build, render every pass, write the three outputs."""

from __future__ import annotations

import platform
from pathlib import Path

from slsim.config.models import Scene


def pass_weights(scene: Scene) -> dict[str, float]:
    """On/off weights of the scene's nominal frame (disabled lights = 0)."""
    from slsim.render.scene import LEDS, projector_pass_name

    w = {projector_pass_name(p): float(p.enabled) for p in scene.projectors}
    if scene.leds is not None:
        w[LEDS] = float(scene.leds.enabled)
    return w


def versions() -> dict[str, str]:
    import drjit
    import mitsuba
    import numpy

    import slsim

    return {"slsim": slsim.__version__, "mitsuba": mitsuba.__version__, "drjit": drjit.__version__,
            "numpy": numpy.__version__, "python": platform.python_version()}


def render_to_directory(scene: Scene, out_dir: Path, spp: int | None = None, seed: int | None = None,
                        quality: str | None = None, progress=None, motion_exposure_s: float | None = None,
                        motion_method: str = "subframes", subframes: int = 8) -> dict:
    """Render ``scene`` and write ``passes.exr``, ``preview.png`` and
    ``scene.json`` into ``out_dir``; returns the scene.json record.

    With ``motion_exposure_s`` the passes are integrated over that
    exposure while the rover drives at ``traverse.speed_m_per_s``
    (``motion_method``: ``subframes`` or ``image``, see
    :mod:`slsim.render.motion`); dots are reported at mid-exposure.
    """
    from slsim.render.outputs import (EXR_UNITS, dots_record, write_passes_exr, write_preview_png,
                                      write_scene_json)
    from slsim.render.passes import render_passes
    from slsim.render.scene import RenderScene
    from slsim.world import build_world

    if progress:
        progress("world")
    world = build_world(scene)
    if progress:
        progress("compile")
    rs = RenderScene(scene, world)
    speed = scene.traverse.speed_m_per_s
    if motion_exposure_s and speed > 0:
        from slsim.render.motion import render_subframes, smear_image_space, translated_pose

        seed_ = scene.render.seed if seed is None else seed
        if motion_method == "subframes":
            passes = render_subframes(rs, motion_exposure_s, speed, subframes, seed_, quality, spp)
        else:
            rs.set_pose(translated_pose(rs.pose, speed * motion_exposure_s / 2, scene.rig.yaw_deg))
            passes = smear_image_space(rs, render_passes(rs, spp=spp, seed=seed_, quality=quality),
                                       motion_exposure_s, speed)
    else:
        passes = render_passes(rs, spp=spp, seed=seed, quality=quality, progress=progress)
    out_dir = Path(out_dir)
    weights = pass_weights(scene)
    record = {
        "scene": scene.model_dump(mode="json"),
        "variant": rs.variant,
        "versions": versions(),
        "render": {"quality": quality or scene.render.quality, "spp_override": spp,
                   "seed": scene.render.seed if seed is None else seed,
                   "motion_blur": None if not (motion_exposure_s and speed > 0) else
                   {"exposure_s": motion_exposure_s, "speed_m_per_s": speed, "method": motion_method}},
        "passes": {name: {"units": EXR_UNITS, "nominal_weight": weights.get(name, 1.0)}
                   for name in passes.images},
        "etendue_m2_sr": rs.etendue,
        "dots": dots_record(passes),
    }
    write_passes_exr(out_dir / "passes.exr", passes.images)
    write_preview_png(out_dir / "preview.png", passes.images, weights)
    write_scene_json(out_dir / "scene.json", record)
    return record
