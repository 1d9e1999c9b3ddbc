"""The p2os client link against a robot on a real pty: a scripted robot that checks every byte
the driver sends, and the emulated robot (kinematic backend) for motion, sonars, odometry
wrap-around and the robot-side watchdog."""

from __future__ import annotations

import math
import threading

import pytest
import serial

from ais.drivers.description import resolve_robot
from ais.drivers.p2os.emulator import P2OSEmulator
from ais.drivers.p2os.link import P2OSError, P2OSLink
from ais.drivers.p2os.packet import Cmd, PacketParser, decode_command, encode_command, frame
from ais.drivers.p2os.sip import Sip, encode_sip
from ais.drivers.robot_backend import KinematicBackend
from ais.drivers.serial_pty import PtyPort

PIONEER = resolve_robot("pioneer")
WAIT_S = 10.0  # generous bound for event waits on a busy machine (not a timing assertion)


class ScriptedRobot:
    """Plays the robot by hand: echoes the SYNCs, records every packet the driver sends."""

    def __init__(self) -> None:
        self.port = PtyPort()
        self.parser = PacketParser()
        self.raw: list[bytes] = []  # each received packet's data bytes, in order
        self.cond = threading.Condition()
        self._stop = False
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self) -> None:
        while not self._stop:
            data = self.port.read(0.05)
            if data is None:
                return
            for pkt in self.parser.feed(data):
                with self.cond:
                    synced = len(self.raw) >= 3
                    self.raw.append(pkt)
                    self.cond.notify_all()
                if not synced and pkt[0] in (0, 1):
                    self.port.write(frame(pkt))
                elif not synced and pkt[0] == 2:
                    self.port.write(frame(b"\x02scripted\0Pioneer\0p3dx-sh\0"))

    def wait_packets(self, n: int) -> list[bytes]:
        with self.cond:
            assert self.cond.wait_for(lambda: len(self.raw) >= n, timeout=WAIT_S), self.raw
            return list(self.raw)

    def close(self) -> None:
        self._stop = True
        self.port.wake()
        self._t.join(timeout=5)
        self.port.close()


@pytest.fixture
def scripted():
    robot = ScriptedRobot()
    yield robot
    robot.close()


def _connect_scripted(robot: ScriptedRobot, **kw) -> P2OSLink:
    link = P2OSLink(robot.port.path, axle_m=PIONEER.drive.axle_m, **kw)
    # The link waits for a first SIP after OPEN: send one as soon as OPEN has arrived.
    t = threading.Thread(target=lambda: (robot.wait_packets(4), robot.port.write(frame(encode_sip(Sip())))))
    t.start()
    link.connect()
    t.join()
    return link


def test_handshake_and_command_bytes_are_exactly_p2os(scripted: ScriptedRobot) -> None:
    link = _connect_scripted(scripted, max_speed_mps=PIONEER.drive.max_speed_mps,
                             max_yaw_rate_radps=PIONEER.drive.max_yaw_rate_radps)
    assert (link.ident.name, link.ident.robot_class, link.ident.subclass) == ("scripted", "Pioneer", "p3dx-sh")
    sent = link.set_speed(0.2, math.radians(-30))
    assert sent == bytes.fromhex("FA FB 06 0B 3B C8 00 D3 3B FA FB 06 15 1B 1E 00 33 1B")
    link.close()
    got = scripted.wait_packets(10)
    cmds = [decode_command(p) for p in got]
    # SYNC0 SYNC1 SYNC2 OPEN PULSE ENABLE 0 (motors off until a client asks), ... VEL 200,
    # RVEL -30, STOP, CLOSE
    assert [(c.cmd, c.value) for c in cmds[:6]] == [(0, 0), (1, 0), (2, 0), (1, 0), (0, 0), (4, 0)]
    tail = [(c.cmd, c.value) for c in cmds[6:] if c.cmd != Cmd.PULSE]
    assert tail == [(Cmd.VEL, 200), (Cmd.RVEL, -30), (Cmd.STOP, 0), (Cmd.CLOSE, 0)]


def test_set_points_are_clamped_to_the_platform(scripted: ScriptedRobot) -> None:
    link = _connect_scripted(scripted, max_speed_mps=0.5, max_yaw_rate_radps=math.radians(90))
    sent = link.set_speed(3.0, -7.0)
    assert sent == encode_command(Cmd.VEL, 500) + encode_command(Cmd.RVEL, -90)
    with pytest.raises(ValueError, match="finite"):
        link.set_speed(float("nan"), 0.0)
    link.close()


