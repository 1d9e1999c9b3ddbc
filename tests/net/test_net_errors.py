"""What goes wrong on the wire: bad payloads, unknown devices, no server, schema mismatch."""

from __future__ import annotations

import math
import threading

import msgpack
import pytest
import zenoh

from ais.client import IrProxy, PlayerClient, Position2dProxy, SonarProxy
from ais.client.errors import SchemaMismatch, ServerLost, ServerNotFound, ServerTimeout, UnknownDevice
from ais.proto import SCHEMA_VERSION, DeviceAddr, Interface, KeyLayout, Stamp, encode
from ais.proto.position2d import Position2dCmd
from ais.proto.sim import Clock, Frame, StepReq, TaskInfo, TimeMode, WorldInfo
from ais.proto.sonar import SonarData
from ais.proto.transport import open_session, session_config

from netutil import free_endpoint, serving

POS = DeviceAddr(robot="pioneer", interface=Interface.POSITION2D, index=0)


@pytest.fixture
def client(node):
    with PlayerClient(node.endpoints[0], timeout_s=10.0) as c:
        c.take_control(POS)  # a lockstep world is stepped by the client holding control
        c.reset(seed=0)
        yield c


def _other_version(msg) -> bytes:
    env = msgpack.unpackb(encode(msg))
    env["v"] = SCHEMA_VERSION + 98
    return msgpack.packb(env)


def test_bad_command_payloads_are_counted_and_do_not_move_the_robot(node, client):
    pos = Position2dProxy(client, robot="pioneer")
    pub = client.publisher(client.keys.cmd(POS))
    before_errors, before_bad = node.stats.decode_errors, node.stats.bad_commands
    bad = [
        b"\xff\xfe garbage",
        encode(StepReq(step_id=1)),  # a valid envelope of the wrong type
        _other_version(Position2dCmd(vx=0.5, va=0.0)),
        msgpack.packb({"v": SCHEMA_VERSION, "t": "position2d.cmd", "b": {"vx": "fast", "va": 0}}),
        msgpack.packb({"v": SCHEMA_VERSION, "t": "position2d.cmd", "b": {"vx": 0.2, "va": 0, "boost": 1}}),
        # strict: no coercion of strings or bools into numbers, no NaN or infinity
        msgpack.packb({"v": SCHEMA_VERSION, "t": "position2d.cmd", "b": {"vx": "0.3", "va": 0.0}}),
        msgpack.packb({"v": SCHEMA_VERSION, "t": "position2d.cmd", "b": {"vx": True, "va": 0.0}}),
        msgpack.packb({"v": SCHEMA_VERSION, "t": "position2d.cmd", "b": {"vx": math.nan, "va": 0.0}}),
        msgpack.packb({"v": SCHEMA_VERSION, "t": "position2d.cmd", "b": {"vx": 0.3, "va": -math.inf}}),
        msgpack.packb({"v": SCHEMA_VERSION, "t": "position2d.cmd", "b": {"vx": 0.3, "va": 0.0, "state": 1}}),
    ]
    for payload in bad:
        pub.put(payload, attachment=client._grant)  # the holder's own, broken: decoding refuses them
    for _ in range(5):
        client.read()
    assert node.stats.decode_errors == before_errors + len(bad)
    assert node.stats.bad_commands == before_bad
    assert math.hypot(pos.x, pos.y) < 1e-6 and pos.xspeed == 0.0
    # The server still works: a good command moves the robot.
    pos.set_speed(0.3, 0.0)
    client.read()
    assert pos.xspeed > 0.0


def test_bad_step_payload_is_counted_and_steps_nothing(node, client):
    errors = node.stats.decode_errors
    client.read()
    seq = client.seq
    client.publisher(client.keys.sim_step).put(b"not a step")
    client.read()
    assert client.seq == seq + 1  # only the good request stepped
    assert node.stats.decode_errors == errors + 1


