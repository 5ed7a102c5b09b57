"""The virtual-bumper detector on 1292x964 8-bit frames, ROI only, one
core: slsim's detector (numpy + scipy.ndimage) against a reference
implementation of the same algorithm written with OpenCV (threshold,
``connectedComponentsWithStats`` at 8-connectivity, the same size filter
and decision), on the same frames in the same run.

Frames: the bumper's 11 dots drawn where its calibration expects them
(Gaussian spots, peak 200 DN, on a noisy 30 DN background), every fourth
frame with a dot shifted or removed, so both decision rules run.
"""

from __future__ import annotations

import numpy as np

from benchmarks.harness import Result, best_of, case

FRAMES = 64


def _frames(calibration) -> list[np.ndarray]:
    rng = np.random.default_rng(0)
    v, u = np.mgrid[0:calibration.height_px, 0:calibration.width_px] + 0.5
    frames = []
    for k in range(FRAMES):
        dots = calibration.expected_px.copy()
        if k % 4 == 1:
            dots[5, 0] += 17.0
        elif k % 4 == 3:
            dots = np.delete(dots, 2, axis=0)
        img = 30 + rng.normal(0, 6, u.shape)
        for x, y in dots:
            img += 200 * np.exp(-((u - x) ** 2 + (v - y) ** 2) / 2.0)
        frames.append(np.clip(np.round(img), 0, 255).astype(np.uint8))
    return frames


def _opencv_detector(calibration, params):
    import cv2

    from slsim.perception.bumper import decide

    x0, y0, x1, y1 = calibration.roi()

    def run(frame):
        roi = frame[y0:y1 + 1, x0:x1 + 1]
        _, binary = cv2.threshold(roi, params.threshold_dn, 255, cv2.THRESH_BINARY)
        count, _, stats, centroids = cv2.connectedComponentsWithStats(binary, connectivity=8)
        keep = stats[1:, cv2.CC_STAT_AREA] >= params.min_pixels
        dots = centroids[1:][keep] + 0.5 + np.array([x0, y0])
        dots = dots[np.argsort(dots[:, 0], kind="stable")]
        return decide(dots, calibration, params.disparity_px)

    return run


@case("perception.bumper_detector")
def bumper_detector() -> Result:
    import cv2

    from slsim.config import load_scene
    from slsim.perception import DetectorParams, calibration_from_scene, detect

    cv2.setNumThreads(1)
    calibration = calibration_from_scene(load_scene("scenes/bumper_night_1p2m.yaml"))
    params = DetectorParams(threshold_dn=100)
    frames = _frames(calibration)
    reference = _opencv_detector(calibration, params)
    ours = [detect(f, calibration, params=params) for f in frames]
    theirs = [reference(f) for f in frames]
    agree = sum(a.hazard == b[0] and a.rule == b[1] for a, b in zip(ours, theirs))
    t_slsim = best_of(lambda: [detect(f, calibration, params=params) for f in frames], repeat=7) / FRAMES
    t_cv = best_of(lambda: [reference(f) for f in frames], repeat=7) / FRAMES
    return Result("perception.bumper_detector", f"{1 / t_slsim:,.0f} frames/s on one core, ROI "
                  f"{calibration.roi()}; verdicts agree with OpenCV's on {agree}/{FRAMES} frames", t_slsim, t_cv,
                  "the same algorithm with OpenCV connectedComponentsWithStats")


@case("perception.pixl_calibration")
def pixl_calibration() -> Result:
    """Seed 001 Eq. 13-16 on 41 synthetic stage steps (0.2 px noise):
    Levenberg-Marquardt (gamma held) against the paper's six-dimensional
    Nelder-Mead on the same centroids."""
    import math

    from slsim.perception.pixl_calibration import fit_levenberg_marquardt, fit_nelder_mead, model_centroids

    true = np.array([0.040, 0.004, math.atan(0.04 / 0.03), math.atan(0.004 / 0.03), 0.020, math.radians(2.0)])
    steps, step_m, focal = np.arange(41), 0.5e-3, 12e-3 / 8.6e-6
    measured = model_centroids(true, steps, step_m, focal) + np.random.default_rng(1).normal(0, 0.2, (41, 2))
    start = true * np.array([1.02, 0.95, 1.01, 0.97, 1.02, 1.0])
    lm = fit_levenberg_marquardt(measured, steps, step_m, focal, start)
    nm = fit_nelder_mead(measured, steps, step_m, focal, start)
    t_lm = best_of(lambda: fit_levenberg_marquardt(measured, steps, step_m, focal, start), repeat=5)
    t_nm = best_of(lambda: fit_nelder_mead(measured, steps, step_m, focal, start), repeat=5)
    return Result("perception.pixl_calibration", f"residual {lm.residual_px:.3f} px (LM) / {nm.residual_px:.3f} px "
                  f"(Nelder-Mead); Jacobian rank {lm.rank} of 6", t_lm, t_nm, "Nelder-Mead, the paper's solver")


@case("perception.pixl_frame")
def pixl_frame() -> Result:
    """Seed 001's pipeline on one rendered 752x580 dense-grid frame (the
    shipped tilted basalt in Mars daylight): detection, Eq. 9-10
    centroids with distortion correction, identification by location maps
    and Eq. 11-12 triangulation. Baseline: OpenCV's connected components
    with statistics at the same threshold on the same difference image
    (detection and plain centroids only)."""
    import cv2

    from slsim.config import load_scene
    from slsim.perception.pixl_identify import location_maps
    from slsim.perception.pixl_ranging import measure
    from slsim.perception.pixl_spots import noise_sigma_dn
    from slsim.pipeline.pixl import PixlBench, design_calibration

    scene = load_scene("scenes/pixl_dense.yaml")
    bench = PixlBench(scene)
    frame = bench.frame(bench.home, seed=2)
    cal = design_calibration(scene, bench.camera, (0.043, 0.063), 9.0)
    maps = location_maps(cal, bench.camera)
    diff = frame.difference_dn
    m = measure(diff, bench.camera, cal, maps)
    binary = (diff > 6 * noise_sigma_dn(diff)).astype(np.uint8)
    t_slsim = best_of(lambda: measure(diff, bench.camera, cal, maps), repeat=5)
    t_cv = best_of(lambda: cv2.connectedComponentsWithStats(binary, connectivity=8), repeat=5)
    return Result("perception.pixl_frame", f"{1 / t_slsim:.0f} frames/s, {int(m.trusted.sum())} of 15 spots ranged",
                  t_slsim, t_cv, "OpenCV connected components on the same threshold")
