"""A client that has gone cannot take control again with a command that arrives late."""

from __future__ import annotations

from ais.proto import DeviceAddr, Interface
from ais.server.control import ControlTable

BASE = DeviceAddr(robot="pioneer", interface=Interface.POSITION2D, index=0)


def test_a_late_command_of_a_departed_client_neither_moves_nor_takes_the_robot() -> None:
    table = ControlTable()
    table.client_up(b"a", "aisc-1@host")
    assert table.command_allowed(BASE, b"a") and table.holder_of(BASE) == b"a"
    assert table.client_down(b"a") == [BASE] and table.holder_of(BASE) is None
    # its stop command, flushed at close, comes after its token's end
    assert not table.command_allowed(BASE, b"a")
    assert table.holder_of(BASE) is None and table.refused[str(BASE)] == 1
    assert not table.take(BASE, b"a")
    # the next client takes control as usual
    table.client_up(b"b", "aisc-2@host")
    assert table.command_allowed(BASE, b"b") and table.holder_of(BASE) == b"b"
