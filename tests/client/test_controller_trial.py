"""Whole trials against a real aisd (lockstep and real time), the CLI, and Ctrl-C."""

from __future__ import annotations

import json
import os
import pickle
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from ais.client.trial import TrialResult, TrialSpec, run_embedded_trial, run_trial
from ais.client.embedded import EmbeddedServer
from ais.client.player import PlayerClient
from ais.client.proxies import Position2dProxy

# What a trial achieves depends on the genes: tests that need a trial to complete use this copy
# (the genes shipped on 2026-12-20), never client/data/default_genes.txt.
COMPLETING_GENES = Path(__file__).resolve().parents[1] / "data" / "genes_completing.txt"


def _check(r: TrialResult, world: str, platform: str) -> None:
    assert r.world == world and r.platform == platform
    assert r.selections > 0 and 0.0 <= r.idiotypic_difference_rate <= 1.0
    assert r.trajectory and r.trajectory_length_m > 0
    assert sum(r.antigen_periods) == r.steps - (1 if r.stop_reason != "interrupted" else 0)


def test_same_seed_same_trial_twice() -> None:
    # W3 draws its layout and start from the seed, so another seed must give another trial.
    a = run_embedded_trial("W3", "pioneer", TrialSpec(robot="pioneer", controller="idiotypic", seed=7, max_time_s=15))
    b = run_embedded_trial("W3", "pioneer", TrialSpec(robot="pioneer", controller="idiotypic", seed=7, max_time_s=15))
    c = run_embedded_trial("W3", "pioneer", TrialSpec(robot="pioneer", controller="idiotypic", seed=8, max_time_s=15))
    _check(a, "W3", "pioneer")
    assert a == b
    assert pickle.loads(pickle.dumps(a)) == a  # a plain record for worker processes
    assert a.trajectory != c.trajectory
    assert a.time_s <= 15.0 + 1e-9
    assert a.completed or (a.time_s == pytest.approx(15.0) and a.stop_reason == "time_limit")


def test_completes_the_block_search_on_the_pioneer() -> None:
    # W3 is a search task that some seeds fail (docs/fidelity.md); seed 3 is one these genes
    # (the test's own copy, so newly shipped genes cannot break it) complete, so a broken
    # search, camera or finish check fails this test.
    r = run_embedded_trial("W3", "pioneer", TrialSpec(robot="pioneer", controller="idiotypic", seed=3,
                                                        genes=COMPLETING_GENES))
    _check(r, "W3", "pioneer")
    assert r.completed and r.time_s < 900 and r.profile == "pioneer-sim"


@pytest.mark.parametrize("world, platform, profile", [("E", "epuck", "epuck"), ("W1", "pioneer", "pioneer-sim")])
def test_same_main_module_completes_e_and_w1(world: str, platform: str, profile: str) -> None:
    r = run_embedded_trial(world, platform, TrialSpec(robot=platform, controller="idiotypic", seed=1,
                                                      genes=COMPLETING_GENES))
    assert r.profile == profile
    assert r.completed and r.time_s < 900


def test_rl_only_has_no_idiotypic_differences() -> None:
    r = run_embedded_trial("E", "epuck", TrialSpec(robot="epuck", controller="rl", seed=2, max_time_s=60))
    _check(r, "E", "epuck")
    assert r.profile == "epuck" and r.idiotypic_difference_rate == 0.0 and r.controller == "rl"


def test_real_time_server() -> None:
    with EmbeddedServer("W3", ["pioneer"], lockstep=False, speed=5.0, seed=3) as srv:
        with PlayerClient(srv.endpoint, timeout_s=10) as client:
            assert not client.lockstep
            r = run_trial(client, TrialSpec(robot="pioneer", controller="idiotypic", seed=3, max_time_s=4.0))
    # in real time a slow loop may miss a tick, so count steps loosely; time is the server's
    assert not r.lockstep and r.steps >= 20 and r.time_s >= 4.0 - 1e-9
    assert r.selections > 0


def _aisc(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "ais.client.cli", *args], capture_output=True, text=True, timeout=timeout
    )


def test_cli_embedded_json() -> None:
    p = _aisc("run", "idiotypic", "--world", "W1", "--robot", "pioneer", "--max-time", "20", "--seed", "4", "--json")
    assert p.returncode == 0, p.stderr
    lines = p.stdout.strip().splitlines()
    assert "embedded lockstep aisd" in lines[0]
    d = json.loads(lines[-1])
    for key in ("controller", "robot", "world", "completed", "time_s", "collisions",
                "idiotypic_difference_rate", "selections", "trajectory_length_m"):
        assert key in d
    assert d["controller"] == "idiotypic" and d["world"] == "W1" and d["time_s"] == pytest.approx(20.0)


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity") or len(os.sched_getaffinity(0)) < 2,
                    reason="needs Linux and 2 CPUs")
