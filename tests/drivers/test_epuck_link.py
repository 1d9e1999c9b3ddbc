"""The e-puck over a real pty: the emulator's ASCII and binary answers byte for byte, and the
client link's speeds, proximity ranges, odometry and camera image."""

from __future__ import annotations

import math
import os
import select
import struct

import numpy as np
import pytest
import serial

from ais.drivers.blobfinder import BlobFinder
from ais.drivers.description import resolve_robot
from ais.drivers.epuck import protocol as pr
from ais.drivers.epuck.emulator import EpuckEmulator
from ais.drivers.epuck.link import EpuckError, EpuckLink
from ais.drivers.ir_table import raw_from_distance
from ais.drivers.robot_backend import KinematicBackend, box_walls
from ais.drivers.serial_pty import PtyPort

EPUCK = resolve_robot("epuck")
IR = next(r for r in EPUCK.rangers if r.interface == "ir")
WAIT_S = 10.0
RED, BLUE, GREY = 0xFF0000, 0x0000FF, 0xB4B4B4


def _backend(start=(0.25, 0.25, 0.0)) -> KinematicBackend:
    # a 0.5 m box: east wall red, the others grey
    return KinematicBackend(EPUCK, walls=box_walls(0.5, 0.5), wall_rgb=[GREY, RED, GREY, GREY], start=start)


@pytest.fixture
def emulated():
    backend = _backend()
    emu = EpuckEmulator(backend).start()
    yield emu, backend
    emu.stop()


def _lines(ser: serial.Serial, n: int) -> list[str]:
    return [ser.readline().decode("ascii") for _ in range(n)]


def test_the_robot_greets_with_welcome(emulated) -> None:
    emu, _ = emulated
    # pyserial flushes the input on open, so read the greeting as a plain file.
    fd = os.open(emu.path, os.O_RDWR | os.O_NOCTTY)
    try:
        got = b""
        while b"help" not in got:
            r, _, _ = select.select([fd], [], [], WAIT_S)
            assert r, got
            got += os.read(fd, 256)
        assert b"WELCOME to the SerCom protocol on e-Puck" in got
    finally:
        os.close(fd)


def test_ascii_commands_answer_as_btcom(emulated) -> None:
    emu, backend = emulated
    ser = serial.Serial(emu.path, pr.BAUD, timeout=WAIT_S)
    try:
        ser.write(b"D,300,-300\rE\rN\rX\rV\rS\rE\r")
        d, e, n, z, v, s, e2 = _lines(ser, 7)
        assert (d, e, z, s, e2) == ("d\r\n", "e,300,-300\r\n", "z,Command not found\r\n", "s\r\n", "e,0,0\r\n")
        assert v.startswith("v,Version")
        vals = [int(x) for x in n.strip().split(",")[1:]]
        want = np.round(backend.read().ir_raw).astype(int).tolist()
        assert n.startswith("n,") and vals == want
        ser.write(b"D,5000,-5000\rE\r")
        assert _lines(ser, 2)[1] == "e,1000,-1000\r\n"  # +-1000 steps/s at most
    finally:
        ser.close()


def test_binary_chain_answers_int16_little_endian(emulated) -> None:
    emu, backend = emulated
    ser = serial.Serial(emu.path, pr.BAUD, timeout=WAIT_S)
    try:
        ser.reset_input_buffer()
        chain = bytes([256 - ord("D")]) + struct.pack("<hh", 250, -120) + bytes([256 - ord("N"), 256 - ord("E"), 0])
        ser.write(chain)
        reply = ser.read(16 + 4)
        prox = struct.unpack("<8h", reply[:16])
        assert list(prox) == np.round(backend.read().ir_raw).astype(int).tolist()
        assert struct.unpack("<hh", reply[16:]) == (250, -120)
        # After the 0x00 the robot is back in ASCII mode.
        ser.write(b"E\r")
        assert ser.readline() == b"e,250,-120\r\n"
        # An unknown binary command drops the rest of its chain (up to the 0x00).
        ser.write(bytes([256 - ord("K"), 256 - ord("E"), 0]) + b"E\r")
        assert ser.readline() == b"e,250,-120\r\n"
        assert emu.stats.skipped_chains == 1
    finally:
        ser.close()


@pytest.mark.parametrize("binary", [True, False], ids=["binary", "ascii"])
def test_link_drives_and_integrates_odometry(emulated, binary: bool) -> None:
    emu, backend = emulated
    d = EPUCK.drive
    link = EpuckLink(emu.path, wheel_radius_m=d.wheel_radius_m, axle_m=d.axle_m, ir=IR, binary=binary)
    assert link.connect().startswith("Version")
    first = link.poll()
    assert link.set_speed(0.05, 0.0) == pr.wheel_steps(0.05, 0.0, wheel_radius_m=d.wheel_radius_m, axle_m=d.axle_m)
    assert emu.wait_until(lambda: emu.speeds == (388, 388), WAIT_S)
    t0 = emu.stats.ticks
    assert emu.wait_until(lambda: emu.stats.ticks >= t0 + 10, WAIT_S)
    link.set_speed(0.0, 0.0)
    assert emu.wait_until(lambda: emu.speeds == (0, 0), WAIT_S)
    r = link.poll()
    moved = backend.true_pose()[0] - 0.25
    per_step = pr.STEP_RAD * d.wheel_radius_m
    counted = (r.steps[0] - first.steps[0]) * per_step
    assert moved > 0.04 and counted == pytest.approx(moved, abs=per_step)
    assert r.pose[0] - first.pose[0] == pytest.approx(counted, abs=1e-9) and r.pose[1] == pytest.approx(0.0)
    link.close()
    assert emu.speeds == (0, 0)


