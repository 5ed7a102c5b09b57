"""Where a traverse drives: the rover's path over the world, in closed form.

The *world* frame is the scene's rover frame at frame 0 (x right, y
forward, z up). Headings are counter-clockwise from +y seen from above,
like ``Rig.yaw_deg``. A path starts at the origin and is either the
polyline through ``traverse.waypoints_m`` (continued straight beyond the
last one) or an arc of constant turn rate (a straight line at 0 deg/s).
"""

from __future__ import annotations

import math

import numpy as np

from slsim.config.models import Traverse


def forward(heading_deg: float) -> np.ndarray:
    """Unit horizontal direction of travel at ``heading_deg``."""
    h = math.radians(heading_deg)
    return np.array([-math.sin(h), math.cos(h)])


def _polyline(traverse: Traverse) -> np.ndarray:
    return np.vstack([[0.0, 0.0], np.asarray(traverse.waypoints_m, float)])


def _turn_radius_m(traverse: Traverse) -> float:
    """Signed radius v / omega of the constant-turn path (inf: straight)."""
    omega = math.radians(traverse.turn_rate_deg_per_s)
    if omega == 0 or traverse.speed_m_per_s == 0:
        return math.inf
    return traverse.speed_m_per_s / omega


def path_point(traverse: Traverse, distance_m: float) -> tuple[np.ndarray, float]:
    """Horizontal position (x, y) [m] and heading [deg] after driving
    ``distance_m`` along the traverse's path."""
    if traverse.waypoints_m:
        points = _polyline(traverse)
        seg = np.diff(points, axis=0)
        lengths = np.linalg.norm(seg, axis=1)
        ends = np.cumsum(lengths)
        k = min(int(np.searchsorted(ends, distance_m, side="right")), len(seg) - 1)
        start = ends[k] - lengths[k]
        direction = seg[k] / lengths[k]
        heading = math.degrees(math.atan2(-direction[0], direction[1]))
        return points[k] + (distance_m - start) * direction, heading
    h0, radius = traverse.heading_deg, _turn_radius_m(traverse)
    if math.isinf(radius):
        return distance_m * forward(h0), h0
    # A circular arc of radius v / omega, turning left for omega > 0.
    turned = distance_m / radius  # [rad]
    position = radius * (math.sin(turned) * forward(h0) + (1 - math.cos(turned)) * forward(h0 + 90.0))
    return position, h0 + math.degrees(turned)


def _distance_to_segments(xy: np.ndarray, a: np.ndarray, b: np.ndarray, last_is_ray: bool) -> np.ndarray:
    """Distance from points ``xy`` (N, 2) to segments a[k] -> b[k]; the last
    one runs on beyond b when ``last_is_ray``."""
    best = np.full(len(xy), np.inf)
    for k, (p, q) in enumerate(zip(a, b)):
        d = q - p
        t = ((xy - p) @ d) / float(d @ d)
        upper = np.inf if (last_is_ray and k == len(a) - 1) else 1.0
        t = np.clip(t, 0.0, upper)
        best = np.minimum(best, np.linalg.norm(xy - (p + t[:, None] * d), axis=1))
    return best


def distance_to_path_m(traverse: Traverse, xy_m: np.ndarray) -> np.ndarray:
    """Horizontal distance [m] from world points ``xy_m`` (N, 2) to the
    whole (endless) path: exact for all three kinds of path."""
    xy = np.atleast_2d(np.asarray(xy_m, float))
    if traverse.waypoints_m:
        pts = _polyline(traverse)
        return _distance_to_segments(xy, pts[:-1], pts[1:], last_is_ray=True)
    h0, radius = traverse.heading_deg, _turn_radius_m(traverse)
    if math.isinf(radius):
        return _distance_to_segments(xy, np.zeros((1, 2)), forward(h0)[None], last_is_ray=True)
    centre = radius * forward(h0 + 90.0)
    return np.abs(np.linalg.norm(xy - centre, axis=1) - abs(radius))


def path_right(traverse: Traverse, xy_m: np.ndarray) -> np.ndarray:
    """Unit horizontal vectors (N, 2) pointing to the right of the path's
    direction of travel at the path point nearest each of ``xy_m``."""
    xy = np.atleast_2d(np.asarray(xy_m, float))
    if traverse.waypoints_m:
        pts = _polyline(traverse)
        a, b = pts[:-1], pts[1:]
        best, right = np.full(len(xy), np.inf), np.zeros_like(xy)
        for k, (p, q) in enumerate(zip(a, b)):
            d = q - p
            t = np.clip(((xy - p) @ d) / float(d @ d), 0.0, np.inf if k == len(a) - 1 else 1.0)
            dist = np.linalg.norm(xy - (p + t[:, None] * d), axis=1)
            closer = dist < best
            best = np.where(closer, dist, best)
            right[closer] = np.array([d[1], -d[0]]) / np.linalg.norm(d)
        return right
    h0, radius = traverse.heading_deg, _turn_radius_m(traverse)
    if math.isinf(radius):
        return np.repeat(forward(h0 - 90.0)[None], len(xy), 0)
    centre = radius * forward(h0 + 90.0)
    out = (xy - centre) / np.linalg.norm(xy - centre, axis=1, keepdims=True)
    # Turning left (radius > 0) the centre lies to the left: right points away from it.
    return out if radius > 0 else -out
