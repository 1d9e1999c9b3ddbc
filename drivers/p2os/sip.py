"""The standard Server Information Packet (SIP): what a P2OS robot reports every 100 ms.

Data bytes (little-endian), in the model's raw units (see ``params``; 1 mm a tick on a p3dx-sh):

    0   type       u8   0x32 motors stopped, 0x33 moving
    1   XPOS       u16  odometric x: a 15-bit counter [DistConvFactor mm] in bits 0-14
    3   YPOS       u16  odometric y: the same
    5   THPOS      s16  [AngleConvFactor rad] heading
    7   LVEL       s16  [VelConvFactor mm/s] left wheel
    9   RVEL       s16  [VelConvFactor mm/s] right wheel
    11  BATTERY    u8   [0.1 V]
    12  STALLBUMP  u16  bit 0: left wheel stalled; bit 8: right wheel stalled; bits 1-7 and
                        9-15: front and rear bumpers
    14  CONTROL    s16  [AngleConvFactor rad] heading set-point
    16  FLAGS      u16  bit 0: motors enabled; bits 1-4: sonar arrays on
    18  COMPASS    u8   [2 deg]
    19  SONARS     u8   number of sonar readings that follow
    20  n x (index u8, range u16 [RangeConvFactor mm])   only the sonars fired since the last SIP
    then GRIP u8, ANPORT u8, ANALOG u8, DIGIN u8, DIGOUT u8, BATTERYX10 u16 [0.1 V],
    CHARGE u8, ROTVEL s16 [0.1 deg/s]

Source: reedhedges/AriaCoda src/ArRobot.cpp, ``ArRobot::processMotorPacket``: XPOS and YPOS
are read ``& 0x7fff`` (the counters are 15 bits wide) and a step between two SIPs is unwrapped
by 0x8000; the battery byte and BATTERYX10 are both ``* .1`` volts; ROTVEL is ``/ 10.0``
deg/s when the packet holds it, else the yaw rate comes from the wheel speeds and
DiffConvFactor. The decoder reads everything up to the sonar pairs and takes each trailing
field if it is there (older firmware stops after the sonars, or after CHARGE).

:class:`Odometry` turns the wrapping counters into a continuous pose: each SIP's step is taken
modulo 0x8000 into [-0x4000, 0x3fff] ticks, then scaled by the model's DistConvFactor (ARIA
unwraps any step over 0x1000 ticks; both agree for every step under 4 m, and a SIP is due
every 0.1 s at most 2.2 m/s).
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field

import numpy as np

from ais.drivers.kinematics import normalize_angle

SIP_STOPPED = 0x32
SIP_MOVING = 0x33
TH_UNIT_RAD = 0.001534  # one THPOS unit (AngleConvFactor of every Pioneer 2/3 in params)
MM = 0.001  # [m] per mm
COUNTER_MASK = 0x7FFF  # XPOS/YPOS: 15-bit counters (ArRobot.cpp: bufToUByte2() & 0x7fff)
COUNTER_MOD = 0x8000
_HEAD = struct.Struct("<BHHhhhBHhHBB")  # type .. sonar count: 20 bytes
_TAIL = struct.Struct("<BBBBBHB")  # grip .. charge state: 8 bytes
_ROTVEL = struct.Struct("<h")  # ROTVEL [0.1 deg/s], after CHARGE on newer ARCOS
FLAG_MOTORS_ON = 0x0001
FLAG_SONARS_ON = 0x001E


@dataclass
class Sip:
    """One standard SIP, in the robot's own units."""

    moving: bool = False
    xpos: int = 0  # [DistConvFactor mm] 15-bit counter
    ypos: int = 0  # [DistConvFactor mm] 15-bit counter
    thpos: int = 0  # [AngleConvFactor rad] s16
    lvel: int = 0  # [VelConvFactor mm/s]
    rvel: int = 0  # [VelConvFactor mm/s]
    battery_dv: int = 120  # [0.1 V] u8
    stall_bump: int = 0
    control: int = 0
    flags: int = 0
    compass: int = 0
    sonars: list[tuple[int, int]] = field(default_factory=list)  # (index, range [RangeConvFactor mm])
    battery_x10: int | None = None  # [0.1 V] BATTERYX10 when the tail is present
    charge_state: int = 0
    rotvel: int | None = None  # [0.1 deg/s] ROTVEL when the firmware sends it

    @property
    def battery_v(self) -> float:
        """[V] BATTERYX10 when the SIP holds it (no 25.5 V cap), else the battery byte."""
        return 0.1 * (self.battery_x10 if self.battery_x10 is not None else self.battery_dv)

    @property
    def left_stalled(self) -> bool:
        """The left wheel is stalled."""
        return bool(self.stall_bump & 0x0001)

    @property
    def right_stalled(self) -> bool:
        """The right wheel is stalled."""
        return bool(self.stall_bump & 0x0100)

    @property
    def motors_enabled(self) -> bool:
        """The motors are powered (FLAGS bit 0)."""
        return bool(self.flags & FLAG_MOTORS_ON)


