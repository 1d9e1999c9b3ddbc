"""Standard SIPs: byte layout, decoding into SI units, 16-bit odometry wrap-around, sonars."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

from ais.drivers.p2os.packet import PacketParser, frame
from ais.drivers.p2os.sip import (
    TH_UNIT_RAD,
    Odometry,
    Sip,
    SipError,
    SonarBank,
    decode_sip,
    encode_sip,
    wrap_delta16,
)


def test_layout_matches_the_documented_offsets() -> None:
    s = Sip(moving=True, xpos=0x1234, ypos=0xFEDC, thpos=-1024, lvel=-150, rvel=300, battery_dv=127,
            stall_bump=0x0100, flags=1, compass=90, sonars=[(3, 1500), (15, 5000)])
    d = encode_sip(s)
    assert d[0] == 0x33
    assert struct.unpack_from("<HHhhh", d, 1) == (0x1234, 0xFEDC, -1024, -150, 300)
    assert d[11] == 127 and struct.unpack_from("<H", d, 12)[0] == 0x0100
    assert d[19] == 2 and struct.unpack_from("<BHBH", d, 20) == (3, 1500, 15, 5000)
    back = decode_sip(d)
    assert back == Sip(**{**s.__dict__, "battery_cv": 1270})
    assert back.right_stalled and not back.left_stalled and back.motors_enabled


def test_a_sip_without_the_trailing_fields_still_decodes() -> None:
    d = encode_sip(Sip(sonars=[(0, 250)]))[:23]
    s = decode_sip(d)
    assert s.sonars == [(0, 250)] and s.battery_cv is None


@pytest.mark.parametrize(("data", "what"), [
    (bytes(10), "at least 20"),
    (bytes([0x20]) + bytes(19), "not a standard SIP"),
    (bytes([0x32]) + bytes(18) + bytes([5]) + bytes(6), "announces 5"),
])
def test_bad_sips_are_refused_by_name(data: bytes, what: str) -> None:
    with pytest.raises(SipError, match=what):
        decode_sip(data)


def test_wrap_delta16() -> None:
    assert wrap_delta16(10, 65530) == 16
    assert wrap_delta16(65530, 10) == -16
    assert wrap_delta16(32767, 0) == 32767
    assert wrap_delta16(32768, 0) == -32768


def test_odometry_unwraps_x_and_y_across_the_16_bit_boundary() -> None:
    odo = Odometry()
    xs = list(range(65000, 65536, 67)) + list(range(0, 900, 67))  # driving +x through the wrap
    ys = [(40 - 9 * k) & 0xFFFF for k in range(len(xs))]  # and -y through zero
    for x, y in zip(xs, ys):
        odo.update(Sip(xpos=x, ypos=y))
    px, py, _ = odo.pose
    assert px == pytest.approx(((xs[-1] - xs[0]) % 65536) * 0.001)
    assert py == pytest.approx(-9 * (len(xs) - 1) * 0.001)
    assert px > 1.0  # continuous: not 0.9 - 65.0


def test_odometry_drives_many_times_around_the_counter() -> None:
    odo = Odometry()
    mm = 0
    for _ in range(3000):  # 150 m in 50 mm steps, over two full 65.536 m wraps
        odo.update(Sip(xpos=mm & 0xFFFF))
        mm += 50
    assert odo.pose[0] == pytest.approx(2999 * 0.05)


def test_heading_units_and_set_pose() -> None:
    odo = Odometry()
    odo.update(Sip(xpos=1000, ypos=0, thpos=1024))  # 1024 units = 1.5708 rad
    assert odo.pose[2] == pytest.approx(1024 * TH_UNIT_RAD)
    odo.set_pose(1.0, 2.0, 0.0)
    assert odo.pose == pytest.approx((1.0, 2.0, 0.0))
    odo.update(Sip(xpos=1000, ypos=500, thpos=1024))  # 0.5 m along the robot's own +y (its heading)
    x, y, a = odo.pose
    assert (x, y) == pytest.approx((1.5, 2.0), abs=1e-4) and a == pytest.approx(0.0)


def test_sonar_bank_keeps_the_newest_reading_of_each_sonar_in_metres() -> None:
    bank = SonarBank(16, min_m=0.0, max_m=5.0)
    assert np.all(bank.ranges == 5.0)
    bank.update([(0, 1234), (7, 250)])
    bank.update([(7, 300), (20, 100), (3, 9000)])
    assert bank.ranges[0] == pytest.approx(1.234) and bank.ranges[7] == pytest.approx(0.3)
    assert bank.ranges[3] == 5.0 and bank.ignored == 1


def test_a_framed_sip_survives_the_parser() -> None:
    s = Sip(moving=False, xpos=5, thpos=math.floor(math.pi / TH_UNIT_RAD), sonars=[(i, 100 * i) for i in range(16)])
    (data,) = PacketParser().feed(frame(encode_sip(s)))
    assert decode_sip(data).sonars == s.sonars
