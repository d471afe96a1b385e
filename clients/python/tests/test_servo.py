"""Servo: following, clamping, the deadman, and the end of the stream."""
import time

import numpy as np
from conftest import wait_for_state

from urmotion import JointVelocities, Twist


def test_servo_clamps_and_the_stream_ending_rests_the_arm(client):
    def commands():
        for _ in range(25):  # 0.5 s at 50 Hz; joint 1 asked for 4 rad/s (limit 2.09; above 2x it is refused)
            yield JointVelocities([4.0, 0, 0, 0, 0, 0])
            time.sleep(0.02)

    replies = list(client.servo(commands()))
    servoing = [r for r in replies if r.state.mode == "servoing"]
    assert servoing, "the arm followed the commands"
    assert any(r.clamped for r in servoing)
    assert all(r.state.commanded_velocities[0] <= 2.0944 + 1e-9 for r in servoing)
    state = wait_for_state(client, lambda s: s.mode == "idle")
    assert np.all(state.commanded_velocities == 0)
    assert state.joints[0] > 0.5  # it did turn: up to 2.09 rad/s (ramped at 5 rad/s²) for ~0.5 s


def test_deadman_rests_a_quiet_client(client):
    def commands():
        yield Twist(linear=[0.02, 0.0, 0.0])
        time.sleep(0.6)  # quiet for far more than the 100 ms deadman
        yield Twist(linear=[0.0, 0.0, 0.0])

    states = []
    for reply in client.servo(commands()):
        states.append((time.monotonic(), reply.state.mode, np.abs(reply.state.commanded_velocities).max()))
    modes = [m for _, m, _ in states]
    assert "servoing" in modes
    # While the client was quiet the arm came to rest (stopping, then idle).
    assert "idle" in modes or "stopping" in modes, modes
    assert client.state().mode == "idle"


def test_a_move_is_refused_while_servoing(client):
    from urmotion import UrmotionError

    def commands():
        for _ in range(20):
            yield Twist(linear=[0.0, 0.01, 0.0])
            time.sleep(0.02)

    replies = client.servo(commands())
    next(replies)
    try:
        list(client.move([-0.6, -0.3, 0.6], 2.0))
        raise AssertionError("a move while servoing must be refused")
    except UrmotionError as refusal:
        assert refusal.code == "busy"
    for _ in replies:
        pass
