"""The epuck driver when its link fails, over real ptys: the line stalls for 5 s, a reply is
cut in half, the pty is closed and the robot comes back under the same name. The driver never
raises out of ``sample``; its devices are in ``faults()`` with a reason naming the port;
commands raise DeviceFailed; the poll thread resynchronises or reconnects by itself."""

from __future__ import annotations

import logging
import os
import re
import time
from pathlib import Path

import numpy as np
import pytest

from ais.drivers.base import DeviceFailed, RobotSpec
from ais.drivers.description import resolve_robot
from ais.drivers.epuck.driver import EpuckRobot
from ais.drivers.epuck.emulator import EpuckEmulator
from ais.drivers.robot_backend import KinematicBackend, box_walls
from ais.proto.position2d import Position2dCmd

EPUCK = resolve_robot("epuck")
WAIT_S = 15.0
STAMP = {"time_s": 0.0, "seq": 0}  # the host's dumped Stamp


def _backend() -> KinematicBackend:
    return KinematicBackend(EPUCK, walls=box_walls(2.0, 2.0), start=(0.5, 1.0, 0.0))


def _robot(device: str, **link) -> EpuckRobot:
    return EpuckRobot(RobotSpec("epuck", EPUCK), {"device": device}, link_options=link or None, retry_s=0.3)


def _wait(pred, timeout_s: float = WAIT_S) -> bool:
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        if pred():
            return True
        time.sleep(0.02)
    return False


@pytest.mark.slow
def test_a_5_s_stall_fails_the_devices_stops_the_wheels_once_back_and_recovers(caplog) -> None:
    caplog.set_level(logging.WARNING, logger="ais.drivers.epuck")
    with EpuckEmulator(_backend()) as emu:
        robot = _robot(emu.path)
        try:
            robot.command(robot.pos_addr, Position2dCmd(vx=0.05, va=0.0))
            assert _wait(lambda: robot.errors == 0 and robot._reading is not None)
            assert emu.speeds == (0, 0)  # motors off until the motor_power request
            robot.set_motor_power(True)
            robot.command(robot.pos_addr, Position2dCmd(vx=0.05, va=0.0))
            assert emu.wait_until(lambda: emu.speeds[0] > 300, WAIT_S)
            emu.stall_link(5.0)
            assert _wait(lambda: robot.faults() != {})
            faults = robot.faults()
            assert set(faults) == {robot.pos_addr, robot.ir_addr}
            reason = faults[robot.pos_addr]
            assert re.match(rf"epuck: serial link {re.escape(emu.path)} stalled: no whole reply for 2\.0 s", reason), reason
            assert reason.endswith("; resynchronising")
            with pytest.raises(DeviceFailed, match="stalled: no whole reply"):
                robot.command(robot.pos_addr, Position2dCmd(vx=0.05, va=0.0))
            assert robot.sample(STAMP) == {}
            assert emu.speeds[0] > 300  # no watchdog on the robot: it drives on while the line is down
            assert _wait(lambda: robot.faults() == {}), robot.faults()
            assert emu.wait_until(lambda: emu.speeds == (0, 0), WAIT_S)  # the queued stop went first
            bodies = robot.sample(STAMP)
            assert set(bodies) == {robot.pos_addr, robot.ir_addr}
            robot.command(robot.pos_addr, Position2dCmd(vx=-0.05, va=0.0))
            assert emu.wait_until(lambda: emu.speeds[0] < -300, WAIT_S)
            assert "resynchronised with" in caplog.text and "back" in caplog.text
        finally:
            robot.close()
        assert emu.wait_until(lambda: emu.speeds == (0, 0), WAIT_S)  # close stops the wheels


def test_a_cut_reply_leaves_the_hosted_data_in_step(caplog) -> None:
    caplog.set_level(logging.WARNING, logger="ais.drivers.epuck")
    backend = _backend()
    with EpuckEmulator(backend) as emu:
        robot = _robot(emu.path, timeout_s=0.5)
        try:
            want = np.round(backend.read().ir_raw).tolist()
            emu.cut_next_reply(0.7)
            assert _wait(lambda: robot.link.resyncs == 1)
            errors = robot.errors
            assert errors >= 1
            time.sleep(1.0)  # ten more polls
            assert robot.errors == errors and robot.faults() == {}
            body = robot.sample(STAMP)[robot.ir_addr][1]
            assert body["raw"] == want
            assert "resynchronised with " + emu.path in caplog.text
        finally:
            robot.close()


def _point(link: Path, target: str) -> None:
    tmp = link.with_suffix(".new")
    os.symlink(target, tmp)
    os.replace(tmp, link)


def test_a_closed_pty_fails_the_devices_and_a_robot_back_under_the_same_name_is_found(tmp_path: Path) -> None:
    name = tmp_path / "epuck"
    first = EpuckEmulator(_backend()).start()
    second = None
    _point(name, first.path)
    robot = _robot(str(name))
    try:
        assert _wait(lambda: robot.sample(STAMP) != {})
        first.stop()  # the robot side of the pty is closed: Bluetooth gone
        assert _wait(lambda: "attempt 2" in robot.faults().get(robot.pos_addr, "")), robot.faults()
        reason = robot.faults()[robot.ir_addr]
        assert reason.startswith(f"epuck: serial link {name} failed: ") and "reconnecting (attempt" in reason, reason
        with pytest.raises(DeviceFailed, match=re.escape(f"serial link {name} failed")):
            robot.set_motor_power(True)
        robot.release_control(robot.pos_addr)  # never raises
        assert robot.sample(STAMP) == {}
        second = EpuckEmulator(_backend()).start()
        _point(name, second.path)
        assert _wait(lambda: robot.faults() == {}), robot.faults()
        assert _wait(lambda: robot.sample(STAMP) != {})
        robot.set_motor_power(True)
        robot.command(robot.pos_addr, Position2dCmd(vx=0.05, va=0.0))
        assert second.wait_until(lambda: second.speeds[0] > 300, WAIT_S)
    finally:
        robot.close()
        for e in (first, second):
            if e is not None:
                e.stop()


def test_motors_only_through_the_motor_power_request_and_held_on_release() -> None:
    from ais.proto.position2d import MotorPowerReq, MotorState

    with EpuckEmulator(_backend()) as emu:
        robot = _robot(emu.path)
        try:
            robot.command(robot.pos_addr, Position2dCmd(vx=0.05, va=0.0))
            time.sleep(0.5)
            assert emu.speeds == (0, 0)
            robot.requests(robot.pos_addr)["motor_power"].handle(MotorPowerReq(state=MotorState.ON))
            robot.command(robot.pos_addr, Position2dCmd(vx=0.05, va=0.0))
            assert emu.wait_until(lambda: emu.speeds[0] > 300, WAIT_S)
            robot.release_control(robot.pos_addr)
            assert emu.wait_until(lambda: emu.speeds == (0, 0), WAIT_S)
            robot.command(robot.pos_addr, Position2dCmd(vx=0.05, va=0.0))
            time.sleep(0.5)
            assert emu.speeds == (0, 0)
        finally:
            robot.close()
