"""The robot side of P2OS on a pseudo-terminal: an emulated Pioneer's microcontroller.

It answers the SYNC0/1/2 handshake (SYNC2's reply holds name, class and subclass), sends a
standard SIP every ``sip_period_s`` while open, applies the motion commands to a
:class:`~ais.drivers.robot_backend.RobotBackend`, and, as ARCOS does, halts the robot when no
command packet has arrived for ``watchdog_s``. What it does with each command:

    SYNC0/1/2 handshake; 0 after OPEN is PULSE        OPEN   start SIPs, zero the odometry
    CLOSE  stop the motors and SIPs, back to unsynced   ENABLE 1/0 motors on/off
    VEL mm/s, RVEL deg/s (+ = counter-clockwise)        VEL2   left (high byte), right (low byte) in 20 mm/s
    SETV mm/s, SETRV deg/s: the maxima                  SETO   odometry back to (0, 0, 0)
    STOP   both set-points to 0                         SONAR 1/0 sonar readings in SIPs on/off
    HOSTBAUD 0-4: recorded (a pty has no baud rate)     anything else: counted and ignored

Motors start disabled (as after power-on): motion commands are held until ENABLE 1.
Every packet that passes the checksum feeds the watchdog, whatever its command. A real
robot also ramps its speed with its acceleration limits; this one takes each set-point at once.

The SIPs are in the raw units of the model ``subclass`` names (``params``, from Player's
robot_params.cc): XPOS/YPOS are 15-bit counters of DistConvFactor-mm ticks (ARIA masks them
with 0x7fff, reedhedges/AriaCoda src/ArRobot.cpp), sonar ranges in RangeConvFactor-mm, and
the wheel speeds are those whose ARIA yaw rate, (RVEL - LVEL) / 2 x DiffConvFactor, is the
body's; ROTVEL [0.1 deg/s] follows CHARGE unless ``send_rotvel`` is false (older ARCOS), and
BATTERYX10 is in 0.1 V as the battery byte.

Faults for tests: :meth:`stall_link` holds the line (nothing read, no SIP sent) while the
robot's clock and watchdog run on; the robot listens at ``host_baud`` only (a pty keeps the
rate the driver set, :func:`~ais.drivers.serial_pty.line_baud`) and ignores bytes sent at
another rate, as a UART at the wrong rate sees only framing errors.
"""

from __future__ import annotations

import logging
import math
from collections import Counter
from dataclasses import dataclass, field

from ais.drivers.p2os.packet import (
    HOSTBAUD_RATES,
    VEL2_UNIT_MMPS,
    Cmd,
    CommandError,
    PacketParser,
    decode_command,
    frame,
)
from ais.drivers.p2os.params import MODELS, RobotParams
from ais.drivers.hardware import EmulatedFirmware
from ais.drivers.kinematics import normalize_angle
from ais.drivers.p2os.sip import FLAG_MOTORS_ON, FLAG_SONARS_ON, Sip, encode_sip
from ais.drivers.robot_backend import RobotBackend
from ais.drivers.serial_pty import PtyPort, line_baud

log = logging.getLogger("ais.drivers.p2os")

FIRMWARE_MAX_MMPS = 2200  # P3-DX firmware bound (ARIA params)
FIRMWARE_MAX_DEGPS = 500


@dataclass
class EmulatorStats:
    """What the emulated robot has received and done."""

    commands: Counter = field(default_factory=Counter)  # command number -> packets applied
    sips: int = 0
    watchdog_stops: int = 0
    unknown: int = 0  # packets with an unknown command or bad argument
    hostbaud: int | None = None
    wrong_baud_bytes: int = 0  # bytes that arrived while the line was at another rate


