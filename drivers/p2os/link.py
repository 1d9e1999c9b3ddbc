"""The client side of P2OS: talk to a Pioneer's microcontroller over a serial port.

:meth:`P2OSLink.connect` opens the port, runs the SYNC0/1/2 handshake (each echoed; SYNC2's
reply names the robot), sends OPEN, PULSE and ENABLE 1 and waits for the first SIP. A
reader thread then decodes every SIP into a continuous odometric pose (the 16-bit counters
unwrapped), wheel velocities, stall and the newest sonar ranges, and sends a PULSE whenever
nothing else went out for ``pulse_s`` (0.5 s, well under the robot's 2 s watchdog).

Velocity set-points are VEL [mm/s] and RVEL [deg/s], clamped to the lower of the platform's
bounds and the firmware's. :meth:`close` sends STOP then CLOSE. Packets that fail the
checksum or the count are rejected and counted by the parser; a packet that passes but is
not a valid SIP is counted in ``bad_sips``; neither changes the pose.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from dataclasses import dataclass

import numpy as np
import serial

from ais.drivers.p2os.packet import Cmd, PacketParser, encode_command
from ais.drivers.p2os.sip import Odometry, SipError, SonarBank, decode_sip, is_sip

log = logging.getLogger("ais.drivers.p2os")

FIRMWARE_MAX_SPEED_MPS = 2.2  # P3-DX (ARIA params)
FIRMWARE_MAX_YAW_DEGPS = 500.0
DEFAULT_BAUD = 9600
BAUD_RATES = (9600, 19200, 38400, 57600, 115200)


class P2OSError(ConnectionError):
    """The robot cannot be reached or does not speak P2OS; the message names the port."""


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
    """One serial connection to a P2OS robot."""

    def __init__(self, port: str, *, baud: int = DEFAULT_BAUD, axle_m: float = 0.33,
                 max_speed_mps: float = FIRMWARE_MAX_SPEED_MPS,
                 max_yaw_rate_radps: float = math.radians(FIRMWARE_MAX_YAW_DEGPS),
                 sonar_count: int = 16, sonar_min_m: float = 0.0, sonar_max_m: float = 5.0,
                 pulse_s: float = 0.5, sync_timeout_s: float = 0.4, sync_tries: int = 5,
                 enable_motors: bool = True, first_sip_timeout_s: float = 5.0) -> None:
        if int(baud) not in BAUD_RATES:
            raise ValueError(f"p2os baud {baud}: P2OS robots use one of {', '.join(map(str, BAUD_RATES))}")
        if not 0.0 < pulse_s < 2.0:
            raise ValueError(f"p2os pulse_s {pulse_s}: must be in (0, 2) s, under the robot's watchdog")
        self.port = str(port)
        self.baud = int(baud)
        self.first_sip_timeout_s = float(first_sip_timeout_s)  # a SIP is due every 100 ms
        self.axle_m = float(axle_m)
        self.max_speed_mps = min(float(max_speed_mps), FIRMWARE_MAX_SPEED_MPS)
        self.max_yaw_rate_radps = min(float(max_yaw_rate_radps), math.radians(FIRMWARE_MAX_YAW_DEGPS))
        self.pulse_s = float(pulse_s)
        self.sync_timeout_s = float(sync_timeout_s)
        self.sync_tries = int(sync_tries)
        self.enable_motors = bool(enable_motors)
        self.parser = PacketParser()
        self.odometry = Odometry()
        self.sonar = SonarBank(sonar_count, min_m=sonar_min_m, max_m=sonar_max_m)
        self.ident: RobotIdent | None = None
        self.bad_sips = 0
        self.other_packets = 0
        self.link_error: str | None = None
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
        self._reader: threading.Thread | None = None

    # ---- connection ---------------------------------------------------------------------

    def connect(self) -> RobotIdent:
        """Open the port, handshake, OPEN, ENABLE, and wait for the first SIP."""
        try:
            self._ser = serial.Serial(self.port, self.baud, timeout=0.05, write_timeout=2.0)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise P2OSError(f"p2os: cannot open serial port {self.port}: {exc}") from None
        try:
            self._ser.reset_input_buffer()
            self.ident = self._handshake()
            self._send(Cmd.OPEN)
            self._send(Cmd.PULSE)
            if self.enable_motors:
                self._send(Cmd.ENABLE, 1)
            self._reader = threading.Thread(target=self._read_loop, name="p2os-reader", daemon=True)
            self._reader.start()
            if not self.wait_sips(1, timeout_s=self.first_sip_timeout_s):
                raise P2OSError(f"p2os: the robot on {self.port} answered the handshake but sent no SIP"
                                f" within {self.first_sip_timeout_s:g} s of OPEN")
        except BaseException:
            self._shutdown_port()
            raise
        log.info("p2os: connected to %s (%s %s) on %s at %d baud", self.ident.name, self.ident.robot_class,
                 self.ident.subclass, self.port, self.baud)
        return self.ident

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

    def _handshake(self) -> RobotIdent:
        stage, misses, t0 = 0, 0, time.monotonic()
        while True:
            self._send(stage)
            got_echo = False
            deadline = time.monotonic() + self.sync_timeout_s
            while time.monotonic() < deadline and not got_echo:
                for pkt in self._read_packets(deadline - time.monotonic()):
                    if is_sip(pkt):
                        # Still open from an earlier client: close it and start again.
                        log.info("p2os: robot on %s was left open; closing it first", self.port)
                        self._send(Cmd.CLOSE)
                        stage = -1
                        got_echo = True
                        break
                    if pkt[0] == stage:
                        got_echo = True
                        if stage == Cmd.SYNC2:
                            return _ident(pkt[1:])
                        break
            if got_echo:
                stage += 1
                continue
            misses += 1
            stage = 0
            if misses >= self.sync_tries:
                raise P2OSError(
                    f"p2os: no answer from a P2OS robot on {self.port} at {self.baud} baud"
                    f" ({misses} SYNC attempts over {time.monotonic() - t0:.1f} s):"
                    " is the robot on, the cable in and the baud rate right (--baud)?"
                )

    # ---- commands -----------------------------------------------------------------------

    def _send(self, cmd: int, arg: int | str | None = None) -> bytes:
        pkt = encode_command(cmd, arg)
        ser = self._ser
        if ser is None:
            raise P2OSError(f"p2os: port {self.port} is not open")
        with self._wlock:
            try:
                ser.write(pkt)
            except (serial.SerialException, OSError) as exc:
                raise P2OSError(f"p2os: writing to {self.port} failed: {exc}") from None
            self._last_write = time.monotonic()
        return pkt

    def clamp(self, v_mps: float, w_radps: float) -> tuple[float, float]:
        """A set-point within the robot's bounds."""
        if not (math.isfinite(v_mps) and math.isfinite(w_radps)):
            raise ValueError(f"p2os set-point ({v_mps}, {w_radps}): must be finite")
        return (max(-self.max_speed_mps, min(self.max_speed_mps, float(v_mps))),
                max(-self.max_yaw_rate_radps, min(self.max_yaw_rate_radps, float(w_radps))))

    def set_speed(self, v_mps: float, w_radps: float) -> bytes:
        """Send VEL [mm/s] and RVEL [deg/s] for (v, w), clamped; returns the bytes sent."""
        v, w = self.clamp(v_mps, w_radps)
        return self._send(Cmd.VEL, int(round(1000.0 * v))) + self._send(Cmd.RVEL, int(round(math.degrees(w))))

    def set_motor_power(self, on: bool) -> bytes:
        """ENABLE 1 or 0."""
        return self._send(Cmd.ENABLE, 1 if on else 0)

    def stop(self) -> bytes:
        """STOP: both set-points to zero at once."""
        return self._send(Cmd.STOP)

    def set_odometry(self, x: float, y: float, yaw: float) -> None:
        """Make the odometric pose read (x, y, yaw) from now on (kept on this side)."""
        with self._cond:
            self.odometry.set_pose(x, y, yaw)

    # ---- data ---------------------------------------------------------------------------

    def _read_loop(self) -> None:
        ser = self._ser
        assert ser is not None
        while not self._stop.is_set():
            try:
                chunk = ser.read(max(1, ser.in_waiting))
            except (serial.SerialException, OSError, TypeError) as exc:
                if not self._stop.is_set():
                    self.link_error = f"p2os: reading {self.port} failed: {exc}"
                    log.error("%s", self.link_error)
                    with self._cond:
                        self._cond.notify_all()
                return
            if chunk:
                pkts = self.parser.feed(chunk)
                if pkts:
                    self._take(pkts)
            if time.monotonic() - self._last_write >= self.pulse_s:
                try:
                    self._send(Cmd.PULSE)
                except P2OSError as exc:
                    if not self._stop.is_set():
                        self.link_error = str(exc)
                        log.error("%s", exc)
                    return

    def _take(self, pkts: list[bytes]) -> None:
        with self._cond:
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
                self.odometry.update(s)
                self.sonar.update(s.sonars)
                self._vx = 0.0005 * (s.lvel + s.rvel)
                self._va = 0.001 * (s.rvel - s.lvel) / self.axle_m
                self._stall = s.left_stalled or s.right_stalled
                self._motors = s.motors_enabled
                self._battery_v = 0.1 * s.battery_dv
                self._sips += 1
                self._received = time.monotonic()
            self._cond.notify_all()

    @property
    def state(self) -> P2OSState:
        """The robot as of the newest SIP."""
        with self._cond:
            x, y, a = self.odometry.pose
            return P2OSState(sips=self._sips, x=x, y=y, yaw=a, vx=self._vx, va=self._va, stall=self._stall,
                             motors_enabled=self._motors, battery_v=self._battery_v,
                             sonar_m=self.sonar.ranges.copy(), received_s=self._received)

    def wait_sips(self, n: int, timeout_s: float) -> bool:
        """Block until at least n SIPs have been decoded since connect (or a link error)."""
        with self._cond:
            return self._cond.wait_for(lambda: self._sips >= n or self.link_error is not None,
                                       timeout=timeout_s) and self._sips >= n

    # ---- shutdown -----------------------------------------------------------------------

    def close(self) -> None:
        """STOP, CLOSE, and release the port (safe to call twice)."""
        if self._ser is None:
            return
        try:
            self._send(Cmd.STOP)
            self._send(Cmd.CLOSE)
            self._ser.flush()
        except (P2OSError, serial.SerialException, OSError) as exc:
            log.warning("p2os: stopping the robot on %s: %s", self.port, exc)
        self._shutdown_port()

    def _shutdown_port(self) -> None:
        self._stop.set()
        if self._reader is not None and self._reader is not threading.current_thread():
            self._reader.join(timeout=2.0)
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
