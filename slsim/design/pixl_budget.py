"""[SEED001] Table 2's error budget as a Monte Carlo over its terms.

Each draw perturbs the instrument the way a term does, lets the laser
meet a target facing the camera at the stand-off, images the spot with a
pinhole camera and triangulates it (Eq. 11-12) with the calibration of
the unperturbed instrument; the error is the triangulated depth minus
the true one. The terms:

* **thermal** -- the camera-laser structure (CTE ``rig.structure_cte_per_k``)
  calibrated at ``rig.calibration_temperature_c`` and used at a structure
  temperature drawn around ``rig.operating_temperature_c`` (sigma
  ``temperature_sigma_c``): the baseline shrinks (Sec I, Fig. 3: 40 ->
  39.91 mm, 53 -> 53.23 mm). Only this one of Table 2's seven thermal
  motions has a physical model in the paper.
* **wavelength** -- the laser's wavelength drifts 0.3 nm/C with a laser
  temperature known to 10 C (Table 2); every beam turns through the
  grating equation (:func:`slsim.rig.beam_directions_projector`).
* **calibration** -- the calibration's distance residual, a Gaussian
  depth error of ``calibration_sigma_m`` (default: the paper's 15.85 um,
  Sec VI; ``slsim pixl calibrate`` measures slsim's own).
* **centroiding** -- a Gaussian centroid error of ``centroid_sigma_px``
  on each axis (default: the paper's 0.29 px, Sec IV).
* **gravity** -- release from 1 g to Mars gravity; the paper gives only
  its allocation, 0.1 mm (Table 2), modelled as a laser pointing error in
  the baseline plane whose 3 sigma gives that allocation at the nominal
  stand-off.

Table 2's figures are read as 3-sigma values (Table 1's requirements are
3 sigma and its total, 0.7 mm, is theirs); a term's figure here is
|mean| + 3 sigma of its errors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from slsim.config.models import Projector, Scene
from slsim.physics.triangulation import closest_point_on_laser
from slsim.perception.pixl_instrument import TIP_OFFSET_M
from slsim.design.thermal import length_at_temperature_m
from slsim.config.adapters import beam_fan, lit_projector
from slsim.rig import beam_directions_projector
from slsim.rig import grating_orders as projector_orders

#: [SEED001] Table 2 [m], 3 sigma.
TABLE_2_M = {"thermal": 0.4e-3, "calibration": 0.3e-3, "centroiding": 0.4e-3, "wavelength": 0.2e-3,
             "gravity": 0.1e-3}
TABLE_2_TOTAL_M = 0.7e-3


@dataclass(frozen=True)
class BudgetInputs:
    """The budget's knobs (module doc); SI units."""

    standoffs_m: tuple[float, ...] = (0.020, 0.030, 0.040)
    temperature_sigma_c: float = 10.0
    wavelength_drift_nm_per_c: float = 0.3
    laser_temperature_sigma_c: float = 10.0
    calibration_sigma_m: float = 15.85e-6
    centroid_sigma_px: float = 0.29
    gravity_m: float = TABLE_2_M["gravity"]
    samples: int = 20000
    seed: int = 0

    def check(self) -> None:
        for name in ("temperature_sigma_c", "wavelength_drift_nm_per_c", "laser_temperature_sigma_c",
                     "calibration_sigma_m", "centroid_sigma_px", "gravity_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name}: must be a finite number >= 0 (got {v!r})")
        if self.samples < 100:
            raise ValueError(f"--samples: at least 100 draws (got {self.samples})")
        if not self.standoffs_m or any(not s > 0 for s in self.standoffs_m):
            raise ValueError("stand-offs must be > 0")


def _corner_beam(projector: Projector, wavelength_nm: np.ndarray) -> np.ndarray:
    """Direction (N, 3), camera frame, at each wavelength, of the grid's
    highest-order beam (a corner: the one a wavelength drift turns most;
    order 0 does not turn at all)."""
    fan = beam_fan(projector)
    k = int(np.argmax(np.abs(projector_orders(fan)).sum(axis=1)))
    return np.array([beam_directions_projector(fan, float(w))[k] for w in np.atleast_1d(wavelength_nm)])