def test_proximity_ranges_use_the_simulators_lookup_table() -> None:
    # Facing the east wall 2 cm off the front sensors' axis origin region: ps0 and ps7 see it.
    x = 0.5 - 0.030 - 0.02
    backend = _backend(start=(x, 0.25, 0.0))
    with EpuckEmulator(backend) as emu:
        d = EPUCK.drive
        link = EpuckLink(emu.path, wheel_radius_m=d.wheel_radius_m, axle_m=d.axle_m, ir=IR)
        link.connect()
        r = link.poll()
        true = backend.read().ranges["ir"]
        assert r.raw.tolist() == np.round(raw_from_distance(IR, np.minimum(true, 1.0))).tolist()
        assert r.ranges_m[0] == pytest.approx(true[0], abs=2e-4)  # integer counts: sub-mm here
        assert r.ranges_m[7] == pytest.approx(true[7], abs=2e-4)
        assert r.raw[0] > 250  # closer than the paper's obstacle threshold
        assert r.ranges_m[3] == IR.max_range_m  # rear sensor: nothing within 7 cm
        link.close()


def test_camera_image_over_the_link_shows_the_red_wall(emulated) -> None:
    emu, _ = emulated
    d = EPUCK.drive
    link = EpuckLink(emu.path, wheel_radius_m=d.wheel_radius_m, axle_m=d.axle_m, ir=IR)
    link.connect()
    img = link.image()
    assert img.shape == (40, 40, 3)
    cam = EPUCK.camera
    blobs = BlobFinder(cam.blobfinder.colors, min_area_px=cam.blobfinder.min_area_px).find(img)
    assert blobs and blobs[0].color == RED and blobs[0].area > 100
    link.close()


def test_no_answer_names_the_port() -> None:
    port = PtyPort()
    try:
        link = EpuckLink(port.path, timeout_s=0.1, tries=2)
        with pytest.raises(EpuckError, match=rf"no answer from an e-puck on {port.path} at 115200 baud"):
            link.connect()
    finally:
        port.close()
    with pytest.raises(EpuckError, match="cannot open serial port /nonexistent/rfcomm0"):
        EpuckLink("/nonexistent/rfcomm0").connect()


def test_turning_reports_the_yaw_rate_the_step_counters_measure(emulated) -> None:
    emu, _ = emulated
    d = EPUCK.drive
    link = EpuckLink(emu.path, wheel_radius_m=d.wheel_radius_m, axle_m=d.axle_m, ir=IR)
    link.connect()
    link.set_speed(0.0, 2.0)
    link.poll()
    t0 = emu.stats.ticks
    assert emu.wait_until(lambda: emu.stats.ticks >= t0 + 20, WAIT_S)
    r = link.poll()
    assert r.va == pytest.approx(2.0, rel=0.02) and abs(r.vx) < 1e-6
    assert math.copysign(1, r.speeds[1]) == 1 and r.speeds[0] == -r.speeds[1]
    link.close()


def test_the_velocity_is_measured_not_the_commanded_speed_e_answers() -> None:
    # -'E' answers the speeds last commanded (BTcom.c); with the robot's clock stopped the
    # wheels have not turned, the counters say so, and so must the velocity.
    with EpuckEmulator(_backend()) as emu:
        emu.frozen = True
        d = EPUCK.drive
        link = EpuckLink(emu.path, wheel_radius_m=d.wheel_radius_m, axle_m=d.axle_m, ir=IR)
        link.connect()
        link.poll()
        link.set_speed(0.1, 0.0)
        r = link.poll()
        assert r.speeds[0] > 700 and r.steps == (0, 0)
        assert r.vx == 0.0 and r.va == 0.0
        link.close()


def test_a_cut_reply_is_resynchronised_and_the_log_says_so(emulated, caplog) -> None:
    # The reproduction: a 0.7 s stall cut a reply; every later poll then read 14 bytes
    # out of step (proximity read as step counts) until restart.
    import logging

    caplog.set_level(logging.WARNING, logger="ais.drivers.epuck")
    emu, backend = emulated
    d = EPUCK.drive
    link = EpuckLink(emu.path, wheel_radius_m=d.wheel_radius_m, axle_m=d.axle_m, ir=IR, timeout_s=0.5)
    link.connect()
    want = np.round(backend.read().ir_raw).tolist()
    assert link.poll().raw.tolist() == want
    emu.cut_next_reply(0.7)
    with pytest.raises(EpuckError, match="resynchronised"):
        link.poll()
    assert emu.cuts == 1 and link.resyncs == 1 and link.stale_bytes >= 12
    assert "resynchronised with " + emu.path in caplog.text
    for _ in range(5):  # in step again: proximity is proximity, the counters are the counters
        r = link.poll()
        assert r.raw.tolist() == want and r.steps == emu.step_counts
    link.close()


def test_a_sub_second_stall_is_waited_out_with_the_default_timeout(emulated) -> None:
    emu, backend = emulated
    d = EPUCK.drive
    link = EpuckLink(emu.path, wheel_radius_m=d.wheel_radius_m, axle_m=d.axle_m, ir=IR)
    link.connect()
    emu.cut_next_reply(0.7)
    assert link.poll().raw.tolist() == np.round(backend.read().ir_raw).tolist()
    assert link.resyncs == 0 and link.short_replies == 0
    link.close()
