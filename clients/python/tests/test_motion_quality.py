"""Time-optimal timing, waypoints and the conditioning telemetry, from Python over gRPC."""
import numpy as np
import pytest

from urmotion import UrmotionError


def test_speed_scale_times_the_move_and_half_takes_twice_as_long(client):
    target = client.state().pose.position + np.array([0.15, 0.0, -0.1])
    full = client.dry_run(target, speed_scale=1.0)
    half = client.dry_run(target, speed_scale=0.5)
    assert full.ok and half.ok
    assert full.timing == "speed_scale"
    assert half.duration == pytest.approx(2 * full.duration, rel=1e-9)
    assert full.optimal_duration is not None and full.optimal_duration <= full.duration
    assert np.all(full.peak_joint_acceleration <= full.acceleration_limit)
    items = list(client.move(target, speed_scale=0.5, rate=50))
    accepted, ended = items[0].move, items[-1].move
    assert accepted.duration == pytest.approx(half.duration, rel=1e-6)
    assert ended.phase == "succeeded", ended
    robot = client.robots()[0]
    assert ended.final_position_error <= robot["default_tolerance"]["position"] == robot["repeatability"]
    np.testing.assert_allclose(robot["acceleration_limits"], [5.0] * 6)
    with pytest.raises(UrmotionError) as refused:
        client.dry_run(target, duration=2.0, speed_scale=0.5)
    assert refused.value.code == "invalid_request" and "not more than one" in refused.value.detail


def test_a_path_through_waypoints_reports_the_segment_it_approaches(client):
    start = client.state().pose.position
    waypoints = [start + [0.1, 0.0, 0.0], start + [0.1, 0.1, 0.0], start + [0.0, 0.1, -0.05]]
    items = list(client.move(waypoints=waypoints, blend_radius=0.02, speed_scale=0.8, rate=100))
    assert items[-1].move.phase == "succeeded", items[-1].move
    segments = [i.progress.segment for i in items if i.kind == "progress" and i.progress.phase == "running"]
    assert segments == sorted(segments) and segments[0] == 0 and segments[-1] == 2 and 1 in segments
    np.testing.assert_allclose(client.state().pose.position, waypoints[-1], atol=1e-4)
    q = client.state().joints
    ended = client.joint_move_and_wait(waypoints=[q + [0.2, 0, 0, 0, 0, 0], q], blend_radius=0.05, speed_scale=1.0)
    assert ended.phase == "succeeded"


def test_state_carries_the_conditioning(client):
    state = client.state()
    assert state.manipulability > 0 and state.sigma_min > 0
    assert state.damping == 0.01 and state.speed_fraction == 1.0
    ended = client.move_and_wait(state.pose.position + [0.05, 0, 0], speed_scale=1.0,
                                 gains={"damping_mode": "adaptive"})
    assert ended.phase == "succeeded"
    with pytest.raises(UrmotionError) as refused:
        client.move_and_wait(state.pose.position, speed_scale=1.0, gains={"damping_mode": "fancy"})
    assert "damping_mode" in refused.value.detail