def test_cli_cpu_runs_the_same_trial() -> None:
    args = ("run", "rl", "--world", "W1", "--max-time", "10", "--seed", "2", "--json")
    plain = _aisc(*args)
    pinned = _aisc(*args, "--cpu", str(max(os.sched_getaffinity(0))))
    assert plain.returncode == 0 and pinned.returncode == 0, (plain.stderr, pinned.stderr)
    assert json.loads(pinned.stdout.strip().splitlines()[-1]) == json.loads(plain.stdout.strip().splitlines()[-1])


def test_cli_cpu_with_connect_is_refused() -> None:
    p = _aisc("run", "rl", "--connect", "tcp/127.0.0.1:1", "--cpu", "0")
    assert p.returncode == 2 and "--cpu is for the embedded server, not with --connect" in p.stderr, p.stderr


def test_cli_bad_gene_file(tmp_path: Path) -> None:
    bad = tmp_path / "g.txt"
    bad.write_text("0 2 537 80 51 2 37 76 50\n1 9 537 80 51 2 37 76 50\n")
    p = _aisc("run", "rl", "--genes", str(bad))
    assert p.returncode == 2
    assert f"{bad}:2: field T = 9 is outside the allowed range 1..6" in p.stderr


@pytest.mark.slow
def test_ctrl_c_stops_the_robot() -> None:
    with EmbeddedServer("W3", ["pioneer"], lockstep=False, speed=1.0, seed=5) as srv:
        proc = subprocess.Popen(
            [sys.executable, "-m", "ais.client.cli", "run", "idiotypic", "--connect", srv.endpoint,
             "--robot", "pioneer", "--progress-every", "1"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
        assert proc.stdout is not None
        lines = []
        for line in proc.stdout:  # wait for the first progress line: the robot is moving
            lines.append(line)
            if line.startswith("t="):
                break
        else:
            proc.wait(timeout=30)
            pytest.fail(f"aisc exited early ({proc.returncode}): {lines} {proc.stderr.read()}")
        with PlayerClient(srv.endpoint, timeout_s=10) as watcher:
            pos = Position2dProxy(watcher, robot="pioneer")
            moving = False
            for _ in range(30):
                watcher.read()
                moving = moving or abs(pos.xspeed) > 0 or abs(pos.yawspeed) > 0
            assert moving, lines
            proc.send_signal(signal.SIGINT)
            rc = proc.wait(timeout=30)
            for _ in range(5):
                watcher.read()
            assert pos.xspeed == 0.0 and pos.yawspeed == 0.0
        assert rc == 130
        assert "robot was told to stop" in proc.stderr.read()


def test_a_spec_pickles_and_runs_the_same_on_one_server_after_other_trials() -> None:
    # The trial unit the experiment runner and the GA send to workers: a spec run on a reused
    # server (reset with its seed) gives what the same spec gives on a fresh server.
    spec = pickle.loads(pickle.dumps(TrialSpec(robot="pioneer", controller="rl", seed=5, max_time_s=8.0)))
    fresh = run_embedded_trial("W3", "pioneer", spec)
    with EmbeddedServer("W3", ["pioneer"], lockstep=True, seed=0) as srv, PlayerClient(srv.endpoint) as client:
        run_trial(client, TrialSpec(robot="pioneer", controller="idiotypic", seed=9, max_time_s=3.0))
        reused = run_trial(client, spec)
    assert pickle.loads(pickle.dumps(reused)) == reused
    assert reused == fresh and reused.world_seed == 5


def test_spec_refuses_bad_values() -> None:
    with pytest.raises(ValueError, match="controller 'x'"):
        TrialSpec(robot="pioneer", controller="x")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="max_time_s"):
        TrialSpec(robot="pioneer", max_time_s=0)
    with pytest.raises(ValueError, match="target_color"):
        TrialSpec(robot="pioneer", target_color=0x1000000)


def test_p_scale_leaves_rl_only_unchanged() -> None:
    # RL-only chooses the highest P and RL's step scales with P (eta is in unscaled units), so
    # scaling P changes nothing for it; the idiotypic network is what p_scale is for.
    from ais.client.controller.params import ControllerParams

    runs = [run_embedded_trial("W2", "pioneer", TrialSpec(robot="pioneer", controller="rl", seed=2, max_time_s=120,
                                                          params=ControllerParams().with_values({"network.p_scale": s})))
            for s in (1.0, 0.125)]
    assert runs[0].trajectory == runs[1].trajectory and runs[0].selections == runs[1].selections