def test_bad_commands_inside_a_step_request_are_refused_and_the_step_still_runs(node, client):
    pos = Position2dProxy(client, robot="pioneer")
    client.read()
    seq, errors, bad = client.seq, node.stats.decode_errors, node.stats.bad_commands
    req = StepReq(step_id=7, commands={
        "nobody/position2d/0": encode(Position2dCmd(vx=0.5, va=0.0)),  # no such device
        "pioneer/sonar/0": encode(Position2dCmd(vx=0.5, va=0.0)),  # takes no commands
        "pioneer/position2d/0": b"\xff\xfe garbage",
    })
    client.publisher(client.keys.sim_step).put(encode(req), attachment=client._grant)
    client.read()
    assert client.seq == seq + 2  # the bad request's step ran, then ours
    assert node.stats.bad_commands == bad + 2 and node.stats.decode_errors == errors + 1
    assert math.hypot(pos.x, pos.y) < 1e-6 and pos.xspeed == 0.0
    # ... and the server reports them over the wire.
    stats = client.server_stats()
    assert (stats.bad_commands, stats.decode_errors, stats.steps) == (bad + 2, errors + 1, node.stats.steps)
    assert 0.0 < stats.step_engine_s < stats.step_busy_s


def test_unknown_robot_lists_the_robots(client):
    with pytest.raises(UnknownDevice, match="robots are pioneer"):
        Position2dProxy(client, robot="nobody")


def test_unknown_device_lists_the_robots_devices(client):
    with pytest.raises(UnknownDevice, match="position2d:0, sonar:0"):
        SonarProxy(client, robot="pioneer", index=3)
    with pytest.raises(UnknownDevice, match="has no ir:0"):
        IrProxy(client, robot="pioneer")


def test_no_server_at_the_endpoint():
    ep = free_endpoint()
    with pytest.raises(ServerNotFound, match=f"no aisd server at {ep}"):
        PlayerClient(ep, timeout_s=1.0)


def test_router_without_an_aisd_server_is_not_found(node):
    # The endpoint answers, but nothing announces itself under this prefix.
    with pytest.raises(ServerNotFound, match="no server announced 'other/@server'"):
        PlayerClient(node.endpoints[0], prefix="other", timeout_s=0.5)


class _FakeServer:
    """A Zenoh peer announcing an aisd server that speaks another schema version.

    We cannot run an aisd of another version, so this peer answers info with an envelope
    whose version differs (``info_version``) and can publish frames of any version.
    """

    def __init__(self, info_version: int) -> None:
        self.endpoint = free_endpoint()
        self.keys = KeyLayout("ais")
        self.session = open_session(session_config(mode="router", listen=[self.endpoint]))
        info = WorldInfo(
            world="X", mode=TimeMode.REALTIME, period_s=0.1, speed=1.0, seed=0, time_s=0.0, robots=[],
            task=TaskInfo(kind="reach_zone", description="", time_limit_s=1.0, target_color=0),
        )
        payload = encode(info) if info_version == SCHEMA_VERSION else _other_version(info)

        def on_info(query: zenoh.Query) -> None:
            with query:
                query.reply(str(query.key_expr), payload)

        self.queryable = self.session.declare_queryable(self.keys.sim_req("info"), on_info)
        self.token = self.session.liveliness().declare_token(self.keys.server_token)

    def close(self) -> None:
        self.token.undeclare()
        self.queryable.undeclare()
        self.session.close()


def test_schema_mismatch_on_world_info():
    fake = _FakeServer(info_version=SCHEMA_VERSION + 98)
    try:
        with pytest.raises(SchemaMismatch, match=f"version {SCHEMA_VERSION + 98}.*speaks {SCHEMA_VERSION}") as err:
            PlayerClient(fake.endpoint, timeout_s=5.0)
        assert err.value.server_version == SCHEMA_VERSION + 98
        assert err.value.client_version == SCHEMA_VERSION
    finally:
        fake.close()


def test_aisc_reports_a_server_of_another_version_in_one_line():
    import subprocess
    import sys

    fake = _FakeServer(info_version=SCHEMA_VERSION + 98)
    try:
        out = subprocess.run([sys.executable, "-m", "ais.client.cli", "run", "rl", "--connect", fake.endpoint],
                             capture_output=True, text=True, timeout=120)
    finally:
        fake.close()
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert out.returncode == 2 and len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    assert lines[0].startswith("aisc: error:") and f"schema version {SCHEMA_VERSION + 98}" in lines[0]