class P2OSEmulator(EmulatedFirmware):
    """An emulated P2OS robot serving one pty; ``path`` is the port a driver opens."""

    def __init__(self, backend: RobotBackend, *, port: PtyPort | None = None, name: str = "ais-emulated",
                 robot_class: str = "Pioneer", subclass: str = "p3dx-sh", sip_period_s: float = 0.1,
                 watchdog_s: float = 2.0, sonars_per_sip: int = 16, odom_origin_mm: tuple[int, int] = (0, 0),
                 battery_dv: int = 125, params: RobotParams | None = None, send_rotvel: bool = True,
                 host_baud: int | None = 9600) -> None:
        super().__init__(backend, port, sip_period_s, "p2os-emulator")
        self.ident = (name, robot_class, subclass)
        # An unknown subclass (to test the driver's refusal) counts as a p3dx-sh does.
        self.params = params or MODELS.get((robot_class.lower(), subclass.lower()), MODELS["pioneer", "p3dx-sh"])
        self.send_rotvel = bool(send_rotvel)
        self.host_baud = host_baud
        self.sip_period_s = float(sip_period_s)
        self.watchdog_s = float(watchdog_s)
        self.sonars_per_sip = int(sonars_per_sip)
        self.origin_mm = (int(odom_origin_mm[0]), int(odom_origin_mm[1]))
        self.battery_dv = int(battery_dv)
        self.stats = EmulatorStats()
        self.parser = PacketParser()
        self._sync = 0  # handshake stage: 0..2 waiting for SYNCn, 3 synced
        self.is_open = False
        self.motors_on = False
        self.sonars_on = True
        self._v_mmps = 0.0
        self._w_degps = 0.0
        self._max_mmps = float(FIRMWARE_MAX_MMPS)
        self._max_degps = float(FIRMWARE_MAX_DEGPS)
        self._odom0 = (0.0, 0.0, 0.0)
        self._sonar_next = 0
        self._emu_time = 0.0
        self._last_cmd = 0.0  # emulated time of the last good packet
        self._tripped = False

    def inject(self, raw: bytes) -> None:
        """Put raw bytes on the line towards the driver (tests: corrupted or cut packets)."""
        self.port.write(raw)

    @property
    def setpoint(self) -> tuple[float, float]:
        """The motion set-point now: v [m/s], w [rad/s] (0 while the motors are off)."""
        if not self.motors_on:
            return 0.0, 0.0
        return self._v_mmps / 1000.0, math.radians(self._w_degps)

    # ---- incoming bytes ---------------------------------------------------------------

    def _at_wrong_rate(self) -> bool:
        rate = line_baud(self.port)
        return self.host_baud is not None and rate is not None and rate != self.host_baud

    def _on_bytes(self, data: bytes) -> None:
        if self._at_wrong_rate():
            self.stats.wrong_baud_bytes += len(data)
            return
        with self._cond:
            for pkt in self.parser.feed(data):
                self._on_packet(pkt)
            self._cond.notify_all()

    def _reply(self, data: bytes) -> None:
        self.port.write(frame(data))

    def _on_packet(self, data: bytes) -> None:
        try:
            c = decode_command(data)
        except CommandError as exc:
            self.stats.unknown += 1
            log.debug("p2os emulator: %s", exc)
            return
        self._last_cmd = self._emu_time
        if self._tripped:
            self._tripped = False
        if self._sync < 3:
            self._handshake(c.cmd)
            return
        if not self.is_open:
            if c.cmd == Cmd.OPEN:
                self.is_open = True
                self._zero_odometry()
            elif c.cmd == Cmd.SYNC0:  # a client starting over
                self._sync = 0
                self._handshake(c.cmd)
                return
            elif c.cmd == Cmd.CLOSE:
                self._sync = 0
            self.stats.commands[c.cmd] += 1
            return
        self.stats.commands[c.cmd] += 1
        cmd, val = c.cmd, c.value
        if cmd == Cmd.PULSE:
            pass
        elif cmd == Cmd.CLOSE:
            self.is_open = False
            self.motors_on = False
            self._v_mmps = self._w_degps = 0.0
            self._sync = 0
            log.info("p2os emulator: CLOSE: motors off, SIPs stopped (%d sent)", self.stats.sips)
        elif cmd == Cmd.ENABLE:
            self.motors_on = val != 0
        elif cmd == Cmd.VEL:
            self._v_mmps = max(-self._max_mmps, min(self._max_mmps, float(val)))
        elif cmd == Cmd.RVEL:
            self._w_degps = max(-self._max_degps, min(self._max_degps, float(val)))
        elif cmd == Cmd.VEL2:
            raw = c.raw16
            left = ((raw >> 8) & 0xFF) - (256 if raw & 0x8000 else 0)
            right = (raw & 0xFF) - (256 if raw & 0x80 else 0)
            lm, rm = left * VEL2_UNIT_MMPS, right * VEL2_UNIT_MMPS
            axle_mm = 2.0 / self.params.diff_conv  # the model's effective axle (DiffConvFactor)
            self._v_mmps = max(-self._max_mmps, min(self._max_mmps, 0.5 * (lm + rm)))
            self._w_degps = max(-self._max_degps, min(self._max_degps, math.degrees((rm - lm) / axle_mm)))
        elif cmd == Cmd.SETV:
            self._max_mmps = float(min(abs(val), FIRMWARE_MAX_MMPS))
        elif cmd == Cmd.SETRV:
            self._max_degps = float(min(abs(val), FIRMWARE_MAX_DEGPS))
        elif cmd == Cmd.SETO:
            self._zero_odometry()
        elif cmd == Cmd.STOP:
            self._v_mmps = self._w_degps = 0.0
        elif cmd == Cmd.SONAR:
            self.sonars_on = val != 0
        elif cmd == Cmd.HOSTBAUD:
            if 0 <= val < len(HOSTBAUD_RATES):
                self.stats.hostbaud = HOSTBAUD_RATES[val]
        else:
            self.stats.commands[c.cmd] -= 1
            self.stats.unknown += 1
        self._apply()

    def _handshake(self, cmd: int) -> None:
        stage = self._sync
        if cmd == stage:
            if cmd == Cmd.SYNC2:
                name, cls, sub = (s.encode("ascii", "replace") + b"\0" for s in self.ident)
                self._reply(bytes([Cmd.SYNC2]) + name + cls + sub)
            else:
                self._reply(bytes([cmd]))
            self._sync = stage + 1
        elif cmd == Cmd.SYNC0:
            self._sync = 0
            self._reply(bytes([Cmd.SYNC0]))
            self._sync = 1
        else:
            self._sync = 0  # out of order: the client must start again

    def _apply(self) -> None:
        v, w = self.setpoint
        self.backend.set_velocity(v, w)

    def _zero_odometry(self) -> None:
        self._odom0 = self.backend.read().odom

    # ---- the robot's clock --------------------------------------------------------------

    def _on_tick(self) -> None:
        with self._cond:
            self.backend.advance(self.sip_period_s)
            self._emu_time += self.sip_period_s
            if (self.is_open and not self._tripped and self._emu_time - self._last_cmd >= self.watchdog_s - 1e-9):
                self._tripped = True
                self._v_mmps = self._w_degps = 0.0
                self.stats.watchdog_stops += 1
                self._apply()
                log.info("p2os emulator: no command for %.1f s: robot halted", self.watchdog_s)
            if self.is_open and not self._loop.holding and not self._at_wrong_rate():
                try:
                    self.port.write(frame(encode_sip(self._sip())))
                except OSError:  # the pty was closed under us (a test pulling the cable)
                    return
                self.stats.sips += 1
            self._cond.notify_all()

    def _sip(self) -> Sip:
        r = self.backend.read()
        x0, y0, a0 = self._odom0
        dx, dy = r.odom[0] - x0, r.odom[1] - y0
        c, s = math.cos(-a0), math.sin(-a0)
        x, y = c * dx - s * dy, s * dx + c * dy
        yaw = normalize_angle(r.odom[2] - a0)
        p = self.params
        # Wheel speeds whose ARIA yaw rate, (RVEL - LVEL) / 2 x DiffConvFactor, is the body's.
        lvel = (1000.0 * r.v_mps - r.w_radps / p.diff_conv) / p.vel_conv
        rvel = (1000.0 * r.v_mps + r.w_radps / p.diff_conv) / p.vel_conv
        sonars: list[tuple[int, int]] = []
        rng = r.ranges.get("sonar")
        if self.sonars_on and rng is not None and len(rng):
            n = len(rng)
            k = min(self.sonars_per_sip, n)
            idx = [(self._sonar_next + j) % n for j in range(k)]
            self._sonar_next = (self._sonar_next + k) % n
            sonars = [(i, int(round(1000.0 * float(rng[i]) / p.range_conv_mm))) for i in idx]
        tick = p.dist_conv_mm  # [mm] per counter tick; the counters are 15 bits (encode_sip masks)
        th = int(round(yaw / p.angle_conv_rad))
        return Sip(
            moving=abs(lvel) + abs(rvel) > 0.5, xpos=int(round((self.origin_mm[0] + 1000.0 * x) / tick)),
            ypos=int(round((self.origin_mm[1] + 1000.0 * y) / tick)), thpos=th,
            lvel=int(round(lvel)), rvel=int(round(rvel)), battery_dv=self.battery_dv, battery_x10=self.battery_dv,
            stall_bump=0x0101 if r.stall else 0, control=th,
            flags=(FLAG_MOTORS_ON if self.motors_on else 0) | (FLAG_SONARS_ON if self.sonars_on else 0),
            sonars=sonars, rotvel=int(round(10.0 * math.degrees(r.w_radps))) if self.send_rotvel else None,
        )