def test_corrupted_and_truncated_sips_are_rejected_counted_and_never_move_the_pose(scripted: ScriptedRobot) -> None:
    link = _connect_scripted(scripted)
    good1 = frame(encode_sip(Sip(xpos=100, sonars=[(0, 1000)])))
    bad = bytearray(frame(encode_sip(Sip(xpos=30000, sonars=[(0, 42)]))))
    bad[5] ^= 0x10  # a flipped bit in XPOS
    cut = frame(encode_sip(Sip(xpos=20000)))[:-5]  # the line lost its last bytes
    good2 = frame(encode_sip(Sip(xpos=350, sonars=[(1, 2000)])))
    scripted.port.write(good1 + bytes(bad) + cut + good2)
    assert link.wait_sips(3, WAIT_S)
    st = link.state
    assert st.sips == 3  # the first from connect, good1 and good2
    assert st.x == pytest.approx(0.350)  # from 0 to 350 mm: neither 30000 nor 20000 was taken
    assert st.sonar_m[0] == pytest.approx(1.0) and st.sonar_m[1] == pytest.approx(2.0)
    assert link.parser.stats.rejected == 2 and link.parser.stats.bad_checksum == 2
    link.close()


def test_no_answer_names_the_port_and_baud() -> None:
    port = PtyPort()  # nobody serves it
    try:
        link = P2OSLink(port.path, baud=19200, sync_timeout_s=0.1, sync_tries=3)
        with pytest.raises(P2OSError, match=rf"{port.path} at 19200 baud \(3 SYNC attempts"):
            link.connect()
        link = P2OSLink(port.path, sync_timeout_s=0.05)  # no rate given: all five, Player's order
        with pytest.raises(P2OSError, match=rf"{port.path} at 9600, 38400, 19200, 115200 or 57600 baud"
                                            r" \(15 SYNC attempts"):
            link.connect()
    finally:
        port.close()
    with pytest.raises(P2OSError, match="cannot open serial port /nonexistent/ttyUSB9"):
        P2OSLink("/nonexistent/ttyUSB9").connect()
    with pytest.raises(ValueError, match="baud 1234"):
        P2OSLink("/dev/null", baud=1234)


@pytest.fixture
def emulated():
    backend = KinematicBackend(PIONEER, start=(2.0, 2.0, 0.0))
    emu = P2OSEmulator(backend).start()
    yield emu, backend
    emu.stop()


def _link(emu: P2OSEmulator, *, motors: bool = True, **kw) -> P2OSLink:
    d = PIONEER.drive
    link = P2OSLink(emu.path, axle_m=d.axle_m, max_speed_mps=d.max_speed_mps, max_yaw_rate_radps=d.max_yaw_rate_radps,
                    first_sip_timeout_s=WAIT_S, **kw)  # a loaded test machine may delay the emulator's first SIP
    link.connect()
    assert not emu.motors_on  # off after connecting, whatever a client wants next
    if motors:
        link.set_motor_power(True)
        assert emu.wait_until(lambda: emu.motors_on, WAIT_S)
    return link


def test_velocity_command_moves_the_emulated_robot_and_sips_report_it(emulated) -> None:
    emu, backend = emulated
    link = _link(emu)
    assert link.ident.robot_class == "Pioneer" and link.params.subclass == "p3dx-sh"
    link.set_speed(0.3, 0.0)
    assert emu.wait_until(lambda: emu.setpoint == (0.3, 0.0), WAIT_S)
    n = link.state.sips
    assert link.wait_sips(n + 10, WAIT_S)  # a second of SIPs
    st = link.state
    tx, ty, _ = backend.true_pose()
    assert st.x == pytest.approx(tx - 2.0, abs=0.002)  # odometry (mm units) follows the body
    assert st.vx == pytest.approx(0.3, abs=0.001) and st.va == pytest.approx(0.0, abs=1e-3)
    assert tx > 2.25
    link.set_speed(0.0, math.radians(45))
    assert emu.wait_until(lambda: emu.setpoint[1] == pytest.approx(math.radians(45)), WAIT_S)
    assert link.wait_sips(link.state.sips + 3, WAIT_S)
    assert link.state.va == pytest.approx(math.radians(45), abs=0.01)
    link.close()
    assert emu.wait_until(lambda: not emu.is_open, WAIT_S)
    assert emu.stats.commands[Cmd.STOP] == 1 and emu.setpoint == (0.0, 0.0)


