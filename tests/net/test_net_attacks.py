"""What a stranger on the network can do, tried with plain zenoh sessions on 127.0.0.1 and
nothing of this project but its wire models: forge the holder's id, lock a robot as a ghost,
release someone else's control, step or reset a lockstep trial it does not hold, and feed
``aisc echo`` forged samples."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
import threading
import time

import msgpack
import pytest
import zenoh
from netutil import serving

from ais.client import PlayerClient, Position2dProxy
from ais.client.errors import ClientError
from ais.client.trial import TrialSpec, run_trial
from ais.proto import SCHEMA_VERSION, DeviceAddr, Interface, decode, encode
from ais.proto.control import ControlReq, ControlState, client_id_of
from ais.proto.position2d import Position2dCmd
from ais.proto.sim import Clock, Frame, ResetReq, StepReq
from ais.proto.transport import open_session, session_config

BASE = DeviceAddr(robot="pioneer", interface=Interface.POSITION2D, index=0)
FORGED = Position2dCmd(vx=-0.5, va=1.57)  # the issue's: reverse and spin


def _stranger(endpoint: str):
    return open_session(session_config(mode="client", connect=[endpoint]))


def _ask(session, key: str, msg, attachment: bytes | None = None) -> bytes:
    for reply in session.get(key, payload=encode(msg), attachment=attachment, timeout=5.0):
        return reply.ok.payload.to_bytes()
    raise AssertionError(f"no reply on {key}")


def test_a_forged_command_with_the_holders_public_id_does_not_move_the_robot_and_is_counted() -> None:
    with serving(lockstep=False, speed=2.0) as node, PlayerClient(node.endpoints[0], timeout_s=10.0) as client:
        pos = Position2dProxy(client, robot="pioneer")
        pos.set_speed(0.2, 0.0)
        client.read()
        holder = next(iter(client.world_info().control.values()))  # what anybody can read off a clock
        assert holder == client.client_id
        spoof = _stranger(node.endpoints[0])
        try:
            key = client.keys.cmd(BASE)
            for att in (holder.encode(), b"", b"\xff\xfe\x00 not utf-8", b"0" * 32):
                for _ in range(10):
                    spoof.put(key, encode(FORGED), attachment=att or None)
            yaw0 = pos.yaw
            deadline = time.monotonic() + 10.0
            while client.server_stats().refused_commands.get(str(BASE), 0) < 40 and time.monotonic() < deadline:
                pos.set_speed(0.2, 0.0)
                client.read()
            for _ in range(10):  # the forged ones would show as reversing and a turn by now
                pos.set_speed(0.2, 0.0)
                client.read()
        finally:
            spoof.close()
        assert client.server_stats().refused_commands == {str(BASE): 40}
        assert pos.xspeed > 0.1 and abs(pos.yaw - yaw0) < 0.05
        assert client.holds == [str(BASE)]


def test_a_ghost_takes_no_control_and_a_forged_release_releases_nothing() -> None:
    with serving(lockstep=False, speed=2.0) as node:
        ghost = _stranger(node.endpoints[0])
        try:
            keys = node.keys
            ghost.put(keys.cmd(BASE), encode(Position2dCmd(vx=0.0, va=0.0)), attachment=b"ghost-client")
            secret = "77" * 16  # a valid proof of an id that has no live token
            state = decode(_ask(ghost, keys.req(BASE, "control"),
                                ControlReq(client=client_id_of(secret), take=True, proof=secret)), ControlState)
            assert not state.granted and "no live liveliness token" in state.why and state.holder is None
            with PlayerClient(node.endpoints[0], timeout_s=10.0) as client:
                pos = Position2dProxy(client, robot="pioneer")
                pos.take_control()  # nothing the ghost did holds the robot
                pos.set_speed(0.2, 0.0)
                client.read()
                # A take under the holder's id with a made-up proof, and releases without its grant.
                state = decode(_ask(ghost, keys.req(BASE, "control"),
                                    ControlReq(client=client.client_id, take=True, proof=secret)), ControlState)
                assert not state.granted and state.holder == client.client_id
                for att in (None, client.client_id.encode(), b"x" * 32):
                    state = decode(_ask(ghost, keys.req(BASE, "control"),
                                        ControlReq(client=client.client_id, take=False), att), ControlState)
                    assert not state.granted and state.holder == client.client_id and "grant" in state.why
                stats = client.server_stats()
                assert stats.refused_requests == 3 and stats.refused_takes == 2
                pos.set_speed(0.25, 0.0)  # still the holder's robot
                for _ in range(20):
                    client.read()
                    if pos.xspeed > 0.2:
                        break
                assert pos.xspeed > 0.2 and client.holds == [str(BASE)]
        finally:
            ghost.close()


def _spoof_lockstep(endpoint: str, stop: threading.Event, counts: dict[str, int]) -> None:
    """Everything a stranger may try on a lockstep trial: steps, commands, resets and releases
    under the holder's public id (read off the frames), as fast as it can."""
    s = _stranger(endpoint)
    frames = s.declare_subscriber("ais/sim/frame", zenoh.handlers.RingChannel(4))
    try:
        holder = b""
        step_id = 1
        while not stop.is_set():
            while (smp := frames.try_recv()) is not None:
                try:
                    clock = decode(decode(smp.payload.to_bytes(), Frame).clock, Clock)
                    holder = next(iter(clock.control.values()), "").encode() or holder
                except Exception:
                    pass
            att = holder or None
            step_id += 1
            s.put("ais/sim/step", encode(StepReq(step_id=step_id, commands={str(BASE): encode(FORGED)})),
                  attachment=att)
            s.put("ais/pioneer/position2d/0/cmd", encode(FORGED), attachment=att)
            for reply in s.get("ais/sim/req/reset", payload=encode(ResetReq(seed=99)), attachment=att, timeout=2.0):
                counts["resets"] += 1
            counts["sent"] += 1
            time.sleep(0.002)
    finally:
        frames.undeclare()
        s.close()


