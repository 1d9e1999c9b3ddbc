"""The server core driven directly, without Zenoh: steps, commands, control, the watchdog,
requests and the real-time schedule, on a real simulated world (B1: fixed starts)."""

from __future__ import annotations

from collections.abc import Iterator

import msgpack
import pytest

from ais.proto import SCHEMA_VERSION, Ack, DeviceAddr, Interface, decode, encode
from ais.proto.codec import from_body
from ais.proto.control import ControlReq, ControlState, client_id_of
from ais.proto.position2d import MotorState, Position2dCmd, Position2dData
from ais.proto.sim import Clock, InfoReq, ResetReq, StatsReq, ServerStats, TimeMode, WorldInfo, step_payload
from ais.server.core import DeviceServer
from ais.server.hosting import open_host

BASE = DeviceAddr(robot="pioneer", interface=Interface.POSITION2D, index=0)
SECRET_A, SECRET_B = "a1" * 16, "b2" * 16
A, B = client_id_of(SECRET_A), client_id_of(SECRET_B)


def _core(*, lockstep: bool = True, **kw: object) -> DeviceServer:
    core = DeviceServer(open_host(["pioneer"], world="B1", seed=0), lockstep=lockstep, **kw)  # type: ignore[arg-type]
    core.start()
    return core


@pytest.fixture
def core() -> Iterator[DeviceServer]:
    c = _core()
    c.client_up(A, "aisc-a")
    c.client_up(B, "aisc-b")
    yield c
    c.close()


def _take(core: DeviceServer, who: str, secret: str) -> bytes:
    """Take control of the base as a client does: its proof in, the grant back (b"" if refused)."""
    reply, _ = core.request(core.keys.req(BASE, "control"), encode(ControlReq(client=who, take=True, proof=secret)))
    return decode(reply, ControlState).grant.encode()


def _go(vx: float = 0.5, va: float = 0.0) -> dict[str, bytes]:
    return {str(BASE): encode(Position2dCmd(vx=vx, va=va))}


def _x(out) -> float:
    cls, body = out.bodies[BASE]
    return from_body(cls, body).px


def test_a_step_applies_its_commands_then_advances_one_period(core: DeviceServer) -> None:
    x0 = _x(core.sample())
    grant = _take(core, A, SECRET_A)
    outs = [core.step(step_payload(i, _go()), grant) for i in range(1, 11)]
    assert [o.seq for o in outs] == list(range(1, 11)) and [o.step_id for o in outs] == list(range(1, 11))
    assert outs[-1].time_s == pytest.approx(10 * core.period_s)
    assert _x(outs[-1]) > x0 + 0.05  # it drove forward
    assert core.stats.steps == 10 and core.stats.commands == 10
    # the step's payloads are the wire's: the frame decodes, its clock names the holder
    data, clock, frame = outs[-1].payloads()
    assert decode(clock, Clock).control == {str(BASE): A}
    assert decode(data[BASE], Position2dData).px == _x(outs[-1])


def test_only_the_holder_steps_a_lockstep_world(core: DeviceServer) -> None:
    out = core.step(step_payload(1, _go()), b"")  # nobody holds control: nobody steps it
    assert out is not None and out.refused and "no client holds control" in out.refused and core.host.seq == 0
    grant = _take(core, A, SECRET_A)
    core.step(step_payload(2, _go()), grant)
    seq = core.host.seq
    for forged in (A.encode(), b"", b"\xff\x00"):  # the holder's public id, nothing, not even UTF-8
        out = core.step(step_payload(3, _go(-0.5)), forged)
        assert out is not None and out.refused and f"held by aisc-a (client {A})" in out.refused
        assert core.host.seq == seq and out.bodies == {}  # the world did not move
    assert core.control.refused_steps == 4


def test_control_is_handed_over_only_on_release_or_departure(core: DeviceServer) -> None:
    grant = _take(core, A, SECRET_A)
    assert grant and not _take(core, B, SECRET_B)
    cmd = core.cmd_keys[core.keys.cmd(BASE)]
    assert not core.command(cmd, encode(Position2dCmd(vx=1.0, va=0.0)), A.encode())  # forged: A's public id
    assert core.command(cmd, encode(Position2dCmd(vx=1.0, va=0.0)), grant)
    assert core.control.refused[str(BASE)] == 1
    release = encode(ControlReq(client=A, take=False))
    state = decode(core.request(core.keys.req(BASE, "control"), release, b"")[0], ControlState)  # forged release
    assert not state.granted and state.holder == A and "grant" in state.why
    core.client_down(A, "aisc-a")  # A's token went: B may take it now
    assert _take(core, B, SECRET_B)


