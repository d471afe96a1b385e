"""The tool, the payload, the inverse kinematics and pose goals through the Python client,
against the real server (gRPC)."""
import numpy as np
import pytest

from urmotion import UrmotionError

TCP = [0.0, 0.0, 0.2, 0.0, 0.0, 0.0]


def test_a_tcp_makes_the_state_pose_the_tools_and_is_refused_while_moving(client):
    flange = client.state().pose
    robot = client.set_tcp(TCP)
    np.testing.assert_allclose(robot["tcp"], TCP)
    assert robot["calibration"]["source"] == "nominal"
    tool = client.state().pose
    np.testing.assert_allclose(tool.position, flange.position + 0.2 * flange.rotation[:, 2], atol=1e-12)
    np.testing.assert_allclose(client.forward_kinematics(client.state().joints, tcp=TCP).position,
                               tool.position, atol=1e-12)
    moving = client.move(tool.position + [0.0, 0.1, 0.0], 2.0)
    assert next(moving).kind == "accepted"
    with pytest.raises(UrmotionError) as refused:
        client.set_tcp([0.0, 0.0, 0.1, 0.0, 0.0, 0.0])
    assert refused.value.code == "busy"
    ended = [f for f in moving if f.kind == "ended"][0]
    assert ended.move.phase == "succeeded"
    np.testing.assert_allclose(client.robots()[0]["tcp"], TCP)


def test_a_payload_is_checked_against_the_rating(client):
    robot = client.set_payload(2.0, [0.0, 0.0, 0.05])
    assert robot["payload"]["mass"] == 2.0 and robot["rated_payload_kg"] == 10.0
    with pytest.raises(UrmotionError) as refused:
        client.set_payload(11.0)
    assert refused.value.code == "invalid_request" and "10 kg" in refused.value.detail
    assert client.robots()[0]["payload"]["mass"] == 2.0


def test_inverse_kinematics_returns_every_solution_exactly(client):
    q = [0.3, -1.2, 1.4, -1.7, -1.3, 0.4]
    pose = client.forward_kinematics(q, tcp=TCP)
    solutions = client.inverse_kinematics(pose, tcp=TCP, near=q)
    assert len(solutions) == 8
    np.testing.assert_allclose(solutions[0]["joints"], q, atol=1e-9)
    assert solutions[0]["configuration"] == {"shoulder": "left", "elbow": "up", "wrist": "not_flipped"}
    for s in solutions:
        back = client.forward_kinematics(s["joints"], tcp=TCP)
        np.testing.assert_allclose(back.position, pose.position, atol=1e-10)
        np.testing.assert_allclose(back.rotation, pose.rotation, atol=1e-10)
    with pytest.raises(UrmotionError) as refused:
        client.inverse_kinematics([3.0, 0.0, 0.5])
    assert refused.value.code == "unreachable_target" and "out of reach" in refused.value.detail


def test_joint_moves_to_a_pose_and_relative_moves(client):
    start = client.state()
    target = {"position": [-0.6, -0.25, 0.45], "rotation_vector": start.pose.rotation_vector}
    done = client.joint_move_and_wait(None, 2.0, pose=target)
    assert done.phase == "succeeded" and done.kind == "joint"
    np.testing.assert_allclose(client.state().pose.position, target["position"], atol=2e-3)
    here = client.state().pose
    # 3 cm along the tool's own z (down, at this orientation).
    done = client.move_and_wait([0.0, 0.0, 0.03], 1.0, frame="tool", relative=True)
    assert done.phase == "succeeded"
    np.testing.assert_allclose(client.state().pose.position, here.position + 0.03 * here.rotation[:, 2], atol=3e-4)
    before = client.state().joints
    assert client.joint_move_and_wait([0.0, 0.0, 0.0, 0.0, 0.0, 0.2], 1.0, relative=True).phase == "succeeded"
    np.testing.assert_allclose(client.state().joints - before, [0, 0, 0, 0, 0, 0.2], atol=2e-3)
