"""Typed scene model: what a scene YAML file may contain.

Units are SI and carried in every field name (wavelength in nm). Unknown
keys are errors. Angle conventions are written on the field that defines
them.

Frames
------
*Rover frame*: x to the right, y forward (direction of travel), z up; the
flat ground is z = 0.

*Camera frame*: x right in the image, y down in the image, z along the
optical axis. The projector frame has the same orientation, displaced by
``rig.baseline_m`` along camera +x ([SEED000] Sec III: "same roll, pitch,
yaw ... separated only by a horizontal baseline b").
"""

from __future__ import annotations

import math
from typing import Annotated, Literal, Union

from pydantic import (AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field, StrictBool,
                      model_validator)

from slsim.spectral.solar import Spectrl2Atmosphere

#: SPECTRL2's default inputs: ASTM G173's reference atmosphere.
_G173_AIR = Spectrl2Atmosphere()


def _not_a_boolean(value):
    """Numbers must be numbers: pydantic would read ``True`` as 1 and YAML
    1.1 reads unquoted ``yes``/``no``/``on``/``off``/``true``/``false`` as
    booleans, so ``power_w: yes`` would silently become 1 W."""
    if isinstance(value, bool):
        raise ValueError("a number is expected, not a boolean: YAML reads unquoted yes/no/on/off/"
                         "true/false as booleans")
    return value


#: A finite float that refuses booleans (non-finite numbers are refused by
#: ``allow_inf_nan=False`` on every model).
Float = Annotated[float, BeforeValidator(_not_a_boolean)]
#: An integer that refuses booleans.
Int = Annotated[int, BeforeValidator(_not_a_boolean)]
#: A switch: only ``true``/``false`` (YAML 1.1 also ``yes``/``no``/``on``/
#: ``off``), never a number or a string.
Bool = StrictBool

Positive = Annotated[Float, Field(gt=0)]
NonNegative = Annotated[Float, Field(ge=0)]
Fraction = Annotated[Float, Field(gt=0, le=1)]
UnitInterval = Annotated[Float, Field(ge=0, le=1)]
#: A spectrum bounded by [0, 1] (reflectance, transmittance, quantum
#: efficiency): a number (spectrally flat) or a curve name from ``spectra/``
#: (see ``slsim spectra``) such as ``qe_icx267``. Named curves are checked
#: against [0, 1] by the loader.
SpectrumRef = Union[UnitInterval, str]


