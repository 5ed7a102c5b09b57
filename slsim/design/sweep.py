"""Laser power x wavelength sweeps of [SEED000] Eq. 1, closed form.

At every grid point -- laser power P [W], wavelength lambda [nm], and
optionally the slant range [m] and the Sun's elevation [deg] -- the
centre dot pixel's laser and Sun photo-electron rates come from Eq. 2-5
(:mod:`slsim.design.sources`), and the contrast is Eq. 1,
C = (L_laser + L_sun) / L_sun.

* **Power costs nothing.** The laser rate is linear in P, so it is
  evaluated once per (lambda, range, elevation) and scaled; the power
  that reaches the scene's threshold T (``hazard.contrast_threshold``)
  is P_T = (T - 1) L_sun / (L_laser / P).
* **The filter tracks the laser** (``filter_mode="track"``, default): the
  scene's band-pass curve is moved by lambda - lambda_0 (lambda_0 the
  scene's laser wavelength), keeping its shape -- a filter bought for
  each wavelength. ``fixed`` keeps the scene's filter, so the laser walks
  out of its pass band. QE, lens, albedo and the solar spectrum are read
  at each wavelength as they are.

Every enabled projector moves to lambda together; the brightest sets the
contrast, as in ``slsim design``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from slsim.config.models import Scene
from slsim.design import sources
from slsim.physics.response import CameraResponse
from slsim.spectral import Curve, resolve_curve, shifted_curve

FILTER_MODES = ("track", "fixed")
COLUMNS = ("sun", "laser_power_w", "wavelength_nm", "range_m", "sun_elevation_deg", "laser_rate_e_per_s",
           "sun_rate_e_per_s", "contrast_ratio", "threshold", "meets_threshold", "power_for_threshold_w")


@dataclass(frozen=True)
class SweepGrid:
    """The axes (each a tuple of values); ``ranges_m`` and
    ``sun_elevations_deg`` None keep the scene's."""

    powers_w: tuple[float, ...]
    wavelengths_nm: tuple[float, ...]
    ranges_m: tuple[float, ...] | None = None
    sun_elevations_deg: tuple[float, ...] | None = None
    filter_mode: str = "track"

    def check(self) -> None:
        """ValueError naming the option for anything impossible."""
        for option, values, low in (("--laser-power-w", self.powers_w, 0.0), ("--wavelength-nm", self.wavelengths_nm, 0.0),
                                    ("--range-m", self.ranges_m, 0.0)):
            if values is not None and not all(math.isfinite(v) and v > low for v in values):
                raise ValueError(f"{option}: every value must be > 0 (got {list(values)})")
        if self.sun_elevations_deg is not None and not all(0 < e <= 90 for e in self.sun_elevations_deg):
            raise ValueError(f"--sun-elevation-deg: every value must be in (0, 90] (got {list(self.sun_elevations_deg)})")
        if self.filter_mode not in FILTER_MODES:
            raise ValueError(f"--filter: must be track or fixed (got {self.filter_mode!r})")


#: Suns a sweep can set side by side: the scene's own, an airless body's
#: (ASTM G173 extraterrestrial at the body's distance; the Moon: 1 AU)
#: and the Earth's surface under a clear sky (SPECTRL2, with its sky).
SUN_MODELS = ("scene", "lunar", "terrestrial")


def parse_suns(text: str) -> tuple[str, ...]:
    """``--suns a,b`` -> the Sun models, each in :data:`SUN_MODELS`."""
    suns = tuple(dict.fromkeys(t.strip() for t in text.split(",") if t.strip()))
    bad = [t for t in suns if t not in SUN_MODELS]
    if bad or not suns:
        raise ValueError(f"--suns: give some of {', '.join(SUN_MODELS)}, comma-separated (got {text!r})")
    return suns


