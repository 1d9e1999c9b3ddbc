"""The standard Server Information Packet (SIP): what a P2OS robot reports every 100 ms.

Data bytes (little-endian), as ARCOS sends them on a P3-DX (1 mm and 1 mm/s a unit):

    0   type       u8   0x32 motors stopped, 0x33 moving
    1   XPOS       u16  [mm] odometric x, wraps at 65536
    3   YPOS       u16  [mm] odometric y, wraps at 65536
    5   THPOS      s16  [0.001534 rad] heading
    7   LVEL       s16  [mm/s] left wheel
    9   RVEL       s16  [mm/s] right wheel
    11  BATTERY    u8   [0.1 V]
    12  STALLBUMP  u16  bit 0: left wheel stalled; bit 8: right wheel stalled; bits 1-7 and
                        9-15: front and rear bumpers
    14  CONTROL    s16  [0.001534 rad] heading set-point
    16  FLAGS      u16  bit 0: motors enabled; bits 1-4: sonar arrays on
    18  COMPASS    u8   [2 deg]
    19  SONARS     u8   number of sonar readings that follow
    20  n x (index u8, range u16 [mm])   only the sonars fired since the last SIP
    then GRIP u8, ANPORT u8, ANALOG u8, DIGIN u8, DIGOUT u8, BATTERYX10 u16, CHARGE u8

The decoder reads everything up to the sonar pairs and takes the trailing fields if they are
there (older firmware stops after the sonars).

:class:`Odometry` turns the wrapping 16-bit counters into a continuous pose: each SIP's step
is taken modulo 65536 into [-32768, 32767] mm, so a robot may drive any distance; a step
larger than 32 m between two SIPs (0.1 s apart) cannot happen at 2.2 m/s.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field

import numpy as np

SIP_STOPPED = 0x32
SIP_MOVING = 0x33
TH_UNIT_RAD = 0.001534  # one THPOS unit
MM = 0.001  # [m] a distance unit on a P3-DX (DistConvFactor 1.0)
_HEAD = struct.Struct("<BHHhhhBHhHBB")  # type .. sonar count: 20 bytes
_TAIL = struct.Struct("<BBBBBHB")  # grip .. charge state: 8 bytes
FLAG_MOTORS_ON = 0x0001
FLAG_SONARS_ON = 0x001E


def normalize_angle(a: float) -> float:
    """Wrap an angle [rad] into (-pi, pi]."""
    a = math.fmod(a + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


@dataclass
class Sip:
    """One standard SIP, in the robot's own units."""

    moving: bool = False
    xpos: int = 0  # [mm] u16
    ypos: int = 0  # [mm] u16
    thpos: int = 0  # [TH_UNIT_RAD] s16
    lvel: int = 0  # [mm/s]
    rvel: int = 0  # [mm/s]
    battery_dv: int = 120  # [0.1 V]
    stall_bump: int = 0
    control: int = 0
    flags: int = 0
    compass: int = 0
    sonars: list[tuple[int, int]] = field(default_factory=list)  # (index, range [mm])
    battery_cv: int | None = None  # [0.01 V] BATTERYX10 when the tail is present
    charge_state: int = 0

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
        SIP_MOVING if s.moving else SIP_STOPPED, s.xpos & 0xFFFF, s.ypos & 0xFFFF, _s16(s.thpos),
        _s16(s.lvel), _s16(s.rvel), _clip(s.battery_dv, 0, 255), s.stall_bump & 0xFFFF, _s16(s.control),
        s.flags & 0xFFFF, _clip(s.compass, 0, 255), len(s.sonars),
    )
    pairs = b"".join(struct.pack("<BH", i & 0xFF, _clip(r, 0, 0xFFFF)) for i, r in s.sonars)
    cv = s.battery_cv if s.battery_cv is not None else 10 * s.battery_dv
    return head + pairs + _TAIL.pack(0, 0, 0, 0, 0, _clip(cv, 0, 0xFFFF), s.charge_state & 0xFF)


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
    s = Sip(moving=typ == SIP_MOVING, xpos=x, ypos=y, thpos=th, lvel=lv, rvel=rv, battery_dv=batt,
            stall_bump=sb, control=ctl, flags=flags, compass=compass, sonars=[(int(i), int(r)) for i, r in sonars])
    if len(data) >= end + _TAIL.size:
        *_, cv, charge = _TAIL.unpack_from(data, end)
        s.battery_cv, s.charge_state = int(cv), int(charge)
    return s


def is_sip(data: bytes) -> bool:
    """Whether a packet's data is a standard SIP (by its type byte)."""
    return len(data) > 0 and data[0] in (SIP_STOPPED, SIP_MOVING)


def _s16(v: int) -> int:
    return max(-0x8000, min(0x7FFF, int(v)))


def _clip(v: int, lo: int, hi: int) -> int:
    return max(lo, min(hi, int(v)))


def wrap_delta16(new: int, old: int) -> int:
    """The step between two readings of a 16-bit counter, in [-32768, 32767]."""
    return ((new - old + 0x8000) & 0xFFFF) - 0x8000


class Odometry:
    """A continuous odometric pose [m, m, rad] from the SIPs' wrapping counters.

    The first SIP is the origin of the raw pose (its x and y, and the heading as reported);
    :meth:`set_pose` lays an offset over it, so set_odom needs no round trip to the robot.
    """

    def __init__(self) -> None:
        self._last: tuple[int, int] | None = None
        self.raw_x_m = 0.0
        self.raw_y_m = 0.0
        self.raw_yaw = 0.0
        self._off = (0.0, 0.0, 0.0)  # pose = off (+) raw, as a rigid transform

    def update(self, s: Sip) -> None:
        """Take one SIP's counters."""
        if self._last is None:
            self._last = (s.xpos, s.ypos)
        self.raw_x_m += wrap_delta16(s.xpos, self._last[0]) * MM
        self.raw_y_m += wrap_delta16(s.ypos, self._last[1]) * MM
        self._last = (s.xpos, s.ypos)
        self.raw_yaw = normalize_angle(s.thpos * TH_UNIT_RAD)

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

    def __init__(self, count: int, *, min_m: float = 0.0, max_m: float = 5.0) -> None:
        self.count = int(count)
        self.min_m, self.max_m = float(min_m), float(max_m)
        self.ranges = np.full(self.count, self.max_m)  # nothing heard yet: no echo
        self.ignored = 0  # readings with an index beyond the array

    def update(self, pairs: list[tuple[int, int]]) -> None:
        """Take one SIP's (index, range [mm]) pairs."""
        for i, mm in pairs:
            if 0 <= i < self.count:
                self.ranges[i] = min(max(mm * MM, self.min_m), self.max_m)
            else:
                self.ignored += 1