class SipError(ValueError):
    """Data bytes that are not a standard SIP."""


def encode_sip(s: Sip) -> bytes:
    """The data bytes of a standard SIP (frame them with ``packet.frame``)."""
    if len(s.sonars) > 40:
        raise ValueError(f"SIP: {len(s.sonars)} sonar readings do not fit one packet (at most 40)")
    head = _HEAD.pack(
        SIP_MOVING if s.moving else SIP_STOPPED, s.xpos & COUNTER_MASK, s.ypos & COUNTER_MASK, _s16(s.thpos),
        _s16(s.lvel), _s16(s.rvel), _clip(s.battery_dv, 0, 255), s.stall_bump & 0xFFFF, _s16(s.control),
        s.flags & 0xFFFF, _clip(s.compass, 0, 255), len(s.sonars),
    )
    pairs = b"".join(struct.pack("<BH", i & 0xFF, _clip(r, 0, 0xFFFF)) for i, r in s.sonars)
    x10 = s.battery_x10 if s.battery_x10 is not None else s.battery_dv  # both [0.1 V]
    tail = _TAIL.pack(0, 0, 0, 0, 0, _clip(x10, 0, 0xFFFF), s.charge_state & 0xFF)
    return head + pairs + tail + (b"" if s.rotvel is None else _ROTVEL.pack(_s16(s.rotvel)))


def decode_sip(data: bytes) -> Sip:
    """A standard SIP from a packet's data bytes; SipError names what does not fit."""
    if len(data) < _HEAD.size:
        raise SipError(f"SIP of {len(data)} bytes: a standard SIP has at least {_HEAD.size}")
    (typ, x, y, th, lv, rv, batt, sb, ctl, flags, compass, n) = _HEAD.unpack_from(data, 0)
    if typ not in (SIP_STOPPED, SIP_MOVING):
        raise SipError(f"packet type {typ:#04x} is not a standard SIP (0x32 or 0x33)")
    end = _HEAD.size + 3 * n
    if len(data) < end:
        raise SipError(f"SIP announces {n} sonar readings but holds {(len(data) - _HEAD.size) // 3}")
    sonars = [struct.unpack_from("<BH", data, _HEAD.size + 3 * k) for k in range(n)]
    s = Sip(moving=typ == SIP_MOVING, xpos=x & COUNTER_MASK, ypos=y & COUNTER_MASK, thpos=th, lvel=lv, rvel=rv, battery_dv=batt,
            stall_bump=sb, control=ctl, flags=flags, compass=compass, sonars=[(int(i), int(r)) for i, r in sonars])
    if len(data) >= end + _TAIL.size:
        *_, x10, charge = _TAIL.unpack_from(data, end)
        s.battery_x10, s.charge_state = int(x10), int(charge)
        if len(data) >= end + _TAIL.size + _ROTVEL.size:
            s.rotvel = int(_ROTVEL.unpack_from(data, end + _TAIL.size)[0])
    return s


def is_sip(data: bytes) -> bool:
    """Whether a packet's data is a standard SIP (by its type byte)."""
    return len(data) > 0 and data[0] in (SIP_STOPPED, SIP_MOVING)


def _s16(v: int) -> int:
    return max(-0x8000, min(0x7FFF, int(v)))


def _clip(v: int, lo: int, hi: int) -> int:
    return max(lo, min(hi, int(v)))


def wrap_delta15(new: int, old: int) -> int:
    """The step [ticks] between two readings of a 15-bit position counter, in [-0x4000, 0x3fff]."""
    return ((new - old + 0x4000) & COUNTER_MASK) - 0x4000


