"""Seed 000's experiment as the paper ran it (Sec V-VI), applied to a scene
and a set request before any frame is made (the scene's ``protocol``,
:class:`slsim.config.models.Protocol`).

**The shutter.** "The exposure was set so that the laser dots were at about
90 % of the camera's full scale" (230 of 255 DN), once per condition, not
per frame. slsim meters it the same way: it renders
``protocol.metering_frames`` frames of the condition's *clear* world (the
same terrain, gravel and light, with every rock, obstacle, hole and crater
removed) at the first poses of the traverse, takes each seen dot's
brightest noise-free pixel (laser plus ambient light, after the PSF), and
sets the shutter that puts the median of those pixels at ``target_dn``:

    t = shutter_scale (target_dn - offset) / (K (median_i(L_i + A_i) + dark))

with K the system gain [DN/e-]. The metering uses render seed
:data:`METERING_SEED` whatever the set's seed, so every set of a condition
has the same shutter. A fixed ``camera.detector.exposure_s`` overrides the
rule.

**Motion blur.** With ``protocol.motion_blur``, the set integrates each
frame over the shutter while the rover drives (the image-space smear of
:mod:`slsim.render.motion`), unless the travel during the shutter is under
:data:`MIN_BLUR_TRAVEL_M` (a third of a pixel's ground footprint at 1.2 m),
which changes no pixel measurably.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from slsim.config.models import Scene

#: Render seed of the metering frames.
METERING_SEED = 0
#: Half-width of the box around each dot's ray-cast pixel searched for its brightest pixel [px].
PEAK_BOX_PX = 3
#: Travel during the shutter below which no motion blur is rendered [m].
MIN_BLUR_TRAVEL_M = 0.0005


@dataclass(frozen=True)
class Metering:
    """What the shutter rule measured: per seen dot of the metering frames,
    the laser rate and the ambient rate at every pixel of the box searched
    for its brightest pixel [e-/s], shape (dots, box pixels), NaN where a
    box runs off the image. The brightest pixel is found anew at every
    laser scale: by day a sunlit pebble beside a faint dot can outshine it,
    and at a higher power no longer does."""

    laser_e_per_s: np.ndarray
    ambient_e_per_s: np.ndarray

    def peaks_e_per_s(self, laser_scale: float = 1.0) -> np.ndarray:
        """Each dot's brightest pixel with the lasers at ``laser_scale`` of their power [e-/s]."""
        if self.laser_e_per_s.shape[0] == 0:
            raise ValueError("protocol: no dot was seen in the clear metering frames")
        return np.nanmax(laser_scale * self.laser_e_per_s + self.ambient_e_per_s, axis=1)

    def level_e_per_s(self, laser_scale: float = 1.0) -> float:
        """The median dot peak with the lasers at ``laser_scale`` of their power [e-/s]."""
        return float(np.median(self.peaks_e_per_s(laser_scale)))

    def level_relative_error(self, laser_scale: float = 1.0, draws: int = 2000, seed: int = 0) -> float:
        """The relative standard error of :meth:`level_e_per_s`, by a
        bootstrap over the metered dots (``draws`` resamples, seeded): how
        far another draw of as many dots of the same ground would move the
        shutter. The shutter scales as 1 / level, so it carries the same
        relative error; by day the false alarms are steep in it (README,
        "Field validation")."""
        peaks = self.peaks_e_per_s(laser_scale)
        rng = np.random.default_rng(seed)
        medians = np.median(peaks[rng.integers(0, len(peaks), size=(draws, len(peaks)))], axis=1)
        return float(np.std(medians, ddof=1) / np.median(peaks))

    def shutter_s(self, scene: Scene, laser_scale: float = 1.0) -> float:
        """The protocol's shutter (module doc) [s]."""
        from slsim.camera.chain import DetectorModel

        p = scene.protocol
        model = DetectorModel.from_scene(scene)
        level = self.level_e_per_s(laser_scale) + model.dark_current_e_per_s
        return p.shutter_scale * (p.target_dn - model.black_offset_dn) / (model.gain_dn_per_e * level)

    def to_record(self) -> dict:
        """The dots metered, and the median laser and ambient rates at their brightest pixels."""
        on = self.laser_e_per_s + self.ambient_e_per_s
        k = np.nanargmax(np.where(np.isnan(on), -np.inf, on), axis=1)
        rows = np.arange(on.shape[0])
        return {"dots": int(on.shape[0]), "median_laser_e_per_s": float(np.median(self.laser_e_per_s[rows, k])),
                "median_ambient_e_per_s": float(np.median(self.ambient_e_per_s[rows, k]))}


def clear_scene(scene: Scene) -> Scene:
    """``scene`` with no rock, obstacle, hole or crater: the clear ground
    the shutter is metered on (same terrain relief, gravel and light)."""
    data = scene.model_dump()
    world = data["world"]
    world.update(obstacles=None, rocks=[], holes=[])
    world["rock_field"].update(density_per_m2=0.0, sfd=None)
    if world.get("terrain_mesh"):
        world["terrain_mesh"]["craters"].update(density_per_m2=0.0, sfd=None)
    data["protocol"] = None
    return Scene.model_validate(data)


