"""Where the rover is at each frame (slsim.pipeline.drive): the steady
drive is the path at constant speed, and seed 000's hand drive meets each
path obstacle head-on, stops with its dots on it, reverses and weaves past."""

import math

import numpy as np
import pytest

from slsim.pipeline.drive import Drive, dots_lead_m
from slsim.pipeline.traverse import frame_time_s, rover_pose
from support import load, with_overrides


def _coarse(**overrides):
    return with_overrides(load("bumper_night_1p2m").model_dump(),
                          {"world.terrain_mesh.grid_spacing_m": 0.05, **overrides})


def test_the_steady_drive_is_the_path_at_constant_speed():
    scene = _coarse(**{"traverse.drive": "steady", "traverse.turn_rate_deg_per_s": 2.0})
    drive = Drive(scene)
    for i in (0, 3, 17):
        assert drive.rover(i) == rover_pose(scene.traverse, frame_time_s(scene.traverse, i))
        assert drive.state(i).velocity_m_per_s == scene.traverse.speed_m_per_s


def test_a_hand_drive_needs_a_straight_path():
    with pytest.raises(ValueError, match="straight path"):
        _coarse(**{"traverse.drive": "hand", "traverse.turn_rate_deg_per_s": 2.0})


def test_the_hand_drive_meets_each_obstacle_head_on_reverses_and_weaves_past():
    """300 frames (about 40 m): speeds in [0, 0.2] m/s forwards and 0.1 m/s
    back, most near 10 cm/s; every stop puts the dot line inside an
    obstacle's run and is followed by a reversal, then frames beside the
    path while the dots pass it; a second drive of the scene, or frame i
    asked for alone, gives the same states."""
    scene = _coarse(**{"traverse.drive": "hand"})
    drive = Drive(scene)
    windows = [(t.enter_m, t.leave_m) for t in drive._path_targets()]
    states = [drive.state(i) for i in range(300)]
    v = np.array([s.velocity_m_per_s for s in states])
    assert v.max() <= 0.2 and v.min() >= -0.1 - 1e-12
    forward = v[v > 0]
    assert 0.07 < np.median(forward) < 0.13
    lead = dots_lead_m(scene)[1]
    stops = [i for i in range(1, 299) if states[i].velocity_m_per_s == 0 and states[i - 1].velocity_m_per_s > 0]
    assert len(stops) >= 10
    for i in stops:
        line = states[i].distance_m + lead
        assert any(a <= line <= b for a, b in windows), i
        after = states[i + 1:i + 6]
        assert any(s.velocity_m_per_s < 0 for s in after)  # it reverses
        assert any(s.lateral_m != 0 for s in states[i + 1:i + 8])  # then weaves
    assert states[150] == Drive(scene).state(150)


@pytest.mark.render
@pytest.mark.slow
def test_the_hand_drive_sees_obstacles_in_longer_runs_than_the_steady_drive(renderer):
    """Labels only, 300 frames each (measured: runs of 3.1 frames against
    2.6, transitions 6.7 % of frames against 13.7 %): meeting obstacles
    head-on and stopping gives longer runs of obstacle frames and fewer
    frames at an obstacle's edge than driving straight through them, at
    about the same share of obstacle frames."""
    from slsim.pipeline.dataset import DatasetRequest, FrameMaker

    stats = {}
    for drive in ("steady", "hand"):
        scene = _coarse(**{"traverse.drive": drive, "world.rocks": [], "world.rock_field.density_per_m2": 0.0})
        maker = FrameMaker(scene, DatasetRequest(frames=300))
        flags, edges = [], []
        for i in range(300):
            maker.enter(maker.segment_of(i))
            label, transition = maker.paper_label(maker.rover(i))
            flags.append(label.hazard)
            edges.append(transition)
        f = np.array(flags, int)
        bounds = np.flatnonzero(np.diff(np.concatenate([[0], f, [0]])))
        stats[drive] = (f.mean(), float(np.mean(bounds[1::2] - bounds[::2])), float(np.mean(edges)))
    (share_s, run_s, edge_s), (share_h, run_h, edge_h) = stats["steady"], stats["hand"]
    assert run_h > 1.1 * run_s and edge_h < 0.7 * edge_s, stats
    assert abs(share_h - share_s) < 0.1 and math.isfinite(run_h)
