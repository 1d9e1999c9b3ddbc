"""State a user can trust with ``aisc run --connect``: the task starts over (or the world, with
--reset), a finished task shows in world_info(), the server's seed is kept unless asked, and
options without effect in the chosen mode are errors. Real aisd, real aisc processes."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from typer.testing import CliRunner

from ais.client import PlayerClient, Position2dProxy
from ais.client.cli import app
from ais.client.embedded import EmbeddedServer

from netutil import serving

AISC = [sys.executable, "-m", "ais.client.cli"]

NEAR_GOAL = """
name = "near-goal"
size_m = [6.0, 3.0]
[task]
kind = "reach_zone"
target_color = 0x0000FF
zone_m = [2.0, 0.5, 3.0, 2.5]
[[walls]]
points_m = [[0, 0], [6, 0], [6, 3], [0, 3]]
closed = true
[[starts]]
pose_m_deg = [1.2, 1.5, 0]
"""


def _aisc(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*AISC, *args], capture_output=True, text=True, timeout=300)


def _result(out: subprocess.CompletedProcess) -> dict:
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_a_finished_task_shows_in_world_info_and_reset_task_starts_it_over(tmp_path):
    """Real time: drive into the goal, out again, start the task over; no stale frame leaks."""
    world = tmp_path / "near.toml"
    world.write_text(NEAR_GOAL)
    with serving(world=str(world), lockstep=False, speed=2.0) as node:
        with PlayerClient(node.endpoints[0], timeout_s=10.0) as client:
            pos = Position2dProxy(client, robot="pioneer")
            for _ in range(100):
                pos.set_speed(0.5, 0.0)
                client.read()
                if client.task_state("pioneer").complete:
                    break
            assert client.world_info().tasks["pioneer"].complete  # visible without a frame
            for _ in range(100):  # back out of the zone
                pos.set_speed(-0.5, 0.0)
                client.read()
                if client.task_state("pioneer").pose.x < 1.6:
                    break
            pos.set_speed(0.0, 0.0)
            client.read()
            before = client.task_state("pioneer")
            assert before.complete and before.distance_m > 1.0
            info = client.reset_task()
            after = client.task_state("pioneer")
            assert not after.complete and after.distance_m < 0.05 and after.contacts == 0
            assert not info.tasks["pioneer"].complete and info.seed == 0
            assert after.pose.x == pytest.approx(before.pose.x, abs=0.05)  # the world stayed as it was


@pytest.mark.slow
def test_a_second_trial_does_not_inherit_the_first_and_the_servers_seed_stays():
    with EmbeddedServer("W2", ["pioneer"], lockstep=True, seed=4) as server:
        first = _aisc("run", "idiotypic", "--connect", server.endpoint, "--json")
        r1 = _result(first)
        assert r1["completed"] and r1["world_seed"] == 4 and r1["reset"] == "task"  # 4 did not become 0
        assert "task reset (the world as it was)" in first.stdout
        with PlayerClient(server.endpoint, timeout_s=10.0) as watcher:
            info = watcher.world_info()
            assert info.seed == 4 and info.tasks["pioneer"].complete  # the finished task is visible
        # The robot stands in the goal: a task reset cannot start it over, and says what to do.
        second = _aisc("run", "idiotypic", "--connect", server.endpoint)
        assert second.returncode == 2, second.stdout
        assert "stands in the goal of world W2 already" in second.stderr and "--reset" in second.stderr
        assert "completed at t = 0.0" not in second.stdout
        third = _aisc("run", "idiotypic", "--connect", server.endpoint, "--reset", "--json")
        r3 = _result(third)
        assert "world reset" in third.stdout
        assert (r3["completed"], r3["world_seed"], r3["reset"]) == (True, 4, "world")
        assert r3["time_s"] == pytest.approx(r1["time_s"]) and r3["steps"] == r1["steps"]  # the same trial
        fourth = _result(_aisc("run", "rl", "--connect", server.endpoint, "--reset", "--seed", "7",
                               "--max-time", "3", "--json"))
        assert (fourth["world_seed"], fourth["seed"], fourth["reset"]) == (7, 7, "world")


@pytest.mark.parametrize(
    "args, message",
    [
        (["--connect", "tcp/127.0.0.1:1", "--world", "W3"], "--world is for the embedded server, not with --connect"),
        (["--connect", "tcp/127.0.0.1:1", "--cpu", "0"], "--cpu is for the embedded server, not with --connect"),
        (["--reset"], "--reset is for --connect"),
        (["--prefix", "lab"], "--prefix is for --connect"),
        (["--config", "/x.json5"], "--config is for --connect"),
        (["--seed", "-1"], "--seed -1: must be >= 0"),
    ],
)
def test_options_without_effect_in_the_mode_are_errors(args, message):
    result = CliRunner().invoke(app, ["run", "rl", *args])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and message in lines[0], result.stderr


def test_help_shows_flags_as_flags_and_both_commands_have_a_version():
    text = CliRunner().invoke(app, ["run", "--help"]).output
    assert "--json " in text and "<bool>" not in text and "equation (8)" in " ".join(text.split())
    from ais.server.cli import app as aisd

    for cli, name in ((app, "aisc"), (aisd, "aisd")):
        out = CliRunner().invoke(cli, ["--version"])
        assert out.exit_code == 0 and out.output.startswith(f"{name} ") and "wire schema" in out.output
    assert "<bool>" not in CliRunner().invoke(aisd, ["serve", "--help"]).output