def sun_variant(scene: Scene, model: str, elevation_deg: float | None = None) -> Scene:
    """``scene`` under Sun ``model`` (:data:`SUN_MODELS`) at its Sun's
    elevation and azimuth, or at ``elevation_deg``; a night scene needs
    ``elevation_deg`` for any model but ``scene``."""
    raw = scene.model_dump(mode="json")
    sun = raw["environment"]["sun"]
    if model != "scene":
        if sun is None and elevation_deg is None:
            raise ValueError(f"--suns {model}: {scene.name} has no Sun; give --sun-elevation-deg")
        base = {"elevation_deg": 45.0, "azimuth_deg": 0.0} if sun is None else \
            {"elevation_deg": sun["elevation_deg"], "azimuth_deg": sun["azimuth_deg"]}
        raw["environment"] = {"body": "moon" if model == "lunar" else "earth",
                              "sun": {**base, "spectrum": "astm_g173_extraterrestrial" if model == "lunar"
                                      else "spectrl2"}}
    if elevation_deg is not None and raw["environment"]["sun"] is not None:
        raw["environment"]["sun"]["elevation_deg"] = float(elevation_deg)
    return Scene.model_validate(raw)


def parse_axis(text: str, option: str) -> tuple[float, ...]:
    """``A:B:N`` -> N values evenly from A to B; ``A:B:N:log`` -> N values
    evenly in log from A to B (both > 0); ``v1,v2,...`` -> those values;
    ``A`` alone: one value."""
    parts = text.split(":")
    try:
        if "," in text and len(parts) == 1:
            return tuple(float(v) for v in text.split(","))
        if len(parts) == 1:
            return (float(parts[0]),)
        if len(parts) in (3, 4):
            a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
            if n < 1 or (len(parts) == 4 and (parts[3] != "log" or not (a > 0 and b > 0))):
                raise ValueError
            return tuple((np.geomspace(a, b, n) if len(parts) == 4 else np.linspace(a, b, n)).tolist())
    except ValueError:
        pass
    raise ValueError(f"{option}: give A:B:N (N values from A to B), A:B:N:log (evenly in log, A and B > 0), "
                     f"v1,v2,... or one number (got {text!r})")


def _variant(scene: Scene, wavelength_nm: float, range_m: float | None, elevation_deg: float | None) -> Scene:
    raw = scene.model_dump(mode="json")
    for p in raw["projectors"]:
        if p["enabled"]:
            p["wavelength_nm"] = float(wavelength_nm)
    if range_m is not None:
        raw["rig"]["slant_range_m"] = float(range_m)
    if elevation_deg is not None and raw["environment"]["sun"] is not None:
        raw["environment"]["sun"]["elevation_deg"] = float(elevation_deg)
    return Scene.model_validate(raw)


def _rates(scene: Scene, filter_curve: Curve) -> tuple[float, float]:
    """(laser rate per watt of the brightest enabled projector, Sun rate) [e-/s]."""
    cam = scene.camera
    response = CameraResponse(resolve_curve(cam.sensor.quantum_efficiency), filter_curve,
                              resolve_curve(cam.lens.transmission))
    best = None
    for proj in scene.projectors:
        if not proj.enabled:
            continue
        g = sources.central_dot_geometry(scene, proj)
        rate = sources.laser_rate_e_per_s(scene, proj, g, sources.laser_spot(scene, proj, g), response)
        if best is None or rate / proj.power_w > best[0]:
            best = (rate / proj.power_w, g)
    if best is None:
        raise ValueError(f"{scene.name}: no enabled projector to sweep")
    return best[0], sources.sun_rate_e_per_s(scene, best[1], response)


def analytic_sweep(scene: Scene, grid: SweepGrid, progress=None, suns: tuple[str, ...] = ("scene",)) -> list[dict]:
    """One row per grid point (:data:`COLUMNS`), power fastest, for each
    Sun model of ``suns`` in turn."""
    rows = []
    for model in suns:
        variant = scene if model == "scene" else sun_variant(scene, model, (grid.sun_elevations_deg or (None,))[0])
        rows += [{"sun": model, **r} for r in _analytic_rows(variant, grid, progress)]
    return rows


