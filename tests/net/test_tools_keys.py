"""aisc devices/keys, echo and hz through the public commands against real in-process servers
(real Zenoh on loopback): every key with its type, measured rates and real-time factor,
YAML output with units, field selection, unknown keys named with the nearest."""

from __future__ import annotations

import json
import re

import pytest
import yaml
from typer.testing import CliRunner

from ais.client.cli import app
from netutil import serving

runner = CliRunner()
SPEED = 5.0  # 0.1 s period: 50 frames per wall second


@pytest.fixture(scope="module")
def realtime():
    with serving(world="W1", lockstep=False, speed=SPEED) as node:
        yield node.endpoints[0]


def test_devices_lists_every_key_with_type_rate_and_the_measured_realtime_factor(realtime) -> None:
    res = runner.invoke(app, ["devices", "--connect", realtime, "--json", "--window", "1.5"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.output.strip().splitlines()[-1])
    keys = {k["key"]: k for k in out["keys"]}
    assert {"sim/clock", "sim/frame", "pioneer/position2d/0/data", "pioneer/position2d/0/cmd",
            "pioneer/sonar/0/data", "pioneer/blobfinder/0/data", "pioneer/ais/state"} <= set(keys)
    assert keys["pioneer/sonar/0/data"]["type"] == "sonar.data" and keys["sim/frame"]["type"] == "sim.frame"
    assert keys["pioneer/ais/state"]["source"] == "controller" and keys["pioneer/ais/state"]["samples"] == 0
    # Rates as measured: the frame per simulated second is the period's; per wall second the speed's.
    assert keys["sim/frame"]["sim_rate_hz"] == pytest.approx(10.0, abs=0.01)
    assert 0.5 * SPEED * 10 < keys["sim/frame"]["rate_hz"] < 1.1 * SPEED * 10
    assert 0.5 * SPEED < out["realtime_factor"] < 1.1 * SPEED and out["speed"] == SPEED
    res = runner.invoke(app, ["keys", "--connect", realtime])
    assert res.exit_code == 0, res.output
    head = res.output.splitlines()[0]
    assert re.search(r"realtime x5 asked, measured x\d\.\d\d", head), head
    line = next(x for x in res.output.splitlines() if x.startswith("ais/pioneer/sonar/0/data"))
    assert "sonar.data" in line and re.search(r"\d+(\.\d+)? Hz", line), line


def test_devices_on_an_idle_lockstep_server_says_so() -> None:
    with serving(world="W1", lockstep=True) as node:
        res = runner.invoke(app, ["devices", "--connect", node.endpoints[0], "--window", "0.5"])
    assert res.exit_code == 0, res.output
    assert "lockstep, idle (nobody stepped it in 0.5 s)" in res.output.splitlines()[0]
    assert "ais/sim/step" in res.output  # the lockstep input key, with its type
    assert re.search(r"ais/sim/step\s+sim.step\s+client", res.output)


def test_echo_prints_yaml_with_units_and_selected_fields(realtime) -> None:
    res = runner.invoke(app, ["echo", "pioneer/position2d/0", "--connect", realtime, "--count", "2"])
    assert res.exit_code == 0, res.output
    docs = [d for d in yaml.safe_load_all(res.output) if d is not None]
    assert len(docs) == 2 and set(docs[0]) == {"stamp", "px", "py", "pa", "vx", "vy", "va", "stall"}
    assert docs[1]["stamp"]["seq"] > docs[0]["stamp"]["seq"]
    assert re.search(r"^px: -?\d+(\.\d+)?  # m$", res.output, re.M) and re.search(r"^va: .*  # rad/s$", res.output, re.M)
    assert "ais/pioneer/position2d/0/data  position2d.data  t = " in res.output
    res = runner.invoke(app, ["echo", "pioneer/sonar/0", "--connect", realtime, "--count", "1", "--field", "ranges.3"])
    assert res.exit_code == 0, res.output
    assert re.search(r"^ranges\.3: \d+\.\d+  # m$", res.output, re.M), res.output
    res = runner.invoke(app, ["echo", "sim/frame", "--connect", realtime, "--count", "1", "--json",
                              "--field", "clock.tasks.pioneer.pose"])
    rec = json.loads(res.output.strip())
    assert set(rec["value"]) == {"x", "y", "yaw"} and rec["type"] == "sim.frame"
    res = runner.invoke(app, ["echo", "pioneer/sonar/0", "--connect", realtime, "--count", "1", "--field", "rangs"])
    assert res.exit_code == 2 and "has no field 'rangs' (fields: stamp, ranges)" in res.output


def test_an_unknown_key_is_an_error_naming_the_nearest_and_the_keys(realtime) -> None:
    res = runner.invoke(app, ["echo", "pioneer/sonr/0", "--connect", realtime, "--timeout", "3"])
    assert res.exit_code == 2, res.output
    assert "no key ais/pioneer/sonr/0 on this server; did you mean pioneer/sonar/0" in res.output
    assert "pioneer/blobfinder/0" in res.output  # the keys there are
    res = runner.invoke(app, ["hz", "pioneer/sonar/9", "--connect", realtime])
    assert res.exit_code == 2 and "no key ais/pioneer/sonar/9/data" in res.output


def test_hz_measures_wall_and_simulated_rates(realtime) -> None:
    res = runner.invoke(app, ["hz", "sim/frame", "--connect", realtime, "--count", "2", "--json"])
    assert res.exit_code == 0, res.output
    reports = [json.loads(x) for x in res.output.strip().splitlines()]
    assert len(reports) == 2 and reports[-1]["key"] == "ais/sim/frame"
    last = reports[-1]
    assert last["sim_rate_hz"] == pytest.approx(10.0, abs=0.01)
    assert 0.5 * SPEED * 10 < last["rate_hz"] < 1.1 * SPEED * 10
    assert last["min_s"] <= 1 / last["rate_hz"] <= last["max_s"] and last["samples"] > 20
    res = runner.invoke(app, ["hz", "pioneer/sonar/0", "--connect", realtime, "--count", "1"])
    assert res.exit_code == 0 and re.search(r"average rate \d+(\.\d+)? Hz  \(10 per simulated s\)", res.output)
    res = runner.invoke(app, ["hz", "sim/frame", "--window", "1"])
    assert res.exit_code == 2 and "--window 1: must be >= 2" in res.output


def test_devices_names_the_holder_of_a_lockstep_trial_between_its_steps() -> None:
    from ais.client import PlayerClient, Position2dProxy

    with serving() as node, PlayerClient(node.endpoints[0], timeout_s=10.0) as client:
        pos = Position2dProxy(client, robot="pioneer")
        pos.set_speed(0.1, 0.0)  # takes control
        client.read()
        res = runner.invoke(app, ["devices", "--connect", node.endpoints[0], "--json", "--window", "0.3"])
        assert res.exit_code == 0, res.output
        rows = {f"{d['robot']}/{d['interface']}/{d['index']}": d for d in json.loads(res.output)["devices"]}
        control = rows["pioneer/position2d/0"]["control"]
        assert control.startswith(client.client_id) and "(" in control  # its public id and label, not "unknown"
        assert rows["pioneer/position2d/0"]["fault"] == ""
