"""The host without the simulator: a driver that owns no world, served by a real node over
real Zenoh and driven by PlayerClient and the proxies."""

from __future__ import annotations

import pytest
from netutil import hosting
from worldless import RANGES_M, Worldless

from ais.client import PlayerClient, Position2dProxy, SonarProxy
from ais.client.errors import RequestFailed
from ais.server.host import DeviceHost
from ais.server.node import Node


def test_a_worldless_driver_is_hosted_and_driven() -> None:
    drv = Worldless()
    with hosting(DeviceHost([drv]), speed=10.0) as node, PlayerClient(node.endpoints[0], timeout_s=10.0) as client:
        info = client.world_info()
        assert info.world is None and info.task is None and info.seed is None
        assert [r.driver for r in info.robots] == ["worldless"]
        assert not client.lockstep
        pos = Position2dProxy(client, robot="bot")
        sonar = SonarProxy(client, robot="bot")
        assert pos.request_geom().max_speed_mps == 1.0  # the driver answers its own requests
        assert sonar.request_geom().max_range_m == 5.0
        client.read()
        assert client.task_state("bot") is None  # no world: no ground truth in the frame
        assert list(sonar.ranges) == RANGES_M
        pos.set_speed(0.5, 0.0)
        t0 = client.time_s
        while client.time_s < t0 + 1.0:
            client.read()
        assert pos.x > 0.2 and abs(pos.y) < 1e-9 and pos.xspeed == 0.5
        pos.set_odometry(3.0, 4.0, 0.0)
        client.read()
        client.read()
        assert pos.x >= 3.0 and pos.y == 4.0
        with pytest.raises(RequestFailed, match="no world"):
            client.reset(1)
        with pytest.raises(RequestFailed, match="no world"):
            client.world_map()  # nothing to draw a trajectory over
        pos.set_speed(5.0, 0.0)  # the driver refuses it; the host counts it and goes on
        client.read()
        client.read()
        assert client.server_stats().bad_commands == 1
        assert pos.xspeed == 0.5
    assert drv.closed and drv.v == 0.0  # the host stopped the base, then closed the driver


def test_lockstep_needs_a_world() -> None:
    with pytest.raises(ValueError, match="owns a world"):
        Node(DeviceHost([Worldless()]), lockstep=True)


def test_two_drivers_may_not_offer_one_device() -> None:
    with pytest.raises(ValueError, match="offered by two drivers"):
        DeviceHost([Worldless("a"), Worldless("a")])
