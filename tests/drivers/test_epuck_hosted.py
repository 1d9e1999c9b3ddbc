"""The epuck driver hosted by a real aisd node with no world, over a real pty to the emulated
e-puck: IR raw and ranges, wheel speeds, odometry, and the camera over the link."""

from __future__ import annotations

import numpy as np
import pytest
from netutil import hosting, read_until

from ais.client import BlobfinderProxy, IrProxy, PlayerClient, Position2dProxy
from ais.client.controller.profile import choose_profile
from ais.drivers.description import resolve_robot
from ais.drivers.epuck.emulator import EpuckEmulator
from ais.drivers.ir_table import distance_from_raw
from ais.drivers.robot_backend import KinematicBackend, box_walls
from ais.server.hosting import open_host

EPUCK = resolve_robot("epuck")
IR = EPUCK.rangers[0]
WAIT_S = 10.0


@pytest.mark.parametrize("binary", ["true", "false"])
def test_hosted_epuck_serves_ir_position_and_link_camera(binary: str) -> None:
    # 4 cm from the red east wall, facing it: the front sensors read it, the camera sees it.
    backend = KinematicBackend(EPUCK, walls=box_walls(0.5, 0.5), wall_rgb=[0xB4B4B4, 0xFF0000, 0xB4B4B4, 0xB4B4B4],
                               start=(0.5 - 0.030 - 0.04, 0.25, 0.0))
    with EpuckEmulator(backend) as emu:
        host = open_host(["epuck"], ["epuck"], driver_options={
            "epuck": {"device": emu.path, "camera": "link", "binary": binary, "image_every": "2"}})
        with hosting(host) as node, PlayerClient(node.endpoints[0], timeout_s=WAIT_S) as client:
            (rinfo,) = client.world_info().robots
            assert rinfo.driver == "epuck" and choose_profile(rinfo.platform, rinfo.driver).name == "epuck"
            ir = IrProxy(client, robot="epuck")
            pos = Position2dProxy(client, robot="epuck")
            blobs = BlobfinderProxy(client, robot="epuck")
            client.read()
            raw = np.array(ir.raw)
            assert raw.tolist() == np.round(backend.read().ir_raw).tolist()
            assert np.allclose(ir.ranges, distance_from_raw(IR, raw))
            assert raw[0] > 150 and raw[3] < 100  # front sees the wall, rear nothing
            assert read_until(client, lambda: blobs.count > 0)
            assert blobs[0].color == 0xFF0000 and (blobs.width, blobs.height) == (40, 40)
            pos.set_speed(-0.05, 0.0)  # motors off after connect: the wheels stay
            assert read_until(client, lambda: True, 5) and emu.speeds == (0, 0)
            pos.set_motor_enable(True)  # the position2d motor_power request, as aisc run sends it
            pos.set_speed(-0.05, 0.0)  # back away from the wall
            assert emu.wait_until(lambda: emu.speeds[0] < 0, WAIT_S)
            assert read_until(client, lambda: pos.x < -0.02)
            assert read_until(client, lambda: abs(pos.xspeed + 0.05) < 0.002)  # measured by the counters
            assert read_until(client, lambda: ir.raw[0] < raw[0])  # further from it now
        assert emu.speeds == (0, 0)  # the host stopped the wheels at shutdown
