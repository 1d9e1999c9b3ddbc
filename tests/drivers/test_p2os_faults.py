"""The p2os driver when its link fails, over real ptys: the emulated Pioneer's line stalls for
5 s, the emulator process is killed, the pty is closed. The driver never raises out of
``sample``; its devices are in ``faults()`` with a reason naming the port; commands
raise DeviceFailed; it reconnects on its own thread and the pose continues."""

from __future__ import annotations

import logging
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ais.drivers.base import DeviceFailed, RobotSpec
from ais.drivers.description import resolve_robot
from ais.drivers.p2os.driver import P2OSRobot
from ais.drivers.p2os.emulator import P2OSEmulator
from ais.drivers.p2os.packet import Cmd
from ais.drivers.robot_backend import KinematicBackend
from ais.proto.position2d import MotorPowerReq, MotorState, Position2dCmd

PIONEER = resolve_robot("pioneer")
WAIT_S = 15.0
STAMP = {"time_s": 0.0, "seq": 0}  # the host's dumped Stamp


def _robot(device: str, **link) -> P2OSRobot:
    return P2OSRobot(RobotSpec("pioneer", PIONEER), {"device": device},
                     link_options={"retry_s": 0.3, "first_sip_timeout_s": 5.0, **link})


def _drive(robot: P2OSRobot, emu: P2OSEmulator | None, v: float) -> None:
    robot.command(robot.pos_addr, Position2dCmd(vx=v, va=0.0))
    if emu is not None:
        assert emu.wait_until(lambda: emu.setpoint == (v, 0.0), WAIT_S)


def _wait(pred, timeout_s: float = WAIT_S) -> bool:
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        if pred():
            return True
        time.sleep(0.02)
    return False


@pytest.mark.slow
def test_a_5_s_stall_fails_the_devices_then_the_link_reconnects_and_the_pose_continues(caplog) -> None:
    caplog.set_level(logging.INFO, logger="ais.drivers.p2os")
    backend = KinematicBackend(PIONEER, start=(2.0, 2.0, 0.0))
    with P2OSEmulator(backend) as emu:
        robot = _robot(emu.path)
        try:
            robot.set_motor_power(True)
            _drive(robot, emu, 0.2)
            assert robot.faults() == {}
            emu.stall_link(5.0)
            assert robot.link.wait_fault(True, WAIT_S)
            at_fault = robot.link.state
            faults = robot.faults()
            assert set(faults) == {robot.pos_addr, robot.sonar_addr}
            reason = faults[robot.pos_addr]
            assert re.fullmatch(rf"pioneer: serial link {re.escape(emu.path)} stalled: no SIP for 2\.0 s;"
                                r" reconnecting( \(attempt \d+\))?", reason), reason
            with pytest.raises(DeviceFailed, match=re.escape(f"pioneer: serial link {emu.path} stalled")):
                robot.command(robot.pos_addr, Position2dCmd(vx=0.1, va=0.0))
            with pytest.raises(DeviceFailed, match="stalled"):
                robot.requests(robot.pos_addr)["motor_power"].handle(MotorPowerReq(state=MotorState.ON))
            assert robot.sample(STAMP) == {}  # no raise, and no stale data stamped as new
            assert _wait(lambda: "attempt 2" in (robot.link.fault or "")), robot.link.fault
            # The STOP could not get through the stalled line: the robot's own watchdog halted it.
            assert emu.wait_until(lambda: emu.stats.watchdog_stops == 1, WAIT_S) and emu.setpoint == (0.0, 0.0)
            # The line carries again after 5 s: the driver finds the robot still open, closes it,
            # reconnects; the motors are as the client left them, the pose goes on from the fault.
            assert robot.link.wait_fault(False, WAIT_S), robot.link.fault
            assert robot.faults() == {}
            assert emu.wait_until(lambda: emu.motors_on, WAIT_S)
            assert emu.stats.commands[Cmd.CLOSE] >= 1
            bodies = robot.sample(STAMP)
            assert set(bodies) == {robot.pos_addr, robot.sonar_addr}
            pos = bodies[robot.pos_addr][1]
            assert pos["px"] == pytest.approx(at_fault.x, abs=0.002) and pos["pa"] == pytest.approx(at_fault.yaw)
            _drive(robot, emu, 0.1)
            n = robot.link.state.sips
            assert robot.link.wait_sips(n + 5, WAIT_S)
            assert robot.link.state.x > at_fault.x + 0.01  # moving on from where it stood
            assert "back after" in caplog.text and "stalled: no SIP for 2.0 s" in caplog.text
        finally:
            robot.close()


_EMULATOR = """
import sys, time
from ais.drivers.description import resolve_robot
from ais.drivers.p2os.emulator import P2OSEmulator
from ais.drivers.robot_backend import KinematicBackend
emu = P2OSEmulator(KinematicBackend(resolve_robot("pioneer"), start=(2.0, 2.0, 0.0))).start()
print(emu.path, flush=True)
while True:
    time.sleep(1.0)
"""


