"""Build the Mitsuba scene dictionary of an slsim scene (plain dicts, after
Mitsuba's own convention), and the layout of what it holds.

Every light group (the Sun's direct beam, the diffuse sky, each projector,
the LED bank) is an emitter. Each group has its own sensors, all at the
camera's pose, whose film SRF carries the group's spectrum (see
:mod:`slsim.render.response`):

* a full-frame sensor (ambient groups; lasers only with
  ``render.laser_full_frame``);
* laser groups: a ``batch`` sensor of small pinhole cameras, one per dot
  window, placed on the ray-cast dots by principal-point offsets;
* ambient groups: a ``batch`` sensor of fixed bands around the beams'
  epipolar rows (:mod:`slsim.render.bands`), independent of the dots.

A scene may also hold *retuned* laser groups (:class:`RetunedLaser`, for
wavelength sweeps): a projector's beams seen through sensors whose SRF
holds another laser line (and a filter moved with it). A film's SRF is
fixed when Mitsuba builds it -- updating ``film.band`` through
``mi.traverse`` leaves the film sampling the old band -- so each line has
its own sensors; the emitter is the projector's own (its spectrum is flat,
the line lives in the SRF).

Mitsuba's camera frame has +X to the image left and +Y up; slsim's camera
frame has x right, y down: the sensor's to_world is built from slsim's
axes with x and y negated. Mitsuba merges identical dicts into one object,
so emitters and batch children get distinct initial values.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import asdict, dataclass, field

import numpy as np

from slsim.config.models import Projector, Scene
from slsim.physics import radiometry as rad
from slsim.physics.optics import CameraModel
from slsim.config.adapters import beam_fan, camera_response, solar_spectra
from slsim.products.passes import LEDS, SKY, SUN, projector_pass_name
from slsim.render.bands import Bands, ambient_bands, band_rows, clip_bands
from slsim.render.film import RenderGrid
from slsim.render.response import BROADBAND_NM, broadband_srf, laser_srf
from slsim.rig import RigPose, beam_directions_rover
from slsim.spectral import load_curve, resolve_curve
from slsim.world import WorldModel


def _csv(values) -> str:
    return ",".join(f"{v:.9g}" for v in np.ravel(values))


def _irregular(wavelengths, values) -> dict:
    return {"type": "irregular", "wavelengths": _csv(wavelengths), "values": _csv(values)}


#: Wavelengths [nm] a tabulated reflectance must reach in Mitsuba: every
#: SRF slsim builds lies inside (silicon's 300-1200 nm, with room).
SPECTRUM_SPAN_NM = (200.0, 2000.0)


def mitsuba_curve_samples(curve) -> tuple[np.ndarray, np.ndarray]:
    """(wavelengths, values) of ``curve`` for an ``irregular`` spectrum.
    Mitsuba's is zero outside its samples; a curve that slsim extends
    with its end values (``extrapolation: constant``, e.g. Sato et al.'s
    321-689 nm Hapke albedos) gets those end values as samples at
    :data:`SPECTRUM_SPAN_NM`, so a 905 nm laser sees the albedo slsim's
    equations use, not a black surface."""
    wl, values = np.asarray(curve.wavelengths_nm, float), np.asarray(curve.values, float)
    if curve.metadata.get("extrapolation", "zero") == "zero":
        return wl, values
    lo, hi = SPECTRUM_SPAN_NM
    if wl[0] > lo:
        wl, values = np.concatenate([[lo], wl]), np.concatenate([[values[0]], values])
    if wl[-1] < hi:
        wl, values = np.concatenate([wl, [hi]]), np.concatenate([values, [values[-1]]])
    return wl, values


@dataclass(frozen=True)
class BeamState:
    """World-frame beams of one projector at the current pose."""

    origins_m: np.ndarray
    directions: np.ndarray
    axis_u: np.ndarray
    powers_w: np.ndarray


def beam_powers_w(projector: Projector) -> np.ndarray:
    """Per-beam power: equal shares of P eta_g eta_o, each beam scaled by a
    factor in [1 - nonuniformity, 1] and renormalised so the brightest beam
    has factor 1 ([SEED001] Sec II: "varies up to 30 % relative to the
    brightest beam"); total power is conserved.

    The pattern is a property of the instrument: drawn from the projector's
    ``beam_pattern_seed`` keyed by its name, never from the world's seed.
    """
    n = projector.beam_count
    total = projector.power_w * projector.grating_efficiency * projector.optics_efficiency
    if projector.beam_nonuniformity == 0 or n == 1:
        return np.full(n, total / n)
    key = zlib.crc32(projector.name.encode())
    rng = np.random.default_rng([projector.beam_pattern_seed, key, n])
    f = 1.0 - projector.beam_nonuniformity * rng.random(n)
    f[int(np.argmax(f))] = 1.0
    f[int(np.argmin(f))] = 1.0 - projector.beam_nonuniformity
    return total * f / f.sum()


def beam_state(projector: Projector, pose: RigPose) -> BeamState:
    d = beam_directions_rover(beam_fan(projector), pose)
    # Transverse axis u: camera x projected perpendicular to each beam.
    cam_x = pose.camera_to_rover[:, 0]
    u = cam_x - (d @ cam_x)[:, None] * d
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    origins = np.repeat(pose.projector_position_m[None, :], len(d), axis=0)
    return BeamState(origins, d, u, beam_powers_w(projector))


def sensor_to_world(pose: RigPose):
    """4x4 Mitsuba to_world for the camera at ``pose``."""
    import mitsuba as mi

    m = np.eye(4)
    m[:3, 0] = -pose.camera_to_rover[:, 0]
    m[:3, 1] = -pose.camera_to_rover[:, 1]
    m[:3, 2] = pose.camera_to_rover[:, 2]
    m[:3, 3] = pose.camera_position_m
    return mi.ScalarTransform4f(m.tolist())


def led_frame(scene: Scene, pose: RigPose) -> tuple[np.ndarray, np.ndarray]:
    """Position and axis of the LED bank: on the optical axis,
    ``leds.distance_m`` short of where it meets the target at the slant range."""
    axis = pose.camera_to_rover[:, 2]
    target = pose.camera_position_m + scene.rig.slant_range_m * axis
    return target - scene.leds.distance_m * axis, axis


def led_exponent(beam_angle_deg: float) -> float:
    """m of I0 cos^m(theta) with half intensity at half the full beam angle:
    m = ln(1/2) / ln(cos(angle / 2)) (1 for 120 deg; 0, isotropic over the
    hemisphere, from 180 deg)."""
    half = math.radians(beam_angle_deg / 2)
    return 0.0 if math.cos(half) <= 1e-9 else math.log(0.5) / math.log(math.cos(half))


def ambient_light_spectra(scene: Scene) -> dict[str, np.ndarray]:
    """The light each ambient pass folds into its SRF, on ``BROADBAND_NM``:
    the Sun's direct-normal irradiance [W m^-2 nm^-1], the isotropic sky's
    radiance L = E_dh / pi [W m^-2 sr^-1 nm^-1] (Earth skies), the LED
    bank's spectrum normalised to 1 over wavelength [nm^-1]; only the
    lights the scene has."""
    out = {}
    spectra = solar_spectra(scene)
    if spectra is not None:
        out[SUN] = spectra.direct_normal(BROADBAND_NM)
        if spectra.diffuse_horizontal is not None:
            out[SKY] = spectra.diffuse_horizontal(BROADBAND_NM) / math.pi
    if scene.leds is not None:
        rel = load_curve(scene.leds.spectrum)(BROADBAND_NM)
        out[LEDS] = rel / rad.integrate(rel, BROADBAND_NM)
    return out


@dataclass(frozen=True)
class RetunedLaser:
    """Projector ``source``'s beams at another line: group ``group``,
    ``projector`` (the source's settings at the new wavelength), seen
    through the scene's filter moved by ``filter_shift_nm``."""

    group: str
    source: str
    projector: Projector
    filter_shift_nm: float = 0.0


def retuned_group(source: str, wavelength_nm: float) -> str:
    """The group name of projector group ``source`` retuned to ``wavelength_nm``."""
    return f"{source}@{wavelength_nm:g}nm"


@dataclass
class Layout:
    """What a built scene holds, by light group (pass name)."""

    groups: list[str] = field(default_factory=list)
    #: Full-frame sensor id per group (None: no full frame).
    frame_sensor: dict[str, str | None] = field(default_factory=dict)
    #: Dot-window batch sensor id per laser group, and its number of children.
    window_sensor: dict[str, str | None] = field(default_factory=dict)
    window_slots: dict[str, int] = field(default_factory=dict)
    #: Ambient-band batch sensor id per ambient group.
    band_sensor: dict[str, str | None] = field(default_factory=dict)
    bands: Bands = Bands((), 0, 0)
    #: Parameter key of the emitted strength of each group that a ray can
    #: reach by BSDF sampling or escape (Sun, sky), and its on value. Delta
    #: emitters (beams, LEDs) are reached only by emitter sampling, so a zero
    #: sampling weight removes them.
    strength: dict[str, tuple[str, float]] = field(default_factory=dict)
    #: The film response of each group, (wavelengths_nm, SRF x light
    #: spectrum): the spectral weights of its signal (the PSF's band).
    film_band: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    #: Each ambient group's light spectrum on ``BROADBAND_NM`` (what its SRF
    #: folds in with the camera response).
    light_spectrum: dict[str, np.ndarray] = field(default_factory=dict)
    #: Retuned laser groups (not in ``groups``: no frame renders them) and
    #: the emitter each one lights with.
    retuned: list[str] = field(default_factory=list)
    emitter: dict[str, str] = field(default_factory=dict)


class SceneDictBuilder:
    """Assemble the Mitsuba dict of ``scene`` at ``pose`` (see module doc)."""

    def __init__(self, scene: Scene, camera: CameraModel, grid: RenderGrid, pose: RigPose, dot_windows: bool,
                 supersample: int = 1, retuned: tuple[RetunedLaser, ...] = (), crop=None):
        self.scene, self.camera, self.grid, self.pose = scene, camera, grid, pose
        #: The sensor window the full-frame films render
        #: (:class:`~slsim.products.crop.Crop`; None: the whole sensor).
        self.crop = None if crop is None or crop.is_full else crop
        self.retuned = tuple(retuned)
        self.dot_windows = dot_windows
        #: Dot windows render k x k sub-pixels per render pixel (the PSF stage's supersampling).
        self.supersample = supersample
        self.window = scene.render.window_px
        self.layout = Layout()
        if dot_windows:
            bands = ambient_bands(scene, camera, band_rows(self.window))
            self.layout.bands = bands if self.crop is None else clip_bands(bands, self.crop)

    def build(self, world: WorldModel, sun_direction: np.ndarray | None) -> tuple[dict, Layout]:
        scene, lay = self.scene, self.layout
        d: dict = {"type": "scene"}
        lights = ambient_light_spectra(scene)
        if SUN in lights:
            d[SUN] = {"type": "directional", "direction": (-sun_direction).tolist(),
                      "irradiance": {"type": "uniform", "value": 1.0}}
            lay.strength[SUN] = (f"{SUN}.irradiance.value", 1.0)
            self._ambient_group(d, SUN, lights[SUN])
            if SKY in lights:
                # A distinct initial value keeps Mitsuba from merging the sky
                # with the Sun's uniform spectrum.
                d[SKY] = {"type": "constant", "radiance": {"type": "uniform", "value": 2.0}}
                lay.strength[SKY] = (f"{SKY}.radiance.value", 1.0)
                self._ambient_group(d, SKY, lights[SKY])
        for proj in scene.projectors:
            name = projector_pass_name(proj)
            d[name] = self._beams_dict(proj)
            self._laser_group(d, name, proj)
        for r in self.retuned:
            if r.source not in lay.groups or r.group in lay.groups or r.group in lay.retuned:
                raise ValueError(f"retuned laser {r.group!r}: needs a projector group {r.source!r} and a new name")
            self._laser_group(d, r.group, r.projector, camera_response(scene, r.filter_shift_nm), listed=False)
            lay.emitter[r.group] = r.source
        if scene.leds is not None:
            d[LEDS] = self._leds_dict()
            self._ambient_group(d, LEDS, lights[LEDS])
        for body in world.bodies:
            d[body.name] = self._mesh(body)
        return d, lay

    # ------------------------------------------------------------------ groups
    def _ambient_group(self, d: dict, group: str, light: np.ndarray) -> None:
        r, lay = self.scene.render, self.layout
        srf = broadband_srf(self.scene, light)
        lay.film_band[group] = srf
        lay.light_spectrum[group] = light
        lay.frame_sensor[group] = f"sensor_{group}_frame"
        d[lay.frame_sensor[group]] = self._frame_sensor(*srf, spp=r.sun_spp, sampler="independent")
        lay.window_sensor[group] = None
        lay.band_sensor[group] = None
        if self.dot_windows and lay.bands.origins:
            sid = f"sensor_{group}_bands"
            lay.band_sensor[group] = sid
            d[sid] = self._band_batch(*srf)
        lay.groups.append(group)

    def _laser_group(self, d: dict, group: str, proj: Projector, response=None, listed: bool = True) -> None:
        r, lay = self.scene.render, self.layout
        srf = laser_srf(self.scene, proj, response)
        lay.film_band[group] = srf
        # Projectors with the same laser line and beam count share their
        # sensors (a retuned line's filter is its own).
        key = f"line_{proj.wavelength_nm:g}nm_{proj.line_width_nm:g}nm".replace(".", "p").replace("-", "m")
        if response is not None:
            key += f"_{zlib.crc32(srf[1].tobytes()):08x}"
        lay.frame_sensor[group] = lay.window_sensor[group] = lay.band_sensor[group] = None
        if not self.dot_windows:
            lay.frame_sensor[group] = f"sensor_{key}_frame"
            d.setdefault(lay.frame_sensor[group], self._frame_sensor(*srf, spp=r.laser_spp, sampler="ldsampler"))
        else:
            sid = f"sensor_{key}_windows{proj.beam_count}"
            lay.window_sensor[group] = sid
            if sid not in d:
                d[sid] = self._window_batch(*srf, slots=proj.beam_count, spp=r.laser_spp,
                                            tag=len(lay.window_slots))
            lay.window_slots[sid] = proj.beam_count
        (lay.groups if listed else lay.retuned).append(group)

    # ------------------------------------------------------------------ sensors
    def _film(self, wavelengths, srf, width: int, height: int) -> dict:
        return {"type": "specfilm", "width": width, "height": height, "component_format": "float32",
                "rfilter": {"type": "box"}, "band": _irregular(wavelengths, srf)}

    def _cropped(self, film: dict) -> dict:
        """A full-frame film rendering only the crop's render pixels
        (Mitsuba's film crop window; the camera stays the whole sensor's)."""
        if self.crop is None:
            return film
        ry0, rows = self.grid.render_rows(self.crop.y0_px, self.crop.height_px)
        return dict(film, crop_offset_x=self.crop.x0_px, crop_offset_y=ry0, crop_width=self.crop.width_px,
                    crop_height=rows)

    def _child(self, film: dict, width: int, offset_x: float, offset_y: float) -> dict:
        fov = math.degrees(2 * math.atan(width * self.camera.pixel_pitch_x_m / (2 * self.camera.focal_length_m)))
        return {"type": "perspective", "fov": fov, "fov_axis": "x", "near_clip": 1e-4, "far_clip": 1e4,
                "to_world": sensor_to_world(self.pose), "film": film,
                "principal_point_offset_x": offset_x, "principal_point_offset_y": offset_y}

    def _window_batch(self, wavelengths, srf, slots: int, spp: int, tag: int) -> dict:
        """``slots`` pinhole cameras, each one ``window_px`` window of the full
        camera, moved onto its dot by principal-point offsets at render time
        (no recompilation when windows move)."""
        k = self.supersample
        w, h = self.window, self.grid.rows_for(self.window)
        film = self._film(wavelengths, srf, w * k, h * k)
        batch = {"type": "batch", "film": dict(film, width=slots * w * k),
                 "sampler": {"type": "ldsampler", "sample_count": max(spp // (k * k), 4)}}
        for j in range(slots):
            # Distinct offsets keep Mitsuba from merging identical children
            # (within a batch and across batches).
            batch[f"w{j}"] = self._child(film, w, 10.0 + j, 10.0 + tag)
        return batch

    def _band_batch(self, wavelengths, srf) -> dict:
        """The ambient bands, fixed in the image: one child per band."""
        bands = self.layout.bands
        w, h = bands.width, self.grid.rows_for(bands.height)
        film = self._film(wavelengths, srf, w, h)
        batch = {"type": "batch", "film": dict(film, width=len(bands.origins) * w),
                 "sampler": {"type": "ldsampler", "sample_count": self.scene.render.window_spp}}
        for k, (x0, y0) in enumerate(bands.origins):
            ry0 = self.grid.first_render_row(y0)
            ox = (x0 + w / 2 - self.grid.width / 2) / w
            oy = (ry0 + h / 2 - self.grid.render_height / 2) / h
            batch[f"b{k}"] = self._child(film, w, ox, oy)
        return batch

    def _frame_sensor(self, wavelengths, srf, spp: int, sampler: str) -> dict:
        cfg, cam = self.scene, self.camera
        thin = cfg.render.thin_lens
        sensor = {"type": "thinlens" if thin else "perspective", "fov": cam.fov_x_deg, "fov_axis": "x",
                  "near_clip": 1e-4, "far_clip": 1e4, "to_world": sensor_to_world(self.pose),
                  "sampler": {"type": sampler, "sample_count": spp},
                  "film": self._cropped(self._film(wavelengths, srf, self.grid.width, self.grid.render_height))}
        if thin:
            sensor["aperture_radius"] = cam.aperture_radius_m
            sensor["focus_distance"] = cfg.render.focus_distance_m or cfg.rig.slant_range_m
        return sensor

    # ------------------------------------------------------------------ lights and shapes
    def _beams_dict(self, proj: Projector) -> dict:
        st = beam_state(proj, self.pose)
        return {"type": "slsim_beams", "count": proj.beam_count, "origins": _csv(st.origins_m),
                "directions": _csv(st.directions), "axis_u": _csv(st.axis_u), "powers_w": _csv(st.powers_w),
                "waist_x_m": proj.waist_radius_x_mm * 1e-3, "waist_y_m": proj.waist_radius_y_mm * 1e-3,
                "divergence_rad": proj.divergence_mrad * 1e-3}

    def _leds_dict(self) -> dict:
        """The LED bank as one generalised-Lambertian point source on the
        camera axis (its spectrum is in the SRF: :func:`ambient_light_spectra`)."""
        leds = self.scene.leds
        position, axis = led_frame(self.scene, self.pose)
        return {"type": "slsim_led", "intensity_w_per_sr": leds.count * leds.radiant_intensity_w_per_sr,
                "exponent": led_exponent(leds.beam_angle_deg), "position": _csv(position), "axis": _csv(axis)}

    def _mesh(self, body):
        import mitsuba as mi

        m = body.mesh
        mesh = mi.Mesh(body.name, len(m.vertices), len(m.faces), has_vertex_normals=False,
                       has_vertex_texcoords=False)
        params = mi.traverse(mesh)
        if body.albedo_scale is not None:
            mesh.add_attribute("vertex_albedo_scale", 1, [0.0] * len(m.vertices))
            params = mi.traverse(mesh)
        for key, value in mesh_buffers(body, params).items():
            params[key] = value
        params.update()
        albedo = body.albedo
        refl = ({"type": "uniform", "value": float(albedo)} if isinstance(albedo, (int, float)) else
                _irregular(*mitsuba_curve_samples(resolve_curve(albedo))))
        bsdf = {"type": "slsim_photometric", "model": body.material, "reflectance": refl}
        if body.material == "hapke":
            bsdf.update({f"hapke_{k}": v for k, v in asdict(self.scene.terrain.surface.hapke_parameters).items()})
        if body.albedo_scale is not None:
            bsdf["vertex_scale"] = True
        mesh.set_bsdf(mi.load_dict(bsdf))
        return mesh


def mesh_buffers(body, params, prefix: str = "") -> dict:
    """A body's geometry as Mitsuba buffers of the types ``params`` holds
    (JIT arrays, or dynamic arrays in scalar variants), keyed as in a mesh's
    own parameters: positions, faces and the optional albedo factor."""
    key = (lambda k: f"{prefix}.{k}") if prefix else (lambda k: k)
    m = body.mesh
    out = {"vertex_positions": type(params[key("vertex_positions")])(np.asarray(m.vertices, np.float32).ravel()),
           "faces": type(params[key("faces")])(np.asarray(m.faces, np.uint32).ravel())}
    if body.albedo_scale is not None:
        out["vertex_albedo_scale"] = type(params[key("vertex_albedo_scale")])(
            np.asarray(body.albedo_scale, np.float32))
    return out