def _depth_error_m(z_m: float, baseline_m: np.ndarray, direction: np.ndarray, centroid_px: np.ndarray,
                   focal_px: tuple[float, float], nominal_baseline_m: float, nominal_direction: np.ndarray) -> np.ndarray:
    """Triangulated minus true depth: the laser (baseline, direction) meets
    the plane Z = ``z_m``; its image, off by ``centroid_px``, is
    triangulated on the nominal laser."""
    t = z_m / direction[:, 2]
    x = baseline_m + t * direction[:, 0]
    y = t * direction[:, 1]
    fx, fy = focal_px
    u = fx * x / z_m + centroid_px[:, 0]
    v = fy * y / z_m + centroid_px[:, 1]
    sight = np.column_stack([u / fx, v / fy, np.ones_like(u)])
    q = closest_point_on_laser([nominal_baseline_m, 0.0, 0.0], nominal_direction, sight)
    return q[:, 2] - z_m


def _turn_in_baseline_plane(d: np.ndarray, angle_rad: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.column_stack([c * d[:, 0] + s * d[:, 2], d[:, 1], -s * d[:, 0] + c * d[:, 2]])


def run_budget(scene: Scene, inputs: BudgetInputs = BudgetInputs()) -> dict:
    """The Monte Carlo of Table 2 for the scene's lit projector's corner
    beam (module doc): per stand-off, each term alone and all together."""
    from slsim.config.adapters import camera_model

    inputs.check()
    projector = lit_projector(scene)
    rig, cam = scene.rig, camera_model(scene)
    focal = (cam.fx_px, cam.fy_px)
    n = inputs.samples
    rng = np.random.default_rng(np.random.SeedSequence([inputs.seed, 5]))
    lam0 = projector.wavelength_nm
    d0 = _corner_beam(projector, np.array([lam0]))[0]
    b0 = rig.baseline_m
    draws = {
        "temperature_c": rig.operating_temperature_c + inputs.temperature_sigma_c * rng.standard_normal(n),
        "wavelength_nm": lam0 + inputs.wavelength_drift_nm_per_c * inputs.laser_temperature_sigma_c
        * rng.standard_normal(n),
        "calibration_m": inputs.calibration_sigma_m * rng.standard_normal(n),
        "centroid_px": inputs.centroid_sigma_px * rng.standard_normal((n, 2)),
        "gravity": rng.standard_normal(n),
    }
    directions = _corner_beam(projector, draws["wavelength_nm"])
    nominal_z = rig.slant_range_m
    # Gravity: a pointing error whose 3 sigma is the allocation at the nominal stand-off.
    probe = 1e-6
    dz_dangle = _depth_error_m(nominal_z, np.array([b0]), _turn_in_baseline_plane(d0[None], np.array([probe])),
                               np.zeros((1, 2)), focal, b0, d0)[0] / probe
    gravity_rad = inputs.gravity_m / 3 / abs(dz_dangle) * draws["gravity"]
    rows = []
    for s in inputs.standoffs_m:
        z = s + TIP_OFFSET_M
        base = np.full(n, b0)
        still = np.tile(d0, (n, 1))
        zero = np.zeros((n, 2))

        def err(baseline=base, direction=still, centroid=zero, extra=0.0):
            return _depth_error_m(z, baseline, direction, centroid, focal, b0, d0) + extra

        baseline_hot = length_at_temperature_m(b0, rig.structure_cte_per_k, rig.calibration_temperature_c,
                                               draws["temperature_c"])
        terms = {"thermal": err(baseline=baseline_hot), "wavelength": err(direction=directions),
                 "calibration": err(extra=draws["calibration_m"]), "centroiding": err(centroid=draws["centroid_px"]),
                 "gravity": err(direction=_turn_in_baseline_plane(still, gravity_rad))}
        total = err(baseline_hot, _turn_in_baseline_plane(directions, gravity_rad), draws["centroid_px"],
                    draws["calibration_m"])

        def figure(e):
            return {"mean_mm": float(np.mean(e) * 1e3), "sigma_mm": float(np.std(e) * 1e3),
                    "three_sigma_mm": float((abs(np.mean(e)) + 3 * np.std(e)) * 1e3)}

        rows.append({"standoff_mm": s * 1e3, "terms": {k: figure(v) for k, v in terms.items()},
                     "total": figure(total),
                     "rss_of_terms_mm": float(math.sqrt(sum(figure(v)["three_sigma_mm"] ** 2 for v in terms.values())))})
    return {"projector": projector.name, "samples": n, "seed": inputs.seed,
            "inputs": {k: (list(v) if isinstance(v, tuple) else v) for k, v in inputs.__dict__.items()},
            "table_2_mm": {k: v * 1e3 for k, v in TABLE_2_M.items()}, "table_2_total_mm": TABLE_2_TOTAL_M * 1e3,
            "table_2_rss_mm": math.sqrt(sum(v**2 for v in TABLE_2_M.values())) * 1e3,
            "standoffs": rows}