def _analytic_rows(scene: Scene, grid: SweepGrid, progress=None) -> list[dict]:
    grid.check()
    lit = [p for p in scene.projectors if p.enabled]
    if not lit:
        raise ValueError(f"{scene.name}: no enabled projector to sweep")
    lambda0 = lit[0].wavelength_nm
    base_filter = resolve_curve(scene.camera.filter)
    threshold = scene.hazard.contrast_threshold if scene.hazard is not None else float("nan")
    ranges = grid.ranges_m or (scene.rig.slant_range_m,)
    sun = scene.environment.sun
    elevations = grid.sun_elevations_deg or ((sun.elevation_deg,) if sun is not None else (float("nan"),))
    rows, total, done = [], len(ranges) * len(elevations) * len(grid.wavelengths_nm), 0
    for r in ranges:
        for e in elevations:
            for lam in grid.wavelengths_nm:
                variant = _variant(scene, lam, r, None if math.isnan(e) else e)
                filt = base_filter if grid.filter_mode == "fixed" else shifted_curve(base_filter, lam - lambda0)
                per_w, sun_rate = _rates(variant, filt)
                p_t = (threshold - 1) * sun_rate / per_w if per_w > 0 and math.isfinite(threshold) else float("nan")
                for p in grid.powers_w:
                    laser = per_w * p
                    c = (laser + sun_rate) / sun_rate if sun_rate > 0 else float("inf")
                    rows.append({"laser_power_w": p, "wavelength_nm": lam, "range_m": r, "sun_elevation_deg": e,
                                 "laser_rate_e_per_s": laser, "sun_rate_e_per_s": sun_rate, "contrast_ratio": c,
                                 "threshold": threshold, "meets_threshold": bool(c > threshold),
                                 "power_for_threshold_w": p_t})
                done += 1
                if progress:
                    progress(done, total)
    return rows


def rate_interval(hits: int, trials: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a success rate (scipy's ``binomtest``);
    (nan, nan) without trials."""
    from scipy.stats import binomtest

    if trials <= 0:
        return float("nan"), float("nan")
    ci = binomtest(int(hits), int(trials)).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)


def _crossing(powers: np.ndarray, rates: np.ndarray, target: float) -> float:
    """The least power where the rate curve reaches ``target``, linear in
    log power between grid points (powers ascending): nan if it never does,
    the first power if it starts there."""
    above = np.flatnonzero(rates >= target)
    if not above.size:
        return float("nan")
    j = int(above[0])
    if j == 0:
        return float(powers[0])
    r0, r1 = rates[j - 1], rates[j]
    f = (target - r0) / (r1 - r0)
    return float(np.exp(np.log(powers[j - 1]) + f * (np.log(powers[j]) - np.log(powers[j - 1]))))


def power_for_rate(powers_w, hits, trials, target: float, confidence: float = 0.95) -> dict:
    """The laser power at which the detection rate reaches ``target`` (the
    design answer), and its interval from the number of trials: where the
    rate, and the upper and lower ends of its Wilson interval at each
    power, first reach the target (the upper end gives the low power).
    ``bound``: ``ok``, ``below`` (already met at the lowest power: the
    answer is at most that) or ``above`` (not met in the sweep)."""
    order = np.argsort(np.asarray(powers_w, float))
    p = np.asarray(powers_w, float)[order]
    k, n = np.asarray(hits, float)[order], np.asarray(trials, float)[order]
    with np.errstate(invalid="ignore", divide="ignore"):
        rate = np.where(n > 0, k / n, np.nan)
    ci = np.array([rate_interval(int(a), int(b), confidence) for a, b in zip(k, n)]).reshape(-1, 2)
    best, low, high = _crossing(p, rate, target), _crossing(p, ci[:, 1], target), _crossing(p, ci[:, 0], target)
    bound = "above" if not np.isfinite(best) else ("below" if best == p[0] else "ok")
    return {"power_w": best, "power_low_w": low, "power_high_w": high, "bound": bound, "target_rate": target,
            "confidence": confidence}
