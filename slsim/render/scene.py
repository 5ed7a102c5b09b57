"""One persistent Mitsuba scene per slsim scene, updated in place.

Every light group (the Sun's direct beam, the diffuse sky, each projector,
the LED bank) is an emitter in one Mitsuba scene. A pass turns one group on
(``sampling_weight`` 1, the others 0), so images are linear in each source
and any power or on/off combination is a weighted sum of passes. Each
group has its own sensors, all at the camera's pose, whose film SRF
carries the group's spectrum (see :mod:`slsim.render.response`): a
full-frame one (ambient light), and a ``batch`` sensor of small pinhole
cameras, one per dot window, that renders every window of a pass in one
call.

New poses update sensors and beams through ``mi.traverse`` -- no
recompilation (a fresh ``load_dict`` recompiles every kernel).

Mitsuba's camera frame has +X to the image left and +Y up; slsim's camera
frame (``slsim.rig``) has x right, y down: the sensor's to_world is built
from slsim's axes with x and y negated.

Mitsuba's perspective camera measures radiance: it has no cos^4 falloff.
slsim multiplies every pass by the natural vignetting cos^4(phi) of each
pixel centre (phi the angle off the optical axis), so a pixel's rate is
L p_x p_y A_a cos^4(phi) / f^2 -- the sum over a spot is then
L A cos(e) A_a cos(phi) / r^2, the power the aperture really collects.

Mitsuba's cameras have square pixels. A sensor with p_y != p_x (PIXL's
8.6 x 8.3 um) is rendered on a square grid of pitch p_x with enough rows
to cover the sensor, then box-resampled in y: each output row is the
exact integral of the piecewise-constant render rows it covers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from slsim.config.models import Projector, Scene
from slsim.physics import radiometry as rad
from slsim.physics.optics import CameraModel
from slsim.physics.sunlight import solar_spectra, sun_direction
from slsim.products.passes import LEDS, SKY, SUN, projector_pass_name
from slsim.render.film import resample_rows, window_of
from slsim.render.response import BROADBAND_NM, broadband_srf, laser_srf
from slsim.rig import RigPose, beam_directions_projector, rig_pose
from slsim.spectral import load_curve, resolve_curve
from slsim.world import WorldModel

def _csv(values) -> str:
    return ",".join(f"{v:.9g}" for v in np.ravel(values))


def _irregular(wavelengths, values) -> dict:
    return {"type": "irregular", "wavelengths": _csv(wavelengths), "values": _csv(values)}


@dataclass(frozen=True)
class BeamState:
    """World-frame beams of one projector at the current pose."""

    origins_m: np.ndarray
    directions: np.ndarray
    axis_u: np.ndarray
    powers_w: np.ndarray


def beam_powers_w(projector: Projector, seed: int = 0) -> np.ndarray:
    """Per-beam power: equal shares of P eta_g eta_o, each beam scaled by a
    factor in [1 - nonuniformity, 1] drawn once from ``seed`` and renormalised
    so the brightest beam has factor 1 (seed 001: "varies up to 30 %
    relative to the brightest beam"); total power is conserved."""
    n = projector.beam_count
    total = projector.power_w * projector.grating_efficiency * projector.optics_efficiency
    if projector.beam_nonuniformity == 0 or n == 1:
        return np.full(n, total / n)
    rng = np.random.default_rng([seed, 7, n])
    f = 1.0 - projector.beam_nonuniformity * rng.random(n)
    f[int(np.argmax(f))] = 1.0
    f[int(np.argmin(f))] = 1.0 - projector.beam_nonuniformity
    return total * f / f.sum()


def beam_state(projector: Projector, pose: RigPose, seed: int = 0) -> BeamState:
    d = beam_directions_projector(projector) @ pose.camera_to_rover.T
    # Transverse axis u: camera x projected perpendicular to each beam.
    cam_x = pose.camera_to_rover[:, 0]
    u = cam_x - (d @ cam_x)[:, None] * d
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    origins = np.repeat(pose.projector_position_m[None, :], len(d), axis=0)
    return BeamState(origins, d, u, beam_powers_w(projector, seed))


def sensor_to_world(pose: RigPose):
    """4x4 Mitsuba to_world for the camera at ``pose``."""
    import mitsuba as mi

    m = np.eye(4)
    m[:3, 0] = -pose.camera_to_rover[:, 0]
    m[:3, 1] = -pose.camera_to_rover[:, 1]
    m[:3, 2] = pose.camera_to_rover[:, 2]
    m[:3, 3] = pose.camera_position_m
    return mi.ScalarTransform4f(m.tolist())


class RenderScene:
    """A built Mitsuba scene for one slsim scene and world (see module doc)."""

    def __init__(self, scene: Scene, world: WorldModel):
        from slsim.render.plugins import register
        from slsim.render.variant import ensure_variant

        self.variant = ensure_variant()
        register()
        import mitsuba as mi

        self.cfg = scene
        s, lens = scene.camera.sensor, scene.camera.lens
        self.width, self.height = s.width_px, s.height_px
        self.camera = CameraModel.from_scene(scene)
        self.etendue = self.camera.etendue_m2_sr()
        self.falloff = self.camera.cos4()
        self.window = scene.render.window_px
        #: Passes are refined in windows around the dots (lasers render only
        #: there), unless asked for full frames, the window would not fit in
        #: the image, or the camera is Mitsuba's thinlens (which has no
        #: principal-point offset to move a window without recompiling).
        self.dot_windows = (not scene.render.laser_full_frame and not scene.render.thin_lens
                              and self.window < min(s.width_px, s.height_px) - 2)
        #: p_y / p_x, and the rows of the square-pixel render grid.
        self.row_scale = s.pixel_pitch_y_um / s.pixel_pitch_x_um
        self.render_height = s.height_px if self.row_scale == 1 else int(math.ceil(s.height_px * self.row_scale)) + 2
        self.window_rows = self.window if self.row_scale == 1 else int(math.ceil(self.window * self.row_scale)) + 2
        self.fov_x_deg = math.degrees(2 * math.atan(s.width_px * s.pixel_pitch_x_um * 1e-6 / (2 * lens.focal_length_mm * 1e-3)))
        self.pose = rig_pose(scene.rig)
        self.projectors = {projector_pass_name(p): p for p in scene.projectors}
        d: dict = {"type": "scene"}
        #: Light group -> ids of its full-frame and dot-window sensors (the
        #: SRF carries the group's spectrum); ``None`` where it has none.
        self.frame_sensor: dict[str, str | None] = {}
        self.window_sensor: dict[str, str | None] = {}
        self.window_slots: dict[str, int] = {}
        self.groups: list[str] = []
        spectra = solar_spectra(scene)
        if spectra is not None:
            sdir = sun_direction(scene.environment.sun)
            d[SUN] = {"type": "directional", "direction": (-sdir).tolist(),
                      "irradiance": {"type": "uniform", "value": 1.0}}
            self._add_group(d, SUN, broadband_srf(scene, spectra.direct_normal(BROADBAND_NM)))
            if spectra.diffuse_horizontal is not None:
                # Isotropic sky: L = E_dh / pi.
                d[SKY] = {"type": "constant", "radiance": {"type": "uniform", "value": 1.0}}
                self._add_group(d, SKY, broadband_srf(scene, spectra.diffuse_horizontal(BROADBAND_NM) / math.pi))
        for name, proj in self.projectors.items():
            d[name] = self._beams_dict(proj)
            # Projectors with the same laser line share their sensors.
            line = f"line_{proj.wavelength_nm:g}nm_{proj.line_width_nm:g}nm".replace(".", "p")
            self._add_group(d, name, laser_srf(scene, proj), key=line, frame=not self.dot_windows,
                            slots=proj.beam_count)
        if scene.leds is not None:
            d[LEDS], led_spectrum = self._leds_dict()
            self._add_group(d, LEDS, broadband_srf(scene, led_spectrum))
        for body in world.bodies:
            d[body.name] = self._mesh(body)
        self.scene = mi.load_dict(d)
        self.params = mi.traverse(self.scene)
        self._sensors = {sen.id(): sen for sen in self.scene.sensors()}
        self._beam_emitters = {e.id(): e for e in self.scene.emitters() if e.id() in self.projectors}
        # Camera rays that escape the scene see the sky only in the sky pass:
        # every other pass hides directly visible emitters (whose spectrum
        # would otherwise be weighted by that pass's SRF).
        self.integrators = {
            (kind, hide): mi.load_dict(dict(cfg, hide_emitters=hide))
            for kind, cfg in (("direct", {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0}),
                              ("path", {"type": "path", "max_depth": scene.render.max_depth}))
            for hide in (True, False)
        }
        self._active: str | None = None

    # ------------------------------------------------------------------ building
    def _add_group(self, d: dict, group: str, srf, key: str | None = None, frame: bool = True,
                   slots: int | None = None) -> None:
        """Register a light group with a full-frame sensor (``frame``) and a
        batch of ``slots`` dot-window sensors (low-discrepancy sampler, one
        render call for all windows), both with ``srf``."""
        key = key or group
        r = self.cfg.render
        self.frame_sensor[group] = self.window_sensor[group] = None
        if frame:
            self.frame_sensor[group] = f"sensor_{key}_frame"
            laser = group in self.projectors
            d.setdefault(self.frame_sensor[group], self._sensor_dict(
                *srf, spp=r.laser_spp if laser else r.sun_spp, sampler="ldsampler" if laser else "independent"))
        if self.dot_windows:
            slots = slots or sum(p.beam_count for p in self.cfg.projectors)
            sid = f"sensor_{key}_windows{slots}"
            self.window_sensor[group] = sid
            if sid not in d:
                d[sid] = self._window_batch_dict(*srf, slots=slots, spp=r.laser_spp)
            self.window_slots[sid] = slots
        self.groups.append(group)

    def _window_batch_dict(self, wavelengths, srf, slots: int, spp: int) -> dict:
        """A Mitsuba ``batch`` sensor of ``slots`` pinhole cameras, each
        seeing one window (``window_px`` x its render rows) of the full
        camera: same pose and pixel pitch, moved onto its window by its
        principal-point offset (no recompilation when windows move)."""
        w, h = self.window, self.window_rows
        s, f = self.cfg.camera.sensor, self.cfg.camera.lens.focal_length_mm * 1e-3
        band = _irregular(wavelengths, srf)
        film = {"type": "specfilm", "width": w, "height": h, "component_format": "float32",
                "rfilter": {"type": "box"}, "band": band}
        fov = math.degrees(2 * math.atan(w * s.pixel_pitch_x_um * 1e-6 / (2 * f)))
        batch = {"type": "batch", "film": dict(film, width=slots * w),
                 "sampler": {"type": "ldsampler", "sample_count": spp}}
        tag = float(len(self.window_slots))  # this batch's index
        for k in range(slots):
            # Distinct offsets keep Mitsuba from merging identical children
            # (within a batch and across batches): merged children would
            # share their principal-point offsets.
            batch[f"w{k}"] = {"type": "perspective", "fov": fov, "fov_axis": "x", "near_clip": 1e-4,
                              "far_clip": 1e4, "to_world": sensor_to_world(self.pose), "film": film,
                              "principal_point_offset_x": 10.0 + k, "principal_point_offset_y": 10.0 + tag}
        return batch

    def _sensor_dict(self, wavelengths, srf, spp: int, sampler: str) -> dict:
        film = {"type": "specfilm", "width": self.width, "height": self.render_height,
                "component_format": "float32", "rfilter": {"type": "box"},
                "band": _irregular(wavelengths, srf)}
        cfg = self.cfg
        kind = "thinlens" if cfg.render.thin_lens else "perspective"
        sensor = {"type": kind, "fov": self.fov_x_deg, "fov_axis": "x",
                  "near_clip": 1e-4, "far_clip": 1e4,
                  "to_world": sensor_to_world(self.pose),
                  "sampler": {"type": sampler, "sample_count": spp}, "film": film}
        if kind == "thinlens":
            lens = cfg.camera.lens
            sensor["aperture_radius"] = lens.focal_length_mm * 1e-3 / (2 * lens.f_number)
            sensor["focus_distance"] = cfg.render.focus_distance_m or cfg.rig.slant_range_m
        return sensor

    def _beams_dict(self, proj: Projector) -> dict:
        st = beam_state(proj, self.pose, self.cfg.world.seed)
        return {"type": "slsim_beams", "count": proj.beam_count, "origins": _csv(st.origins_m),
                "directions": _csv(st.directions), "axis_u": _csv(st.axis_u), "powers_w": _csv(st.powers_w),
                "waist_x_m": proj.waist_radius_x_mm * 1e-3, "waist_y_m": proj.waist_radius_y_mm * 1e-3,
                "divergence_rad": proj.divergence_mrad * 1e-3}

    def _leds_dict(self) -> tuple[dict, np.ndarray]:
        """The LED bank as one spot light between camera and target, and its
        spectrum normalised to 1 over wavelength (folded into the SRF)."""

        leds = self.cfg.leds
        rel = load_curve(leds.spectrum)(BROADBAND_NM)
        spectrum = rel / rad.integrate(rel, BROADBAND_NM)
        return {"type": "spot",
                "intensity": {"type": "uniform", "value": leds.count * leds.radiant_intensity_w_per_sr},
                "cutoff_angle": leds.beam_angle_deg / 2, "beam_width": leds.beam_angle_deg / 2 * 0.95,
                "to_world": self._leds_to_world(self.pose)}, spectrum

    def _leds_to_world(self, pose: RigPose):
        """The bank sits on the optical axis, ``leds.distance_m`` short of
        where the axis meets the target at the slant range."""
        import mitsuba as mi

        axis = pose.camera_to_rover[:, 2]
        target = pose.camera_position_m + self.cfg.rig.slant_range_m * axis
        origin = target - self.cfg.leds.distance_m * axis
        return mi.ScalarTransform4f().look_at(origin=origin.tolist(), target=target.tolist(),
                                              up=pose.camera_to_rover[:, 1].tolist())

    def _mesh(self, body):
        import mitsuba as mi

        m = body.mesh
        mesh = mi.Mesh(body.name, len(m.vertices), len(m.faces), has_vertex_normals=False,
                       has_vertex_texcoords=False)
        params = mi.traverse(mesh)
        # The buffers' own types: JIT arrays, or dynamic arrays in scalar variants.
        params["vertex_positions"] = type(params["vertex_positions"])(np.asarray(m.vertices, np.float32).ravel())
        params["faces"] = type(params["faces"])(np.asarray(m.faces, np.uint32).ravel())
        params.update()
        albedo = body.albedo
        refl = ({"type": "uniform", "value": float(albedo)} if isinstance(albedo, (int, float)) else
                _irregular(resolve_curve(albedo).wavelengths_nm, resolve_curve(albedo).values))
        bsdf = {"type": "slsim_photometric", "model": body.material, "reflectance": refl}
        if body.albedo_scale is not None:
            mesh.add_attribute("vertex_albedo_scale", 1, np.asarray(body.albedo_scale, np.float32).tolist())
            bsdf["vertex_scale"] = True
        mesh.set_bsdf(mi.load_dict(bsdf))
        return mesh

    # ------------------------------------------------------------------ updating
    def set_pose(self, pose: RigPose) -> None:
        """Move the rig (camera, projectors, LEDs follow) without recompiling."""
        import mitsuba as mi

        self.pose = pose
        tw = sensor_to_world(pose)
        for sid in self._sensors:
            if sid in self.window_slots:
                for k in range(self.window_slots[sid]):
                    self.params[f"{sid}.w{k}.to_world"] = tw
            else:
                self.params[f"{sid}.to_world"] = tw
        for name, proj in self.projectors.items():
            st = beam_state(proj, pose, self.cfg.world.seed)
            self._beam_emitters[name].set_beams(st.origins_m, st.directions, st.axis_u, st.powers_w)
        if LEDS in self.groups:
            self.params[f"{LEDS}.to_world"] = self._leds_to_world(pose)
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
        self.cfg = self.cfg.model_copy(update={"environment": self.cfg.environment.model_copy(
            update={"sun": sun.model_copy(update={"elevation_deg": elevation_deg, "azimuth_deg": azimuth_deg})})})
        d = -sun_direction(self.cfg.environment.sun)
        self.params[f"{SUN}.to_world"] = mi.ScalarTransform4f().look_at(
            origin=[0, 0, 0], target=d.tolist(), up=[0, 0, 1] if abs(d[2]) < 0.999 else [0, 1, 0])
        self.params.update()

    def _activate(self, group: str) -> None:
        if self._active == group:
            return
        for g in self.groups:
            self.params[f"{g}.sampling_weight"] = 1.0 if g == group else 0.0
        self.params.update()
        self._active = group

    # ------------------------------------------------------------------ rendering
    def _integrator(self, group: str, quality: str | None):
        quality = quality or self.cfg.render.quality
        return self.integrators[("path" if quality == "full" else "direct", group != SKY)], quality

    def render_group(self, group: str, spp: int | None = None, seed: int = 0,
                     quality: str | None = None) -> np.ndarray:
        """Render one light group over the full frame; e-/s per pixel, (H, W) float32."""
        import mitsuba as mi

        if group not in self.groups:
            raise KeyError(f"no light group {group!r}; this scene has {', '.join(self.groups)}")
        sensor_id = self.frame_sensor[group]
        if sensor_id is None:
            raise ValueError(f"{group}: no full-frame sensor (laser passes render in dot windows "
                             f"unless render.laser_full_frame)")
        self._activate(group)
        integrator, quality = self._integrator(group, quality)
        if spp is None:
            r = self.cfg.render
            spp = r.laser_spp if group in self.projectors else (r.full_spp if quality == "full" else r.sun_spp)
        img = np.array(mi.render(self.scene, sensor=self._sensors[sensor_id], integrator=integrator, spp=spp,
                                 seed=seed), dtype=np.float32)[..., 0] * np.float32(self.etendue)
        return self._to_output_rows(img, 0, 0, self.height) * self.falloff

    def render_windows(self, group: str, centres_px: np.ndarray, spp: int | None = None, seed: int = 0,
                       quality: str | None = None) -> list[np.ndarray]:
        """Render one light group in a ``window_px`` window centred (to the
        nearest pixel) on each of ``centres_px``; one Mitsuba call per batch
        of windows. Returns the (window, window) tiles in e-/s per pixel."""
        import mitsuba as mi

        sid = self.window_sensor.get(group)
        if sid is None:
            raise ValueError(f"{group}: no window sensor (windows are off for this scene)")
        self._activate(group)
        integrator, _ = self._integrator(group, quality)
        if spp is None:
            spp = self.cfg.render.laser_spp if group in self.projectors else self.cfg.render.window_spp
        spp = max(spp, 4)  # the low-discrepancy sampler's smallest square
        slots, w, h = self.window_slots[sid], self.window, self.window_rows
        tiles = []
        for start in range(0, len(centres_px), slots):
            chunk = centres_px[start:start + slots]
            origins = []
            for k, centre in enumerate(chunk):
                x0, y0 = self.window_origin(centre)
                ry0 = int(math.floor(self._render_row(y0)))
                origins.append((x0, y0, ry0))
                # Offsets in units of the child's film, from the full camera's centre.
                self.params[f"{sid}.w{k}.principal_point_offset_x"] = (x0 + w / 2 - self.width / 2) / w
                self.params[f"{sid}.w{k}.principal_point_offset_y"] = (ry0 + h / 2 - self.render_height / 2) / h
            self.params.update()
            img = np.array(mi.render(self.scene, sensor=self._sensors[sid], integrator=integrator, spp=spp,
                                     seed=seed + start), dtype=np.float32)[..., 0] * np.float32(self.etendue)
            for k, (x0, y0, ry0) in enumerate(origins):
                tile = self._to_output_rows(img[:, k * w:(k + 1) * w], ry0, y0, w)
                tiles.append(tile * window_of(self.falloff, x0, y0, w))
        return tiles

    def _render_row(self, out_row):
        """Render-grid row coordinate of an output-grid row boundary."""
        return (np.asarray(out_row, float) - self.height / 2) * self.row_scale + self.render_height / 2

    def _to_output_rows(self, tile: np.ndarray, render_y0: int, out_y0: int, out_rows: int) -> np.ndarray:
        """Box-resample render rows onto output rows of pitch p_y (identity
        for square pixels)."""
        if self.row_scale == 1:
            return tile
        edges = self._render_row(np.arange(out_y0, out_y0 + out_rows + 1)) - render_y0
        return resample_rows(tile, edges, self.row_scale)

    def window_origin(self, centre_px: tuple[float, float]) -> tuple[int, int]:
        """Top-left pixel of the window centred (to the nearest pixel) on ``centre_px``."""
        half = self.window // 2
        return int(math.floor(centre_px[0])) - half, int(math.floor(centre_px[1])) - half
