"""The client side of P2OS: talk to a Pioneer's microcontroller over a serial port.

:meth:`P2OSLink.connect` opens the port, runs the SYNC0/1/2 handshake (each echoed; SYNC2's
reply names the robot's class and subclass, which choose the conversion factors in
``params``), sends OPEN, PULSE and ENABLE 0, and waits for the first SIP. When no rate is
forced and the handshake gets no answer, it tries the rates in Player's order, 9600, 38400,
19200, 115200, 57600 (playerproject/player server/drivers/mixed/p2os/p2os.cc, MainSetup:
``bauds[]``), and logs the one that answered.

The motors stay off until :meth:`set_motor_power` switches them on, as Player's p2os driver
does (its position2d MOTOR_POWER request, p2os.cc ``ToggleMotorPower``; the firmware's
default is off).

An I/O thread then decodes every SIP into a continuous odometric pose (the 15-bit counters
unwrapped, scaled by the model's DistConvFactor), wheel velocities, stall, battery and sonar
ranges, and sends a PULSE whenever nothing else went out for ``pulse_s`` (0.5 s, well under
the robot's 2 s watchdog). The same thread watches the link: no SIP for ``stall_s``, a read
or write that fails, or a write that does not complete within ``write_timeout_s`` is a
*fault*. It then tries to STOP the robot (the robot's own 2 s watchdog halts it if even that
cannot reach it), closes the port and reconnects every ``retry_s`` until the robot answers
again; :attr:`fault` says what happened meanwhile, and commands raise :class:`LinkFault`.
Once back, the pose continues from where it stood (OPEN zeroed the robot's counters) and the
motors are as clients last asked.

Velocity set-points are VEL [mm/s] and RVEL [deg/s], clamped to the lower of the platform's
bounds and the model's. :meth:`close` sends STOP then CLOSE. Packets that fail the checksum or
the count are rejected and counted by the parser; a packet that passes but is not a valid
SIP is counted in ``bad_sips``; neither changes the pose.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from dataclasses import dataclass

import numpy as np
import serial

from ais.drivers.kinematics import clamp_setpoint
from ais.drivers.p2os.packet import Cmd, PacketParser, encode_command
from ais.drivers.p2os.params import RobotParams, robot_params
from ais.drivers.p2os.sip import Odometry, Sip, SipError, SonarBank, decode_sip, is_sip

log = logging.getLogger("ais.drivers.p2os")

FIRMWARE_MAX_SPEED_MPS = 2.2  # P3-DX MaxVelocity 2200 mm/s (robot_params.cc, p3dx_sh_params)
FIRMWARE_MAX_YAW_DEGPS = 500.0  # P3-DX MaxRVelocity
DEFAULT_BAUD = 9600
BAUD_RATES = (9600, 19200, 38400, 57600, 115200)
PROBE_ORDER = (9600, 38400, 19200, 115200, 57600)  # Player's p2os.cc MainSetup, bauds[]
PROBE_TRIES = 3  # SYNC attempts per rate while probing (p2os.cc: num_sync_attempts = 3)


class P2OSError(ConnectionError):
    """The robot cannot be reached or does not speak P2OS; the message names the port."""


class LinkFault(P2OSError):
    """The link is down (stalled, dropped) and being reconnected; the message says how."""


@dataclass(frozen=True)
class RobotIdent:
    """What SYNC2's reply says about the robot."""

    name: str
    robot_class: str
    subclass: str


@dataclass(frozen=True)
class P2OSState:
    """The robot as the newest SIP reports it, in SI units."""

    sips: int  # SIPs decoded since connect
    x: float  # [m] continuous odometric pose
    y: float
    yaw: float  # [rad] in (-pi, pi]
    vx: float  # [m/s]
    va: float  # [rad/s]
    stall: bool
    motors_enabled: bool
    battery_v: float
    sonar_m: np.ndarray  # newest range of each sonar [m]
    received_s: float  # time.monotonic() of the newest SIP