def test_the_watchdog_stops_a_base_after_its_timeout_in_simulated_time() -> None:
    core = _core(cmd_timeout_s=0.5)
    try:
        core.client_up(A, "a")
        grant = _take(core, A, SECRET_A)
        core.step(step_payload(1, _go(0.6)), grant)
        moving = [core.step(step_payload(i, {}), grant) for i in range(2, 5)]
        assert all(from_body(*o.bodies[BASE]).vx > 0.3 for o in moving)  # within the timeout: still driving
        outs = [core.step(step_payload(i, {}), grant) for i in range(5, 10)]
        stepped = [o for o in outs if not o.refused]
        assert core.watchdog.stops == 1 and from_body(*stepped[-1].bodies[BASE]).vx == 0.0
        assert core.control.holder_of(BASE) is None  # the watchdog ended control too, so
        assert outs[-1].refused and not stepped[-1].control  # the grant steps nothing now
    finally:
        core.close()


def test_bad_payloads_are_counted_and_answered_never_raised(core: DeviceServer) -> None:
    grant = _take(core, A, SECRET_A)
    assert core.step(b"\x00garbage", grant) is None and core.stats.decode_errors == 1
    nan = msgpack.packb({"v": SCHEMA_VERSION, "t": "position2d.cmd", "b": {"vx": float("nan"), "va": 0.0}})
    assert not core.command(core.cmd_keys[core.keys.cmd(BASE)], nan, grant)
    assert core.stats.decode_errors == 2
    out = core.step(step_payload(1, {"pioneer/position2d/7": encode(Position2dCmd(vx=1.0, va=0.0))}), grant)
    assert out is not None and not out.refused and core.stats.bad_commands == 1
    # A command made in this process without validation: the driver's clamp refuses it.
    unchecked = Position2dCmd.model_construct(vx=float("nan"), vy=0.0, va=0.0, state=MotorState.ON)
    assert not core.command(core.cmd_keys[core.keys.cmd(BASE)], unchecked, grant)
    assert core.stats.bad_commands == 2 and core.stats.commands == 0
    reply, publish = core.request(core.keys.sim_req("info"), b"not a request")
    ack = decode(reply, Ack)
    assert not ack.ok and "sim/req/info" in ack.error and publish is None
    reply, _ = core.request(core.keys.sim_req("nope"), encode(InfoReq()))
    assert "no request" in decode(reply, Ack).error


def test_requests_answer_as_over_the_wire(core: DeviceServer) -> None:
    info = decode(core.request(core.keys.sim_req("info"), encode(InfoReq()))[0], WorldInfo)
    assert info.mode is TimeMode.LOCKSTEP and info.world == "B1" and info.robots[0].name == "pioneer"
    grant = _take(core, A, SECRET_A)
    for i in range(1, 6):
        core.step(step_payload(i, _go()), grant)
    reply, publish = core.request(core.keys.sim_req("reset"), encode(ResetReq(seed=4)), b"")  # a stranger's
    assert not decode(reply, Ack).ok and publish is None and core.host.seq == 5
    reply, publish = core.request(core.keys.sim_req("reset"), encode(ResetReq(seed=4)), grant)
    assert decode(reply, Ack).ok and publish is not None and publish.seq == 0  # step 0 goes out before the Ack
    stats = decode(core.request(core.keys.sim_req("stats"), encode(StatsReq()))[0], ServerStats)
    assert stats.steps == 5 and stats.queries == 4 and stats.refused_requests == 1


def test_real_time_has_a_schedule_and_ignores_step_requests() -> None:
    core = _core(lockstep=False, speed=2.0)
    try:
        assert core.schedule is not None and core.schedule.interval_s == pytest.approx(core.period_s / 2.0)
        assert core.step(step_payload(1, {}), b"") is None and core.stats.ignored_steps == 1
        out = core.tick()
        assert out.advanced and out.seq == 1 and core.stats.steps == 1
    finally:
        core.close()


def test_lockstep_needs_a_world() -> None:
    with pytest.raises(ValueError, match="speed"):
        DeviceServer(open_host(["pioneer"], world="B1"), speed=0.0)
