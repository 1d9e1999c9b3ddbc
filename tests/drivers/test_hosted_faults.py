"""One aisd hosting a Pioneer (p2os) and an e-puck (epuck), each on its own pty, with real
Zenoh on loopback: the Pioneer's line stalls for 5 s. The server keeps serving, the e-puck keeps
driving and reporting, a request to the failed Pioneer is refused with the driver's reason,
and the Pioneer is back by itself when the line carries again."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner
from netutil import hosting, read_until

from ais.client import PlayerClient, Position2dProxy
from ais.client.cli import app
from ais.client.errors import DeviceFault
from ais.drivers.description import resolve_robot
from ais.drivers.epuck.emulator import EpuckEmulator
from ais.drivers.p2os.emulator import P2OSEmulator
from ais.drivers.robot_backend import KinematicBackend, box_walls
from ais.server.hosting import open_host

WAIT_S = 10.0


def _faulted_read(client: PlayerClient, periods: int = 100) -> DeviceFault | None:
    """The DeviceFault a read raises within ``periods`` reads, or None."""
    for _ in range(periods):
        try:
            client.read()
        except DeviceFault as exc:
            return exc
    return None


@pytest.mark.slow
def test_a_stalled_pioneer_leaves_the_server_and_the_epuck_working() -> None:
    pb = KinematicBackend(resolve_robot("pioneer"), start=(2.0, 2.0, 0.0))
    eb = KinematicBackend(resolve_robot("epuck"), walls=box_walls(3.0, 3.0), start=(0.5, 1.5, 0.0))
    with P2OSEmulator(pb) as pemu, EpuckEmulator(eb) as eemu:
        host = open_host(["pioneer", "epuck"], ["p2os", "epuck"],
                         driver_options={"p2os": {"device": pemu.path}, "epuck": {"device": eemu.path}})
        p2os = next(d for d in host.drivers if d.robots[0].name == "pioneer")
        with hosting(host) as node, PlayerClient(node.endpoints[0], timeout_s=WAIT_S) as client, \
                PlayerClient(node.endpoints[0], timeout_s=WAIT_S) as other:
            pio = Position2dProxy(client, robot="pioneer")
            epk = Position2dProxy(other, robot="epuck")  # another client, of the e-puck alone
            pio.set_motor_enable(True)
            epk.set_motor_enable(True)
            pemu.stall_link(5.0)
            fault = _faulted_read(client)  # the Pioneer's client is told at its next read
            assert fault is not None and "pioneer/position2d/0" in fault.faults
            assert set(fault.faults) <= {"pioneer/position2d/0", "pioneer/sonar/0"}  # never the e-puck's
            assert "pioneer: serial link" in str(fault) and "stalled: no SIP for 2.0 s" in str(fault)
            assert "pioneer/position2d/0" in client.world_info().faults  # and so is anyone who asks
            res = CliRunner().invoke(app, ["devices", "--connect", node.endpoints[0], "--json", "--window", "0.3"])
            rows = {f"{d['robot']}/{d['interface']}/{d['index']}": d for d in json.loads(res.output)["devices"]}
            assert "stalled" in rows["pioneer/position2d/0"]["fault"] and rows["epuck/position2d/0"]["fault"] == ""
            with pytest.raises(Exception, match=r"DeviceFailed: pioneer: serial link .* stalled: no SIP for 2\.0 s"):
                pio.set_motor_enable(True)
            bad = client.server_stats().bad_commands
            pio.set_speed(0.1, 0.0)  # refused by the driver, counted by the server
            x0 = epk.x
            epk.set_speed(0.05, 0.0)
            assert read_until(other, lambda: epk.x > x0 + 0.02)  # the e-puck drives on meanwhile
            assert client.server_stats().bad_commands >= bad + 1
            # The line carries again: the Pioneer is back without a restart.
            assert read_until(other, lambda: p2os.faults() == {}, 200)
            client.read()  # no fault now
            pio.set_speed(0.2, 0.0)
            assert pemu.wait_until(lambda: pemu.setpoint == (0.2, 0.0), WAIT_S)
            assert read_until(client, lambda: pio.xspeed > 0.15)
