"""Two robots in one world, and the real-time clock."""

from __future__ import annotations

import math

import pytest

from ais.client import IrProxy, PlayerClient, Position2dProxy, SonarProxy
from ais.server.hosting import robot_specs

from netutil import serving


def test_two_robots_in_one_world_are_both_controllable():
    with serving(["pioneer", "epuck"]) as node, PlayerClient(node.endpoints[0], timeout_s=10.0) as client:
        assert sorted(r.name for r in client.world_info().robots) == ["epuck", "pioneer"]
        pioneer = Position2dProxy(client, robot="pioneer")
        epuck = Position2dProxy(client, robot="epuck")
        ir = IrProxy(client, robot="epuck")
        sonar = SonarProxy(client, robot="pioneer")
        for _ in range(10):
            pioneer.set_speed(0.3, 0.0)
            epuck.set_speed(0.0, 1.0)
            client.read()
        assert math.hypot(pioneer.x, pioneer.y) > 0.15 and abs(pioneer.yaw) < 0.05
        assert math.hypot(epuck.x, epuck.y) < 0.01 and epuck.yaw > 0.5
        assert ir.count == len(ir.raw) == len(ir.poses) == 8
        assert ir[0] == ir.ranges[0]
        assert sonar.count == 16
        assert set(client.task_state("epuck").model_dump()) >= {"pose", "contacts"}


def test_robot_names_must_be_distinct():
    with pytest.raises(ValueError, match="two robots named 'pioneer'"):
        robot_specs(["pioneer", "pioneer"])
    assert [s.name for _, s in robot_specs(["pioneer", "pioneer"], names=["a", "b"])] == ["a", "b"]


def test_real_time_clock_ticks_and_time_increases():
    with serving(lockstep=False, speed=20.0) as node, PlayerClient(node.endpoints[0], timeout_s=10.0) as client:
        assert not client.lockstep
        pos = Position2dProxy(client, robot="pioneer")
        times, seqs = [], []
        for _ in range(5):
            client.read()
            times.append(client.time_s)
            seqs.append(client.seq)
        assert all(b > a for a, b in zip(times, times[1:])), times
        assert all(b > a for a, b in zip(seqs, seqs[1:])), seqs
        assert pos.stamp is not None and pos.stamp.seq == seqs[-1]
        assert node.stats.ignored_steps == 0


def test_world_map_is_the_layout_of_the_current_seed() -> None:
    with serving(world="W3", seed=4) as node, PlayerClient(node.endpoints[0], timeout_s=10.0) as client:
        Position2dProxy(client, robot="pioneer").take_control()  # the holder steps a lockstep world
        a = client.world_map()
        assert (a.world, a.size_m) == ("W3", (9.0, 9.0))
        assert len(a.segments_m) == len(a.kinds) == len(a.colors)
        assert {k.value for k in a.kinds} == {"wall", "obstacle", "block"} and a.block_center_m is not None
        assert a.colors[a.kinds.index(next(k for k in a.kinds if k.value == "block"))] == 0xFF0000
        client.reset(5)
        b = client.world_map()
        assert b.segments_m != a.segments_m  # the seed redraws the boxes and the block
        client.read()
        ts = client.task_state("pioneer")
        assert abs(ts.pose.x - b.starts[0].x) < 0.1 and abs(ts.pose.y - b.starts[0].y) < 0.1
