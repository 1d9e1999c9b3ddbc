"""aisc stops the robot on SIGTERM and SIGHUP as on Ctrl-C: a real aisd in real time, a real
aisc process, and a second client that watches the robot's speed in the data. Also when aisc
was started with SIGINT ignored (a background job of a non-interactive shell, nohup)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest

from ais.client import PlayerClient, Position2dProxy
from ais.client.embedded import EmbeddedServer


@pytest.mark.parametrize(
    "signum, inherited_ignore",
    [(signal.SIGTERM, False), (signal.SIGHUP, False), (signal.SIGINT, False), (signal.SIGINT, True)],
    ids=["SIGTERM", "SIGHUP", "SIGINT", "SIGINT-inherited-ignored"],
)
def test_a_stop_signal_stops_the_robot_before_aisc_exits(signum, inherited_ignore):
    server = EmbeddedServer("W1", ["pioneer"], lockstep=False)
    aisc = None
    try:
        with PlayerClient(server.endpoint, timeout_s=10.0) as watcher:
            pos = Position2dProxy(watcher, robot="pioneer")
            cmd = [sys.executable, "-m", "ais.client.cli", "run", "idiotypic", "--connect", server.endpoint,
                   "--robot", "pioneer"]
            if inherited_ignore:  # the shell ignores SIGINT and exec's aisc, which inherits that
                cmd = ["sh", "-c", "trap '' INT; exec \"$@\"", "sh", *cmd]
            aisc = subprocess.Popen(
                cmd,
                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                env={**os.environ, "PYTHONFAULTHANDLER": "1"},  # SIGABRT dumps every thread's stack
            )
            for _ in range(900):  # up to 90 s of frames: aisc starts, then drives
                watcher.read()
                if abs(pos.xspeed) > 0.01:
                    break
            assert abs(pos.xspeed) > 0.01, "aisc never drove the robot"
            aisc.send_signal(signum)
            try:
                out, err = aisc.communicate(timeout=60)
            except subprocess.TimeoutExpired:  # say where it hangs
                aisc.send_signal(signal.SIGABRT)
                out, err = aisc.communicate(timeout=30)
                pytest.fail(f"aisc did not exit within 60 s of {signum.name}; its threads:\n{err}\nstdout:\n{out}")
            err = f"{err}\nstdout:\n{out}"
            # aisc has exited: its stop went out before its session closed. The server's own
            # command watchdog (2 s) would need 20 frames; the stop shows within a few.
            speeds = []
            for _ in range(5):
                watcher.read()
                speeds.append((pos.xspeed, pos.yawspeed))
            assert speeds[-1] == pytest.approx((0.0, 0.0), abs=1e-3), (speeds, err)
            assert aisc.returncode == 128 + signum, err
            assert f"interrupted ({signum.name})" in err and "Traceback" not in err, err
    finally:
        if aisc is not None and aisc.poll() is None:
            aisc.kill()
            aisc.wait()
        server.stop()