class Odometry:
    """A continuous odometric pose [m, m, rad] from the SIPs' wrapping counters.

    ``dist_conv_mm`` and ``angle_conv_rad`` are the model's factors (``params``). The first
    SIP is the origin of the raw pose (its heading as reported); :meth:`set_pose` lays an
    offset over it, so set_odom needs no round trip to the robot. After a reconnect the
    robot's counters start again (OPEN zeroes them): :meth:`rebase` makes the next SIP
    continue the pose where it stood instead of jumping.
    """

    def __init__(self, dist_conv_mm: float = 1.0, angle_conv_rad: float = TH_UNIT_RAD) -> None:
        self.dist_m = float(dist_conv_mm) * MM  # [m] per counter tick
        self.angle_conv_rad = float(angle_conv_rad)
        self._last: tuple[int, int] | None = None
        self._yaw_base = 0.0  # added to THPOS: nonzero after a rebase
        self._rebase_yaw = False
        self.raw_x_m = 0.0
        self.raw_y_m = 0.0
        self.raw_yaw = 0.0
        self._off = (0.0, 0.0, 0.0)  # pose = off (+) raw, as a rigid transform

    def set_factors(self, dist_conv_mm: float, angle_conv_rad: float) -> None:
        """Use a model's factors (once SYNC2 has named it)."""
        self.dist_m = float(dist_conv_mm) * MM
        self.angle_conv_rad = float(angle_conv_rad)

    def rebase(self) -> None:
        """Take the next SIP's counters as a fresh origin that continues the current pose."""
        if self._last is not None:
            self._last = None
            self._rebase_yaw = True

    def update(self, s: Sip) -> None:
        """Take one SIP's counters."""
        x, y = s.xpos & COUNTER_MASK, s.ypos & COUNTER_MASK
        th = s.thpos * self.angle_conv_rad
        if self._last is None:
            self._last = (x, y)
            if self._rebase_yaw:
                self._yaw_base = self.raw_yaw - th
                self._rebase_yaw = False
        # Unwrap in ticks, where the counter wraps, then scale (ArRobot.cpp does the same).
        dx = wrap_delta15(x, self._last[0]) * self.dist_m
        dy = wrap_delta15(y, self._last[1]) * self.dist_m
        if self._yaw_base:  # after a rebase the robot's axes turned with its zeroed heading
            c, sn = math.cos(self._yaw_base), math.sin(self._yaw_base)
            dx, dy = c * dx - sn * dy, sn * dx + c * dy
        self.raw_x_m += dx
        self.raw_y_m += dy
        self._last = (x, y)
        self.raw_yaw = normalize_angle(self._yaw_base + th)

    @property
    def pose(self) -> tuple[float, float, float]:
        """x [m], y [m], yaw [rad] in (-pi, pi]."""
        ox, oy, oa = self._off
        c, s = math.cos(oa), math.sin(oa)
        return (ox + c * self.raw_x_m - s * self.raw_y_m, oy + s * self.raw_x_m + c * self.raw_y_m,
                normalize_angle(oa + self.raw_yaw))

    def set_pose(self, x: float, y: float, yaw: float) -> None:
        """Make the current pose read (x, y, yaw) from now on."""
        oa = normalize_angle(yaw - self.raw_yaw)
        c, s = math.cos(oa), math.sin(oa)
        self._off = (x - (c * self.raw_x_m - s * self.raw_y_m), y - (s * self.raw_x_m + c * self.raw_y_m), oa)


class SonarBank:
    """The newest range of each sonar [m]; a SIP updates only the sonars it carries."""

    def __init__(self, count: int, *, min_m: float = 0.0, max_m: float = 5.0, range_conv_mm: float = 1.0) -> None:
        self.count = int(count)
        self.unit_m = float(range_conv_mm) * MM  # [m] per raw range unit (RangeConvFactor)
        self.min_m, self.max_m = float(min_m), float(max_m)
        self.ranges = np.full(self.count, self.max_m)  # nothing heard yet: no echo
        self.ignored = 0  # readings with an index beyond the array

    def update(self, pairs: list[tuple[int, int]]) -> None:
        """Take one SIP's (index, range [RangeConvFactor mm]) pairs."""
        for i, raw in pairs:
            if 0 <= i < self.count:
                self.ranges[i] = min(max(raw * self.unit_m, self.min_m), self.max_m)
            else:
                self.ignored += 1
