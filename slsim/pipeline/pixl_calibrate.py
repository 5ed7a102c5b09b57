"""PIXL calibration sweep on rendered frames ([SEED001] Sec VI, Fig. 17-18).

The instrument steps away from a flat, uniform target on a translation
stage, ``step_m`` at a time over its working range; the stage axis makes
an angle ``gamma_deg`` with the boresight (in the camera's x-z plane) and
each position is off by a Gaussian ``stage_error_m`` (on-axis accuracy,
5 um in the paper). Every position is rendered (the rig moves in place),
exposed as a laser-on / laser-off pair, and its spots are found,
identified (location maps of the design geometry) and centroided. Each
beam's Eq. 16 line is then fitted to its centroids by Levenberg-Marquardt
and by Nelder-Mead (``slsim.perception.pixl_calibration``).

The target faces the camera and is uniform, so moving the instrument
across it changes nothing in the image: the stage's misalignment gamma is
unobservable, as the rank check reports, and the fit holds it at 0. The
bench moves step cos(gamma) along the boresight per step, while the
held fit takes dZ = step; the data fix only B / dZ and Z_0 / dZ, so the
fitted B_x, B_y and Z_0 come out 1 / cos(gamma) too large (4e-5 at
0.5 deg: 1.5 um of the 40 mm baseline) and every distance residual is
unchanged. (Freed, the paper's dZ = step / cos(gamma) could not even
represent a step shorter than the stage's.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from slsim.config.models import Scene
from slsim.perception.pixl_calibration import NAMES, GridCalibration, calibrate_grid
from slsim.perception.pixl_identify import LocationMaps, location_maps
from slsim.perception.pixl_instrument import TIP_OFFSET_M, BeamLine, PixlCalibration
from slsim.perception.pixl_ranging import measure
from slsim.pipeline.pixl import PixlBench, bench_scene, design_calibration
from slsim.config.adapters import lit_projector

#: Working ranges of [SEED001] Sec III, stand-off from the tip [m]: the
#: dense grid 20-40 mm (Fig. 9), the sparse grid 20-100 mm (Fig. 10).
WORKING_RANGES_M = {"dense": (0.020, 0.040), "sparse": (0.020, 0.100)}
#: The calibration target: a uniform plane large enough for every beam at the far end.
CALIBRATION_TARGET = {"kind": "plane", "size_m": 0.4, "offset_m": [0.0, 0.0]}


@dataclass(frozen=True)
class StageSweep:
    """The translation stage of a calibration (module doc)."""

    step_m: float = 0.5e-3
    standoff_range_m: tuple[float, float] | None = None
    gamma_deg: float = 0.5
    stage_error_m: float = 5e-6
    seed: int = 0

    def check(self, projector_name: str = "dense") -> None:
        """ValueError, naming the option, for a sweep that cannot calibrate
        ``projector_name``'s grid."""
        if not (math.isfinite(self.step_m) and self.step_m > 0):
            raise ValueError(f"--step-mm: must be > 0 (got {self.step_m * 1e3:g})")
        lo, hi = self.range_for(projector_name)
        if not (0 < lo < hi):
            raise ValueError(f"--range-mm: must be 0 < near < far (got {lo * 1e3:g}, {hi * 1e3:g})")
        if self.positions(projector_name) < 6:
            raise ValueError(f"--step-mm: {hi * 1e3 - lo * 1e3:g} mm of travel holds "
                             f"{self.positions(projector_name)} positions; a fit needs at least 6")
        if not abs(self.gamma_deg) < 30:
            raise ValueError(f"--gamma-deg: must be within +-30 deg (got {self.gamma_deg:g})")
        if not (math.isfinite(self.stage_error_m) and self.stage_error_m >= 0):
            raise ValueError(f"--stage-error-um: must be >= 0 (got {self.stage_error_m * 1e6:g})")

    def range_for(self, projector_name: str) -> tuple[float, float]:
        return self.standoff_range_m or WORKING_RANGES_M.get(projector_name, WORKING_RANGES_M["dense"])

    def positions(self, projector_name: str) -> int:
        """Stage positions over the range, both ends included."""
        lo, hi = self.range_for(projector_name)
        return int(math.floor((hi - lo) / self.step_m + 1e-9)) + 1