def dot_boxes(dots: dict, shape: tuple[int, int], crop=None) -> np.ndarray:
    """Flat pixel indices into an image of ``shape`` (of the ``crop``;
    None: the whole sensor) of the box within :data:`PEAK_BOX_PX` of each
    seen dot (``dots``: projector name ->
    :class:`~slsim.products.truth.DotTruth`), shape (dots, box pixels), -1
    where the box runs off the image; dots whose box misses it are left out."""
    x0, y0 = (0, 0) if crop is None else (crop.x0_px, crop.y0_px)
    h, w = shape
    d = np.arange(-PEAK_BOX_PX, PEAK_BOX_PX + 1)
    out = []
    for truth in dots.values():
        for (u, v), seen in zip(truth.pixel_uv, truth.visible):
            if not seen:
                continue
            r = int(np.floor(v)) - y0 + d[:, None]
            c = int(np.floor(u)) - x0 + d[None, :]
            inside = (r >= 0) & (r < h) & (c >= 0) & (c < w)
            if inside.any():
                out.append(np.where(inside, r * w + c, -1).ravel())
    return np.asarray(out, int).reshape(-1, d.size ** 2)


def at_boxes(image: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """``image``'s values at ``boxes`` (:func:`dot_boxes`), NaN off the image."""
    flat = np.asarray(image, float).ravel()
    return np.where(boxes >= 0, flat[np.maximum(boxes, 0)], np.nan)


def dot_peaks(passes: dict, dots: dict, scene: Scene, crop=None) -> tuple[np.ndarray, np.ndarray]:
    """(laser, ambient) rates [e-/s] at every pixel of each seen dot's box
    (:func:`dot_boxes`), for passes of the ``crop`` (None: the whole
    sensor)."""
    from slsim.camera.exposure import combine_passes
    from slsim.camera.frames import frame_weights

    on = combine_passes(passes, frame_weights(scene, passes, lasers=True))
    ambient = combine_passes(passes, frame_weights(scene, passes, lasers=False))
    boxes = dot_boxes(dots, on.shape, crop)
    return at_boxes(on - ambient, boxes), at_boxes(ambient, boxes)


_METERINGS: dict = {}


def meter(scene: Scene, crop: str | None = None) -> Metering:
    """Render the clear metering frames of ``scene`` (module doc) and
    measure its dots; kept per scene and crop."""
    from slsim.pipeline.dataset import FrameMaker
    from slsim.pipeline.sets import DatasetRequest
    from slsim.pipeline.traverse import posed_rig
    from slsim.render.passes import render_passes

    clear = clear_scene(scene)
    key = (clear.model_dump_json(), crop, scene.protocol.metering_frames)
    if key not in _METERINGS:
        n = scene.protocol.metering_frames
        maker = FrameMaker(clear, DatasetRequest(frames=n, seed=METERING_SEED, crop=crop))
        lasers, ambients = [], []
        for i in range(n):
            maker.enter(maker.segment_of(i))
            rover = maker.rover(i)
            maker.rs.set_pose(posed_rig(maker.body_pose, rover))
            plane = (rover.position_m, rover.rotation()[:, 2])
            passes = render_passes(maker.rs, seed=METERING_SEED * 1000 + i, ground_plane=plane)
            la, am = dot_peaks(passes.images, passes.dots, clear, maker.crop)
            lasers.append(la)
            ambients.append(am)
        _METERINGS[key] = Metering(np.concatenate(lasers), np.concatenate(ambients))
    return _METERINGS[key]


def protocol_scene(scene: Scene, crop: str | None = None) -> Scene:
    """``scene`` with the protocol's fixed shutter in
    ``camera.detector.exposure_s`` (unchanged without a ``dots_at_target``
    protocol, or with a fixed shutter already)."""
    p = scene.protocol
    if p is None or p.shutter != "dots_at_target" or scene.camera.detector.exposure_s is not None:
        return scene
    t = meter(scene, crop).shutter_s(scene)
    data = scene.model_dump()
    data["camera"]["detector"]["exposure_s"] = t
    return Scene.model_validate(data)


def protocol_request(scene: Scene, request):
    """``request`` with the protocol's motion blur over the (protocol)
    shutter of ``scene`` (module doc); unchanged when the request sets its
    own blur, or without a protocol."""
    p, t = scene.protocol, scene.camera.detector.exposure_s
    if p is None or not p.motion_blur or request.motion_blur_s is not None or t is None:
        return request
    if scene.traverse.speed_m_per_s * t < MIN_BLUR_TRAVEL_M:
        return request
    return replace(request, motion_blur_s=t, motion_method="image")


def protocol_threshold(scene: Scene) -> float | None:
    """The protocol's fixed binary threshold [DN], or None: F1-best per
    condition (the Fig. 11 sweep), or no protocol."""
    p = scene.protocol
    return None if p is None or p.threshold_dn == "f1_best" else float(p.threshold_dn)


def apply_protocol(scene: Scene, request) -> tuple[Scene, object]:
    """The scene and request a set of ``scene`` is made with under its
    protocol (:func:`protocol_scene`, then :func:`protocol_request`)."""
    fixed = protocol_scene(scene, request.crop)
    return fixed, protocol_request(fixed, request)
