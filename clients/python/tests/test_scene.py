"""The scene through the Python clients (gRPC), against the real server: objects in and out,
the check, a move refused naming what it would run into, and a planned one around it."""
import asyncio

import numpy as np
import pytest

from urmotion import UrmotionError
from urmotion.aio import AsyncClient


def _box(name, position, size=(0.08, 0.08, 0.08)):
    return {"name": name, "type": "box", "size": list(size), "pose": {"position": list(position)}}


def test_a_box_in_the_way_refuses_the_move_naming_it_and_removing_it_lets_it_run(client):
    start = client.state().pose.position
    goal = start + [0.0, 0.3, 0.0]
    scene = client.add_object(_box("fixture", start + [0.0, 0.15, 0.0]))
    assert [o["name"] for o in scene["objects"]] == ["floor", "fixture"]
    with pytest.raises(UrmotionError) as refused:
        client.move_and_wait(goal, speed_scale=0.5)
    assert refused.value.code == "collision"
    assert "box 'fixture'" in refused.value.detail
    np.testing.assert_allclose(client.state().pose.position, start, atol=1e-9)
    prediction = client.dry_run(goal, speed_scale=0.5)
    assert not prediction.ok and prediction.code == "collision"
    client.remove_object("fixture")
    prediction = client.dry_run(goal, speed_scale=0.5)
    assert prediction.ok and prediction.clearance["distance"] > 0.01
    assert client.move_and_wait(goal, speed_scale=0.5).phase == "succeeded"
    assert client.state().clearance["distance"] > 0.01


def test_the_check_and_bad_objects(client):
    check = client.check([1.843, 0.131, 2.812, 0.199, 2.87, -1.571])
    assert check["in_collision"] and len(check["shapes"]) == 10
    assert client.check()["in_collision"] is False
    with pytest.raises(UrmotionError) as refused:
        client.add_object({"name": "a", "type": "sphere", "radius": -1.0})
    assert refused.value.code == "invalid_request" and "radius" in refused.value.detail
    with pytest.raises(UrmotionError) as missing:
        client.remove_object("nothing")
    assert missing.value.code == "not_found"
    scene = client.set_scene([], padding=0.02)
    assert scene["objects"] == [] and scene["padding"] == 0.02


def test_a_planned_joint_move_goes_around_the_wall_asyncio(server):
    async def run():
        async with AsyncClient(server.grpc, robot="ur10") as c:
            home = (await c.state()).joints
            mid = home.copy()
            mid[0] = 0.6
            wall = (await c.forward_kinematics(mid)).position
            await c.add_object(_box("wall", wall, size=(0.3, 0.3, 0.3)))
            goal = home.copy()
            goal[0] = 1.2
            with pytest.raises(UrmotionError) as refused:
                await c.joint_move_and_wait(goal, speed_scale=0.5)
            assert refused.value.code == "collision"
            ended = await c.joint_move_and_wait(goal, speed_scale=0.5, avoid_collisions=True, seed=3)
            assert ended.phase == "succeeded"
            assert (await c.check())["in_collision"] is False
    asyncio.run(run())
