"""The official CoppeliaSim ZeroMQ remote-API client (PyPI `coppeliasim-zmqremoteapi-client`
2.0.4, unmodified) drives `urmotion emulate coppeliasim` end to end, as it would CoppeliaSim."""
import math

import cbor2
import numpy as np
import pytest
import zmq
from coppeliasim_zmqremoteapi_client import RemoteAPIClient

from conftest import CoppeliaSimEmulator, Server


@pytest.fixture
def emulator():
    e = CoppeliaSimEmulator("--speed", "0", "--lag", "0")
    yield e
    e.close()


def test_require_lookups_stepping_targets_and_stop(emulator):
    client = RemoteAPIClient("127.0.0.1", emulator.port)
    sim = client.require("sim")
    joints = [sim.getObject("/UR10/joint", {"index": i}) for i in range(6)]
    assert len(set(joints)) == 6 and all(isinstance(h, int) and h >= 0 for h in joints)
    assert sim.getObject("/UR10/joint", {"index": 6, "noError": True}) == -1
    with pytest.raises(Exception, match="does not exist"):
        sim.getObject("/UR5")
    with pytest.raises(Exception, match="No such function"):
        client.call("sim.noSuchFunction", [])
    assert sim.simulation_stopped == 0 and sim.simulation_advancing_running == 17

    dt = sim.getSimulationTimeStep()
    assert dt == pytest.approx(0.05)
    assert sim.setStepping(True) == 0
    sim.startSimulation()
    assert sim.getSimulationState() & sim.simulation_advancing
    start = [sim.getJointPosition(h) for h in joints]
    targets = [q + 0.01 * (i + 1) for i, q in enumerate(start)]
    for h, t in zip(joints, targets):
        sim.setJointTargetPosition(h, t)
    assert sim.getJointTargetPosition(joints[2]) == pytest.approx(targets[2])
    times = []
    for _ in range(5):
        sim.step()
        times.append(sim.getSimulationTime())
    # One dt per step, exactly as the stepping handshake promises.
    assert np.allclose(np.diff([0.0] + times), dt)
    assert np.allclose([sim.getJointPosition(h) for h in joints], targets, atol=1e-12)
    pose = sim.getObjectPose(sim.getObject("/UR10/connection"))
    assert len(pose) == 7 and math.isclose(np.linalg.norm(pose[3:]), 1.0, rel_tol=1e-12)

    assert sim.setStepping(False) == 1
    sim.stopSimulation()
    assert sim.getSimulationState() == sim.simulation_stopped
    assert sim.getSimulationTime() == 0.0
    # A stop restores the scene's initial state.
    assert np.allclose([sim.getJointPosition(h) for h in joints], start)


def test_a_protocol_1_request_gets_the_version_mismatch_reply(emulator):
    context = zmq.Context()
    socket = context.socket(zmq.REQ)
    socket.setsockopt(zmq.RCVTIMEO, 5000)
    socket.connect(emulator.endpoint)
    socket.send(cbor2.dumps({"func": "sim.getObject", "args": ["/UR10"]}))
    reply = cbor2.loads(socket.recv())
    assert reply["success"] is False
    assert "version does not match" in reply["error"]
    socket.close()
    context.term()


def test_the_service_and_the_official_client_share_the_simulation(emulator):
    from urmotion import Client

    server = Server("--backend", f"coppeliasim://127.0.0.1:{emulator.port}")
    try:
        with Client(server.grpc) as client:
            ended = client.move_and_wait([-0.5, -0.3, 0.6], duration=2.0)
            assert ended.phase == "succeeded"
            state = client.state()
        observer = RemoteAPIClient("127.0.0.1", emulator.port)
        sim = observer.require("sim")
        tip = sim.getObjectPose(sim.getObject("/UR10/connection"))
        # The simulator's tip is the service's effector point.
        assert np.allclose(tip[:3], [-0.5, -0.3, 0.6], atol=3e-4)
        assert state.backend_time == pytest.approx(state.tick * 0.05, abs=1e-9)
    finally:
        server.close()
