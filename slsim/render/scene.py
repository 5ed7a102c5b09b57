"""One persistent Mitsuba scene per slsim scene, updated in place.

The dict is assembled by :mod:`slsim.render.builder`; this module holds
the built scene and its state -- the rig pose, the Sun's direction and the
active light group -- and renders passes. Film post-processing (cos^4,
non-square pixels, distortion) is :mod:`slsim.render.film`.

A pass turns one light group on and every other one off: zero sampling
weight for all of them (emitter sampling never picks them) and zero
emitted strength for the lights a BSDF-sampled ray can reach (the sky
above all: at ``quality: full`` rays escaping after a bounce would
otherwise collect the sky's radiance weighted by the pass's SRF). So
images are linear in each source, and any power or on/off combination is
a weighted sum of passes.

New poses update sensors and beams through ``mi.traverse`` -- no
recompilation (a fresh ``load_dict`` recompiles every kernel).

Mitsuba's perspective camera measures radiance: it has no cos^4 falloff.
slsim multiplies every pass by the natural vignetting cos^4(phi) of each
pixel centre, so a pixel's rate is L G cos^4(phi) with G the pixel's
etendue (:class:`slsim.physics.optics.CameraModel`), and the sum over a
spot is L A cos(e) G cos(phi) / (p_x p_y r^2 / f^2) -- the power the
aperture really collects.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import replace

import numpy as np

from slsim.config.models import Scene
from slsim.interrupts import native_section
from slsim.config.adapters import camera_model, rig_mount, sun_direction
from slsim.products.crop import Crop
from slsim.products.passes import LEDS, SKY, SUN, projector_pass_name
from slsim.render.builder import RetunedLaser, SceneDictBuilder, beam_state, led_frame, sensor_to_world
from slsim.render.film import RenderGrid, apply_distortion, pinhole_window, window_of
from slsim.render.psf import PsfStage
from slsim.rig import RigPose, rig_pose
from slsim.world import WorldModel


@contextlib.contextmanager
def _evaluated_calls(on: bool):
    """Dr.Jit's evaluated (not symbolic) virtual calls while ``on``.

    A batch sensor calls its children through a virtual call, and Dr.Jit
    records a symbolic call for *every* registered sensor, used or not. A
    scene holding retuned laser lines has a dozen sensors per line, so at
    8 lines each batch render cost 0.33 s instead of 0.09 s (1292 x 964
    lunar scene, 11 windows); evaluated calls visit only the children
    used: 0.17 s, the same images to 1e-6. Calls nested in the
    integrator's loops stay symbolic (Dr.Jit says so at warning level,
    silenced here)."""
    if not on:
        yield
        return
    import drjit as dr

    level = dr.log_level()
    dr.set_flag(dr.JitFlag.SymbolicCalls, False)
    dr.set_log_level(dr.LogLevel.Error)
    try:
        yield
    finally:
        dr.set_flag(dr.JitFlag.SymbolicCalls, True)
        dr.set_log_level(level)


class RenderScene:
    """A built Mitsuba scene for one slsim scene and world (see module doc).

    State: ``pose`` (the rig, :class:`~slsim.rig.RigPose`) and
    ``sun_direction_rover`` (unit vector towards the Sun), both changed only
    through :meth:`set_pose` and :meth:`set_sun`; ``cfg`` is the scene as
    built and never changes.
    """

    def __init__(self, scene: Scene, world: WorldModel, retuned: tuple[RetunedLaser, ...] = (),
                 crop: Crop | None = None):
        from slsim.render.variant import ensure_variant

        self.variant = ensure_variant()
        with native_section():  # plugins registered, the scene loaded: not cut by an interrupt
            self._build(scene, world, tuple(retuned), crop)

    def _build(self, scene: Scene, world: WorldModel, retuned: tuple[RetunedLaser, ...], crop: Crop | None) -> None:
        from slsim.render.plugins import register

        register()
        import mitsuba as mi

        self.cfg = scene
        self.camera = camera_model(scene)
        self.grid = RenderGrid.from_camera(self.camera)
        self.width, self.height = self.camera.width_px, self.camera.height_px
        #: The sensor window the passes are (:class:`~slsim.products.crop.Crop`;
        #: the whole sensor unless asked); dot truth and ray casts stay in
        #: the sensor's coordinates.
        self.out_crop = Crop.full(self.width, self.height) if crop is None else crop
        if (self.out_crop.sensor_width_px, self.out_crop.sensor_height_px) != (self.width, self.height):
            raise ValueError(f"crop {self.out_crop.to_record()}: not of this {self.width} x {self.height} px sensor")
        #: The window of the pinhole grid that is rendered: ``out_crop``, or
        #: with lens distortion the pinhole pixels whose light the distortion
        #: carries into it (:func:`~slsim.render.film.pinhole_window`).
        self.crop = pinhole_window(self.camera, self.out_crop)
        self.etendue = self.camera.etendue_m2_sr()
        self.falloff = self.camera.cos4()
        self.window = scene.render.window_px
        #: Laser passes render only in windows around their dots, unless asked
        #: for full frames, the window would not fit in the image, or the
        #: camera is Mitsuba's thinlens (no principal-point offset to move a
        #: window without recompiling).
        self.dot_windows = (not scene.render.laser_full_frame and not scene.render.thin_lens
                            and self.window < min(self.width, self.height) - 2)
        psf = scene.camera.psf
        #: Laser windows are rendered this many times finer per axis (the PSF's supersampling).
        self.supersample = psf.supersample if psf is not None and psf.active and self.dot_windows else 1
        self.pose = rig_pose(rig_mount(scene.rig))
        self.sun_direction_rover = sun_direction(scene.environment.sun)
        self.projectors = {projector_pass_name(p): p for p in scene.projectors}
        #: Retuned laser groups (:class:`~slsim.render.builder.RetunedLaser`) by name.
        self.retuned = {r.group: r for r in retuned}
        self._adopt(world)
        d, self.layout = SceneDictBuilder(scene, self.camera, self.grid, self.pose, self.dot_windows,
                                          self.supersample, retuned, self.crop).build(world, self.sun_direction_rover)
        self.groups = self.layout.groups
        #: The optics' PSF per pass (None: pinhole images).
        self.psf = PsfStage.for_scene(scene, self.camera, self.layout.film_band,
                                      {g: r.projector for g, r in self.retuned.items()})
        #: Size of the surface cells that carry one speckle phase [m]
        #: (``camera.speckle.cell_um``, or half a fine pixel's footprint at
        #: the slant range).
        sp = scene.camera.speckle
        fine_footprint_m = (self.camera.pixel_pitch_x_m / self.supersample * scene.rig.slant_range_m
                            / self.camera.focal_length_m)
        self.speckle_cell_m = None if sp is None else (
            sp.cell_um * 1e-6 if sp.cell_um is not None else fine_footprint_m / 2)
        self.scene = mi.load_dict(d)
        self.world_names = [b.name for b in world.bodies]
        self.params = mi.traverse(self.scene)
        self._sensors = {sen.id(): sen for sen in self.scene.sensors()}
        #: Batch sensors (dot windows, ambient bands): they call their children.
        self._batch_ids = set(self.layout.window_slots) | {b for b in self.layout.band_sensor.values() if b}
        self._emitters = {e.id(): e for e in self.scene.emitters()}
        # Camera rays that escape the scene see the sky only in the sky pass:
        # every other pass hides directly visible emitters.
        self.integrators = {
            (kind, hide): mi.load_dict(dict(cfg, hide_emitters=hide))
            for kind, cfg in (("direct", {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0}),
                              ("path", {"type": "path", "max_depth": scene.render.max_depth}))
            for hide in (True, False)
        }
        self._active: str | None = None

    # ------------------------------------------------------------------ world
    def _adopt(self, world: WorldModel) -> None:
        #: The world rendered now, without its meshes (Mitsuba holds the
        #: geometry; a long traverse need not keep two copies of a region);
        #: its objects by name (what ray casts name).
        self.world = replace(world, bodies=[replace(b, mesh=None, albedo_scale=None) for b in world.bodies])
        self.objects = world.objects()
        #: Merged bodies: (first faces, part names) to name a hit by its face.
        self._parts = {b.name: (np.array([p.first_face for p in b.parts]), [p.name for p in b.parts])
                       for b in world.bodies if b.parts is not None}

    def set_world(self, world: WorldModel) -> None:
        """Swap in the world of another region (the same bodies by name, new
        meshes): the geometry buffers are rewritten and the acceleration
        structure rebuilt, without recompiling any kernel."""
        from slsim.render.builder import mesh_buffers

        names = sorted(b.name for b in world.bodies)
        if names != sorted(self.world_names):
            raise ValueError(f"set_world: the bodies differ ({names} vs {sorted(self.world_names)})")
        for body in world.bodies:
            for key, value in mesh_buffers(body, self.params, body.name).items():
                self.params[f"{body.name}.{key}"] = value
        with native_section():
            self.params.update()
        # Mitsuba refreshes only the environment emitter's view of the scene;
        # the directional Sun keeps the bounding sphere it was built with,
        # which sets its shadow rays. Refresh it, so a swapped-in region
        # renders as a freshly built one.
        if SUN in self._emitters:
            self._emitters[SUN].set_scene(self.scene)
        self._adopt(world)

    def surface_names(self, shape_ids: np.ndarray, prims: np.ndarray) -> np.ndarray:
        """Names of the objects hit: shape ids, or for merged bodies the part
        whose face range holds the primitive."""
        out = np.asarray(shape_ids, dtype=object).copy()
        for body, (firsts, names) in self._parts.items():
            sel = out == body
            if not sel.any():
                continue
            if not names:
                out[sel] = ""
                continue
            k = np.searchsorted(firsts, np.asarray(prims)[sel], side="right") - 1
            out[sel] = np.array(names, dtype=object)[np.clip(k, 0, None)]
        return out

    # ------------------------------------------------------------------ state
    def sensor(self, group: str, kind: str = "frame"):
        """The Mitsuba sensor of ``group``: ``frame``, ``windows`` or ``bands``."""
        table = {"frame": self.layout.frame_sensor, "windows": self.layout.window_sensor,
                 "bands": self.layout.band_sensor}[kind]
        sid = table.get(group)
        return None if sid is None else self._sensors[sid]

    def projector(self, group: str):
        """The projector settings a laser group renders with (a retuned
        group's: its source at the new line)."""
        return self.retuned[group].projector if group in self.retuned else self.projectors[group]

    def lit(self, group: str) -> bool:
        """Whether some frame of the scene lights ``group`` (an enabled
        projector, enabled LEDs, the Sun and sky)."""
        if group in self.projectors:
            return self.projectors[group].enabled
        if group == LEDS:
            return self.cfg.leds is not None and self.cfg.leds.enabled
        return True

    def integrator(self, group: str, quality: str | None = None):
        """The integrator a pass of ``group`` uses at ``quality``."""
        quality = quality or self.cfg.render.quality
        return self.integrators[("path" if quality == "full" else "direct", group != SKY)]

    def set_pose(self, pose: RigPose) -> None:
        """Move the rig (camera, projectors, LEDs follow) without recompiling."""
        self.pose = pose
        tw = sensor_to_world(pose)
        for sid in self._sensors:
            children = self.layout.window_slots.get(sid)
            if children is not None:
                for k in range(children):
                    self.params[f"{sid}.w{k}.to_world"] = tw
            elif sid in self.layout.band_sensor.values():
                for k in range(len(self.layout.bands.origins)):
                    self.params[f"{sid}.b{k}.to_world"] = tw
            else:
                self.params[f"{sid}.to_world"] = tw
        for name, proj in self.projectors.items():
            st = beam_state(proj, pose)
            self._emitters[name].set_beams(st.origins_m, st.directions, st.axis_u, st.powers_w)
        if LEDS in self.groups:
            self._emitters[LEDS].set_frame(*led_frame(self.cfg, pose))
        self.params.update()

    def set_sun(self, elevation_deg: float, azimuth_deg: float) -> None:
        """Move the Sun without recompiling (angles as in the scene's ``Sun``).

        Exact where the Sun's spectrum does not depend on its elevation
        (blackbody, ASTM G173 AM0 or a fixed tabulated spectrum); a
        SPECTRL2 Sun changes colour with elevation, which lives in the
        pass's SRF, so it needs a new scene.
        """
        import mitsuba as mi

        sun = self.cfg.environment.sun
        if sun is None or SUN not in self.groups:
            raise ValueError(f"{self.cfg.name}: has no Sun to move")
        if sun.spectrum == "spectrl2":
            raise ValueError(f"{self.cfg.name}: a SPECTRL2 Sun's spectrum depends on its elevation; "
                             f"build a new scene for a new elevation")
        from slsim.config.models import Sun

        moved = Sun.model_validate({**sun.model_dump(), "elevation_deg": elevation_deg, "azimuth_deg": azimuth_deg})
        self.sun_direction_rover = sun_direction(moved)
        d = -self.sun_direction_rover
        self.params[f"{SUN}.to_world"] = mi.ScalarTransform4f().look_at(
            origin=[0, 0, 0], target=d.tolist(), up=[0, 0, 1] if abs(d[2]) < 0.999 else [0, 1, 0])
        self.params.update()

    def _activate(self, group: str) -> None:
        source = self.layout.emitter.get(group, group)  # a retuned laser lights with its projector
        if self._active == source:
            return
        for g in self.groups:
            self.params[f"{g}.sampling_weight"] = 1.0 if g == source else 0.0
        for g, (key, on) in self.layout.strength.items():
            self.params[key] = on if g == source else 0.0
        self.params.update()
        self._active = source

    # ------------------------------------------------------------------ rendering
    def _render(self, sensor, group: str, spp: int, seed: int, quality: str | None) -> np.ndarray:
        """One Mitsuba render of ``group`` on ``sensor``: e-/s per pixel before cos^4."""
        import mitsuba as mi

        self._activate(group)
        evaluated = bool(self.retuned) and sensor.id() in self._batch_ids
        with native_section(), _evaluated_calls(evaluated):  # the kernel traces slsim's Python plugins
            img = mi.render(self.scene, sensor=sensor, integrator=self.integrator(group, quality), spp=spp,
                            seed=seed)
            img = np.array(img, dtype=np.float32)
        return img[..., 0] * np.float32(self.etendue)

    def blank(self) -> np.ndarray:
        """A zero pinhole pass: float32 of the rendered window's shape."""
        return np.zeros(self.crop.shape, np.float32)

    def distort(self, pinhole: np.ndarray) -> np.ndarray:
        """A pinhole pass of the rendered window carried through the lens
        distortion onto ``out_crop`` (:func:`~slsim.render.film.apply_distortion`)."""
        return apply_distortion(pinhole, self.camera, source=self.crop, target=self.out_crop)

    def render_group(self, group: str, spp: int | None = None, seed: int = 0,
                     quality: str | None = None) -> np.ndarray:
        """Render one light group over the full frame (the crop of it);
        e-/s per pixel, float32 of the crop's shape."""
        if group not in self.groups and group not in self.retuned:
            raise KeyError(f"no light group {group!r}; this scene has {', '.join(self.groups)}")
        sensor = self.sensor(group, "frame")
        if sensor is None:
            raise ValueError(f"{group}: no full-frame sensor (laser passes render in dot windows "
                             f"unless render.laser_full_frame)")
        if spp is None:
            r = self.cfg.render
            full = (quality or r.quality) == "full"
            laser = group in self.projectors or group in self.retuned
            spp = r.laser_spp if laser else (r.full_spp if full else r.sun_spp)
        img = self._render(sensor, group, spp, seed, quality)
        c = self.crop
        ry0 = 0 if c.is_full else self.grid.render_rows(c.y0_px, c.height_px)[0]  # the film's first row
        return self.grid.to_output_rows(img, ry0, c.y0_px, c.height_px) * c.of(self.falloff)

    def render_windows(self, group: str, centres_px: np.ndarray, spp: int | None = None, seed: int = 0,
                       quality: str | None = None) -> list[tuple[int, int, int, np.ndarray]]:
        """Render a laser group in a ``window_px`` window centred (to the
        nearest pixel) on each of ``centres_px``; one Mitsuba call per batch
        of windows. Returns ``(x0, y0, ry0, tile)`` per window: its output
        origin, its first render row and the tile on the render grid
        (``rows_for(window_px)`` x ``window_px`` render pixels, each cut
        into ``supersample`` x ``supersample``), in e-/s per render pixel
        before cos^4. ``spp`` counts samples per render pixel."""
        sid = self.layout.window_sensor.get(group)
        if sid is None:
            raise ValueError(f"{group}: no window sensor (windows are off, or {group} is not a laser pass)")
        k = self.supersample
        spp = self.cfg.render.laser_spp if spp is None else spp
        spp = max(spp // (k * k), 4)  # ldsampler's smallest square
        slots, w, h = self.layout.window_slots[sid], self.window, self.grid.rows_for(self.window)
        tiles = []
        for start in range(0, len(centres_px), slots):
            origins = []
            for j, centre in enumerate(centres_px[start:start + slots]):
                x0, y0 = self.window_origin(centre)
                ry0 = self.grid.first_render_row(y0)
                origins.append((x0, y0, ry0))
                # Offsets in units of the child's film, from the full camera's centre.
                self.params[f"{sid}.w{j}.principal_point_offset_x"] = (x0 + w / 2 - self.width / 2) / w
                self.params[f"{sid}.w{j}.principal_point_offset_y"] = (ry0 + h / 2 - self.grid.render_height / 2) / h
            self.params.update()
            img = self._render(self._sensors[sid], group, spp, seed + start, quality)
            for j, (x0, y0, ry0) in enumerate(origins):
                tiles.append((x0, y0, ry0, img[:, j * w * k:(j + 1) * w * k]))
        return tiles

    def render_bands(self, group: str, spp: int | None = None, seed: int = 0,
                     quality: str | None = None) -> list[tuple[int, int, np.ndarray]]:
        """Render an ambient group in its fixed bands (:mod:`slsim.render.bands`)
        at ``window_spp``; returns ``(x0, y0, tile)`` per band, e-/s per pixel."""
        sensor = self.sensor(group, "bands")
        if sensor is None:
            return []
        bands = self.layout.bands
        spp = max(self.cfg.render.window_spp if spp is None else spp, 4)
        img = self._render(sensor, group, spp, seed, quality)
        w, out = bands.width, []
        for k, (x0, y0) in enumerate(bands.origins):
            ry0 = self.grid.first_render_row(y0)
            tile = self.grid.to_output_rows(img[:, k * w:(k + 1) * w], ry0, y0, bands.height)
            out.append((x0, y0, tile * window_of(self.falloff, x0, y0, w, bands.height)))
        return out

    def window_origin(self, centre_px: tuple[float, float]) -> tuple[int, int]:
        """Top-left pixel of the ``window_px`` window whose centre is nearest
        ``centre_px`` (within half a pixel, for even and odd sizes)."""
        w = self.window
        return int(math.floor(centre_px[0] - w / 2 + 0.5)), int(math.floor(centre_px[1] - w / 2 + 0.5))
