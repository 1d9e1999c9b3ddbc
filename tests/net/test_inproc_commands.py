"""A repeated set-point reuses its command message: the server must get exactly what a new
message would carry (sign of zero, motor state), and bad values must still be refused."""

from __future__ import annotations

import math

import pytest
from pydantic import ValidationError

from ais.client import PlayerClient, Position2dProxy


def _pending(client: PlayerClient, pos: Position2dProxy):
    return client._pending[pos._cmd_key][1]


def test_a_repeated_set_point_reuses_the_message_and_a_changed_one_does_not() -> None:
    client = PlayerClient.in_process("W1", ["pioneer"], seed=0)
    try:
        pos = Position2dProxy(client, "pioneer")
        pos.set_speed(0.2, 0.1)
        first = _pending(client, pos)
        pos.set_speed(0.2, 0.1)
        assert _pending(client, pos) is first
        client.read()
        pos.set_speed(0.2, 0.1)
        assert _pending(client, pos) is first  # across steps too
        for vx, va in [(0.2, 0.0), (0.2, -0.0), (0.0, -0.0), (-0.0, -0.0), (1, -0.0)]:
            before = _pending(client, pos)
            pos.set_speed(vx, va)
            got = _pending(client, pos)
            assert got is not before
            assert (got.vx, got.va) == (vx, va)
            assert [math.copysign(1.0, x) for x in (got.vx, got.va)] == [math.copysign(1.0, x) for x in (vx, va)]
        assert type(_pending(client, pos).vx) is float  # validation made the int a float
        pos.set_motor_enable(False)
        pos.set_speed(1.0, -0.0)
        assert _pending(client, pos).state.value == "off"  # the state is part of the command
        pos.set_motor_enable(True)
        pos.set_speed(0.3, 0.1)
        for bad in (math.nan, math.inf, True):
            with pytest.raises(ValidationError):
                pos.set_speed(bad, 0.1)
        with pytest.raises(ValidationError):
            pos.set_speed(0.3, math.nan)
        pos.set_speed(0.3, 0.1)
        client.read()
        client.read()
        assert pos.xspeed == pytest.approx(0.3, abs=0.05) and pos.yawspeed == pytest.approx(0.1, abs=0.05)
    finally:
        client.close()
