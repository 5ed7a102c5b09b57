"""Ambient passes at another laser line without re-rendering them.

With a filter that tracks the laser (``slsim sweep --filter track``) the
Sun, sky and LED passes change with the sweep's wavelength: their film
SRF holds the filter. A pass's pixel p is

    I_p(lambda) = integral R_lambda(l) S(l) rho_p(l) G_p dl,

R_lambda the camera response with the filter moved to lambda (QE x
filter x lens x l / hc, [SEED001] Eq. 7-8), S the light's spectrum,
rho_p the spectral reflectance of the surface the pixel sees and G_p
everything spectrally flat (geometry, shadows, the per-pebble albedo
factor). Where rho_p is a material's spectrum times a flat factor, the
pass *refolds* exactly:

    I_p(lambda) = I_p(lambda_0) k_m(lambda),
    k_m(lambda) = integral R_lambda S rho_m / integral R_lambda_0 S rho_m,

so one render at the scene's own line gives the pass at every line. That
holds exactly for Lambertian and Lunar-Lambert surfaces with direct light
(their reflectance is linear in the albedo). Hapke's is not: its multiple
scattering term is non-linear in w, so rho_m is taken as Hapke's
reflectance at the scene's nominal geometry (the central dot's Sun
incidence, emission and phase) for w(l); the per-pixel geometry then
enters only through the ratio r(w(l)) / r(w(l_0)) over one filter band,
which varies little with it (``tests/test_rendered_sweep.py`` measures the
error against a pass rendered at the new line). Interreflections
(``quality: full``) mix materials and are refolded as the material seen.

The material of each pixel comes from one ray cast through its centre
(:func:`slsim.render.raycast.cast_pixels`); pixels that see nothing (the
sky) refold with rho = 1. :class:`FrameAmbient` holds one rendered
frame's ambient light and gives it at any line, casting only the rays a
sweep needs (the detector's rows and the dots).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slsim.config.models import Scene
from slsim.design.sources import central_dot_geometry
from slsim.physics import radiometry as rad
from slsim.physics.hapke import radiance_factor
from slsim.config.adapters import camera_response
from slsim.render.response import BROADBAND_NM
from slsim.spectral import resolve_curve


@dataclass(frozen=True)
class SurfaceSpectra:
    """Spectral reflectance shapes on ``BROADBAND_NM`` (flat factors
    dropped) of every object a ray can hit, by name; index 0 is "nothing"."""

    names: list[str]
    reflectance: np.ndarray  # (len(names) + 1, len(BROADBAND_NM))

    def index_map(self, pixel_names: np.ndarray) -> np.ndarray:
        """Each pixel's row of ``reflectance`` (0 where it sees nothing)."""
        lookup = {n: k + 1 for k, n in enumerate(self.names)}
        found, inverse = np.unique(np.asarray(pixel_names, dtype=object).ravel().astype(str), return_inverse=True)
        rows = np.array([lookup.get(str(n), 0) for n in found], np.int32)
        return rows[inverse].reshape(np.shape(pixel_names))


def _hapke_shape(scene: Scene, w: np.ndarray) -> np.ndarray:
    """Hapke's radiance factor at the scene's nominal geometry for w(l)."""
    lit = [p for p in scene.projectors if p.enabled] or list(scene.projectors)
    g = central_dot_geometry(scene, lit[0])
    if g.sun_incidence_deg is None:  # no Sun: the LEDs and sky light it from near the camera
        return radiance_factor(g.emission_deg, g.emission_deg, 0.0, w, scene.terrain.surface.hapke_parameters)
    return radiance_factor(g.sun_incidence_deg, g.emission_deg, g.sun_phase_deg, w,
                           scene.terrain.surface.hapke_parameters)


def surface_spectra(scene: Scene, bodies) -> SurfaceSpectra:
    """The reflectance shapes of ``bodies`` (a world's bodies: their
    material and albedo; merged bodies name each part)."""
    names, rows = [], [np.ones_like(BROADBAND_NM)]
    for body in bodies:
        albedo = resolve_curve(body.albedo)(BROADBAND_NM)
        shape = _hapke_shape(scene, albedo) if body.material == "hapke" else albedo
        for name in ([p.name for p in body.parts] if body.parts else [body.name]):
            names.append(name)
            rows.append(shape)
    return SurfaceSpectra(names, np.vstack(rows))


