"""The library's raw key API (ais.client.bus) and the tools' commands on a real server."""

from __future__ import annotations

import json
import threading
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ais.client.bus import Bus, server_bus
from ais.client.cli import app
from ais.client.errors import RequestFailed, ServerNotFound, ServerTimeout
from ais.client.player import PlayerClient
from ais.client.proxies import Position2dProxy
from ais.client.tools.mcapfile import read_recording
from netutil import free_endpoint, serving


def test_subscribe_put_serve_and_tokens_between_two_sessions() -> None:
    endpoint = free_endpoint()
    with Bus(None, listen=[endpoint], mode="router", prefix="t1") as router, Bus(endpoint, prefix="t1") as bus:
        router.declare_token("@dev/r/sonar/0")
        router.serve("q/**", lambda key, raw: b"echo:" + key.encode() + b":" + raw)
        router.serve("bad", lambda key, raw: 1 / 0)
        with bus.subscribe("a/**") as sub:
            assert router.wait_for_subscriber("a/x", timeout_s=5)
            pub = router.publisher("a/x")
            for i in range(5):
                pub.put(bytes([i]))
            router.put("a/y/z", b"zz")
            got = list(sub.take(6, timeout_s=5))
        assert [(s.key, s.payload) for s in got] == [("t1/a/x", bytes([i])) for i in range(5)] + [("t1/a/y/z", b"zz")]
        assert all(s.publish_ns is not None and abs(s.publish_ns - s.time_ns) < 60e9 for s in got)  # router-stamped
        assert got[0].rel(bus.keys) == "a/x"
        assert sub.closed and sub.recv(0.01) is None  # closed by the with block, recv gives up
        assert bus.request("q/1", b"hi") == b"echo:t1/q/1:hi"
        with pytest.raises(RequestFailed, match="ZeroDivisionError"):
            bus.request("bad")
        with pytest.raises(ServerTimeout):
            bus.request("nobody", timeout_s=0.2)
        assert bus.tokens("@dev/**") == ["t1/@dev/r/sonar/0"]
        assert bus.tokens("@server", timeout_s=0.5) == []


def test_a_subscription_waiting_in_recv_is_ended_by_close() -> None:
    endpoint = free_endpoint()
    with Bus(None, listen=[endpoint], mode="router") as bus:
        sub = bus.subscribe("nothing/**")
        out: list[object] = []
        reader = threading.Thread(target=lambda: out.append(sub.recv()))
        reader.start()
        sub.close()
        reader.join(5)
        assert not reader.is_alive() and out == [None]


def test_server_bus_names_the_endpoint_when_nobody_is_there() -> None:
    endpoint = free_endpoint()
    with Bus(None, listen=[endpoint], mode="router"):
        with pytest.raises(ServerNotFound, match="nothing announced 'ais/@server'"):
            server_bus(endpoint, timeout_s=0.3)


runner = CliRunner()


def test_aisc_devices_and_echo_on_a_real_time_server() -> None:
    with serving(world="W1", lockstep=False, speed=5.0) as node:
        ep = node.endpoints[0]
        res = runner.invoke(app, ["devices", "--connect", ep, "--json"])
        assert res.exit_code == 0, res.output
        listing = json.loads(res.output.strip().splitlines()[-1])
        assert listing["world"] == "W1" and listing["mode"] == "realtime"
        rows = {(d["interface"], d["index"]): d for d in listing["devices"]}
        assert rows[("position2d", 0)]["control"] == "free"  # nobody has commanded it
        assert rows[("sonar", 0)]["control"] == ""
        assert rows[("sonar", 0)]["key"] == "ais/pioneer/sonar/0/data"
        assert all(d["announced"] for d in listing["devices"])
        res = runner.invoke(app, ["devices", "--connect", ep])
        assert res.exit_code == 0 and "position2d" in res.output and "free" in res.output
        with PlayerClient(ep, timeout_s=10) as holder:
            Position2dProxy(holder, robot="pioneer").set_speed(0.0, 0.0)  # the first command takes control
            holder.read()
            res = runner.invoke(app, ["devices", "--connect", ep, "--json"])
            rows = {(d["interface"], d["index"]): d for d in json.loads(res.output.strip().splitlines()[-1])["devices"]}
            assert rows[("position2d", 0)]["control"] not in ("free", "unknown", "")
        res = runner.invoke(app, ["echo", "pioneer/sonar/0", "--connect", ep, "--count", "3", "--json"])
        assert res.exit_code == 0, res.output
        lines = [json.loads(x) for x in res.output.strip().splitlines()]
        assert [x["type"] for x in lines] == ["sonar.data"] * 3
        assert all(len(x["body"]["ranges"]) == 16 for x in lines)
        seqs = [x["body"]["stamp"]["seq"] for x in lines]
        assert seqs == sorted(seqs) and len(set(seqs)) == 3
        res = runner.invoke(app, ["echo", "sim/clock", "--connect", ep, "--count", "2"])
        assert res.exit_code == 0 and res.output.count("sim.clock") == 2


def test_aisc_record_for_a_duration(tmp_path) -> None:
    out = tmp_path / "rt.mcap"
    with serving(world="W1", lockstep=False, speed=5.0) as node:
        res = runner.invoke(app, ["record", "--connect", node.endpoints[0], "--out", str(out),
                                  "--duration", "1", "--json"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.output.strip().splitlines()[-1])
    keys = {r.key for r in read_recording(out)}
    assert summary["frames"] > 5 and summary["wire_messages"] == len(list(read_recording(out)))
    assert summary["format"] == "both" and summary["foxglove_messages"] > summary["frames"]
    assert {"ais/sim/frame", "ais/sim/clock", "ais/pioneer/sonar/0/data", "ais/sim/req/map"} <= keys


@pytest.mark.parametrize("args, says", [
    (["echo", "sim/clock", "--connect", "tcp/127.0.0.1:1", "--timeout", "0.5"], "tcp/127.0.0.1:1"),
    (["echo", "sim/clock", "--count", "0"], "--count 0"),
    (["record", "--out", "x.mcap", "--duration", "-1"], "--duration -1"),
    (["replay", "no-such.mcap"], "no-such.mcap"),
    (["view", "no-such.mcap"], "no-such.mcap"),
    (["replay", str(Path(__file__).resolve().parents[2] / "README.md")], "not a readable MCAP file"),
])
def test_tool_user_errors_are_one_line_and_exit_2(args: list[str], says: str) -> None:
    res = runner.invoke(app, args)
    assert res.exit_code == 2, res.output
    lines = [x for x in res.output.strip().splitlines() if x]
    assert len(lines) == 1 and lines[0].startswith("aisc: error:") and says in lines[0], res.output