@dataclass
class CalibrationRun:
    """What a rendered calibration produced: the calibration, both
    solvers' fits, the logged centroids (steps, beams, 2; undistorted,
    from the principal point), the stage's nominal and true positions,
    the location maps, the rendered rig's own lines and the home frame's
    difference image."""

    calibration: PixlCalibration
    lm: GridCalibration
    nm: GridCalibration
    measured_px: np.ndarray
    steps: np.ndarray
    step_m: float
    true_offsets_m: np.ndarray
    gamma_rad: float
    depth_start_m: float
    maps: LocationMaps
    truth_lines: tuple[BeamLine, ...]
    sample_difference_dn: np.ndarray
    sample_centroids_px: np.ndarray
    flags: list[str] = field(default_factory=list)
    #: The lines the fit started from: the nominal design's (the rendered rig's without one).
    design_beams: tuple[BeamLine, ...] = ()

    def report(self) -> dict:
        """The figures of [SEED001] Sec VI, both solvers, and the fitted
        lines against the rendered geometry."""
        def solver(g: GridCalibration) -> dict:
            return {"centroid_residual_px": g.centroid_rms_px, "distance_residual_um": g.distance_rms_m * 1e6,
                    "seconds": float(sum(f.seconds for f in g.fits))}

        beams = []
        for k, fit in enumerate(self.lm.fits):
            t = self.truth_lines[k]
            beams.append({"beam": k, **{n: float(v) for n, v in zip(NAMES, fit.parameters)},
                          "sigmas": {n: (None if not math.isfinite(s) else float(s)) for n, s in zip(NAMES, fit.sigmas)},
                          "rank": fit.rank, "residual_px": fit.residual_px,
                          "error_vs_geometry": {"baseline_x_um": (fit.parameters[0] - t.baseline_x_m) * 1e6,
                                                "baseline_y_um": (fit.parameters[1] - t.baseline_y_m) * 1e6,
                                                "beta_x_mdeg": math.degrees(fit.parameters[2] - t.beta_x_rad) * 1e3,
                                                "beta_y_mdeg": math.degrees(fit.parameters[3] - t.beta_y_rad) * 1e3}})
        lm, nm = solver(self.lm), solver(self.nm)
        null = self.lm.fits[0].unobservable
        return {"projector": self.calibration.projector, "steps": int(len(self.steps)), "step_mm": self.step_m * 1e3,
                "standoff_range_mm": [(self.depth_start_m - TIP_OFFSET_M) * 1e3,
                                      (self.depth_start_m + self.steps[-1] * self.step_m - TIP_OFFSET_M) * 1e3],
                "gamma_deg": math.degrees(self.gamma_rad),
                "centroid_residual_px": lm["centroid_residual_px"], "distance_residual_um": lm["distance_residual_um"],
                "paper": {"centroid_residual_px": 0.2241, "distance_residual_um": 15.85},
                "solvers": {"levenberg-marquardt": lm, "nelder-mead": nm,
                            "time_ratio_lm_over_nm": lm["seconds"] / max(nm["seconds"], 1e-12)},
                "rank": int(self.lm.fits[0].rank), "parameters": len(NAMES),
                "unobservable": [dict(zip(NAMES, map(float, v))) for v in null],
                "spots_logged": int(np.sum(np.all(np.isfinite(self.measured_px), axis=-1))),
                "location_maps": self.maps.report(), "beams": beams, "flags": self.flags}


def spot_radius_px(diff_dn: np.ndarray, spots) -> float:
    """Median half-maximum radius of the spots: sqrt(pixels above half the peak / pi)."""
    radii = []
    for s in spots:
        y0, y1, x0, x1 = s.box
        radii.append(math.sqrt(np.count_nonzero(diff_dn[y0:y1, x0:x1] > s.peak_dn / 2) / math.pi))
    return float(np.median(radii)) if radii else 5.0