def test_sonar_ranges_decode_into_metres_matching_the_body(emulated) -> None:
    emu, backend = emulated
    link = _link(emu)
    assert link.wait_sips(3, WAIT_S)
    want = backend.read().ranges["sonar"]
    assert link.state.sonar_m == pytest.approx(want, abs=0.0006)  # mm resolution
    assert len(link.state.sonar_m) == 16 and want.min() < 3.0
    link.close()


def test_odometry_wraps_around_15_bits_into_a_continuous_pose() -> None:
    backend = KinematicBackend(PIONEER, start=(1.0, 2.0, 0.0), walls=[[0, 0, 8, 0], [8, 0, 8, 4], [8, 4, 0, 4], [0, 4, 0, 0]])
    with P2OSEmulator(backend, odom_origin_mm=(32530, 0)) as emu:
        link = _link(emu)
        link.set_speed(0.5, 0.0)
        # 0.5 m/s: the raw 15-bit XPOS passes 32767 -> 0 after 0.47 s; wait for 1.5 s of SIPs.
        assert link.wait_sips(link.state.sips + 15, WAIT_S)
        link.stop()
        assert emu.wait_until(lambda: emu.setpoint == (0.0, 0.0), WAIT_S)
        assert link.wait_sips(link.state.sips + 2, WAIT_S)
        travelled = backend.true_pose()[0] - 1.0
        assert travelled > 0.5  # the counter wrapped
        assert link.state.x == pytest.approx(travelled, abs=0.002)
        link.close()


def test_robot_watchdog_halts_the_robot_when_the_driver_goes_silent(emulated) -> None:
    emu, backend = emulated
    # A driver that stops talking (crashed, cable pulled): hand-made handshake, one VEL, silence.
    ser = serial.Serial(emu.path, 9600, timeout=0.2)
    try:
        for c in (Cmd.SYNC0, Cmd.SYNC1, Cmd.SYNC2, Cmd.OPEN):
            ser.write(encode_command(c))
        ser.write(encode_command(Cmd.ENABLE, 1) + encode_command(Cmd.VEL, 200))
        assert emu.wait_until(lambda: emu.setpoint[0] == 0.2, WAIT_S)
        x_moving = backend.true_pose()[0]
        assert emu.wait_until(lambda: emu.stats.watchdog_stops == 1, WAIT_S)
        assert emu.setpoint == (0.0, 0.0)
        stopped_at, sips_then = backend.true_pose()[0], emu.stats.sips
        assert stopped_at > x_moving
        assert emu.wait_until(lambda: emu.stats.sips >= sips_then + 5, WAIT_S)  # half a second on
        assert backend.true_pose()[0] == stopped_at  # it stays halted
        # 2 s at 0.2 m/s before the halt: about 0.4 m from where VEL arrived
        assert stopped_at - 2.0 == pytest.approx(0.4, abs=0.05)
    finally:
        ser.close()


def test_the_link_keeps_the_watchdog_fed(emulated) -> None:
    emu, _ = emulated
    link = _link(emu)
    link.set_speed(0.1, 0.0)
    assert link.wait_sips(35, WAIT_S)  # 3.5 s with no command but the link's PULSEs
    assert emu.stats.watchdog_stops == 0 and emu.setpoint == (0.1, 0.0)
    assert emu.stats.commands[Cmd.PULSE] >= 6
    link.close()


def test_corrupted_command_is_rejected_by_the_robot(emulated) -> None:
    emu, backend = emulated
    link = _link(emu)
    bad = bytearray(encode_command(Cmd.VEL, 200))
    bad[6] ^= 0x01
    link._ser.write(bytes(bad))  # as if the line flipped a bit of a real VEL
    link.set_motor_power(True)  # a good packet behind it
    assert emu.wait_until(lambda: emu.parser.stats.bad_checksum == 1, WAIT_S)
    assert emu.setpoint == (0.0, 0.0)
    link.close()


def test_a_robot_left_open_is_closed_and_reconnected(emulated) -> None:
    emu, _ = emulated
    first = _link(emu)
    first._shutdown_port()  # gone without STOP or CLOSE: the robot keeps sending SIPs
    assert emu.is_open
    second = _link(emu)
    assert second.ident.name == "ais-emulated" and emu.is_open
    assert emu.stats.commands[Cmd.CLOSE] >= 1
    second.close()


def test_motor_power_off_holds_the_robot(emulated) -> None:
    emu, backend = emulated
    link = _link(emu)
    link.set_motor_power(False)
    link.set_speed(0.3, 0.0)
    assert emu.wait_until(lambda: emu.stats.commands[Cmd.RVEL] == 1, WAIT_S)
    assert emu.setpoint == (0.0, 0.0)
    assert link.wait_sips(link.state.sips + 3, WAIT_S)
    assert not link.state.motors_enabled and link.state.vx == 0.0
    link.close()


