"""Traverse poses: the path, the terrain under the wheels, the posed rig."""

import math

import numpy as np
import pytest

from slsim.config.models import Traverse
from slsim.pipeline.traverse import RoverPose, frame_time_s, path_point, posed_rig, rover_pose


def test_straight_path_runs_along_the_heading():
    tr = Traverse(speed_m_per_s=0.1, frame_rate_hz=0.5, heading_deg=30.0)
    pose = rover_pose(tr, frame_time_s(tr, 5))  # 10 s, 1 m
    # Heading 30 deg counter-clockwise from +y: towards -x.
    assert (pose.x_m, pose.y_m) == pytest.approx((-math.sin(math.radians(30)), math.cos(math.radians(30))))
    assert pose.heading_deg == 30.0 and pose.pitch_deg == pose.roll_deg == 0.0


def test_constant_turn_is_a_circle_of_radius_v_over_omega():
    """Left turn at 6 deg/s and 0.1 m/s: radius 0.955 m. After 15 s the
    rover has turned 90 deg; it stands one radius left and one ahead of the
    start, and the path length equals v t (measured by fine chords)."""
    tr = Traverse(speed_m_per_s=0.1, turn_rate_deg_per_s=6.0)
    radius = 0.1 / math.radians(6.0)
    end = rover_pose(tr, 15.0)
    assert (end.x_m, end.y_m) == pytest.approx((-radius, radius), rel=1e-12)
    assert end.heading_deg == pytest.approx(90.0)
    pts = np.array([path_point(tr, d)[0] for d in np.linspace(0, 1.5, 3001)])
    assert np.linalg.norm(np.diff(pts, axis=0), axis=1).sum() == pytest.approx(1.5, rel=1e-6)
    centre = np.array([-radius, 0.0])
    np.testing.assert_allclose(np.linalg.norm(pts - centre, axis=1), radius, rtol=1e-12)


def test_waypoints_are_followed_at_constant_speed():
    tr = Traverse(speed_m_per_s=0.1, waypoints_m=[(0.0, 1.0), (1.0, 1.0)])
    xy, heading = path_point(tr, 1.5)
    assert tuple(xy) == pytest.approx((0.5, 1.0)) and heading == pytest.approx(-90.0)  # towards +x
    xy, heading = path_point(tr, 0.4)
    assert tuple(xy) == pytest.approx((0.0, 0.4)) and heading == pytest.approx(0.0)


@pytest.mark.parametrize("heading_deg", [0.0, 35.0, -120.0])
def test_wheels_on_a_plane_put_the_rover_on_its_normal(heading_deg):
    """On the plane z = a x + b y + c the body's up axis is the plane's
    normal, its forward axis lies in the plane along the heading, and the
    reference point is on the plane (exact for a plane)."""
    a, b, c = 0.12, -0.2, 0.05
    tr = Traverse(speed_m_per_s=0.1, heading_deg=heading_deg, wheelbase_m=0.7, track_m=0.5)
    pose = rover_pose(tr, 3.0, ground=lambda x, y: a * x + b * y + c)
    rot = pose.rotation()
    normal = np.array([-a, -b, 1.0]) / math.sqrt(a * a + b * b + 1)
    np.testing.assert_allclose(rot[:, 2], normal, atol=1e-12)
    forward = rot[:, 1]
    h = math.radians(heading_deg)
    horizontal = forward[:2] / np.linalg.norm(forward[:2])
    np.testing.assert_allclose(horizontal, [-math.sin(h), math.cos(h)], atol=1e-12)
    assert forward @ normal == pytest.approx(0.0, abs=1e-12)
    assert pose.z_m == pytest.approx(a * pose.x_m + b * pose.y_m + c, abs=1e-12)


def test_posed_rig_is_a_rigid_motion(scene_kit):
    from slsim.rig import rig_pose
    from slsim.config.adapters import rig_mount

    body = rig_pose(rig_mount(scene_kit.load("bumper_night_1p2m").rig))
    rover = RoverPose(0.3, 1.2, 0.05, heading_deg=25.0, pitch_deg=4.0, roll_deg=-3.0)
    world = posed_rig(body, rover)
    np.testing.assert_allclose(world.camera_to_rover.T @ world.camera_to_rover, np.eye(3), atol=1e-12)
    assert np.linalg.norm(world.projector_position_m - world.camera_position_m) == pytest.approx(
        np.linalg.norm(body.projector_position_m - body.camera_position_m), rel=1e-12)
    # The camera keeps its height above the wheels' plane, along the body's up axis.
    up = rover.rotation()[:, 2]
    assert (world.camera_position_m - rover.position_m) @ up == pytest.approx(body.camera_position_m[2])


@pytest.mark.render
def test_a_rover_on_a_slope_sees_what_it_sees_on_the_flat(renderer, scene_kit):
    """The rig follows the ground: a rover standing on a 12 deg slope (flat
    world) sees its dots at the very pixels it sees them on level ground."""
    from slsim.render.raycast import cast_dots
    from slsim.rig import rig_pose
    from slsim.config.adapters import rig_mount
    from slsim.world import build_world, ground_height

    level = scene_kit.variant("bumper_night_1p2m")
    sloped = scene_kit.variant("bumper_night_1p2m", **{"terrain.slope_deg": 12.0, "terrain.slope_azimuth_deg": 40.0,
                                                       "traverse.heading_deg": 20.0})
    rs0, rs1 = scene_kit.build(level), scene_kit.build(sloped)
    rover = rover_pose(sloped.traverse, 0.0, ground=ground_height(sloped, build_world(sloped)))
    assert abs(rover.pitch_deg) > 1 and abs(rover.roll_deg) > 1
    rs1.set_pose(posed_rig(rig_pose(rig_mount(sloped.rig)), rover))
    d0 = cast_dots(rs0, rs0.projectors["laser_laser"])
    d1 = cast_dots(rs1, rs1.projectors["laser_laser"])
    assert d0.visible.all() and d1.visible.all()
    np.testing.assert_allclose(d1.pixel_uv, d0.pixel_uv, atol=1e-3)
    np.testing.assert_allclose(d1.range_m, d0.range_m, rtol=1e-6)
