"""e-puck protocol pieces: binary command bytes, chains, RGB565, wheel-speed conversion."""

from __future__ import annotations

import numpy as np
import pytest

from ais.drivers.description import resolve_robot
from ais.drivers.epuck import protocol as pr
from ais.drivers.ir_table import distance_from_raw, raw_from_distance

EPUCK = resolve_robot("epuck")
IR = next(r for r in EPUCK.rangers if r.interface == "ir")


def test_binary_command_bytes_are_minus_the_letter() -> None:
    assert pr.bin_byte("N") == 256 - ord("N") == 0xB2
    assert pr.bin_byte("D") == 0xBC and pr.bin_letter(0xBC) == "D"
    assert pr.encode_chain(("D", (100, -100)), ("N", ())) == bytes([0xBC, 100, 0, 0x9C, 0xFF, 0xB2, 0])
    with pytest.raises(ValueError, match="int16 arguments"):
        pr.encode_chain(("D", (1,)))
    with pytest.raises(ValueError, match="known are"):
        pr.encode_chain(("X", ()))


def test_rgb565_round_trip_keeps_pure_colours_and_the_top_bits() -> None:
    img = np.zeros((2, 3, 3), np.uint8)
    img[0, 0] = (255, 0, 0)
    img[0, 1] = (0, 255, 0)
    img[0, 2] = (0, 0, 255)
    img[1, 0] = (255, 255, 255)
    img[1, 1] = (200, 100, 50)
    raw = pr.rgb_to_565(img)
    assert raw[:2] == bytes([0xF8, 0x00])  # red: RRRRRGGG GGGBBBBB, high byte first
    back = pr.rgb_from_565(raw, 3, 2)
    assert back[0, 0].tolist() == [255, 0, 0] and back[0, 2].tolist() == [0, 0, 255]
    assert back[1, 0].tolist() == [255, 255, 255]
    assert np.all(np.abs(back.astype(int) - img.astype(int)) <= 7)
    with pytest.raises(ValueError, match="RGB565"):
        pr.rgb_from_565(raw[:-1], 3, 2)


def test_wheel_steps_follow_the_description_and_saturate() -> None:
    d = EPUCK.drive
    left, right = pr.wheel_steps(d.max_speed_mps, 0.0, wheel_radius_m=d.wheel_radius_m, axle_m=d.axle_m)
    assert left == right and abs(left - 1000) <= 1  # the description's max speed: 1000 steps/s, to 4 digits
    left, right = pr.wheel_steps(0.0, 1.0, wheel_radius_m=d.wheel_radius_m, axle_m=d.axle_m)
    assert left == -right and right == round(0.5 * d.axle_m / (pr.STEP_RAD * d.wheel_radius_m))
    assert pr.wheel_steps(5.0, 0.0, wheel_radius_m=d.wheel_radius_m, axle_m=d.axle_m) == (1000, 1000)
    v, w = pr.body_velocity(1000, 1000, wheel_radius_m=d.wheel_radius_m, axle_m=d.axle_m)
    assert v == pytest.approx(d.max_speed_mps, rel=1e-3) and w == 0.0


def test_ascii_parsing() -> None:
    assert pr.parse_ascii("d,10,-20\r") == ("D", [10, -20])
    assert pr.parse_reply("n,1,2,3,4,5,6,7,8", "N", 8) == [1, 2, 3, 4, 5, 6, 7, 8]
    with pytest.raises(ValueError, match="expected 'e"):
        pr.parse_reply("z,Command not found", "E", 2)
    with pytest.raises(ValueError, match="integers"):
        pr.parse_ascii("D,a,b")


def test_the_ir_table_inverts_the_simulators_table() -> None:
    rows = IR.lookup or []
    dists = np.array([p.distance_m for p in rows])
    assert distance_from_raw(IR, raw_from_distance(IR, dists)) == pytest.approx(dists)
    mids = 0.5 * (dists[1:] + dists[:-1])
    assert distance_from_raw(IR, raw_from_distance(IR, mids)) == pytest.approx(mids)
    top = max(p.raw for p in rows)
    low = min(p.raw for p in rows)
    assert distance_from_raw(IR, np.array([top + 100, low, 0.0])).tolist() == [0.0, IR.max_range_m, IR.max_range_m]