def _drive_straight(emu: P2OSEmulator, link: P2OSLink, backend: KinematicBackend, v: float, sips: int) -> float:
    x0 = link.state.x
    t0 = backend.true_pose()[0]
    link.set_speed(v, 0.0)
    assert emu.wait_until(lambda: emu.setpoint == (v, 0.0), WAIT_S)
    assert link.wait_sips(link.state.sips + sips, WAIT_S)
    link.stop()
    assert emu.wait_until(lambda: emu.setpoint == (0.0, 0.0), WAIT_S)
    assert link.wait_sips(link.state.sips + 2, WAIT_S)
    moved = backend.true_pose()[0] - t0
    assert link.state.x - x0 == pytest.approx(moved, abs=0.003)
    return moved


@pytest.mark.parametrize(("subclass", "factor"), [("p3dx", 0.485), ("p3at", 0.465), ("p2dx", 0.84), ("p3dx-sh", 1.0)])
def test_the_distance_factor_comes_from_the_model_sync2_names(subclass: str, factor: float) -> None:
    # An older p3dx counts 0.485 mm a tick (Player robot_params.cc): read as 1 mm a tick its
    # odometry was 2.06 times too long.
    backend = KinematicBackend(PIONEER, start=(1.0, 2.0, 0.0))
    with P2OSEmulator(backend, subclass=subclass) as emu:
        link = _link(emu)
        assert link.params.dist_conv_mm == factor
        assert _drive_straight(emu, link, backend, 0.5, 8) > 0.3
        link.close()


def test_sonar_ranges_use_the_models_range_factor() -> None:
    backend = KinematicBackend(PIONEER, start=(2.0, 2.0, 0.0))
    with P2OSEmulator(backend, subclass="p2dx") as emu:  # RangeConvFactor 0.268 mm a unit
        link = _link(emu, motors=False)
        assert link.wait_sips(3, WAIT_S)
        assert link.state.sonar_m == pytest.approx(backend.read().ranges["sonar"], abs=0.0003)
        link.close()


def test_an_unknown_model_is_refused_by_name(caplog) -> None:
    from ais.drivers.p2os.params import UnknownModel

    backend = KinematicBackend(PIONEER, start=(2.0, 2.0, 0.0))
    with P2OSEmulator(backend, subclass="p3dx-turbo") as emu:
        link = P2OSLink(emu.path)
        with pytest.raises(UnknownModel, match=r"names itself 'Pioneer' 'p3dx-turbo'.*drivers/p2os/params\.py"
                                                r".*robot_params\.cc"):
            link.connect()
        assert not emu.motors_on


@pytest.mark.parametrize("rotvel", [True, False], ids=["ROTVEL", "DiffConvFactor"])
def test_the_yaw_rate_is_the_firmwares(emulated, rotvel: bool) -> None:
    emu, _ = emulated
    emu.send_rotvel = rotvel  # older ARCOS sends no ROTVEL: the wheel speeds and DiffConvFactor give it
    link = _link(emu)
    link.set_speed(0.0, math.radians(45))
    assert emu.wait_until(lambda: emu.setpoint[1] == pytest.approx(math.radians(45)), WAIT_S)
    assert link.wait_sips(link.state.sips + 3, WAIT_S)
    assert link.state.va == pytest.approx(math.radians(45), rel=0.003)
    link.close()


def test_the_battery_reads_in_volts(emulated) -> None:
    emu, _ = emulated  # battery_dv 125: 12.5 V
    link = _link(emu, motors=False)
    assert link.state.battery_v == pytest.approx(12.5)
    link.close()


@pytest.mark.parametrize("rate", [38400, 115200, 57600])
def test_a_robot_at_another_rate_is_found_by_probing(rate: int, caplog) -> None:
    import logging

    caplog.set_level(logging.INFO, logger="ais.drivers.p2os")
    backend = KinematicBackend(PIONEER, start=(2.0, 2.0, 0.0))
    with P2OSEmulator(backend, host_baud=rate) as emu:
        link = P2OSLink(emu.path, sync_timeout_s=0.2)  # no rate forced: probe
        link.connect()
        assert link.baud == rate and emu.stats.wrong_baud_bytes > 0
        assert f"at {rate} baud (found by probing)" in caplog.text
        link.close()
        with pytest.raises(P2OSError, match=rf"{emu.path} at 9600 baud \(5 SYNC attempts"):
            P2OSLink(emu.path, baud=9600, sync_timeout_s=0.1).connect()  # --baud forces one rate