def _observe(endpoint: str, stop: threading.Event, counts: dict[str, int]) -> None:
    """A client that only reads (the documented loop, minus the commands), the whole time."""
    with PlayerClient(endpoint, timeout_s=2.0) as watcher:
        Position2dProxy(watcher, robot="pioneer")
        while not stop.is_set():
            try:
                watcher.read()
                counts["reads"] += 1
            except ClientError:
                time.sleep(0.01)  # nobody holds control yet, or a slow step: it never steps itself


def test_a_lockstep_trial_is_the_same_with_an_observer_reading_and_a_spoofer_beside_it() -> None:
    spec = TrialSpec(robot="pioneer", controller="idiotypic", seed=4, max_time_s=40.0)
    with serving(world="W3", seed=4) as node, PlayerClient(node.endpoints[0], timeout_s=20.0) as client:
        alone = run_trial(client, spec)
    counts = {"reads": 0, "sent": 0, "resets": 0}
    with serving(world="W3", seed=4) as node:
        stop = threading.Event()
        threads = [threading.Thread(target=f, args=(node.endpoints[0], stop, counts), daemon=True)
                   for f in (_observe, _spoof_lockstep)]
        for t in threads:
            t.start()
        time.sleep(0.5)  # both at work before the trial takes control
        try:
            with PlayerClient(node.endpoints[0], timeout_s=20.0) as client:
                crowded = run_trial(client, spec)
        finally:
            stop.set()
            for t in threads:
                t.join(timeout=20)
        stats = node.stats
        refused_steps = node.control.refused_steps
    assert dataclasses.asdict(crowded) == dataclasses.asdict(alone)
    assert counts["reads"] > 50 and counts["sent"] > 50  # they were really there
    assert refused_steps >= counts["sent"] // 2 and stats.steps == crowded.steps  # only the trial stepped


# ---- aisc echo against forged samples ---------------------------------------------------------

