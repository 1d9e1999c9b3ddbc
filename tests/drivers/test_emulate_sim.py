"""The emulated firmwares over the simulated world (what `aisd emulate` serves): the P2OS robot
in W3 and the e-puck in E, through the real links on real ptys; and the hardware drivers'
geometry equal to the simulated robots'."""

from __future__ import annotations

import math
import select
import signal
import subprocess
import sys

import numpy as np
import pytest
import serial

from ais.drivers.base import RobotSpec, load_driver
from ais.drivers.description import builtin_robots, resolve_robot
from ais.drivers.epuck.link import EpuckLink
from ais.drivers.geometry import position2d_geom, ranger_geom
from ais.drivers.p2os.link import P2OSLink
from ais.drivers.p2os.packet import Cmd, encode_command
from ais.drivers.sim.emulator_backend import SimBackend
from ais.proto.common import DeviceAddr, Interface

WAIT_S = 10.0
PIONEER, EPUCK = resolve_robot("pioneer"), resolve_robot("epuck")


@pytest.mark.parametrize("platform", ["pioneer", "epuck"])
def test_hardware_geometry_is_the_simulated_robots(platform: str) -> None:
    desc = resolve_robot(platform)
    world = load_driver("sim").open([RobotSpec("r", desc)], world="E" if platform == "epuck" else "W1")
    try:
        pos = DeviceAddr(robot="r", interface=Interface.POSITION2D, index=0)
        sim_geom = world.requests(pos)["geom"].handle(None)
        hw = position2d_geom(desc)
        assert (sim_geom.size_x, sim_geom.size_y, sim_geom.wheel_radius_m, sim_geom.axle_m) == \
            (hw.size_x, hw.size_y, hw.wheel_radius_m, hw.axle_m)
        assert sim_geom.pose.x == pytest.approx(hw.pose.x, abs=1e-12)
        assert sim_geom.pose.y == pytest.approx(hw.pose.y, abs=1e-12)
        spec = desc.rangers[0]
        rng = DeviceAddr(robot="r", interface=Interface(spec.interface), index=spec.index)
        assert world.requests(rng)["geom"].handle(None) == ranger_geom(spec)
    finally:
        world.close()


def test_p2os_emulator_drives_the_simulated_pioneer_in_w3() -> None:
    backend = SimBackend(PIONEER, world="W3", seed=3)
    emu = load_driver("p2os").emulator(backend).start()
    try:
        d = PIONEER.drive
        link = P2OSLink(emu.path, axle_m=d.axle_m, max_speed_mps=d.max_speed_mps,
                        max_yaw_rate_radps=d.max_yaw_rate_radps)
        link.connect()
        link.set_motor_power(True)  # off after connect, as on the real robot
        assert link.wait_sips(3, WAIT_S)
        sim = backend.read()
        # The simulator's sonar (noisy, 1 cm + 1 %) reaches the driver in mm, a SIP or two later.
        assert np.allclose(link.state.sonar_m, sim.ranges["sonar"], atol=0.08)
        x0 = backend.true_pose()
        link.set_speed(0.3, 0.0)
        assert emu.wait_until(lambda: emu.setpoint == (0.3, 0.0), WAIT_S)
        n = link.state.sips
        assert link.wait_sips(n + 10, WAIT_S)
        link.stop()
        assert emu.wait_until(lambda: emu.setpoint == (0.0, 0.0), WAIT_S)
        assert link.wait_sips(link.state.sips + 3, WAIT_S)
        x1 = backend.true_pose()
        moved = math.hypot(x1[0] - x0[0], x1[1] - x0[1])
        st = link.state
        assert moved > 0.25
        # Odometry through P2OS (mm, 0.001534 rad units) is the simulator's own odometry.
        odom = backend.read().odom
        assert (st.x, st.y) == pytest.approx(odom[:2], abs=0.002)
        assert st.yaw == pytest.approx(odom[2], abs=0.002)
        link.close()
    finally:
        emu.stop()
        backend.close()


def test_the_simulated_pioneer_halts_when_the_driver_goes_silent() -> None:
    backend = SimBackend(PIONEER, world="W3", seed=3)
    emu = load_driver("p2os").emulator(backend).start()
    try:
        ser = serial.Serial(emu.path, 9600, timeout=0.2)
        for c in (Cmd.SYNC0, Cmd.SYNC1, Cmd.SYNC2, Cmd.OPEN):
            ser.write(encode_command(c))
        ser.write(encode_command(Cmd.ENABLE, 1) + encode_command(Cmd.RVEL, 30))  # turn on the spot
        assert emu.wait_until(lambda: emu.setpoint[1] > 0, WAIT_S)
        assert emu.wait_until(lambda: emu.stats.watchdog_stops == 1, WAIT_S)
        trip = backend.world.seq
        # The set-point 0 acts from the next physics substep: let one period go by first.
        assert emu.wait_until(lambda: backend.world.seq >= trip + 2, WAIT_S)
        a_stop, ticks = backend.true_pose()[2], backend.world.seq
        assert emu.wait_until(lambda: backend.world.seq >= ticks + 5, WAIT_S)
        assert backend.true_pose()[2] == pytest.approx(a_stop, abs=1e-3)  # it stays halted
        ser.close()
    finally:
        emu.stop()
        backend.close()


def test_epuck_emulator_in_world_e() -> None:
    backend = SimBackend(EPUCK, world="E", seed=1)
    emu = load_driver("epuck").emulator(backend).start()
    try:
        ir = EPUCK.rangers[0]
        link = EpuckLink(emu.path, wheel_radius_m=EPUCK.drive.wheel_radius_m, axle_m=EPUCK.drive.axle_m, ir=ir)
        link.connect()
        r = link.poll()
        sim_raw = backend.read().ir_raw
        assert np.allclose(r.raw, sim_raw, rtol=0.15, atol=15)  # the simulator's noisy table readings
        link.set_speed(0.05, 0.0)
        t = emu.stats.ticks
        assert emu.wait_until(lambda: emu.stats.ticks >= t + 10, WAIT_S)
        link.stop()
        r2 = link.poll()
        assert r2.pose[0] > 0.03  # the step counters saw it drive
        img = link.image()
        assert img.shape == (40, 40, 3) and img.std() > 0  # the rendered world, not a blank
        link.close()
    finally:
        emu.stop()
        backend.close()


def test_aisd_emulate_epuck_prints_its_pty_and_stops_on_sigterm() -> None:
    proc = subprocess.Popen([sys.executable, "-m", "ais.server", "emulate", "epuck", "--world", "E"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        r, _, _ = select.select([proc.stdout], [], [], 120)
        assert r
        path = proc.stdout.readline().strip()
        link = EpuckLink(path)
        assert link.connect().startswith("Version")
        link.close()
    finally:
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert f"on {path}: aisd serve --robot epuck --driver epuck --device {path}" in err


def test_aisd_emulate_refuses_a_robot_without_a_hardware_driver(tmp_path) -> None:
    text = builtin_robots()["pioneer"].read_text()
    f = tmp_path / "simonly.toml"
    f.write_text(text.replace('drivers = ["sim", "p2os", "ros2"]', 'drivers = ["sim"]'))
    done = subprocess.run([sys.executable, "-m", "ais.server", "emulate", str(f), "--world", "W3"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "lists no hardware driver to emulate" in done.stderr