def _emulator_process() -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen([sys.executable, "-c", _EMULATOR], stdout=subprocess.PIPE, text=True)
    path = proc.stdout.readline().strip()
    assert path.startswith("/dev/pts/"), path
    return proc, path


def _point(link: Path, target: str) -> None:
    tmp = link.with_suffix(".new")
    os.symlink(target, tmp)
    os.replace(tmp, link)  # atomic, as udev renames a device node


def test_the_emulator_dies_and_a_new_one_on_the_same_name_is_found(tmp_path: Path) -> None:
    # The driver opens a stable name (as /dev/pioneer from the udev rules); the robot behind it
    # dies (kill -9: the pty vanishes) and comes back on a new pty under the same name.
    first, pty1 = _emulator_process()
    second = None
    name = tmp_path / "pioneer"
    _point(name, pty1)
    robot = _robot(str(name))
    try:
        robot.set_motor_power(True)
        _drive(robot, None, 0.2)
        assert robot.link.wait_sips(robot.link.state.sips + 3, WAIT_S)
        first.send_signal(signal.SIGKILL)
        first.wait(timeout=10)
        assert robot.link.wait_fault(True, WAIT_S)
        reason = robot.faults()[robot.pos_addr]
        assert reason.startswith(f"pioneer: serial link {name} failed: reading:") and "reconnecting" in reason, reason
        with pytest.raises(DeviceFailed, match=re.escape(f"serial link {name} failed")):
            robot.command(robot.pos_addr, Position2dCmd(vx=0.1, va=0.0))
        assert robot.sample(STAMP) == {}
        assert _wait(lambda: "attempt 2" in (robot.link.fault or "")), robot.link.fault
        second, pty2 = _emulator_process()
        _point(name, pty2)
        assert robot.link.wait_fault(False, WAIT_S), robot.link.fault
        assert robot.faults() == {} and robot.link.reconnects == 1
        assert robot.link.state.motors_enabled or robot.link.wait_sips(robot.link.state.sips + 2, WAIT_S)
        _drive(robot, None, 0.1)  # accepted again
    finally:
        robot.close()
        for p in (first, second):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait(timeout=10)


def test_a_closed_pty_fails_the_devices_and_close_still_returns() -> None:
    backend = KinematicBackend(PIONEER, start=(2.0, 2.0, 0.0))
    emu = P2OSEmulator(backend).start()
    robot = _robot(emu.path)
    try:
        emu.stop()  # the robot side of the pty is closed: a pulled USB adapter
        assert robot.link.wait_fault(True, WAIT_S)
        reason = robot.faults()[robot.sonar_addr]
        assert reason.startswith(f"pioneer: serial link {emu.path} ") and "reconnecting" in reason, reason
        assert _wait(lambda: "attempt 3" in (robot.link.fault or "")), robot.link.fault
        with pytest.raises(DeviceFailed):
            robot.set_motor_power(True)
        robot.release_control(robot.pos_addr)  # never raises, even now
        assert robot.sample(STAMP) == {}
    finally:
        t0 = time.monotonic()
        robot.close()
        assert time.monotonic() - t0 < 6.0


def test_motors_only_through_the_motor_power_request_and_off_on_release() -> None:
    # Player's semantics (p2os.cc: MOTOR_POWER -> ToggleMotorPower): off after connect, on by
    # the request, and the host switches them off when the controlling client lets go.
    backend = KinematicBackend(PIONEER, start=(2.0, 2.0, 0.0))
    with P2OSEmulator(backend) as emu:
        robot = _robot(emu.path)
        try:
            assert emu.wait_until(lambda: emu.stats.commands[Cmd.ENABLE] == 1, WAIT_S) and not emu.motors_on
            robot.command(robot.pos_addr, Position2dCmd(vx=0.2, va=0.0))  # state ON, but the motors are off
            assert robot.link.wait_sips(robot.link.state.sips + 3, WAIT_S)
            assert emu.stats.commands[Cmd.VEL] == 0 and emu.setpoint == (0.0, 0.0)
            robot.requests(robot.pos_addr)["motor_power"].handle(MotorPowerReq(state=MotorState.ON))
            assert emu.wait_until(lambda: emu.motors_on, WAIT_S)
            _drive(robot, emu, 0.2)
            robot.release_control(robot.pos_addr)
            assert emu.wait_until(lambda: not emu.motors_on and emu.stats.commands[Cmd.STOP] >= 1, WAIT_S)
            robot.command(robot.pos_addr, Position2dCmd(vx=0.2, va=0.0))  # the next client must enable first
            assert robot.link.wait_sips(robot.link.state.sips + 3, WAIT_S)
            assert emu.stats.commands[Cmd.VEL] == 1 and emu.setpoint == (0.0, 0.0)
        finally:
            robot.close()