FUZZ = [
    b"",
    b"\xc1",
    b"\xff" * 64,
    msgpack.packb({"v": SCHEMA_VERSION, "t": None, "b": {}}),  # the case
    msgpack.packb({"v": SCHEMA_VERSION, "t": 7, "b": {}}),
    msgpack.packb({"v": SCHEMA_VERSION, "t": ["sim.clock"], "b": {}}),
    msgpack.packb({"v": SCHEMA_VERSION, "t": "sim.clock", "b": None}),
    msgpack.packb({"v": SCHEMA_VERSION, "t": "sim.clock", "b": {"time_s": math.nan, "seq": -1}}),
    msgpack.packb({"v": SCHEMA_VERSION, "t": "sim.clock", "b": {"time_s": 1.0, "seq": 2 ** 63}}),
    msgpack.packb({"v": SCHEMA_VERSION, "t": "sim.clock", "b": {"time_s": "1", "seq": 1}}),
    msgpack.packb({"v": SCHEMA_VERSION, "t": "sim.frame", "b": {"clock": b"\x00", "data": {"x": 1}}}),
    msgpack.packb({"v": SCHEMA_VERSION, "t": "no.such", "b": {}}),
    msgpack.packb({"v": None, "t": "sim.clock", "b": {}}),
    msgpack.packb({"v": SCHEMA_VERSION, "t": "sim.clock", "b": {"time_s": 1.0, "seq": 1, "tasks": {"r": [1]}}}),
    msgpack.packb([{"v": 1}] * 3),
    msgpack.packb({"v": SCHEMA_VERSION, "t": "sim.clock", "b": {"time_s": 1.0, "seq": 1, "extra": {"a": [[[]]]}}}),
    msgpack.packb({"v": SCHEMA_VERSION, "t": "sim.clock"}),
    msgpack.packb({"v": SCHEMA_VERSION, "t": "sim.clock", "b": {"time_s": 1.0, "seq": 1, "control": {"p": 3}}}),
]


@pytest.mark.parametrize("as_json", [False, True], ids=["yaml", "json"])
def test_aisc_echo_survives_every_forged_sample_of_the_fuzz_set(as_json: bool) -> None:
    with serving(lockstep=False, speed=1.0) as node:
        ep = node.endpoints[0]
        key = "sim/clock"  # a key the server has: its real clocks come between the forged ones
        n = 3 * len(FUZZ)
        cmd = [sys.executable, "-m", "ais.client.cli", "echo", key, "--connect", ep, "--count", str(n),
               "--timeout", "20"] + (["--json"] if as_json else [])
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        s = _stranger(ep)
        try:
            deadline = time.monotonic() + 30
            # The echo subscribes after it starts: keep sending the set until it has seen them all.
            while proc.poll() is None and time.monotonic() < deadline:
                for payload in FUZZ:
                    s.put(f"ais/{key}", payload)
                time.sleep(0.3)
            out, err = proc.communicate(timeout=30)
        finally:
            s.close()
            if proc.poll() is None:
                proc.kill()
    assert proc.returncode == 0, err
    assert "Traceback" not in err and "aisc: error" not in err, err
    if as_json:
        rows = [json.loads(line) for line in out.splitlines() if line.strip()]
        assert len(rows) == n and all(r["key"] == f"ais/{key}" for r in rows)
        bad = [r for r in rows if r.get("type") is None]
        assert len(bad) >= len(FUZZ) and all("bad message" in r["error"] for r in bad)
    else:
        docs = [d for d in out.split("---") if d.strip()]
        assert len(docs) == n and sum("bad message" in d for d in docs) >= len(FUZZ)


@pytest.mark.slow
def test_a_copied_token_keeps_no_departed_holder_in_control_past_the_hold_timeout() -> None:
    with serving(lockstep=False, speed=2.0, hold_timeout_s=5.0, cmd_timeout_s=0.0) as node:
        victim = PlayerClient(node.endpoints[0], timeout_s=10.0)
        Position2dProxy(victim, robot="pioneer").take_control()
        token = f"ais/@client/{victim.client_id}/" + node.control.labels[victim.client_id]
        copier = _stranger(node.endpoints[0])
        copy = copier.liveliness().declare_token(token)  # the same key: the victim looks alive
        try:
            time.sleep(1.0)  # the copy reaches aisd first (else the victim's leaving is seen alone)
            victim._transport.close()  # the victim dies without releasing (as a crash does)
            time.sleep(0.5)
            assert node.control.holder_of(BASE) == victim.client_id  # the copy keeps it "alive" (< 5 s)
            with PlayerClient(node.endpoints[0], timeout_s=10.0) as other:
                pos = Position2dProxy(other, robot="pioneer")
                deadline = time.monotonic() + 20.0
                while True:  # after the hold timeout (5 s here) the robot is free again
                    try:
                        pos.take_control()
                        break
                    except ClientError:
                        assert time.monotonic() < deadline, "the copied token held the robot"
                        time.sleep(0.2)
                assert other.holds == [str(BASE)]
        finally:
            copy.undeclare()
            copier.close()
