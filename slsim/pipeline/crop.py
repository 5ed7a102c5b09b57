"""``--crop``: render only the pixels a consumer reads.

A consumer is named; its region is the sensor pixels it reads, and the
crop is that region grown so each of those pixels is rendered as in a
whole frame (:func:`slsim.render.crop.grown_crop`: the PSF's reach, the
motion smear, a margin). Known consumers (:data:`CONSUMERS`):

* ``detector``, for a bumper scene (one with ``hazard``): seed 000's
  detector ROI from the rig's calibration (:mod:`slsim.perception.calibration`),
  together with the background ROI its ``shifted`` mode reads
  (2 D + 1 rows above, or below where that leaves the image), so every
  background mode runs on a cropped set;
* ``detector``, for a PIXL scene (a grid projector enabled, no
  ``hazard``): the union of the location maps of [SEED001] Sec V, each
  beam's spot trajectory over the working range widened by the spot
  radius (:func:`slsim.perception.pixl_identify.location_maps`).
"""

from __future__ import annotations

import math

import numpy as np

from slsim.config.models import Scene
from slsim.products.crop import Crop

CONSUMERS = ("detector",)

#: PIXL's working range along the boresight [m] and the spot radius
#: [px] its location maps are drawn with ([SEED001] Sec V: 20-100 mm
#: ranges are calibrated; spots of 0.5 mm are a few pixels).
PIXL_RANGE_M = (0.020, 0.100)
PIXL_SPOT_RADIUS_PX = 3.0


def check_consumer(consumer: str | None) -> None:
    if consumer is not None and consumer not in CONSUMERS:
        raise ValueError(f"--crop: {consumer!r} is not a known consumer; known: {', '.join(CONSUMERS)}")


def bumper_region(scene: Scene) -> tuple[int, int, int, int]:
    """The bumper detector's ROI and its shifted background ROI (x0, y0, x1, y1), inclusive."""
    from slsim.perception import DetectorParams, calibration_from_scene
    from slsim.perception.bumper import _shifted_rows

    cal = calibration_from_scene(scene)
    x0, y0, x1, y1 = cal.roi()
    try:
        rows = _shifted_rows(cal, DetectorParams(background="shifted"), y0, y1)
        y0, y1 = min(y0, rows.start), max(y1, rows.stop - 1)
    except ValueError:  # no room for the background ROI: the detector's ROI alone
        pass
    return x0, y0, x1, y1


def pixl_region(scene: Scene) -> tuple[int, int, int, int]:
    """The bounding box of the union of the lit grid's location maps (x0, y0, x1, y1), inclusive."""
    from slsim.perception.pixl_identify import location_maps
    from slsim.config.adapters import camera_model
    from slsim.pipeline.pixl import design_calibration

    camera = camera_model(scene)
    maps = location_maps(design_calibration(scene, camera, PIXL_RANGE_M, PIXL_SPOT_RADIUS_PX), camera)
    rows, cols = np.nonzero(maps.maps.any(axis=0))
    if not rows.size:
        raise ValueError(f"{scene.name}: no beam of the lit grid lands in the image over "
                         f"{PIXL_RANGE_M[0] * 1e3:g}-{PIXL_RANGE_M[1] * 1e3:g} mm; nothing to crop to")
    return int(cols.min()), int(rows.min()), int(cols.max()), int(rows.max())


def consumer_region(scene: Scene, consumer: str) -> tuple[int, int, int, int]:
    """The sensor pixels ``consumer`` reads (module doc), inclusive corners."""
    check_consumer(consumer)
    if scene.hazard is not None:
        return bumper_region(scene)
    if any(p.enabled and p.beams.layout != "row" for p in scene.projectors):
        return pixl_region(scene)
    raise ValueError(f"--crop {consumer}: scene {scene.name!r} has no detector region (a bumper scene needs "
                     f"hazard.min_obstacle_height_m; a PIXL scene an enabled grid projector)")


def motion_smear_px(scene: Scene, motion_blur_s: float | None) -> float:
    """How far the ground's image moves over an exposure of
    ``motion_blur_s`` while the rover drives at ``traverse.speed_m_per_s``
    (a hand drive: its ``max_speed_m_per_s``) [px]: the largest motion of the ground point seen at the sensor's
    corners and centre (0 for a still frame)."""
    from slsim.config.adapters import camera_model, rig_mount, terrain_plane
    from slsim.rig import rig_pose

    tr = scene.traverse
    speed = tr.max_speed_m_per_s if tr.drive == "hand" else tr.speed_m_per_s
    if not motion_blur_s or speed == 0:
        return 0.0
    camera, pose = camera_model(scene), rig_pose(rig_mount(scene.rig))
    p0, normal = terrain_plane(scene)
    w, h = camera.width_px, camera.height_px
    uv = np.array([[0.5, 0.5], [w - 0.5, 0.5], [0.5, h - 0.5], [w - 0.5, h - 0.5], [w / 2, h / 2]])
    x, y = camera.normalised(uv[:, 0], uv[:, 1])
    rays = np.column_stack([x, y, np.ones_like(x)]) @ pose.camera_to_rover.T
    with np.errstate(divide="ignore", invalid="ignore"):
        t = ((p0 - pose.camera_position_m) @ normal) / (rays @ normal)
    ground = pose.camera_position_m + t[:, None] * rays
    ground = ground[np.isfinite(t) & (t > 0)]
    if not len(ground):
        return 0.0
    move = np.array([0.0, speed * motion_blur_s, 0.0])  # along the rover's forward axis
    moved = camera.project((ground - move - pose.camera_position_m) @ pose.camera_to_rover)
    still = camera.project((ground - pose.camera_position_m) @ pose.camera_to_rover)
    return float(np.nanmax(np.hypot(*(moved - still).T)))


def frame_crop(scene: Scene, consumer: str | None, motion_blur_s: float | None = None) -> Crop | None:
    """The crop of ``consumer`` (None: the whole sensor)."""
    from slsim.render.crop import grown_crop

    if consumer is None:
        return None
    check_consumer(consumer)
    region = consumer_region(scene, consumer)
    return grown_crop(scene, region, math.ceil(motion_smear_px(scene, motion_blur_s)))
