"""Antigen coding (Table 1) and blob info from crafted readings, for both robots."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from ais.client.controller.antigen import Antigen, encode_antigen
from ais.client.controller.blobinfo import Direction, get_blob_info
from ais.client.controller.profile import resolve_profile

EPUCK = resolve_profile("epuck").distance
PIONEER = resolve_profile("pioneer-sim").distance
PIONEER_REAL = resolve_profile("pioneer-real").distance


def _ir(**raw: float) -> np.ndarray:
    r = np.full(8, 60.0)  # background: nothing within 7 cm
    for k, v in raw.items():
        r[int(k[1:])] = v
    return r


def _sonar(**ranges: float) -> np.ndarray:
    r = np.full(16, 5.0)
    for k, v in ranges.items():
        r[int(k[1:])] = v
    return r


@pytest.mark.parametrize(
    "readings, seen, expected",
    [
        (_ir(), False, Antigen.TARGET_UNSEEN),
        (_ir(), True, Antigen.TARGET_SEEN),
        (_ir(s0=249), False, Antigen.TARGET_UNSEEN),
        (_ir(s1=250), False, Antigen.OBSTACLE_RIGHT),
        (_ir(s2=800), True, Antigen.OBSTACLE_RIGHT),
        (_ir(s3=400), True, Antigen.OBSTACLE_REAR),
        (_ir(s4=2399), False, Antigen.OBSTACLE_REAR),
        (_ir(s7=300), False, Antigen.OBSTACLE_LEFT),
        (_ir(s0=2400), False, Antigen.COLLISION_RIGHT),
        (_ir(s3=4000), True, Antigen.COLLISION_REAR),
        (_ir(s5=3000), False, Antigen.COLLISION_LEFT),
        # the maximum reading decides the side: collision left beats an obstacle right
        (_ir(s1=900, s6=2600), True, Antigen.COLLISION_LEFT),
        (_ir(s1=2600, s6=900), True, Antigen.COLLISION_RIGHT),
    ],
)
def test_epuck_max_ir(readings: np.ndarray, seen: bool, expected: Antigen) -> None:
    assert encode_antigen(readings, EPUCK, target_seen=seen) == expected


@pytest.mark.parametrize(
    "readings, seen, expected",
    [
        (_sonar(), False, Antigen.TARGET_UNSEEN),
        (_sonar(s3=0.16), True, Antigen.TARGET_SEEN),
        (_sonar(s4=0.15), False, Antigen.OBSTACLE_RIGHT),
        (_sonar(s9=0.10), True, Antigen.OBSTACLE_RIGHT),
        (_sonar(s10=0.12), False, Antigen.OBSTACLE_REAR),
        (_sonar(s13=0.05), False, Antigen.OBSTACLE_REAR),
        (_sonar(s0=0.12), False, Antigen.OBSTACLE_LEFT),
        (_sonar(s15=0.14), False, Antigen.OBSTACLE_LEFT),
        (_sonar(s6=0.04), False, Antigen.COLLISION_RIGHT),
        (_sonar(s12=0.01), True, Antigen.COLLISION_REAR),
        (_sonar(s14=0.02), False, Antigen.COLLISION_LEFT),
        (_sonar(s2=0.03, s5=0.10), False, Antigen.COLLISION_LEFT),
        # the minimum range decides the side
        (_sonar(s2=0.10, s5=0.03), False, Antigen.COLLISION_RIGHT),
        (_sonar(s2=np.nan, s5=0.10), False, Antigen.OBSTACLE_RIGHT),
    ],
)
def test_pioneer_min_sonar(readings: np.ndarray, seen: bool, expected: Antigen) -> None:
    assert encode_antigen(readings, PIONEER, target_seen=seen) == expected


def test_real_pioneer_has_the_wider_obstacle_threshold() -> None:
    r = _sonar(s7=0.25)
    assert encode_antigen(r, PIONEER, target_seen=False) == Antigen.TARGET_UNSEEN
    assert encode_antigen(r, PIONEER_REAL, target_seen=False) == Antigen.OBSTACLE_RIGHT


def test_too_few_readings_is_an_error() -> None:
    with pytest.raises(ValueError, match="need at least 16 values"):
        encode_antigen(np.ones(8), PIONEER, target_seen=False)


def test_antigen_classes() -> None:
    assert [a.index for a in Antigen] == list(range(8))
    assert [a.danger for a in Antigen] == [0, 0, 1, 1, 1, 2, 2, 2]


@dataclass
class _B:
    color: int
    area: int
    x: int


BLUE, RED = 0x0000FF, 0xFF0000
SPEC = resolve_profile("pioneer-sim").blobfinder


def test_blob_info_largest_target_blob_and_direction() -> None:
    assert not get_blob_info([], 80, 60, BLUE, SPEC).seen
    assert not get_blob_info([_B(RED, 500, 40)], 80, 60, BLUE, SPEC).seen
    info = get_blob_info([_B(BLUE, 30, 70), _B(RED, 900, 5), _B(BLUE, 120, 5)], 80, 60, BLUE, SPEC)
    assert info.seen and info.direction is Direction.LEFT and info.area_frac == pytest.approx(120 / 4800)
    assert get_blob_info([_B(BLUE, 50, 40)], 80, 60, BLUE, SPEC).direction is Direction.CENTRE
    assert get_blob_info([_B(BLUE, 50, 79)], 80, 60, BLUE, SPEC).direction is Direction.RIGHT
    # the centre band is a third of the image: columns ~27..52 of 80
    assert get_blob_info([_B(BLUE, 50, 26)], 80, 60, BLUE, SPEC).direction is Direction.LEFT
    assert get_blob_info([_B(BLUE, 50, 27)], 80, 60, BLUE, SPEC).direction is Direction.CENTRE
    assert get_blob_info([_B(BLUE, 50, 53)], 80, 60, BLUE, SPEC).direction is Direction.RIGHT


def test_the_danger_table_is_each_antigens_danger() -> None:
    """The main module reads DANGER[antigen] every period in place of the properties."""
    from ais.client.controller.antigen import DANGER

    for a in Antigen:
        assert DANGER[a] == a.danger and (DANGER[a] == 2) is a.is_collision
