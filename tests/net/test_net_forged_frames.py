"""A forged or foreign frame never ends a client: counted, logged once per kind, skipped.

Real aisd nodes, real PlayerClients and a second real Zenoh session that puts what a stray
or hostile program could put on ``ais/sim/frame``.
"""

from __future__ import annotations

import json
import logging
import subprocess
import sys
import threading

import msgpack
import pytest

from ais.client import PlayerClient, Position2dProxy
from ais.client.embedded import EmbeddedServer
from ais.proto import SCHEMA_VERSION, encode
from ais.proto.sim import Clock, Frame
from ais.proto.transport import open_session, session_config

from netutil import serving

FORGED = [
    msgpack.packb({"v": 99, "t": "sim.frame", "b": {}}),  # the example: another version
    b"\xc1 not msgpack at all",
    msgpack.packb({"v": SCHEMA_VERSION, "t": "sim.frame", "b": {"clock": b"garbage", "data": {}}}),
    msgpack.packb({"v": SCHEMA_VERSION, "t": "sim.frame", "b": {"clock": 7}}),
]
KINDS = {"ais/sim/frame: schema version", "ais/sim/frame: not msgpack",
         "ais/sim/frame (its clock): not msgpack", "ais/sim/frame: field 'clock'"}


@pytest.mark.parametrize("lockstep", [True, False], ids=["lockstep", "realtime"])
def test_forged_frames_are_counted_once_logged_per_kind_and_reading_goes_on(lockstep, caplog):
    caplog.set_level(logging.WARNING, logger="ais.client")
    with serving(lockstep=lockstep, speed=4.0) as node:
        forger = open_session(session_config(mode="client", connect=[node.endpoints[0]]))
        try:
            with PlayerClient(node.endpoints[0], timeout_s=10.0) as client:
                pos = Position2dProxy(client, robot="pioneer")
                pos.take_control()  # in lockstep the holder steps the world
                client.read()
                first = client.seq
                sent = 0
                for i in range(12):
                    forger.put("ais/sim/frame", FORGED[i % len(FORGED)])
                    sent += 1
                    pos.set_speed(0.2, 0.0)
                    client.read()
                reads = 0
                while sum(client.bad_frames.values()) < sent and reads < 500:  # the last ones are on their way
                    client.read()
                    reads += 1
                assert client.seq > first + 12 - 1
                assert set(client.bad_frames) == KINDS and sum(client.bad_frames.values()) == sent
                assert client.decode_errors == sent
                assert pos.xspeed > 0.0  # the good frames kept coming through
        finally:
            forger.close()
    warnings = [r.getMessage() for r in caplog.records if r.name == "ais.client"]
    assert len(warnings) == len(KINDS), warnings  # once per kind, not once per frame
    assert all(w.startswith("ignoring bad message on 'ais/sim/frame") for w in warnings), warnings


def test_a_running_aisc_survives_forged_frames():
    """The issue's case: a forged v99 frame ended every running aisc with a traceback."""
    server = EmbeddedServer("W1", ["pioneer"], lockstep=False, speed=5.0)
    stop = threading.Event()
    forger = open_session(session_config(mode="client", connect=[server.endpoint]))

    def forge() -> None:
        while not stop.wait(0.02):  # pacing only: about 50 forged frames a second
            forger.put("ais/sim/frame", FORGED[0])
            forger.put("ais/sim/frame", encode(Frame(clock=msgpack.packb({"v": 99}))))

    thread = threading.Thread(target=forge, daemon=True)
    thread.start()
    try:
        out = subprocess.run(
            [sys.executable, "-m", "ais.client.cli", "run", "rl", "--connect", server.endpoint,
             "--robot", "pioneer", "--max-time", "3", "--json"],
            capture_output=True, text=True, timeout=120,
        )
    finally:
        stop.set()
        thread.join()
        forger.close()
        server.stop()
    assert out.returncode == 0, out.stderr
    assert "Traceback" not in out.stderr
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["time_s"] >= 3.0 - 0.2
    ignored = [line for line in out.stderr.splitlines() if line.startswith("ignoring bad message")]
    assert 1 <= len(ignored) <= 3, out.stderr  # one per kind


def test_a_clock_of_another_version_in_a_frame_is_counted_too():
    with serving(lockstep=True) as node:
        forger = open_session(session_config(mode="client", connect=[node.endpoints[0]]))
        try:
            with PlayerClient(node.endpoints[0], timeout_s=10.0) as client:
                Position2dProxy(client, robot="pioneer").take_control()
                clock = msgpack.unpackb(encode(Clock(time_s=1.0, seq=1)))
                clock["v"] = 99
                forger.put("ais/sim/frame", encode(Frame(clock=msgpack.packb(clock))))
                reads = 0
                while not client.bad_frames and reads < 500:
                    client.read()
                    reads += 1
                assert client.bad_frames == {"ais/sim/frame (its clock): schema version": 1}
        finally:
            forger.close()
