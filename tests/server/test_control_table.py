"""The control table: control is taken with a proof of identity and used with a grant."""

from __future__ import annotations

from ais.proto import DeviceAddr, Interface
from ais.proto.control import client_id_of
from ais.server.control import ControlTable

BASE = DeviceAddr(robot="pioneer", interface=Interface.POSITION2D, index=0)
SECRET_A, SECRET_B = "aa" * 16, "bb" * 16
A, B = client_id_of(SECRET_A), client_id_of(SECRET_B)


def _table() -> ControlTable:
    t = ControlTable()
    t.client_up(A, "aisc-a@host")
    t.client_up(B, "aisc-b@host")
    return t


def test_a_take_needs_the_secret_of_a_live_client_and_returns_a_128_bit_grant() -> None:
    t = _table()
    assert not t.take(BASE, A, SECRET_B).granted  # B's secret is not A's proof
    assert not t.take(BASE, A, "").granted
    ghost_secret = "cc" * 16
    ghost = t.take(BASE, client_id_of(ghost_secret), ghost_secret)  # a valid proof, but no live token
    assert not ghost.granted and "no live liveliness token" in ghost.why
    assert t.holder_of(BASE) is None and t.refused_takes == 3
    got = t.take(BASE, A, SECRET_A)
    assert got.granted and len(bytes.fromhex(got.grant)) == 16 and t.holder_of(BASE) == A
    assert t.wire == {str(BASE): A} and got.grant not in str(t.wire)  # the clock shows the id, never the grant


def test_only_the_holders_grant_commands_steps_and_releases() -> None:
    t = _table()
    grant = t.take(BASE, A, SECRET_A).grant.encode()
    assert t.command_allowed(BASE, grant) and t.step_allowed(grant)
    for forged in (A.encode(), b"", b"\xff\xfe not utf-8", b"0" * 32):  # the public id, nothing, garbage
        assert not t.command_allowed(BASE, forged) and not t.step_allowed(forged)
        assert not t.release(BASE, forged)
    assert t.refused[str(BASE)] == 4 and t.refused_steps == 4 and t.refused_requests == 4
    assert not t.take(BASE, B, SECRET_B).granted  # held: B is refused
    assert t.may_change(BASE, b"") and t.may_change(None, b"")  # a stranger may not reset or change it
    assert not t.may_change(BASE, grant) and not t.may_change(None, grant)
    assert t.release(BASE, grant) and t.holder_of(BASE) is None
    assert not t.command_allowed(BASE, grant)  # released: the grant is worth nothing now


def test_a_departed_client_loses_control_and_its_late_commands_are_refused() -> None:
    t = _table()
    grant = t.take(BASE, A, SECRET_A).grant.encode()
    assert t.client_down(A) == [BASE] and t.holder_of(BASE) is None
    assert not t.command_allowed(BASE, grant)  # its stop, flushed after its token went
    assert not t.take(BASE, A, SECRET_A).granted  # it is gone: no token, no control
    assert t.take(BASE, B, SECRET_B).granted  # the next client takes it as usual


def test_one_grant_per_client_while_it_holds_anything() -> None:
    t = _table()
    other = DeviceAddr(robot="p2", interface=Interface.POSITION2D, index=0)
    g1, g2 = t.take(BASE, A, SECRET_A).grant, t.take(other, A, SECRET_A).grant
    assert g1 == g2
    assert t.release(BASE, g1.encode()) and t.command_allowed(other, g1.encode())  # still holds the other
    assert t.release_device(other) == A  # the watchdog ends it
    again = t.take(BASE, A, SECRET_A).grant
    assert again != g1  # a new grant after holding nothing


def test_a_holder_that_uses_its_grant_for_nothing_too_long_goes_stale() -> None:
    now = [100.0]
    t = ControlTable(hold_timeout_s=30.0, clock=lambda: now[0])
    t.client_up(A, "a")
    t.client_up(B, "b")
    grant = t.take(BASE, A, SECRET_A).grant.encode()
    now[0] += 29.0
    assert t.stale() == [] and t.command_allowed(BASE, grant)  # a command keeps it fresh
    now[0] += 29.0
    assert t.stale() == [] and t.step_allowed(grant)  # so does a step
    now[0] += 31.0
    assert t.stale() == [(BASE, A)]  # silent for 31 s: its token may be a stranger's copy
    assert t.release_device(BASE) == A and t.take(BASE, B, SECRET_B).granted
    assert ControlTable(hold_timeout_s=0.0).stale() == []
