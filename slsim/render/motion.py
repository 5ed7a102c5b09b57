"""Motion blur from the rover's motion during an exposure ([SEED000] Sec VI).

Two ways to integrate the passes over an exposure of ``exposure_s`` while
the rover drives at ``speed_m_per_s`` along its forward axis:

* :func:`render_subframes` -- exact: render at K sub-frame poses evenly
  spaced in time, t_k = (k + 1/2) T / K, and average (each sub-frame with
  its own seed).
* :func:`smear_image_space` -- fast: from passes rendered at mid-exposure,
  move each dot's window along the segment between its ray-cast positions
  at the start and end of the exposure, and move ambient light along the
  image motion of the ground plane (a homography), symmetrically about
  mid-exposure. Exact for dot positions and for ambient light on the
  ground plane; brightness changes during the exposure are taken at their
  mid-exposure value (second order), and objects off the ground plane
  (rocks) get the ground's motion (an error of order height / range).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.ndimage import map_coordinates

from slsim.render.passes import Passes, render_passes
from slsim.render.raycast import cast_all_dots
from slsim.render.scene import RenderScene
from slsim.render.film import add_tile, window_of
from slsim.render.psf import ownership_masks
from slsim.rig import RigPose, central_ground_point, intersect_plane
from slsim.config.adapters import rig_mount


def translated_pose(pose: RigPose, displacement_m: float, heading_deg: float = 0.0,
                    pitch_deg: float = 0.0) -> RigPose:
    """The rig moved ``displacement_m`` along the rover's direction of travel,
    ``heading_deg`` counter-clockwise from the rover frame's +y seen from
    above (0: straight ahead), climbing at the rover's ``pitch_deg`` (nose
    up positive, :class:`~slsim.pipeline.traverse.RoverPose`'s convention):
    the wheels follow the ground, so on a slope the rig keeps its height
    above it. The rig's own ``yaw_deg`` is how it is mounted on the rover
    and does not change where the rover drives."""
    a, p = np.radians(heading_deg), np.radians(pitch_deg)
    d = displacement_m * np.array([-np.sin(a) * np.cos(p), np.cos(a) * np.cos(p), np.sin(p)])
    return replace(pose, camera_position_m=pose.camera_position_m + d,
                   projector_position_m=pose.projector_position_m + d)


def render_subframes(rs: RenderScene, exposure_s: float, speed_m_per_s: float, subframes: int = 8,
                     seed: int = 0, quality: str | None = None, spp: int | None = None,
                     heading_deg: float = 0.0, ground_plane=None,
                     pitch_deg: float = 0.0) -> Passes:
    """Passes integrated over the exposure by sub-frame rendering, the
    exposure starting at ``rs``'s current pose and the rover driving along
    ``heading_deg`` (see :func:`translated_pose`); ``ground_plane`` as in
    :func:`~slsim.render.passes.render_passes`."""
    start = rs.pose
    total: dict[str, np.ndarray] = {}
    try:
        for k in range(subframes):
            rs.set_pose(translated_pose(start, speed_m_per_s * exposure_s * (k + 0.5) / subframes, heading_deg,
                                        pitch_deg))
            p = render_passes(rs, spp=spp, seed=seed * 997 + k, quality=quality, ground_plane=ground_plane)
            for name, img in p.images.items():
                total[name] = total.get(name, 0.0) + img.astype(np.float64) / subframes
    finally:
        rs.set_pose(start)
    rs.set_pose(translated_pose(start, speed_m_per_s * exposure_s / 2, heading_deg, pitch_deg))
    dots = cast_all_dots(rs, ground_plane)  # at mid-exposure
    rs.set_pose(start)
    return Passes({k: v.astype(np.float32) for k, v in total.items()}, dots)


def ground_flow_px(rs: RenderScene, displacement_m: float, heading_deg: float = 0.0,
                   ground_plane=None, pitch_deg: float = 0.0) -> np.ndarray:
    """Image motion (du, dv) over the exposure of the ground-plane point seen
    at each pixel centre from the current (mid-exposure) pose, when the rig
    moves ``displacement_m`` along ``heading_deg``, centred on
    mid-exposure; (H, W, 2) over the rendered crop. The ground plane is ``ground_plane`` (point,
    normal) or the scene's terrain plane."""
    cfg, camera = rs.cfg, rs.camera
    if ground_plane is None:
        ground_plane = central_ground_point(rig_mount(cfg.rig)), cfg.terrain.normal
    p0, normal = ground_plane
    d = rs.crop.of(camera.pixel_rays()).reshape(-1, 3) @ rs.pose.camera_to_rover.T  # the rendered pixels
    pts = intersect_plane(rs.pose.camera_position_m, d, p0, normal)
    px = lambda pose: camera.project(pose.to_camera(pts))  # noqa: E731
    flow = (px(translated_pose(rs.pose, displacement_m / 2, heading_deg, pitch_deg))
            - px(translated_pose(rs.pose, -displacement_m / 2, heading_deg, pitch_deg)))
    return np.nan_to_num(flow).reshape(*rs.crop.shape, 2)


