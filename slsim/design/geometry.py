"""Closed-form virtual-bumper geometry ([SEED000] Sec III, Eq. 5-10).

Symbols: r slant range [m], b baseline [m], f focal length [m] (or in
pixels, f_px = f / pixel pitch), theta the rig pitch from the downward
vertical (see :class:`slsim.config.models.Rig`), gamma the inter-beam
angle [rad], w the swath width [m].
"""

from __future__ import annotations

import math

# Eq. 7-8 live with the other triangulation the detector needs too.
from slsim.physics.triangulation import height_change_m, min_disparity_px, range_change_m  # noqa: F401


def focal_length_px(focal_length_m: float, pixel_pitch_m: float) -> float:
    """Focal length expressed in pixels, f / p."""
    return focal_length_m / pixel_pitch_m


def pixel_footprint_m2(slant_range_m: float, focal_px: float) -> float:
    """[SEED000] Eq. 5: S(r) = r^2 / f^2, ground area seen by one pixel
    (on a plane normal to the line of sight), f in pixels."""
    return slant_range_m**2 / focal_px**2


def ground_distance_m(slant_range_m: float, pitch_deg: float) -> float:
    """Distance on the ground ahead of the sensor where the dots land,
    r sin(theta) ([SEED000] text of Eq. 9)."""
    return slant_range_m * math.sin(math.radians(pitch_deg))


def stop_distance_m(speed_m_per_s: float, frame_rate_hz: float, processing_latency_s: float,
                    braking_distance_m: float) -> float:
    """d_stop of [SEED000] Eq. 6: travel during one frame interval (image
    acquisition) and processing, plus the braking distance."""
    return speed_m_per_s * (1.0 / frame_rate_hz + processing_latency_s) + braking_distance_m


def eq6_look_ahead_m(slant_range_m: float, pitch_deg: float) -> float:
    """Left side of [SEED000] Eq. 6 as printed, r tan(theta)."""
    return slant_range_m * math.tan(math.radians(pitch_deg))


def beams_for_swath(swath_width_m: float, slant_range_m: float, inter_beam_angle_rad: float) -> float:
    """[SEED000] Eq. 9: N = (2 / gamma) atan((w / 2) / r) + 1 (not rounded)."""
    return 2.0 / inter_beam_angle_rad * math.atan(swath_width_m / 2.0 / slant_range_m) + 1.0


def dot_spacing_px(inter_beam_angle_rad: float, focal_px: float) -> float:
    """Neutral image spacing of neighbouring dots, f tan(gamma) [px].

    [SEED000] Eq. 10 (w / N > dd) read in the image: the spacing between
    neighbouring dots must exceed the minimum disparity, or a shifted dot
    cannot be told from its neighbour.
    """
    return focal_px * math.tan(inter_beam_angle_rad)