def refold_factors(scene: Scene, light_spectrum: np.ndarray, spectra: SurfaceSpectra,
                   filter_shift_nm: float) -> np.ndarray:
    """k_m for every row of ``spectra`` (module doc): the pass with the
    filter moved by ``filter_shift_nm`` over the pass as rendered."""
    r0 = camera_response(scene).electrons_per_joule(BROADBAND_NM)
    r1 = camera_response(scene, filter_shift_nm).electrons_per_joule(BROADBAND_NM)
    out = np.zeros(len(spectra.reflectance))
    for k, rho in enumerate(spectra.reflectance):
        base = rad.integrate(r0 * light_spectrum * rho, BROADBAND_NM)
        out[k] = rad.integrate(r1 * light_spectrum * rho, BROADBAND_NM) / base if base > 0 else 0.0
    return out


def refold(image: np.ndarray, index_map: np.ndarray, factors: np.ndarray) -> np.ndarray:
    """``image`` (a pass rendered at the scene's line) at another line."""
    return (image * factors[index_map]).astype(np.float32)


class FrameAmbient:
    """The laser-off rate of one rendered frame (``images``, combined with
    ``weights``) at any swept line: refolded by material in the detector's
    ``rows`` and at the dot peaks (a ray per pixel), and bounded above
    elsewhere (the brightest pixel there times the largest factor: what
    the bloom guard needs). Unchanged where ``refolds`` is False (a fixed
    filter) and at the scene's own line ``lambda0_nm``."""

    def __init__(self, rs, images: dict, weights: dict[str, float], rows: tuple[int, int], lambda0_nm: float,
                 refolds: bool):
        self.rs, self.scene, self.images, self.rows, self.lambda0 = rs, rs.cfg, images, rows, lambda0_nm
        self.weights = weights
        self.base = sum((w * images[a] for a, w in weights.items()), np.zeros((rs.height, rs.width)))
        #: Whether other lines see other ambient light (a tracking filter).
        self.refolds = refolds and bool(weights)
        y0, y1 = rows
        #: Each pass's brightest pixel outside the rows.
        self.outside = {a: float(max(images[a][:y0].max(initial=0.0), images[a][y1:].max(initial=0.0)))
                        for a in self.weights}
        self.peaks = np.zeros(0, int)
        self.index_frame = None

    def locate(self, peaks: np.ndarray) -> None:
        """Cast the rays for the detector's rows and the dot ``peaks``
        (flat pixel indices, the same at every line)."""
        from slsim.render.raycast import cast_pixels

        self.peaks = peaks
        if not self.refolds:
            return
        rs = self.rs
        self.spectra = surface_spectra(self.scene, rs.world.bodies)
        y0, y1 = self.rows
        self.index_rows = self.spectra.index_map(cast_pixels(rs, np.arange(y0, y1)[:, None])[1])
        w = rs.width
        self.index_peaks = self.spectra.index_map(cast_pixels(rs, peaks // w, peaks % w)[1])

    def _factors(self, lam: float) -> dict[str, np.ndarray]:
        shift = lam - self.lambda0
        return {a: refold_factors(self.scene, self.rs.layout.light_spectrum[a], self.spectra, shift)
                for a in self.weights}

    def at(self, lam: float) -> tuple[np.ndarray, np.ndarray, float]:
        """(rate in the rows, at the peaks, a bound on it outside the rows) at ``lam``."""
        y0, y1 = self.rows
        if not self.refolds or lam == self.lambda0:
            return self.base[y0:y1], self.base.ravel()[self.peaks], sum(w * self.outside[a]
                                                                         for a, w in self.weights.items())
        k = self._factors(lam)
        rows = sum(w * self.images[a][y0:y1] * k[a][self.index_rows] for a, w in self.weights.items())
        peaks = sum(w * self.images[a].ravel()[self.peaks] * k[a][self.index_peaks] for a, w in self.weights.items())
        bound = sum(w * self.outside[a] * float(k[a].max()) for a, w in self.weights.items())
        return rows, peaks, bound

    def full(self, lam: float) -> np.ndarray:
        """The whole frame at ``lam``, a ray per pixel (the bloom guard's
        slow path)."""
        from slsim.render.raycast import cast_pixels

        if not self.refolds or lam == self.lambda0:
            return self.base
        if self.index_frame is None:  # one ray per pixel, once per frame
            self.index_frame = self.spectra.index_map(cast_pixels(self.rs)[1])
        index = self.index_frame
        k = self._factors(lam)
        return sum(w * self.images[a] * k[a][index] for a, w in self.weights.items())