def _smear(image: np.ndarray, flow: np.ndarray, steps: int) -> np.ndarray:
    """Time average of the image moving by s x flow, s uniform in [-1/2, 1/2]."""
    h, w = image.shape
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    out = np.zeros((h, w))
    for k in range(steps):
        s = (k + 0.5) / steps - 0.5
        out += map_coordinates(image, [yy - s * flow[..., 1], xx - s * flow[..., 0]], order=1, mode="constant")
    return (out / steps).astype(np.float32)


def _crop_dot_tiles(rs: RenderScene, name: str, image: np.ndarray, dots) -> list[tuple[int, int, int, np.ndarray]]:
    """A full-frame laser pass cut into each dot's own neighbourhood (its
    window and the PSF's reach around it, the pixels nearer it than any
    other dot's), ``(dot index, x0, y0, tile)`` as in ``Passes.dot_tiles``."""
    ks = np.flatnonzero(dots.hit)
    reach = rs.window // 2 + (rs.psf.reach_px(name) if rs.psf is not None else 0)
    size = 2 * reach + 1
    origins = [tuple(int(c) for c in np.floor(dots.pinhole_uv[k]) - reach) for k in ks]
    masks = ownership_masks(origins, (size, size), (size, size))
    return [(int(k), x0, y0, window_of(image, *rs.crop.local(x0, y0), size) * mask)
            for k, (x0, y0), mask in zip(ks, origins, masks)]


def smear_image_space(rs: RenderScene, passes: Passes, exposure_s: float, speed_m_per_s: float,
                      steps: int = 16, heading_deg: float = 0.0, ground_plane=None,
                      pitch_deg: float = 0.0) -> Passes:
    """Blur pinhole passes (``render_passes(..., distort=False)``) rendered
    at ``rs``'s current pose, taken as mid-exposure (see module doc); the
    lens distortion is applied after the smear, as the optics would. The
    rover drives along ``heading_deg`` over ``ground_plane`` (default: the
    scene's terrain plane)."""
    disp = speed_m_per_s * exposure_s
    flow_ground = ground_flow_px(rs, disp, heading_deg, ground_plane, pitch_deg)
    mid = rs.pose
    try:
        rs.set_pose(translated_pose(mid, -disp / 2, heading_deg, pitch_deg))
        start_dots = cast_all_dots(rs, ground_plane)
        rs.set_pose(translated_pose(mid, disp / 2, heading_deg, pitch_deg))
        end_dots = cast_all_dots(rs, ground_plane)
    finally:
        rs.set_pose(mid)
    out: dict[str, np.ndarray] = {}
    for name, img in passes.images.items():
        if name not in rs.projectors:
            out[name] = _smear(img, flow_ground, steps)
            continue
        # Each dot's light moves with the dot, from its start to its end
        # position (smeared tile by tile: laser light is only there).
        d0, d1 = start_dots[name], end_dots[name]
        blurred = np.zeros_like(img)
        tiles = passes.dot_tiles.get(name)
        for k, x0, y0, tile in (tiles if tiles is not None else _crop_dot_tiles(rs, name, img, passes.dots[name])):
            if not (d0.hit[k] and d1.hit[k]):
                continue
            shift = d1.pinhole_uv[k] - d0.pinhole_uv[k]
            pad = int(np.ceil(np.abs(shift).max() / 2)) + 1
            padded = np.pad(tile, pad)
            add_tile(blurred, _smear(padded, np.broadcast_to(shift, padded.shape + (2,)), steps),
                     *rs.crop.local(x0 - pad, y0 - pad))
        out[name] = blurred
    return Passes({k: rs.distort(v) for k, v in out.items()}, passes.dots)


def motion_blurred_passes(rs: RenderScene, exposure_s: float, speed_m_per_s: float, method: str = "subframes",
                          seed: int = 0, subframes: int = 8, quality: str | None = None, spp: int | None = None,
                          heading_deg: float = 0.0, ground_plane=None,
                          pitch_deg: float = 0.0) -> Passes:
    """Passes of an exposure of ``exposure_s`` starting at ``rs``'s pose while
    the rover drives at ``speed_m_per_s`` along ``heading_deg`` (climbing at
    ``pitch_deg``: :func:`translated_pose`), by
    ``method`` ``subframes`` (exact) or ``image`` (the smear; module doc);
    ``rs`` keeps its pose."""
    if method == "subframes":
        return render_subframes(rs, exposure_s, speed_m_per_s, subframes, seed, quality, spp, heading_deg,
                                ground_plane, pitch_deg)
    start = rs.pose
    try:
        rs.set_pose(translated_pose(start, speed_m_per_s * exposure_s / 2, heading_deg, pitch_deg))
        pinhole = render_passes(rs, spp=spp, seed=seed, quality=quality, distort=False, ground_plane=ground_plane)
        return smear_image_space(rs, pinhole, exposure_s, speed_m_per_s, heading_deg=heading_deg,
                                 ground_plane=ground_plane, pitch_deg=pitch_deg)
    finally:
        rs.set_pose(start)
