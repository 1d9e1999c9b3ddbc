"""The p2os driver hosted by a real aisd node (real Zenoh on 127.0.0.1) with no world, talking
P2OS over a real pty to the emulated robot, and driven by PlayerClient and the proxies."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from netutil import hosting, read_until

from ais.client import BlobfinderProxy, PlayerClient, Position2dProxy, SonarProxy
from ais.client.controller.profile import choose_profile
from ais.drivers.camera_source import load_colors
from ais.drivers.description import resolve_robot
from ais.drivers.geometry import position2d_geom, ranger_geom
from ais.drivers.p2os.emulator import P2OSEmulator
from ais.drivers.p2os.packet import Cmd
from ais.drivers.robot_backend import KinematicBackend
from ais.server.hosting import open_host

PIONEER = resolve_robot("pioneer")
WAIT_S = 10.0


@pytest.fixture
def emulated():
    backend = KinematicBackend(PIONEER, start=(2.0, 2.0, 0.0))
    emu = P2OSEmulator(backend).start()
    yield emu, backend
    emu.stop()


def test_hosted_p2os_serves_position_and_sonar_with_no_world(emulated) -> None:
    emu, backend = emulated
    host = open_host(["pioneer"], ["p2os"], driver_options={"p2os": {"device": emu.path}})
    with hosting(host) as node, PlayerClient(node.endpoints[0], timeout_s=WAIT_S) as client:
        info = client.world_info()
        assert info.world is None and info.task is None
        (rinfo,) = info.robots
        assert (rinfo.platform, rinfo.driver) == ("pioneer", "p2os")
        prof = choose_profile(rinfo.platform, rinfo.driver)  # what the controller does, unchanged
        assert prof.name == "pioneer-real" and prof.transfer.zeta == 0.750
        assert (prof.distance.obstacle_threshold, prof.distance.collision_threshold) == (0.30, 0.04)
        pos = Position2dProxy(client, robot="pioneer")
        sonar = SonarProxy(client, robot="pioneer")
        assert pos.request_geom() == position2d_geom(PIONEER)
        assert sonar.request_geom() == ranger_geom(PIONEER.rangers[0])
        client.read()
        assert len(sonar.ranges) == 16
        assert np.allclose(sonar.ranges, backend.read().ranges["sonar"], atol=0.0006)
        pos.set_speed(0.3, 0.0)  # motors off after connect (Player's semantics): nothing moves
        assert emu.wait_until(lambda: emu.stats.commands[Cmd.ENABLE] == 1, WAIT_S)  # the ENABLE 0 of connect
        assert read_until(client, lambda: True, 5) and emu.stats.commands[Cmd.VEL] == 0 and not emu.motors_on
        pos.set_motor_enable(True)  # the position2d motor_power request, as aisc run sends it
        assert emu.wait_until(lambda: emu.motors_on, WAIT_S)
        pos.set_speed(0.3, math.radians(20))
        assert read_until(client, lambda: pos.x > 0.25)
        assert pos.xspeed == pytest.approx(0.3, abs=0.002) and pos.yaw > 0.05
        assert emu.setpoint == pytest.approx((0.3, math.radians(20)), abs=0.01)
        pos.set_motor_enable(False)
        assert emu.wait_until(lambda: not emu.motors_on, WAIT_S)
        pos.set_odometry(1.0, -1.0, 0.5)
        assert read_until(client, lambda: abs(pos.x - 1.0) < 0.01 and abs(pos.yaw - 0.5) < 0.01)
        pos.set_speed(0.2, 0.0)  # motors off: the command carries that state, the robot stays
        assert emu.wait_until(lambda: emu.stats.commands[Cmd.STOP] == 1, WAIT_S) and emu.setpoint == (0.0, 0.0)
        pos.set_motor_enable(True)
        pos.set_speed(5.0, 0.0)  # beyond the platform's 0.5 m/s: clamped, not refused
        assert emu.wait_until(lambda: emu.motors_on and emu.setpoint[0] == 0.5, WAIT_S)
    # Shutdown: the host stopped the base, then the driver sent STOP and CLOSE.
    assert emu.wait_until(lambda: not emu.is_open, WAIT_S)
    assert emu.stats.commands[Cmd.STOP] >= 1 and emu.setpoint == (0.0, 0.0)


def test_hosted_p2os_with_a_camera_file_offers_the_blobfinder(emulated, tmp_path: Path) -> None:
    emu, _ = emulated
    video = tmp_path / "door.avi"
    blue = next(c for c in load_colors("paper").colors if c.color == 0x0000FF).rgb
    out = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10, (320, 240))
    for _ in range(10):
        img = np.full((240, 320, 3), 120, np.uint8)
        img[60:180, 200:260] = (blue & 0xFF, (blue >> 8) & 0xFF, blue >> 16)  # BGR
        out.write(img)
    out.release()
    host = open_host(["pioneer"], ["p2os"], driver_options={"p2os": {"device": emu.path, "camera": str(video),
                                                                      "colors": "paper"}})
    with hosting(host) as node, PlayerClient(node.endpoints[0], timeout_s=WAIT_S) as client:
        blobs = BlobfinderProxy(client, robot="pioneer")
        assert read_until(client, lambda: blobs.count > 0)
        b = blobs[0]
        assert (blobs.width, blobs.height) == (80, 60)
        # columns 200-259 of 320 are 50-64 of 80, rows 60-179 of 240 are 15-44 of 60
        assert b.color == 0x0000FF and (b.left, b.right, b.top, b.bottom) == (50, 64, 15, 44)


def _aisd(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ais.server", *args], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize(("args", "said"), [
    (["--driver", "p2os"], "p2os driver: needs option 'device'"),
    (["--driver", "p2os", "--device", "/nonexistent/ttyUSB7"], "cannot open serial port /nonexistent/ttyUSB7"),
    (["--device", "/dev/ttyUSB0"], "--device: options of a hardware driver"),
    (["--driver", "p2os", "--device", "/dev/null", "--world", "W3"], "--world W3"),
    (["--driver", "p2os", "--device", "/dev/null", "--baud", "1234"], "p2os baud 1234"),
    (["--driver", "p2os", "--colors", "paper", "--device", "/dev/null"], "give 'camera' too"),
])
def test_bad_hardware_options_exit_2_with_one_line(args: list[str], said: str) -> None:
    done = _aisd("serve", "--robot", "pioneer", *args, "--listen", "tcp/127.0.0.1:1")
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("aisd: error:") and said in lines[0], done.stderr


@pytest.mark.slow
def test_nothing_answering_on_the_port_is_a_clear_error() -> None:
    from ais.drivers.serial_pty import PtyPort

    port = PtyPort()
    try:
        done = _aisd("serve", "--robot", "pioneer", "--driver", "p2os", "--device", port.path,
                     "--listen", "tcp/127.0.0.1:1")
    finally:
        port.close()
    assert done.returncode == 2
    assert f"no answer from a P2OS robot on {port.path} at 9600, 38400, 19200, 115200 or 57600 baud" in done.stderr
    assert "Traceback" not in done.stderr


def test_the_servers_command_watchdog_stops_the_robot_when_the_client_goes_silent(emulated) -> None:
    emu, backend = emulated
    host = open_host(["pioneer"], ["p2os"], driver_options={"p2os": {"device": emu.path}})
    with hosting(host) as node, PlayerClient(node.endpoints[0], timeout_s=WAIT_S) as client:
        pos = Position2dProxy(client, robot="pioneer")
        pos.set_motor_enable(True)
        pos.set_speed(0.2, 0.0)
        assert emu.wait_until(lambda: emu.setpoint == (0.2, 0.0), WAIT_S)
        # The client keeps reading but commands nothing: after --cmd-timeout (2 s) aisd stops
        # the base through the driver (VEL 0, RVEL 0), while the driver's PULSEs keep the
        # robot's own 2 s watchdog from tripping.
        assert emu.wait_until(lambda: emu.setpoint == (0.0, 0.0), WAIT_S)
        assert client.server_stats().watchdog_stops == 1
        assert emu.stats.watchdog_stops == 0 and emu.is_open
        assert emu.stats.commands[Cmd.VEL] == 2