class P2OSLink:
    """One serial connection to a P2OS robot, kept up by its own I/O thread."""

    def __init__(self, port: str, *, baud: int | None = None, axle_m: float = 0.33,
                 max_speed_mps: float = FIRMWARE_MAX_SPEED_MPS,
                 max_yaw_rate_radps: float = math.radians(FIRMWARE_MAX_YAW_DEGPS),
                 sonar_count: int = 16, sonar_min_m: float = 0.0, sonar_max_m: float = 5.0,
                 pulse_s: float = 0.5, sync_timeout_s: float = 0.4, sync_tries: int = 5,
                 enable_motors: bool = False, first_sip_timeout_s: float = 5.0, stall_s: float = 2.0,
                 retry_s: float = 1.0, write_timeout_s: float = 0.5) -> None:
        if baud is not None and int(baud) not in BAUD_RATES:
            raise ValueError(f"p2os baud {baud}: P2OS robots use one of {', '.join(map(str, BAUD_RATES))}")
        if not 0.0 < pulse_s < 2.0:
            raise ValueError(f"p2os pulse_s {pulse_s}: must be in (0, 2) s, under the robot's watchdog")
        self.port = str(port)
        self.forced_baud = None if baud is None else int(baud)
        self.baud = self.forced_baud or DEFAULT_BAUD  # the rate in use (found by probing)
        self.first_sip_timeout_s = float(first_sip_timeout_s)  # a SIP is due every 100 ms
        self.axle_m = float(axle_m)  # only for VEL2-free fallbacks; the yaw rate uses the model's factors
        self._want_speed = float(max_speed_mps)
        self._want_yaw = float(max_yaw_rate_radps)
        self.max_speed_mps = min(self._want_speed, FIRMWARE_MAX_SPEED_MPS)
        self.max_yaw_rate_radps = min(self._want_yaw, math.radians(FIRMWARE_MAX_YAW_DEGPS))
        self.pulse_s = float(pulse_s)
        self.sync_timeout_s = float(sync_timeout_s)
        self.sync_tries = int(sync_tries)
        self.stall_s = float(stall_s)
        self.retry_s = float(retry_s)
        self.write_timeout_s = float(write_timeout_s)
        self.motors_wanted = bool(enable_motors)  # what clients last asked for
        self.parser = PacketParser()
        self.odometry = Odometry()
        self.sonar = SonarBank(sonar_count, min_m=sonar_min_m, max_m=sonar_max_m)
        self.ident: RobotIdent | None = None
        self.params: RobotParams | None = None
        self.bad_sips = 0
        self.other_packets = 0
        self.reconnects = 0  # faults recovered from
        self.fault_count = 0  # faults seen
        self._fault: str | None = None
        self._write_fault: str | None = None  # a failed write seen on the host's thread
        self._ser: serial.Serial | None = None
        self._cond = threading.Condition()
        self._wlock = threading.Lock()
        self._last_write = 0.0
        self._sips = 0
        self._vx = self._va = 0.0
        self._stall = False
        self._motors = False
        self._battery_v = 0.0
        self._received = 0.0
        self._stop = threading.Event()
        self._io: threading.Thread | None = None

    # ---- connection ---------------------------------------------------------------------

    def connect(self) -> RobotIdent:
        """Open the port, find the rate, handshake, OPEN, ENABLE 0, wait for the first SIP,
        and start the I/O thread (which keeps the link up from then on)."""
        self._open_and_sync(initial=True)
        assert self.ident is not None and self.params is not None
        log.info("p2os: connected to %s (%s %s) on %s at %d baud%s; motors off until a client enables them",
                 self.ident.name, self.ident.robot_class, self.ident.subclass, self.port, self.baud,
                 "" if self.forced_baud else " (found by probing)")
        p = self.params
        log.info("p2os: model %s: DistConvFactor %g mm/tick, DiffConvFactor %g, RangeConvFactor %g mm,"
                 " AngleConvFactor %g rad (Player robot_params.cc)", p.subclass, p.dist_conv_mm, p.diff_conv,
                 p.range_conv_mm, p.angle_conv_rad)
        log.info("p2os: battery %.1f V at connect", self._battery_v)
        self._io = threading.Thread(target=self._io_loop, name="p2os-io", daemon=True)
        self._io.start()
        return self.ident

    def _open_port(self, baud: int) -> None:
        try:
            self._ser = serial.Serial(self.port, baud, timeout=0.05, write_timeout=self.write_timeout_s)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise P2OSError(f"p2os: cannot open serial port {self.port}: {exc}") from None
        self._ser.reset_input_buffer()

    def _open_and_sync(self, *, initial: bool) -> None:
        """Open, probe the rates, handshake and OPEN; on failure the port is closed again."""
        rates = (self.forced_baud,) if self.forced_baud else PROBE_ORDER
        tries = self.sync_tries if len(rates) == 1 else PROBE_TRIES
        t0, attempts = time.monotonic(), 0
        try:
            self._open_port(rates[0])
            ident = None
            for k, rate in enumerate(rates):
                if k:
                    assert self._ser is not None
                    self._ser.baudrate = rate  # tcsetattr on the open port, as p2os.cc does
                    self._ser.reset_input_buffer()
                    log.info("p2os: no answer on %s at %d baud; trying %d", self.port, rates[k - 1], rate)
                ident, n = self._handshake(tries)
                attempts += n
                if ident is not None:
                    self.baud = rate
                    break
            if ident is None:
                said = f"{rates[0]} baud" if len(rates) == 1 else f"{', '.join(map(str, rates[:-1]))} or {rates[-1]} baud"
                raise P2OSError(
                    f"p2os: no answer from a P2OS robot on {self.port} at {said}"
                    f" ({attempts} SYNC attempts over {time.monotonic() - t0:.1f} s):"
                    " is the robot on, the cable in and the baud rate right (--baud)?"
                )
            params = robot_params(ident.robot_class, ident.subclass, where=self.port)  # UnknownModel
            with self._cond:
                self.ident, self.params = ident, params
                self.odometry.set_factors(params.dist_conv_mm, params.angle_conv_rad)
                self.sonar.unit_m = params.range_conv_mm * 0.001
                self.max_speed_mps = min(self._want_speed, params.max_vel_mmps / 1000.0)
                self.max_yaw_rate_radps = min(self._want_yaw, math.radians(params.max_rvel_degps))
                if not initial:
                    self.odometry.rebase()
                sips0 = self._sips
            self._send_raw(Cmd.OPEN)
            self._send_raw(Cmd.PULSE)
            # Motors as clients last asked (off at first connect); an explicit ENABLE 0 also
            # switches off motors a crashed client left on.
            self._send_raw(Cmd.ENABLE, 1 if self.motors_wanted else 0)
            deadline = time.monotonic() + self.first_sip_timeout_s
            while time.monotonic() < deadline:
                self._pump(deadline - time.monotonic())
                if self._sips > sips0:
                    return
            raise P2OSError(f"p2os: the robot on {self.port} answered the handshake but sent no SIP"
                            f" within {self.first_sip_timeout_s:g} s of OPEN")
        except BaseException:
            self._close_port()
            raise

    def _pump(self, timeout_s: float) -> int:
        """Read whatever arrives within timeout_s (at least one read) and take its SIPs."""
        ser = self._ser
        assert ser is not None
        deadline = time.monotonic() + max(0.0, timeout_s)
        n = 0
        while True:
            chunk = ser.read(max(1, ser.in_waiting))
            if chunk:
                pkts = self.parser.feed(chunk)
                if pkts:
                    self._take(pkts)
                    return len(pkts)
            if time.monotonic() >= deadline:
                return n

    def _read_packets(self, timeout_s: float) -> list[bytes]:
        assert self._ser is not None
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            chunk = self._ser.read(max(1, self._ser.in_waiting))
            if chunk:
                pkts = self.parser.feed(chunk)
                if pkts:
                    return pkts
        return []

    def _handshake(self, tries: int) -> tuple[RobotIdent | None, int]:
        """SYNC0/1/2 at the port's current rate: (ident, attempts), ident None if no answer."""
        stage, misses = 0, 0
        while True:
            if self._stop.is_set():
                raise P2OSError(f"p2os: closing {self.port}")
            self._send_raw(stage)
            got_echo = False
            deadline = time.monotonic() + self.sync_timeout_s
            while time.monotonic() < deadline and not got_echo:
                for pkt in self._read_packets(deadline - time.monotonic()):
                    if is_sip(pkt):
                        # Still open from an earlier client: close it and start again.
                        log.info("p2os: robot on %s was left open; closing it first", self.port)
                        self._send_raw(Cmd.CLOSE)
                        stage = -1
                        got_echo = True
                        break
                    if pkt[0] == stage:
                        got_echo = True
                        if stage == Cmd.SYNC2:
                            return _ident(pkt[1:]), misses + 1
                        break
            if got_echo:
                stage += 1
                continue
            misses += 1
            stage = 0
            if misses >= tries:
                return None, misses

    # ---- commands -----------------------------------------------------------------------

    def _send_raw(self, cmd: int, arg: int | str | None = None) -> bytes:
        pkt = encode_command(cmd, arg)
        ser = self._ser
        if ser is None:
            raise P2OSError(f"p2os: port {self.port} is not open")
        with self._wlock:
            try:
                ser.write(pkt)
            except serial.SerialTimeoutException:
                raise P2OSError(f"serial link {self.port} stalled: a write did not complete within"
                                f" {self.write_timeout_s:g} s") from None
            except (serial.SerialException, OSError, TypeError, AttributeError) as exc:
                raise P2OSError(f"serial link {self.port} failed: writing: {exc}") from None
            self._last_write = time.monotonic()
        return pkt

    def _send(self, cmd: int, arg: int | str | None = None) -> bytes:
        """A command from a client (the host's thread): refused while the link is down."""
        fault = self._fault
        if fault is not None:
            raise LinkFault(fault)
        try:
            return self._send_raw(cmd, arg)
        except P2OSError as exc:
            self._write_fault = str(exc)  # the I/O thread takes it from here
            raise LinkFault(str(exc)) from None

    def clamp(self, v_mps: float, w_radps: float) -> tuple[float, float]:
        """A set-point within the robot's bounds (ValueError if not finite)."""
        return clamp_setpoint(v_mps, w_radps, self.max_speed_mps, self.max_yaw_rate_radps, who="p2os")

    def set_speed(self, v_mps: float, w_radps: float) -> bytes:
        """Send VEL [mm/s] and RVEL [deg/s] for (v, w), clamped; returns the bytes sent."""
        v, w = self.clamp(v_mps, w_radps)
        return self._send(Cmd.VEL, int(round(1000.0 * v))) + self._send(Cmd.RVEL, int(round(math.degrees(w))))

    def set_motor_power(self, on: bool) -> bytes:
        """ENABLE 1 or 0 (Player's MOTOR_POWER); kept across reconnects."""
        self.motors_wanted = bool(on)
        return self._send(Cmd.ENABLE, 1 if on else 0)

    def stop(self) -> bytes:
        """STOP: both set-points to zero at once."""
        return self._send(Cmd.STOP)

    def set_odometry(self, x: float, y: float, yaw: float) -> None:
        """Make the odometric pose read (x, y, yaw) from now on (kept on this side)."""
        with self._cond:
            self.odometry.set_pose(x, y, yaw)

    # ---- the I/O thread: data, keep-alive, faults and reconnection ----------------------

    @property
    def fault(self) -> str | None:
        """What is wrong with the link now (port and what happened), or None while it is up."""
        return self._fault

    def _io_loop(self) -> None:
        while not self._stop.is_set():
            reason = self._serve()
            if reason is None or self._stop.is_set():
                return
            self._recover(reason)

    def _serve(self) -> str | None:
        """Read SIPs and keep the watchdog fed until a fault (its reason) or stop (None)."""
        ser = self._ser
        if ser is None:
            return f"serial link {self.port} failed: the port is closed"
        last_sip = max(self._received, time.monotonic())
        n = self._sips
        while not self._stop.is_set():
            if self._write_fault is not None:
                return self._write_fault
            try:
                chunk = ser.read(max(1, ser.in_waiting))
            except (serial.SerialException, OSError, TypeError, AttributeError) as exc:
                return f"serial link {self.port} failed: reading: {exc}"
            if chunk:
                pkts = self.parser.feed(chunk)
                if pkts:
                    self._take(pkts)
            now = time.monotonic()
            if self._sips != n:
                n, last_sip = self._sips, now
            elif now - last_sip >= self.stall_s:
                return f"serial link {self.port} stalled: no SIP for {self.stall_s:.1f} s"
            if now - self._last_write >= self.pulse_s:
                try:
                    self._send_raw(Cmd.PULSE)
                except P2OSError as exc:
                    return str(exc)
        return None

    def _recover(self, reason: str) -> None:
        """Stop the robot if the line still carries it, drop the port, reconnect until it answers."""
        t0 = time.monotonic()
        self.fault_count += 1
        with self._cond:
            self._fault = f"{reason}; reconnecting"
            self._cond.notify_all()
        log.error("p2os: %s; stopping the robot if the line allows and reconnecting every %g s",
                  reason, self.retry_s)
        try:
            self._send_raw(Cmd.STOP)  # may never arrive: the robot's own watchdog halts it after 2 s
        except P2OSError:
            pass
        self._close_port()
        attempt = 0
        while not self._stop.is_set():
            attempt += 1
            with self._cond:
                self._fault = f"{reason}; reconnecting (attempt {attempt})"
            self.parser.reset()
            try:
                self._open_and_sync(initial=False)
            except (P2OSError, ValueError) as exc:
                if attempt == 1 or attempt % 10 == 0:
                    log.warning("p2os: reconnecting to %s, attempt %d: %s", self.port, attempt, exc)
                self._stop.wait(self.retry_s)
                continue
            with self._cond:
                self._fault = None
                self._write_fault = None
                self.reconnects += 1
                self._cond.notify_all()
            log.warning("p2os: link to %s on %s back after %.1f s (%d attempts) at %d baud; the pose"
                        " continues from where it stood; motors %s", self.ident.name if self.ident else "?",
                        self.port, time.monotonic() - t0, attempt, self.baud,
                        "on (as clients asked)" if self.motors_wanted else "off")
            return

    def _take(self, pkts: list[bytes]) -> None:
        with self._cond:
            p = self.params
            for pkt in pkts:
                if not is_sip(pkt):
                    self.other_packets += 1
                    continue
                try:
                    s = decode_sip(pkt)
                except SipError as exc:
                    self.bad_sips += 1
                    log.debug("p2os: %s", exc)
                    continue
                self._take_sip(s, p)
            self._cond.notify_all()

    def _take_sip(self, s: Sip, p: RobotParams | None) -> None:
        vel = p.vel_conv if p is not None else 1.0
        diff = p.diff_conv if p is not None else 2.0 / (1000.0 * self.axle_m)
        self.odometry.update(s)
        self.sonar.update(s.sonars)
        lv, rv = s.lvel * vel, s.rvel * vel  # [mm/s]
        self._vx = 0.0005 * (lv + rv)
        # The firmware's own yaw rate when it sends one; else ARIA's DiffConvFactor formula
        # (reedhedges/AriaCoda src/ArRobot.cpp, processMotorPacket: myRotVel).
        self._va = math.radians(0.1 * s.rotvel) if s.rotvel is not None else 0.5 * (rv - lv) * diff
        self._stall = s.left_stalled or s.right_stalled
        self._motors = s.motors_enabled
        self._battery_v = s.battery_v
        self._sips += 1
        self._received = time.monotonic()

    @property
    def state(self) -> P2OSState:
        """The robot as of the newest SIP."""
        with self._cond:
            x, y, a = self.odometry.pose
            return P2OSState(sips=self._sips, x=x, y=y, yaw=a, vx=self._vx, va=self._va, stall=self._stall,
                             motors_enabled=self._motors, battery_v=self._battery_v,
                             sonar_m=self.sonar.ranges.copy(), received_s=self._received)

    def wait_sips(self, n: int, timeout_s: float) -> bool:
        """Block until at least n SIPs have been decoded since connect."""
        with self._cond:
            return self._cond.wait_for(lambda: self._sips >= n, timeout=timeout_s)

    def wait_fault(self, faulted: bool, timeout_s: float) -> bool:
        """Block until the link is faulted (True) or up again (False)."""
        with self._cond:
            return self._cond.wait_for(lambda: (self._fault is not None) == faulted, timeout=timeout_s)

    # ---- shutdown -----------------------------------------------------------------------

    def close(self) -> None:
        """STOP, CLOSE, and release the port (safe to call twice)."""
        self._stop.set()
        if self._io is not None and self._io is not threading.current_thread():
            self._io.join(timeout=5.0)
        if self._ser is None:
            return
        try:
            self._send_raw(Cmd.STOP)
            self._send_raw(Cmd.CLOSE)
            self._ser.flush()
        except (P2OSError, serial.SerialException, OSError) as exc:
            log.warning("p2os: stopping the robot on %s: %s", self.port, exc)
        self._close_port()

    def _shutdown_port(self) -> None:
        """Stop the I/O thread and drop the port without a word to the robot (tests: a crash)."""
        self._stop.set()
        if self._io is not None and self._io is not threading.current_thread():
            self._io.join(timeout=5.0)
        self._close_port()

    def _close_port(self) -> None:
        ser, self._ser = self._ser, None
        if ser is not None:
            try:
                ser.close()
            except (serial.SerialException, OSError):
                pass


def _ident(raw: bytes) -> RobotIdent:
    parts = raw.split(b"\0")
    txt = [p.decode("ascii", "replace") for p in parts[:3]] + ["", "", ""]
    return RobotIdent(name=txt[0], robot_class=txt[1], subclass=txt[2])