def run_calibration(scene: Scene, sweep: StageSweep = StageSweep(), laser_spp: int | None = None,
                    progress=None, nominal: Scene | None = None) -> CalibrationRun:
    """Render, identify, centroid and fit a calibration sweep (module doc);
    ``progress(done, total)`` is called after each stage position.
    ``nominal``: the rig as designed, whose geometry identifies the spots
    and starts the fit, when the rendered (built) ``scene`` differs from it
    (default: the rendered rig itself)."""
    from slsim.perception.pixl_spots import detect_spots

    projector = lit_projector(scene)
    sweep.check(projector.name)
    lo, hi = sweep.range_for(projector.name)
    bench = PixlBench(bench_scene(scene, target=CALIBRATION_TARGET, laser_spp=laser_spp))
    camera, home_depth = bench.camera, scene.rig.slant_range_m
    n = sweep.positions(projector.name)
    steps = np.arange(n, dtype=float)
    z_start = lo + TIP_OFFSET_M
    gamma = math.radians(sweep.gamma_deg)
    rng = np.random.default_rng(np.random.SeedSequence([sweep.seed, 17]))
    offsets = steps * sweep.step_m + rng.normal(0.0, sweep.stage_error_m, n)
    seeds = np.random.SeedSequence([sweep.seed, 18]).generate_state(n, np.uint32)

    def pose(i):
        return bench.pose(z_start - home_depth + offsets[i] * math.cos(gamma), (offsets[i] * math.sin(gamma), 0.0))

    # The design geometry's maps, with the spots' size from the middle of the range.
    mid = n // 2
    probe = bench.frame(pose(mid), seed=int(seeds[mid]))
    radius = spot_radius_px(probe.difference_dn, detect_spots(probe.difference_dn, camera))
    margin = 0.1 * (hi - lo)
    span = (z_start - margin, z_start + (hi - lo) + margin)
    truth = design_calibration(bench.scene, camera, span, radius)  # the rendered rig's own lines
    design = truth if nominal is None else design_calibration(
        bench_scene(nominal, target=CALIBRATION_TARGET, laser_spp=laser_spp), camera, span, radius)
    maps = location_maps(design, camera)
    measured = np.full((n, len(design.beams), 2), np.nan)
    pp = np.asarray(camera.principal_point_px)
    flags = []
    sample = None
    for i in range(n):
        frame = probe if i == mid else bench.frame(pose(i), seed=int(seeds[i]))
        m = measure(frame.difference_dn, camera, design, maps)
        ok = m.trusted
        measured[i, ok] = m.undistorted_px[ok] - pp
        if m.flags():
            flags.append(f"step {i}: " + "; ".join(m.flags()))
        if i == mid:
            sample = (frame.difference_dn, m.centroid_px)
        if progress:
            progress(i + 1, n)
    initial = np.array([[b.baseline_x_m, b.baseline_y_m, b.beta_x_rad, b.beta_y_rad, z_start, 0.0]
                        for b in design.beams])
    focal = design.focal_px
    lm = calibrate_grid(measured, steps, sweep.step_m, focal, initial, "levenberg-marquardt")
    nm = calibrate_grid(measured, steps, sweep.step_m, focal, initial, "nelder-mead")
    lines = tuple(BeamLine(*f.parameters[:4], residual_px=f.residual_px) for f in lm.fits)
    calibration = PixlCalibration(projector.name, lines, focal, design.principal_point_px,
                                  (z_start, z_start + steps[-1] * sweep.step_m), radius,
                                  {"centroid_residual_px": lm.centroid_rms_px,
                                   "distance_residual_um": lm.distance_rms_m * 1e6})
    return CalibrationRun(calibration, lm, nm, measured, steps, sweep.step_m, offsets, gamma, z_start, maps,
                          truth.beams, sample[0], sample[1], flags, design.beams)