class Strict(BaseModel):
    """Base of every scene model: unknown keys, NaN and infinities are errors."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


# --------------------------------------------------------------------------- sun and body
class Atmosphere(Strict):
    """SPECTRL2 clear-sky inputs (used only with ``spectrum: spectrl2``);
    the defaults are ASTM G173's reference atmosphere
    (:class:`slsim.spectral.solar.Spectrl2Atmosphere`)."""

    surface_pressure_pa: Positive = _G173_AIR.surface_pressure_pa
    precipitable_water_cm: NonNegative = _G173_AIR.precipitable_water_cm
    ozone_atm_cm: NonNegative = _G173_AIR.ozone_atm_cm
    aerosol_turbidity_500nm: NonNegative = _G173_AIR.aerosol_turbidity_500nm
    ground_albedo: UnitInterval = _G173_AIR.ground_albedo
    day_of_year: Annotated[Int, Field(ge=1, le=366)] = _G173_AIR.day_of_year


def _above_horizon(elevation_deg: float) -> float:
    if elevation_deg <= 0:
        raise ValueError("the Sun must stand above the horizon (elevation_deg > 0); "
                         "for night, with no Sun at all, write `sun: null`")
    return elevation_deg


class Sun(Strict):
    """The Sun as seen from the scene.

    ``elevation_deg`` is the angle of the Sun above the local horizontal
    plane, 0 < elevation <= 90 (90 = zenith); a Sun on or below the horizon
    is refused -- night is ``sun: null``.

    ``azimuth_deg`` is measured in the horizontal plane from the rover's
    forward axis (+y), positive **clockwise seen from above** (the compass
    sense: towards +x, the rover's right): 0 = Sun straight ahead, 90 = Sun
    on the right, 180 = Sun behind the rover (low phase angle, opposition
    brightening). NOTE: ``rig.yaw_deg`` turns the other way
    (counter-clockwise seen from above).
    """

    spectrum: Literal["blackbody", "astm_g173_extraterrestrial", "astm_g173_direct",
                      "astm_g173_global", "spectrl2"] = Field(
        "blackbody", description="Solar spectrum. astm_g173_direct, astm_g173_global and spectrl2 are "
                                 "spectra under the Earth's atmosphere: refused on the Moon and Mars.")
    temperature_k: Positive = 5772.0
    #: Heliocentric distance; when omitted it follows from ``environment.body``
    #: and ``orbit_position``.
    distance_au: Positive | None = None
    orbit_position: Literal["mean", "perihelion", "aphelion"] = "mean"
    elevation_deg: Annotated[Float, Field(le=90, description=(
        "Sun above the local horizontal [deg], 0 < elevation <= 90; night is `sun: null`.")),
        AfterValidator(_above_horizon)]
    azimuth_deg: Float = Field(0.0, description=(
        "From rover forward (+y), CLOCKWISE seen from above (compass sense: 90 = Sun on the rover's "
        "right, +x). Opposite sense to rig.yaw_deg."))
    atmosphere: Atmosphere = Atmosphere()


class Environment(Strict):
    body: Literal["earth", "moon", "mars"]
    #: ``null`` means night: no Sun at all.
    sun: Sun | None = None


# --------------------------------------------------------------------------- camera
class Sensor(Strict):
    """Detector: geometry, spectral QE and the noise figures of [SEED001] Sec II.

    Names follow EMVA 1288 [EMVA1288] where it has one (QE, saturation capacity,
    dark current, temporal dark noise).
    """

    name: str = "sensor"
    width_px: Annotated[Int, Field(gt=0)]
    height_px: Annotated[Int, Field(gt=0)]
    pixel_pitch_x_um: Positive
    pixel_pitch_y_um: Positive
    quantum_efficiency: SpectrumRef
    full_well_e: Positive
    read_noise_e: NonNegative
    dark_current_e_per_s: NonNegative = 0.0
    dark_reference_temperature_c: Float = 20.0
    #: Temperature rise that doubles the dark current.
    dark_doubling_temperature_c: Positive = 6.3
    temperature_c: Float = 20.0
    adc_bits: Annotated[Int, Field(ge=1, le=16)] = 8


class Stages(Strict):
    """Switches of the detector chain's stages, in chain order (hot pixels
    are part of the dark current; blooming of the full well)."""

    prnu: Bool = True
    dark_current: Bool = True
    hot_pixels: Bool = True
    photon_shot_noise: Bool = True
    full_well: Bool = True
    blooming: Bool = True
    read_noise: Bool = True
    adc: Bool = True


class AutoExposure(Strict):
    """Exposure that brings a bright percentile of the laser frame to a
    target level ([SEED000] Sec V: dots at 90 % of full scale, 230 of 255)."""

    target_dn: Positive = 230.0
    #: Percentile of the frame's pixels that is set to ``target_dn``.
    percentile: Annotated[Float, Field(gt=0, le=100)] = 100.0
    min_exposure_s: Positive = 1e-6
    max_exposure_s: Positive = 10.0


class Detector(Strict):
    """Detector chain after the photo-electron rates (EMVA 1288 names, [EMVA1288]).

    System gain K [DN/e-] defaults to the gain that maps the full well onto
    the ADC's full scale, K = (2^N - 1) / full well ([SEED001]'s
    quantisation of 1e5 e- into 8 bits); ``iso_gain`` multiplies it (an
    ISO-like analogue gain, [SEED000]'s "ISO400 equivalent").
    """

    system_gain_dn_per_e: Positive | None = None
    iso_gain: Positive = 1.0
    black_offset_dn: NonNegative = 0.0
    #: Dark-signal non-uniformity: std of the per-pixel dark current, as a
    #: fraction of the mean (a fixed pattern of the sensor).
    dsnu: NonNegative = 0.0
    #: Photo-response non-uniformity: std of the per-pixel gain (fraction).
    prnu: Annotated[Float, Field(ge=0, lt=1)] = 0.0
    hot_pixel_fraction: Annotated[Float, Field(ge=0, le=1)] = 0.0
    hot_pixel_dark_current_e_per_s: NonNegative = 1000.0
    #: Seed of the sensor's fixed patterns (PRNU, DSNU, hot pixels).
    fixed_pattern_seed: Annotated[Int, Field(ge=0)] = 0
    stages: Stages = Stages()
    #: Fixed shutter [s]; ``null`` uses ``auto_exposure`` for frames, and the
    #: exposure that fills the well for ``slsim budget``.
    exposure_s: Positive | None = None
    auto_exposure: AutoExposure = AutoExposure()


class Lens(Strict):
    focal_length_mm: Positive
    f_number: Positive
    transmission: SpectrumRef = 1.0


class Psf(Strict):
    """The optics' point-spread function, applied to every pass between the
    rendered irradiance and the detector (:mod:`slsim.physics.psf`).

    ``diffraction``: the Airy pattern of the circular pupil at
    ``lens.f_number`` (read as the image-side working f-number), averaged
    over the pass's spectral band. ``aberration_sigma_um``: a Gaussian blur
    for lens aberrations or defocus (Mitsuba's pinhole renders have none;
    ``render.thin_lens`` already renders geometric defocus, so this adds to
    it). ``charge_diffusion_sigma_um``: the Gaussian spread of charge in the
    silicon. Laser windows are rendered ``supersample`` x ``supersample``
    finer, convolved, then binned (exact pixel integration for dots of
    1-2 px); ambient passes, smooth at the pixel scale, are convolved at the
    pixel pitch with the pixel-integrated kernel. The kernel is cut where
    all but ``energy_tolerance`` of the PSF's energy lies inside, and
    renormalised, so every pass keeps its energy.
    """

    diffraction: Bool = True
    aberration_sigma_um: NonNegative = 0.0
    charge_diffusion_sigma_um: NonNegative = 0.0
    supersample: Literal[1, 2, 4, 8] = 4
    energy_tolerance: Annotated[Float, Field(gt=0, le=0.1)] = 0.01

    @property
    def gaussian_sigma_m(self) -> float:
        """The two Gaussian blurs combined (their variances add) [m]."""
        return math.hypot(self.aberration_sigma_um, self.charge_diffusion_sigma_um) * 1e-6

    @property
    def active(self) -> bool:
        return self.diffraction or self.gaussian_sigma_m > 0


class Speckle(Strict):
    """Laser speckle on the laser passes (:mod:`slsim.physics.speckle`):
    each laser window is imaged as a coherent field through the lens's
    pupil at ``lens.f_number``, with random phases fixed to the surface
    (one per ``cell_um`` cube, seeded by ``seed``; default: half the fine
    render pixel's footprint at the rig's slant range) plus each point's
    optical path from the laser to the camera, so the pattern changes as
    the rig moves (it decorrelates over a fraction of a millimetre of
    travel at the bumper's 1.2 m). It replaces
    the Airy part of the laser passes' PSF (its mean is that PSF); the
    Gaussian blurs still apply. ``contrast``: the point contrast, 1 for
    fully developed polarised speckle, 1/sqrt(2) = 0.707 for fully
    depolarised light, lower for partially developed speckle."""

    contrast: Annotated[Float, Field(gt=0, le=1)] = 1.0
    seed: Annotated[Int, Field(ge=0)] = 0
    cell_um: Positive | None = None


class Camera(Strict):
    sensor: Sensor
    lens: Lens
    #: ``null``: no PSF (the pinhole image, as Mitsuba renders it).
    psf: Psf | None = Psf()
    #: ``null``: laser dots as incoherent light (no speckle).
    speckle: Speckle | None = None
    #: Band-pass filter in front of the lens (1.0 = none).
    filter: SpectrumRef = 1.0
    detector: Detector = Detector()


# --------------------------------------------------------------------------- projectors
class BeamRow(Strict):
    """N beams in one fan from a diffraction grating ([SEED000] Fig. 5).

    The beams follow the grating equation, not equal angles: order m leaves
    at sin(theta_m) = m sin(gamma), gamma = ``inter_beam_angle_deg`` (the
    period puts order 1 at gamma at the design wavelength), so the outer
    beams of a wide fan are spread slightly more than m gamma. The fan lies
    in the plane spanned by the baseline (camera x) and the optical axis, so
    every dot stays on one image row (the epipolar line).
    """

    layout: Literal["row"]
    count: Annotated[Int, Field(gt=0)]
    inter_beam_angle_deg: Positive


class BeamGrid(Strict):
    """A rows x columns grid of beams ([SEED001] dense 15 / sparse 35).

    ``pitch_x_deg`` is the angle between neighbouring columns (about camera
    y), ``pitch_y_deg`` between neighbouring rows (about camera x).
    """

    layout: Literal["grid"]
    rows: Annotated[Int, Field(gt=0)]
    columns: Annotated[Int, Field(gt=0)]
    pitch_x_deg: Positive
    pitch_y_deg: Positive


class Projector(Strict):
    """A laser dot projector: a diode, a diffraction grating and optics.

    ``power_w`` is the diode's emitted power; each beam carries
    power_w x grating_efficiency x optics_efficiency / beam count ([SEED001]
    Sec II). Beams are Gaussian with 1/e^2 waist radii ``waist_radius_x_mm``
    and ``waist_radius_y_mm`` and half-angle 1/e^2 divergence
    ``divergence_mrad``: w(z) = sqrt(w0^2 + (theta z)^2).

    ``toe_in_x_deg`` / ``toe_in_y_deg`` rotate the whole pattern about
    camera y / camera x, towards the camera axis for positive values (PIXL
    tilts its lasers so the spots meet the camera axis at the standoff).
    """

    name: str
    wavelength_nm: Positive
    #: Full width at half maximum of the (Gaussian) laser line.
    line_width_nm: Positive = 1.0
    power_w: Positive
    grating_efficiency: Fraction = 1.0
    optics_efficiency: Fraction = 1.0
    beams: Annotated[Union[BeamRow, BeamGrid], Field(discriminator="layout")]
    waist_radius_x_mm: Positive
    waist_radius_y_mm: Positive
    divergence_mrad: NonNegative = 0.0
    #: Largest shortfall of a beam's power relative to the brightest, as a
    #: fraction ([SEED001]: "varies up to 30 %").
    beam_nonuniformity: Annotated[Float, Field(ge=0, lt=1)] = 0.0
    #: Seed of this projector's beam-power pattern (an instrument property:
    #: drawn from this seed keyed by the projector's name, never from the
    #: world's seed).
    beam_pattern_seed: Annotated[Int, Field(ge=0)] = 0
    toe_in_x_deg: Float = 0.0
    toe_in_y_deg: Float = 0.0
    #: Laser wavelength drift with diode temperature, and how well that
    #: temperature is known ([SEED001] Table 2: 0.3 nm/C, known to 10 C).
    wavelength_drift_nm_per_c: Float = 0.3
    temperature_uncertainty_c: NonNegative = 10.0
    enabled: Bool = True

    @property
    def beam_count(self) -> int:
        b = self.beams
        return b.count if isinstance(b, BeamRow) else b.rows * b.columns


class LedBank(Strict):
    """Context-imaging LEDs ([SEED001] Sec II): ``count`` LEDs of radiant
    intensity ``radiant_intensity_w_per_sr`` each, ``distance_m`` from the
    target, spectral shape ``spectrum`` (relative, normalised here)."""

    count: Annotated[Int, Field(gt=0)]
    radiant_intensity_w_per_sr: Positive
    distance_m: Positive
    #: Full beam angle of each LED.
    beam_angle_deg: Annotated[Float, Field(gt=0, le=180)] = 120.0
    spectrum: str = "cie:LED-B3"
    enabled: Bool = False


# --------------------------------------------------------------------------- rig and surfaces
class Rig(Strict):
    """Camera + projector mounting ([SEED000] Fig. 7).

    ``pitch_deg`` is theta of [SEED000] Eq. 6-9: the angle between the
    optical axis (and the parallel central beam) and the downward vertical.
    Hence an obstacle of height dh shifts the dot by dr = dh / cos(theta)
    along the beam (Eq. 8), and the central dot meets flat ground
    r sin(theta) ahead of the sensor (Eq. 9's text). 0 = looking straight
    down. ``slant_range_m`` is r, the distance from the sensor to flat
    ground along the central beam ([SEED000]'s "target distance").

    ``yaw_deg`` turns the whole rig about rover +z, positive
    **counter-clockwise seen from above** (the mathematical sense: +10 looks
    10 deg to the rover's LEFT, towards -x). NOTE: this is the opposite
    sense to ``environment.sun.azimuth_deg`` and ``terrain.slope_azimuth_deg``
    (clockwise, compass): a Sun at azimuth +30 and a rig yawed by -30 look
    the same way.

    ``roll_deg`` turns camera and projector together about the optical
    axis (right-handed about camera +z, which points out of the lens):
    positive roll turns camera +x towards camera +y (image down), i.e. the
    camera turns CLOCKWISE as seen from behind it looking out along its
    axis; on a rig pitched forward its +x side -- where the projector sits,
    ``baseline_m`` away -- dips towards the ground. In the image the scene
    turns COUNTER-CLOCKWISE (a point right of the image centre moves up).
    """

    baseline_m: Positive
    pitch_deg: Annotated[Float, Field(ge=0, lt=90, description=(
        "Optical axis from the downward vertical [deg] (seed 000 theta): 0 = straight down."))]
    roll_deg: Float = Field(0.0, description=(
        "About the optical axis [deg]: positive turns the camera CLOCKWISE seen from behind it (camera +x, "
        "the projector side, towards image down); the image content turns COUNTER-CLOCKWISE."))
    yaw_deg: Float = Field(0.0, description=(
        "About rover +z [deg], COUNTER-CLOCKWISE seen from above (+ = look left, towards -x). Opposite "
        "sense to environment.sun.azimuth_deg (clockwise)."))
    slant_range_m: Positive
    #: Thermal expansion of the structure between camera and projector
    #: ([SEED001] Fig. 3: aluminium), and the temperatures it is calibrated
    #: at and operated at.
    structure_cte_per_k: NonNegative = 23.1e-6
    calibration_temperature_c: Float = 20.0
    operating_temperature_c: Float = 20.0

    @property
    def mount_height_m(self) -> float:
        import math

        return self.slant_range_m * math.cos(math.radians(self.pitch_deg))


class HapkeFit(Strict):
    """Hapke's parameters other than w (:mod:`slsim.physics.hapke`): the
    double Henyey-Greenstein ``b``, ``c`` (c > 0 backscatters), shadow
    hiding amplitude B_S0 and width h_S, coherent backscatter B_C0 and h_C,
    macroscopic roughness theta_bar [deg] and porosity phi."""

    b: Annotated[Float, Field(gt=-1, lt=1)] = 0.0
    c: Annotated[Float, Field(ge=-1, le=1)] = 0.0
    shoe_amplitude: NonNegative = 0.0
    shoe_width: Positive = 0.06
    cboe_amplitude: NonNegative = 0.0
    cboe_width: Positive = 1.0
    roughness_deg: Annotated[Float, Field(ge=0, lt=90)] = 0.0
    porosity: Annotated[Float, Field(ge=0, lt=0.752)] = 0.0
    h_function: Literal["hapke2002", "hapke1981"] = "hapke2002"


def _known_hapke_soil(value):
    if isinstance(value, str):
        from slsim.physics.hapke import HAPKE_SOILS

        if value not in HAPKE_SOILS:
            raise ValueError(f"unknown Hapke soil {value!r}; known: {', '.join(sorted(HAPKE_SOILS))}")
    return value


class Surface(Strict):
    """Reflectance of terrain or target.

    ``lunar_lambert`` is [SEED000] Eq. 4 with McEwen's L(alpha); ``albedo``
    is R0(lambda) there, and the plain albedo for ``lambertian``. ``hapke``
    is Hapke's model with the opposition effects (:mod:`slsim.physics.hapke`):
    ``albedo`` is then the single-scattering albedo w(lambda), and
    ``hapke`` names a published lunar fit or gives the parameters. Rocks on
    a Hapke terrain keep Lunar-Lambert with their own albedos.
    """

    material: Literal["lambertian", "lunar_lambert", "hapke"] = "lambertian"
    albedo: SpectrumRef
    hapke: Annotated[Union[HapkeFit, str], AfterValidator(_known_hapke_soil)] = "apollo14_fra_mauro_sato2014"

    @property
    def hapke_parameters(self):
        """The :class:`~slsim.physics.hapke.HapkeParameters` of ``hapke``."""
        from slsim.physics.hapke import HapkeParameters, hapke_soil

        return hapke_soil(self.hapke) if isinstance(self.hapke, str) else HapkeParameters(**self.hapke.model_dump())


class Terrain(Strict):
    """The ground (or target) plane and its surface.

    The plane passes through the point where the rig's central ray meets
    it at ``rig.slant_range_m``. ``slope_deg`` is the angle of its normal
    from the vertical; ``slope_azimuth_deg`` is the direction the normal
    leans towards, measured like the Sun's azimuth (from rover +y,
    clockwise seen from above, 90 = towards the rover's right).
    """

    surface: Surface
    slope_deg: Annotated[Float, Field(ge=0, lt=90)] = 0.0
    slope_azimuth_deg: Float = Field(0.0, description=(
        "Direction the normal leans towards, from rover forward (+y), CLOCKWISE seen from above like the "
        "Sun's azimuth (opposite sense to rig.yaw_deg)."))

    @property
    def normal(self):
        import math

        import numpy as np

        t, a = math.radians(self.slope_deg), math.radians(self.slope_azimuth_deg)
        return np.array([math.sin(t) * math.sin(a), math.sin(t) * math.cos(a), math.cos(t)])


# --------------------------------------------------------------------------- world
def _check_range(model, lo: str, hi: str):
    if getattr(model, lo) >= getattr(model, hi):
        raise ValueError(f"{lo} must be smaller than {hi} (got {getattr(model, lo)} and {getattr(model, hi)})")
    return model


def _law_or_own(kind: str, sfd: str | None, d_min_m: float, density_per_m2: float,
                exponent: float) -> tuple[float, float]:
    """(N(>= d_min) per m^2, exponent) of the published law ``sfd``
    (:mod:`slsim.physics.sfd`), or the scene's own power law without one."""
    if sfd is None:
        return density_per_m2, exponent
    from slsim.physics.sfd import law

    published = law(kind, sfd)
    return published.density_per_m2(d_min_m), published.exponent


def _known_sfd(kind: str):
    def check(value):
        if value is not None:
            from slsim.physics.sfd import law

            law(kind, value)
        return value
    return check


class Craters(Strict):
    """Craters with a power-law size-frequency distribution between
    ``min_diameter_m`` and ``max_diameter_m``: N(>D) per m^2 =
    density_per_m2 (D / min_diameter_m)^-sfd_exponent, or the published
    law ``sfd`` names (:mod:`slsim.physics.sfd`: ``trask_1966``,
    ``viper_env_spec_2021``), never both.

    ``profile`` (:mod:`slsim.world.craters`): ``bowl`` (a paraboloid with
    a rim of ``rim_height_to_diameter``) or ``fassett_thomson_2014`` (the
    fresh lunar profile, its rim-to-floor depth scaled to
    ``depth_to_diameter``), each crater then degraded by topographic
    diffusion to kappa t / R^2 drawn uniformly in [0, ``degradation_max``].
    """

    density_per_m2: NonNegative = 0.0
    sfd: Annotated[str | None, AfterValidator(_known_sfd("crater"))] = None
    min_diameter_m: Positive = 0.1
    max_diameter_m: Positive = 1.0
    sfd_exponent: Positive = 2.0
    depth_to_diameter: Annotated[Float, Field(gt=0, le=0.5)] = 0.15
    rim_height_to_diameter: NonNegative = 0.03
    profile: Literal["bowl", "fassett_thomson_2014"] = "bowl"
    degradation_max: Annotated[Float, Field(ge=0, le=0.5)] = 0.0

    @model_validator(mode="after")
    def _ordered(self) -> "Craters":
        if self.sfd is not None and self.density_per_m2 > 0:
            raise ValueError(f"give either sfd ({self.sfd!r}) or density_per_m2, not both")
        if self.degradation_max > 0 and self.profile == "bowl":
            raise ValueError("degradation_max needs profile: fassett_thomson_2014 (the bowl does not degrade)")
        return _check_range(self, "min_diameter_m", "max_diameter_m")

    @property
    def density(self) -> float:
        """N(>= min_diameter_m) per m^2, from ``sfd`` or ``density_per_m2``."""
        return _law_or_own("crater", self.sfd, self.min_diameter_m, self.density_per_m2, self.sfd_exponent)[0]

    @property
    def exponent(self) -> float:
        return _law_or_own("crater", self.sfd, self.min_diameter_m, self.density_per_m2, self.sfd_exponent)[1]


class Gravel(Strict):
    """Pea-gravel granularity ([SEED000] Sec VI): pebbles as small bumps
    (occluders) each with its own albedo factor (variegation)."""

    pebbles_per_m2: NonNegative = 0.0
    diameter_m: Positive = 0.009
    height_m: NonNegative = 0.003
    #: Standard deviation of the log albedo factor of one pebble.
    albedo_log_sigma: NonNegative = 0.25


class TerrainMesh(Strict):
    """Heightfield terrain: fractal (fBm) roughness plus craters and gravel.

    The terrain is defined over the whole plane (:mod:`slsim.world.field`)
    and meshed, every ``grid_spacing_m``, where the rover can see it: the
    ``size_x_m`` x ``size_y_m`` rectangle centred at (0, ``centre_y_m``)
    in the rover's own frame, carried along with the rover on a traverse
    (whole tiles of about 0.5 m that touch it). Roughness has a power
    spectrum ~ k^-(2 hurst + 2) and the pointwise RMS ``rms_height_m``.
    """

    size_x_m: Positive = 3.0
    size_y_m: Positive = 3.0
    centre_y_m: Float = 1.0
    grid_spacing_m: Annotated[Float, Field(gt=0.0005)] = 0.01
    rms_height_m: NonNegative = 0.005
    hurst: Annotated[Float, Field(gt=0, lt=1)] = 0.8
    craters: Craters = Craters()
    gravel: Gravel = Gravel()


RockClass = Literal["large_angular", "ejecta_block", "small_angular", "aggregate", "rounded"]


class PlacedRock(Strict):
    """One rock ([SEED000] Fig. 10 classes) at a rover-frame ground position."""

    rock_class: RockClass
    position_m: tuple[Float, Float]
    size_m: Positive
    #: A number (flat) or a curve name, e.g. ``rock_bright_33pct``.
    albedo: SpectrumRef = 0.2
    yaw_deg: Float = 0.0
    #: Fraction of the rock's height buried below the local ground.
    burial: Annotated[Float, Field(ge=0, lt=1)] = 0.2


class RockField(Strict):
    """Rocks placed at random with a power-law size-frequency law between
    ``min_size_m`` and ``max_size_m``: N(>D) per m^2 = density_per_m2
    (D / min_size_m)^-sfd_exponent, or the published law ``sfd`` names
    (:mod:`slsim.physics.sfd`: ``viper_env_spec_2021``), never both. Each
    rock sinks by a fraction of its height drawn uniformly in
    ``burial_range``."""

    density_per_m2: NonNegative = 0.0
    sfd: Annotated[str | None, AfterValidator(_known_sfd("rock"))] = None
    min_size_m: Positive = 0.05
    max_size_m: Positive = 0.4
    sfd_exponent: Positive = 2.5
    classes: list[RockClass] = ["large_angular", "ejecta_block", "small_angular", "aggregate"]
    #: Albedo drawn uniformly in [min, max] ([SEED000] Sec V: <10 % to 33 %).
    albedo_range: tuple[Annotated[Float, Field(gt=0, le=1)], Annotated[Float, Field(gt=0, le=1)]] = (0.10, 0.33)
    burial_range: tuple[Annotated[Float, Field(ge=0, lt=1)], Annotated[Float, Field(ge=0, lt=1)]] = (0.2, 0.2)

    @model_validator(mode="after")
    def _ordered(self) -> "RockField":
        if self.albedo_range[0] > self.albedo_range[1]:
            raise ValueError(f"albedo_range must be [min, max] (got {list(self.albedo_range)})")
        if self.burial_range[0] > self.burial_range[1]:
            raise ValueError(f"burial_range must be [min, max] (got {list(self.burial_range)})")
        if self.sfd is not None and self.density_per_m2 > 0:
            raise ValueError(f"give either sfd ({self.sfd!r}) or density_per_m2, not both")
        return _check_range(self, "min_size_m", "max_size_m")

    @property
    def density(self) -> float:
        """N(>= min_size_m) per m^2, from ``sfd`` or ``density_per_m2``."""
        return _law_or_own("rock", self.sfd, self.min_size_m, self.density_per_m2, self.sfd_exponent)[0]

    @property
    def exponent(self) -> float:
        return _law_or_own("rock", self.sfd, self.min_size_m, self.density_per_m2, self.sfd_exponent)[1]


class Hole(Strict):
    """A negative obstacle: a steep-walled pit in the terrain."""

    position_m: tuple[Float, Float]
    diameter_m: Positive
    depth_m: Positive


ObstacleKind = Literal["large_angular", "ejecta_block", "small_angular", "aggregate", "hole", "crater"]


class Obstacles(Strict):
    """Hazards on the rover's path, for labelled traverse sets ([SEED000]
    Sec VI: 30-40 % of the frames see one).

    The plane is cut into square cells of a side chosen from ``share``
    (:mod:`slsim.world.obstacles`); each cell draws one candidate at a
    uniform position and keeps it when it lies within half the hazard
    swath (``hazard.swath_width_m``) of the line the dots sweep (the
    traverse's path moved right by the central dot's offset) and at least
    ``clearance_m`` from its start. ``height_range_m`` is how far a rock
    stands out of the ground or how deep a hole or crater goes below it.
    Obstacles need a terrain mesh: the flat-world route
    (``terrain_mesh: null``) stays the exact analytic plane and places none.
    """

    #: The share of the path (of frames, on a steady drive) whose beams land
    #: on an obstacle. A hand drive (``traverse.drive``) weaves past what it
    #: met, so fewer of its frames see one (25-31 % for 0.35 over 600-1,000
    #: frames of the night scene's labels).
    share: Annotated[Float, Field(gt=0, lt=1)] = 0.35
    kinds: Annotated[list[ObstacleKind], Field(min_length=1)] = [
        "large_angular", "ejecta_block", "small_angular", "aggregate", "hole", "crater"]
    height_range_m: tuple[Positive, Positive] = (0.12, 0.30)
    #: Rock albedo drawn uniformly in [min, max] ([SEED000] Sec V: <10 % to 33 %).
    albedo_range: tuple[Annotated[Float, Field(gt=0, le=1)], Annotated[Float, Field(gt=0, le=1)]] = (0.10, 0.33)
    clearance_m: NonNegative = 1.0

    @model_validator(mode="after")
    def _ordered(self) -> "Obstacles":
        for name in ("height_range_m", "albedo_range"):
            lo, hi = getattr(self, name)
            if lo > hi:
                raise ValueError(f"{name} must be [min, max] (got {[lo, hi]})")
        return self


class PixlTarget(Strict):
    """[SEED001] targets, centred on the camera axis at the slant range.

    ``plane``: flat uniform albedo. ``edge``: black/white halves
    (Fig. 14), the boundary at ``edge_angle_deg`` to the image x axis.
    ``step``: a ``step_height_m`` step (Fig. 15). ``abraded_basalt``: rough
    rock with a flat abraded disc of ``abrasion_diameter_m``, a
    ``dimple_depth_m`` dimple and a ``abrasion_depth_m`` drop at its edge
    (Fig. 20-21). ``pebble``: a plane with a sphere of ``pebble_radius_m``
    half sunk into it at ``pebble_offset_m`` (the obstacle the sparse grid
    must see when approaching a sample). ``offset_m`` translates the target
    in its own plane (for scans across an edge or a step).
    """

    kind: Literal["plane", "edge", "step", "abraded_basalt", "pebble"] = "plane"
    size_m: Positive = 0.06
    grid_spacing_m: Annotated[Float, Field(gt=0.00005)] = 0.0002
    offset_m: tuple[Float, Float] = (0.0, 0.0)
    dark_albedo: Annotated[Float, Field(gt=0, le=1)] = 0.03
    edge_angle_deg: Float = 10.0
    step_height_m: Positive = 0.93e-3
    abrasion_diameter_m: Positive = 0.025
    abrasion_depth_m: Positive = 2.0e-3
    dimple_diameter_m: Positive = 0.005
    dimple_depth_m: Positive = 2.4e-3
    dimple_offset_m: tuple[Float, Float] = (0.006, 0.0)
    rock_rms_height_m: NonNegative = 0.6e-3
    pebble_radius_m: Positive = 3.0e-3
    pebble_offset_m: tuple[Float, Float] = (-0.008, 0.004)


class World(Strict):
    """What is built and rendered. One of ``terrain_mesh`` (rover scenes)
    or ``target`` (PIXL) describes the ground; rocks and holes sit on it.

    With neither (``terrain_mesh: null``, the flat-world route) the ground
    is the exact plane of ``terrain`` (through the point the rig's axis
    meets at ``rig.slant_range_m``, tilted by ``slope_deg``), 100 m across:
    the analytic reference every radiometry test renders against. Rocks
    and holes are still placed on it (holes need a terrain mesh).
    """

    seed: Annotated[Int, Field(ge=0)] = 0
    terrain_mesh: TerrainMesh | None = None
    target: PixlTarget | None = None
    rocks: list[PlacedRock] = []
    rock_field: RockField = RockField()
    holes: list[Hole] = []
    obstacles: Obstacles | None = None


class Distortion(Strict):
    """Brown-Conrady radial-tangential distortion (OpenCV convention) on
    normalised image coordinates."""

    k1: Float = 0.0
    k2: Float = 0.0
    k3: Float = 0.0
    p1: Float = 0.0
    p2: Float = 0.0


def _power_of_4(n: int) -> int:
    if n & (n - 1) or (n.bit_length() - 1) % 2:
        raise ValueError("must be a power of 4 for the low-discrepancy sampler")
    return n


PowerOf4 = Annotated[Int, Field(gt=0), AfterValidator(_power_of_4)]


class Render(Strict):
    """How passes are rendered.

    ``quality: fast`` is direct light only (one Sun sample per pixel
    sample); ``full`` adds interreflections (path tracing to
    ``max_depth``). Ambient passes (Sun, sky, LEDs) are rendered over the
    frame at ``sun_spp`` (``full_spp`` for ``full``) and refined at
    ``window_spp`` in fixed bands half a window high around each beam's
    epipolar row (the rows every dot stays on, whatever the terrain), so dot
    pixels meet the noise bar while where the dots land never changes how
    an ambient pixel is sampled (no seam that gives the labels away); a grid
    whose bands would cover over a quarter of the frame (PIXL) gets a
    uniformly sampled frame instead. Laser passes are rendered at
    ``laser_spp`` in a ``window_px`` window around each of their own
    ray-cast dots (their light is nowhere else). Both refinements use a
    low-discrepancy sampler (powers of 4).
    """

    quality: Literal["fast", "full"] = "fast"
    sun_spp: Annotated[Int, Field(gt=0)] = 1
    full_spp: Annotated[Int, Field(gt=0)] = 1
    max_depth: Annotated[Int, Field(ge=2)] = 5
    laser_spp: PowerOf4 = 256
    window_spp: PowerOf4 = 64
    window_px: Annotated[Int, Field(ge=4)] = 16
    #: Render the laser passes over the whole frame instead of windows.
    laser_full_frame: Bool = False
    thin_lens: Bool = False
    focus_distance_m: Positive | None = None
    distortion: Distortion | None = None
    seed: Annotated[Int, Field(ge=0)] = 0


# --------------------------------------------------------------------------- operations
class Traverse(Strict):
    """Rover motion and timing ([SEED000] Sec V-VI).

    The rover drives from the origin of the rover frame of the scene (the
    *world* frame of a traverse: x right, y forward, z up at frame 0) at
    ``speed_m_per_s``, taking a frame every 1 / ``frame_rate_hz`` seconds.
    Its heading is measured like the rig's yaw: counter-clockwise from +y
    seen from above. With ``waypoints_m`` it follows that polyline from the
    origin (heading along each segment); otherwise it turns at the constant
    ``turn_rate_deg_per_s`` (positive: to the left), 0 for a straight line.
    Its pitch and roll follow the ground under four wheels, ``wheelbase_m``
    apart front to back and ``track_m`` apart side to side, centred on the
    point under the camera.
    """

    speed_m_per_s: NonNegative = 0.0
    frame_rate_hz: Positive = 1.0
    processing_latency_s: NonNegative = 0.0
    braking_distance_m: NonNegative = 0.0
    heading_deg: Float = 0.0
    turn_rate_deg_per_s: Float = 0.0
    #: Points (x, y) [m] in the world frame the rover drives through, after
    #: the origin; empty: the constant-turn path.
    waypoints_m: list[tuple[Float, Float]] = []
    wheelbase_m: Positive = 0.6
    track_m: Positive = 0.5
    #: ``steady``: ``speed_m_per_s`` all the way. ``hand``: seed 000's
    #: hand-driven test (Sec VI, :mod:`slsim.pipeline.drive`): speeds
    #: drawn per frame interval between 0 and ``max_speed_m_per_s``,
    #: mostly ``speed_m_per_s``; the rover meets each path obstacle
    #: head-on, stops with its dots on it, reverses away and weaves past.
    #: A hand drive needs a straight path (no turn rate, no waypoints).
    drive: Literal["steady", "hand"] = "steady"
    max_speed_m_per_s: Positive = 0.2

    @model_validator(mode="after")
    def _hand_drive_is_straight(self) -> "Traverse":
        if self.drive == "hand":
            if self.turn_rate_deg_per_s or self.waypoints_m:
                raise ValueError("drive: hand drives a straight path; set turn_rate_deg_per_s: 0 and no waypoints_m")
            if not 0 < self.speed_m_per_s <= self.max_speed_m_per_s:
                raise ValueError(f"drive: hand needs 0 < speed_m_per_s <= max_speed_m_per_s (got "
                                 f"{self.speed_m_per_s:g} and {self.max_speed_m_per_s:g})")
        return self

    @model_validator(mode="after")
    def _distinct_waypoints(self) -> "Traverse":
        previous = (0.0, 0.0)
        for k, point in enumerate(self.waypoints_m):
            if tuple(point) == previous:
                raise ValueError(f"waypoints_m[{k}] {list(point)} repeats the point before it "
                                 "(the path starts at the origin)")
            previous = tuple(point)
        return self


class HandLabel(Strict):
    """How seed 000's hand labels are modelled on slsim's geometric label
    when a condition is scored against the paper
    (:mod:`slsim.scoring.labelling`): each end of each encounter one frame
    early or late with probability ``miss_rate_per_end / 2`` each; a frame
    an obstacle frame only where a dot lands ``min_contact_m`` or more up
    the obstacle. Both 0: the geometric label. Neither changes a frame or
    a label record, so a finished set is scored again under new values."""

    miss_rate_per_end: UnitInterval = 0.0
    min_contact_m: NonNegative = 0.0


class Hazard(Strict):
    """Hazard-detection requirements ([SEED000] Sec III)."""

    #: Smallest obstacle to detect (dh of Eq. 8).
    min_obstacle_height_m: Positive
    #: Swath w perpendicular to travel that the dots must cover (Eq. 9).
    swath_width_m: Positive
    #: Threshold T of Eq. 1 on (L_laser + L_sun) / L_sun.
    contrast_threshold: Annotated[Float, Field(gt=1)] = 2.0
    #: The paper's hand labels, modelled for scoring against it (None: the
    #: geometric label).
    hand_label: HandLabel | None = None


class Protocol(Strict):
    """How seed 000's field experiment was run (Sec V-VI), as
    ``slsim fig13``, ``slsim dataset`` and ``slsim sweep --rendered`` apply
    it (:mod:`slsim.pipeline.protocol`).

    ``shutter``: ``dots_at_target`` fixes one shutter per condition, set
    once so the laser dots on clear ground reach ``target_dn`` (90 % of
    full scale, 230 of 255, Sec V): the median over the seen dots of
    ``metering_frames`` clear frames of each dot's brightest noise-free
    pixel, times ``shutter_scale`` (1 by day; a night shutter longer than
    the rule is an unknown of the night scene). ``auto`` meters every frame
    (``camera.detector.auto_exposure``). A fixed
    ``camera.detector.exposure_s`` overrides either.
    ``motion_blur``: the rover moves while the shutter is open (the night
    test's false-negative source, Sec VI).
    ``threshold_dn``: ``f1_best``, each condition's F1-best binary
    threshold of the Fig. 11 sweep (how the paper chose its day and night
    T), or a fixed number.
    """

    shutter: Literal["dots_at_target", "auto"] = "dots_at_target"
    target_dn: Positive = 230.0
    shutter_scale: Annotated[Float, Field(ge=1)] = 1.0
    metering_frames: Annotated[Int, Field(ge=1, le=64)] = 4
    motion_blur: Bool = True
    threshold_dn: Union[Literal["f1_best"], Positive] = "f1_best"


class Unknown(Strict):
    """An input the seed papers do not give (README, "Field validation"):
    its prior range, where that range comes from, and whether the value the
    scene holds is assumed or was inferred from field data.

    ``fields`` are dotted paths into the scene set together to one value;
    a list item is named by its ``name`` (``projectors.laser.power_w``).
    """

    name: str
    fields: Annotated[list[str], Field(min_length=1)]
    unit: str = ""
    prior: tuple[Float, Float]
    #: Where the prior range comes from (a datasheet, a typical value, a measurement).
    source: str
    #: ``assumed``: the scene's value is a prior guess; ``inferred``: fitted to field data.
    status: Literal["assumed", "inferred"] = "assumed"
    #: Conditions (scene names) whose field counts the value was inferred from.
    fitted_to: list[str] = []
    #: The fit's interval of the value, when inferred.
    interval: tuple[Float, Float] | None = None
    #: Sample the prior on a log scale in sensitivity screening.
    log_scale: Bool = False

    @model_validator(mode="after")
    def _consistent(self) -> "Unknown":
        lo, hi = self.prior
        if not lo < hi:
            raise ValueError(f"prior must be [low, high] with low < high (got {[lo, hi]})")
        if self.log_scale and lo <= 0:
            raise ValueError(f"log_scale needs a positive prior (got {[lo, hi]})")
        if self.status == "inferred" and not self.fitted_to:
            raise ValueError("an inferred value names the conditions it was fitted to (fitted_to)")
        return self


class Scene(Strict):
    """A complete scene: what ``slsim design``/``budget`` and renders read."""

    name: str
    description: str = ""
    environment: Environment
    camera: Camera
    rig: Rig
    projectors: Annotated[list[Projector], Field(min_length=1)]
    leds: LedBank | None = None
    terrain: Terrain
    traverse: Traverse = Traverse()
    hazard: Hazard | None = None
    world: World = World()
    render: Render = Render()
    #: The field experiment's protocol (None: per-frame auto-exposure, no rule).
    protocol: Protocol | None = None
    #: Inputs no seed paper gives, with their priors and status (provenance).
    unknowns: list[Unknown] = []

    @model_validator(mode="after")
    def _unknowns_resolve(self) -> "Scene":
        from slsim.config.unknowns import check_unknowns

        check_unknowns(self)
        return self

    @model_validator(mode="after")
    def _unique_projector_names(self) -> "Scene":
        names = [p.name for p in self.projectors]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise ValueError(f"projector names must be unique, repeated: {', '.join(dupes)}")
        return self
