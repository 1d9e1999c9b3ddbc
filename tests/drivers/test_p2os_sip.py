"""Standard SIPs: byte layout, decoding into SI units, the 15-bit position counters' wrap-around
(reedhedges/AriaCoda src/ArRobot.cpp masks XPOS/YPOS with 0x7fff), the model's factors, sonars."""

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
    wrap_delta15,
)


def test_layout_matches_the_documented_offsets() -> None:
    s = Sip(moving=True, xpos=0x1234, ypos=0x7EDC, thpos=-1024, lvel=-150, rvel=300, battery_dv=127,
            stall_bump=0x0100, flags=1, compass=90, sonars=[(3, 1500), (15, 5000)], rotvel=-123)
    d = encode_sip(s)
    assert d[0] == 0x33
    assert struct.unpack_from("<HHhhh", d, 1) == (0x1234, 0x7EDC, -1024, -150, 300)
    assert d[11] == 127 and struct.unpack_from("<H", d, 12)[0] == 0x0100
    assert d[19] == 2 and struct.unpack_from("<BHBH", d, 20) == (3, 1500, 15, 5000)
    # GRIP ANPORT ANALOG DIGIN DIGOUT, BATTERYX10 [0.1 V], CHARGE, ROTVEL [0.1 deg/s]
    assert struct.unpack_from("<5BHBh", d, 26) == (0, 0, 0, 0, 0, 127, 0, -123) and len(d) == 26 + 10
    back = decode_sip(d)
    assert back == Sip(**{**s.__dict__, "battery_x10": 127})
    assert back.right_stalled and not back.left_stalled and back.motors_enabled


def test_battery_is_in_tenths_of_a_volt_in_both_fields() -> None:
    # ArRobot.cpp: the battery byte "* .1" and BATTERYX10 "bufToUByte2() * .1"
    assert decode_sip(encode_sip(Sip(battery_dv=125))).battery_v == pytest.approx(12.5)
    assert decode_sip(encode_sip(Sip(battery_dv=255, battery_x10=262))).battery_v == pytest.approx(26.2)
    assert decode_sip(encode_sip(Sip(battery_dv=125))[:26]).battery_v == pytest.approx(12.5)  # no tail


def test_the_high_bit_of_xpos_and_ypos_is_not_part_of_the_counter() -> None:
    d = bytearray(encode_sip(Sip(xpos=5, ypos=7)))
    d[2] |= 0x80  # bit 15 of XPOS
    d[4] |= 0x80
    s = decode_sip(bytes(d))
    assert (s.xpos, s.ypos) == (5, 7)


def test_a_sip_without_the_trailing_fields_still_decodes() -> None:
    d = encode_sip(Sip(sonars=[(0, 250)]))[:23]
    s = decode_sip(d)
    assert s.sonars == [(0, 250)] and s.battery_x10 is None and s.rotvel is None
    s = decode_sip(encode_sip(Sip(sonars=[(0, 250)]))[:31])  # up to CHARGE: no ROTVEL
    assert s.battery_x10 == 120 and s.rotvel is None


@pytest.mark.parametrize(("data", "what"), [
    (bytes(10), "at least 20"),
    (bytes([0x20]) + bytes(19), "not a standard SIP"),
    (bytes([0x32]) + bytes(18) + bytes([5]) + bytes(6), "announces 5"),
])
def test_bad_sips_are_refused_by_name(data: bytes, what: str) -> None:
    with pytest.raises(SipError, match=what):
        decode_sip(data)


def test_wrap_delta15() -> None:
    assert wrap_delta15(10, 32760) == 18
    assert wrap_delta15(32760, 10) == -18
    assert wrap_delta15(0x3FFF, 0) == 0x3FFF
    assert wrap_delta15(0x4000, 0) == -0x4000


def test_backing_up_through_zero_keeps_a_continuous_pose() -> None:
    # The reproduction: true x 20, 10, 0, -10 mm read 0, -10, -20, +32738 mm when
    # the 15-bit counter was unwrapped as 16 bits.
    odo = Odometry()
    for x in (20, 10, 0, -10, -20):
        odo.update(decode_sip(encode_sip(Sip(xpos=x))))
    assert odo.pose[0] == pytest.approx(-0.040)


def test_odometry_unwraps_x_and_y_across_the_15_bit_boundary() -> None:
    odo = Odometry()
    xs = list(range(32200, 32768, 67)) + list(range(0, 900, 67))  # driving +x through the wrap
    ys = [(40 - 9 * k) & 0x7FFF for k in range(len(xs))]  # and -y through zero
    for x, y in zip(xs, ys):
        odo.update(decode_sip(encode_sip(Sip(xpos=x, ypos=y))))
    px, py, _ = odo.pose
    assert px == pytest.approx(((xs[-1] - xs[0]) % 32768) * 0.001)
    assert py == pytest.approx(-9 * (len(xs) - 1) * 0.001)
    assert px > 1.0  # continuous: not 0.9 - 32.7


def test_odometry_drives_many_times_around_the_counter() -> None:
    odo = Odometry()
    mm = 0
    for _ in range(3000):  # 150 m in 50 mm steps, over four full 32.768 m wraps
        odo.update(decode_sip(encode_sip(Sip(xpos=mm))))
        mm += 50
    assert odo.pose[0] == pytest.approx(2999 * 0.05)


def test_the_models_distance_factor_scales_ticks_after_the_unwrap() -> None:
    # A p3dx (DistConvFactor 0.485 mm a tick, Player robot_params.cc): 1 m is 2062 ticks.
    odo = Odometry(dist_conv_mm=0.485)
    ticks = [(32000 + k * 103) & 0x7FFF for k in range(21)]  # 2060 ticks, through the wrap
    for t in ticks:
        odo.update(Sip(xpos=t))
    assert odo.pose[0] == pytest.approx(2060 * 0.485e-3)


def test_rebase_continues_the_pose_after_the_robot_zeroes_its_counters() -> None:
    odo = Odometry()
    odo.update(Sip(xpos=1000, thpos=0))
    odo.update(Sip(xpos=1500, thpos=512))
    before = odo.pose
    odo.rebase()  # a reconnect: OPEN zeroed XPOS and THPOS
    odo.update(Sip(xpos=0, thpos=0))
    assert odo.pose == pytest.approx(before)
    odo.update(Sip(xpos=100, thpos=0))  # 0.1 m ahead along the heading it had (45 deg)
    a = 512 * TH_UNIT_RAD
    assert odo.pose == pytest.approx((before[0] + 0.1 * math.cos(a), before[1] + 0.1 * math.sin(a), before[2]))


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