def test_held_back_warnings_are_counted_per_kind_and_reported_at_shutdown(caplog):
    """10 000 NaN commands are not reported as 'more like' some other warning."""
    import logging

    caplog.set_level(logging.WARNING, logger="ais.server")
    with serving(lockstep=False, speed=1.0) as node:
        with PlayerClient(node.endpoints[0], timeout_s=10.0) as client:
            pub = client.publisher(client.keys.cmd(POS))
            nan = msgpack.packb({"v": SCHEMA_VERSION, "t": "position2d.cmd", "b": {"vx": math.nan, "va": 0.0}})
            for _ in range(2000):
                pub.put(nan)
            client.publisher(client.keys.sim_step).put(encode(StepReq(step_id=1)))  # ignored in real time
            for _ in range(200):
                if node.stats.decode_errors >= 2000 and node.stats.ignored_steps >= 1:
                    break
                client.read()
            assert node.stats.decode_errors == 2000 and node.stats.ignored_steps == 1
    import re

    lines = [r.getMessage() for r in caplog.records if r.name == "ais.server"]
    kind = "ais/pioneer/position2d/0/cmd: field 'vx'"
    nan_lines = [line for line in lines if line.startswith("bad message on 'ais/pioneer/position2d/0/cmd': field 'vx'")]
    held = sum(int(m) for line in nan_lines for m in re.findall(r"and (\d+) more like it", line))
    flushed = sum(int(m) for line in lines for m in re.findall(rf"^{re.escape(kind)}: (\d+) more warnings held back$",
                                                              line))
    assert len(nan_lines) + held + flushed == 2000 and flushed > 0, lines  # every one counted, as its own kind
    assert any(line.startswith("step request ignored") and "more like" not in line for line in lines), lines


def _read_while_publishing(fake: "_FakeServer", client: PlayerClient, frame: bytes) -> list[BaseException]:
    """Run client.read() on a thread while ``fake`` publishes ``frame``; what read() raised."""
    errors: list[BaseException] = []

    def read() -> None:
        try:
            client.read()
        except BaseException as exc:
            errors.append(exc)

    reader = threading.Thread(target=read)
    reader.start()
    while reader.is_alive():  # until the reader gives up
        fake.session.put(fake.keys.sim_frame, frame)
        reader.join(timeout=0.05)
    return errors


def test_frames_of_another_version_are_counted_not_raised():
    """Anybody may put on the frame key: only the bound server's WorldInfo decides a mismatch."""
    fake = _FakeServer(info_version=SCHEMA_VERSION)
    try:
        with PlayerClient(fake.endpoint, timeout_s=3.0) as client:
            frame = _other_version(Frame(clock=encode(Clock(time_s=0.1, seq=1))))
            errors = _read_while_publishing(fake, client, frame)
            assert len(errors) == 1 and isinstance(errors[0], ServerTimeout), errors  # no valid frame came
            assert client.bad_frames.get("ais/sim/frame: schema version", 0) >= 1
    finally:
        fake.close()


@pytest.mark.slow
def test_data_of_another_version_inside_a_frame_is_counted_not_raised():
    fake = _FakeServer(info_version=SCHEMA_VERSION)
    try:
        with PlayerClient(fake.endpoint, timeout_s=5.0) as client:
            client.subscribe(DeviceAddr(robot="pioneer", interface=Interface.SONAR, index=0), SonarData)
            old_sonar = _other_version(SonarData(stamp=Stamp(time_s=0.1, seq=1), ranges=[1.0] * 16))
            frame = encode(Frame(clock=encode(Clock(time_s=0.1, seq=1)), data={"pioneer/sonar/0": old_sonar}))
            errors = _read_while_publishing(fake, client, frame)
            # the frame's clock is good, so read() keeps waiting for the sonar's first good data
            assert len(errors) == 1 and isinstance(errors[0], ServerTimeout), errors
            assert client.bad_frames.get("ais/sim/frame (data of pioneer/sonar/0): schema version", 0) >= 1
    finally:
        fake.close()
