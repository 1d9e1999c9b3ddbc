"""aisd as its own process: serve over tcp, shut down on SIGTERM, refuse bad input; the CLI lists."""

from __future__ import annotations

import math
import os
import socket
import subprocess
import sys

import pytest
from typer.testing import CliRunner

from ais.client import PlayerClient, Position2dProxy
from ais.client.embedded import EmbeddedServer
from ais.drivers.description import builtin_robots
from ais.proto.cpus import thread_cpus
from ais.server.cli import app
from ais.drivers.sim.world_schema import builtin_worlds


def test_server_and_client_in_separate_processes():
    server = EmbeddedServer("W1", ["pioneer"], lockstep=True, seed=3)
    try:
        with PlayerClient(server.endpoint, timeout_s=10.0) as client:
            assert client.lockstep and client.world_info().seed == 3
            pos = Position2dProxy(client, robot="pioneer")
            for _ in range(10):
                pos.set_speed(0.25, 0.0)
                client.read()
            assert client.seq == 10
            assert math.hypot(pos.x, pos.y) > 0.1
    finally:
        code = server.stop()
    assert code == 0, server.log
    assert any("stopped after" in line for line in server.log), server.log


@pytest.mark.parametrize(
    "args, named",
    [
        (["--world", "W9"], "unknown world 'W9'"),
        (["--world", "W1", "--robot", "tank"], "unknown robot 'tank'"),
        (["--world", "W1", "--driver", "p9os"], "unknown driver 'p9os'"),
        (["--world", "W1", "--robot", "pioneer", "--robot", "pioneer"], "two robots named 'pioneer'"),
        (["--world", "W1", "--name", "a/b"], "robot name 'a/b'"),
        (["--world", "W1", "--speed", "0"], "speed 0.0"),
        (["--world", "W1", "--seed", "-1"], "seed"),
        (["--world", "/nonexistent/world.toml"], "/nonexistent/world.toml"),
        (["--world", "W1", "--listen", "tcp127.0.0.1"], "endpoint 'tcp127.0.0.1'"),
        (["--world", "W1", "--config", "/nonexistent/zenoh.json5"], "zenoh config file /nonexistent/zenoh.json5"),
        (["--world", "W1", "--cpu", "4096"], "--cpu 4096: not a CPU this process may use"),
    ],
)
def test_bad_input_exits_2_with_one_line(args, named):
    result = CliRunner().invoke(app, ["serve", "--listen", "tcp/127.0.0.1:1", *args])
    assert result.exit_code == 2, result.output
    err = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(err) == 1 and err[0].startswith("aisd: error:") and named in err[0], result.stderr


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity") or len(os.sched_getaffinity(0)) < 2,
                    reason="needs Linux and 2 CPUs")
def test_cpu_gives_the_engine_thread_its_cpu_alone():
    cpu = max(os.sched_getaffinity(0))
    server = EmbeddedServer("W1", ["pioneer"], lockstep=True, cpu=cpu)
    try:
        with PlayerClient(server.endpoint, timeout_s=10.0) as client:
            Position2dProxy(client, robot="pioneer").take_control()  # the holder steps a lockstep world
            for _ in range(5):
                client.read()  # the serving thread has pinned itself before it served these
            threads = thread_cpus(server.pid)
        on_it = [name for name, cpus in threads.items() if cpu in cpus]
        assert len(on_it) == 1 and threads[on_it[0]] == {cpu}, threads  # the engine thread, alone
        assert len(threads) > 3  # Zenoh's threads, the CLI's main thread: all moved off it
    finally:
        assert server.stop() == 0, server.log


def test_bad_input_in_a_real_process_has_no_traceback():
    done = subprocess.run(
        [sys.executable, "-m", "ais.server", "serve", "--world", "W9", "--listen", "tcp/127.0.0.1:1"],
        capture_output=True, text=True, timeout=60,
    )
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [done.stderr.strip()] and "unknown world 'W9'" in done.stderr
    assert "Traceback" not in done.stderr


def test_busy_port_is_a_clear_error():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        result = CliRunner().invoke(app, ["serve", "--world", "W1", "--listen", f"tcp/127.0.0.1:{port}"])
    assert result.exit_code == 2
    assert result.stderr.startswith("aisd: error: cannot open zenoh session") and str(port) in result.stderr


def test_worlds_lists_the_builtins():
    result = CliRunner().invoke(app, ["worlds"])
    assert result.exit_code == 0
    for name in builtin_worlds():
        assert any(line.startswith(name) for line in result.output.splitlines()), result.output
    assert "reach_block" in result.output and "reach_zone" in result.output


def test_robots_lists_the_platforms_and_drivers():
    result = CliRunner().invoke(app, ["robots"])
    assert result.exit_code == 0
    for name in builtin_robots():
        assert any(line.startswith(name) and "sim" in line for line in result.output.splitlines())
    assert "installed drivers: " in result.output
