"""How far a render's light reaches across a crop's edge.

A cropped pass (:class:`~slsim.products.crop.Crop`) must give every pixel
a consumer reads the same distribution as a whole frame. Three things
carry light sideways before the camera sees it, and each widens the
crop around the pixels that are read:

* the optics' PSF: a pass is convolved with its kernel, padded by
  reflection (ambient) or zeros (full-frame lasers) at the crop's edge, so
  pixels within the kernel's radius of the edge differ from a whole
  frame's; :func:`psf_reach_px` is the widest radius of the scene's passes;
* motion smear (the pipeline adds the image motion over the exposure);
* a safety margin, :data:`MARGIN_PX`.

Laser dots need no growth: each is rendered in its own window whenever
its window or PSF reaches into the crop (:func:`~slsim.render.passes.window_dots`).
"""

from __future__ import annotations

import math

from slsim.config.models import Scene
from slsim.physics.optics import CameraModel
from slsim.config.adapters import camera_model
from slsim.products.crop import Crop
from slsim.products.passes import projector_pass_name
from slsim.render.builder import ambient_light_spectra
from slsim.render.psf import PsfStage
from slsim.render.response import broadband_srf, laser_srf

#: Pixels added on every side beyond the PSF's and the smear's reach.
MARGIN_PX = 4


def psf_reach_px(scene: Scene, camera: CameraModel | None = None) -> int:
    """The largest kernel radius of the scene's passes [px of p_x, rounded
    up to whole rows of p_y]; 0 without a PSF."""
    camera = camera or camera_model(scene)
    bands = {g: broadband_srf(scene, light) for g, light in ambient_light_spectra(scene).items()}
    bands.update({projector_pass_name(p): laser_srf(scene, p) for p in scene.projectors})
    stage = PsfStage.for_scene(scene, camera, bands)
    if stage is None:
        return 0
    reach = max(stage.reach_px(g) for g in stage.psfs)
    return int(math.ceil(reach * max(1.0, camera.pixel_pitch_x_m / camera.pixel_pitch_y_m)))


def grown_crop(scene: Scene, region_px: tuple[int, int, int, int], extra_px: int = 0,
               camera: CameraModel | None = None) -> Crop:
    """The crop that renders sensor pixels ``region_px`` (x0, y0, x1, y1,
    inclusive) as a whole frame would: grown on every side by the PSF's
    reach, ``extra_px`` (the caller's: motion smear) and
    :data:`MARGIN_PX`, clipped to the sensor and aligned for the keyed
    noise (:meth:`Crop.around`)."""
    camera = camera or camera_model(scene)
    g = psf_reach_px(scene, camera) + int(math.ceil(extra_px)) + MARGIN_PX
    x0, y0, x1, y1 = region_px
    return Crop.around(x0 - g, y0 - g, x1 + g, y1 + g, camera.width_px, camera.height_px)
