"""Safety in the device host: the command watchdog and one controller per base, over real
Zenoh with real clients (and real client processes killed the hard way)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

import pytest
from netutil import hosting, serving
from worldless import Worldless

from ais.client import PlayerClient, Position2dProxy
from ais.client.errors import ControlHeld, LockstepIdle
from ais.server.host import DeviceHost


def _watch(endpoint: str, robot: str = "pioneer"):
    client = PlayerClient(endpoint, timeout_s=10.0)
    return client, Position2dProxy(client, robot=robot)


def test_lockstep_watchdog_counts_simulated_time() -> None:
    with serving(cmd_timeout_s=2.0) as node, PlayerClient(node.endpoints[0], timeout_s=10.0) as client:
        pos = Position2dProxy(client, robot="pioneer")
        client.reset(0)
        pos.set_speed(0.3, 0.0)  # once: the held command goes out with the next step only
        speeds = []
        with pytest.raises(LockstepIdle):  # the watchdog ends control too: nothing steps the world then
            for _ in range(40):  # 4 s of simulated time, however long it takes on this machine
                client.read()
                speeds.append(pos.xspeed)
        assert max(speeds[:15]) > 0.2  # it drove ...
        assert speeds[-1] == 0.0 and 20 <= len(speeds) <= 24  # ... and was stopped after 2 s of simulated silence
        stats = client.server_stats()
        assert stats.watchdog_stops == 1 and stats.cmd_timeout_s == 2.0 and client.holds == []
        client.reset(0)
        for _ in range(40):  # a client that keeps commanding is never stopped
            pos.set_speed(0.3, 0.0)
            client.read()
        assert pos.xspeed > 0.2 and client.server_stats().watchdog_stops == 1


def test_watchdog_off() -> None:
    with serving(cmd_timeout_s=0.0) as node, PlayerClient(node.endpoints[0], timeout_s=10.0) as client:
        pos = Position2dProxy(client, robot="pioneer")
        client.reset(0)
        pos.set_speed(0.3, 0.0)
        for _ in range(40):
            client.read()
        assert pos.xspeed > 0.2 and client.server_stats().watchdog_stops == 0


def test_real_time_watchdog_stops_a_silent_client_on_any_driver() -> None:
    drv = Worldless()
    with hosting(DeviceHost([drv]), speed=1.0, cmd_timeout_s=0.5) as node:
        with PlayerClient(node.endpoints[0], timeout_s=10.0) as client:
            pos = Position2dProxy(client, robot="bot")
            pos.set_speed(0.4, 0.0)
            client.read()
            deadline = time.monotonic() + 5.0
            while drv.v != 0.0 and time.monotonic() < deadline:
                client.read()  # reading is not commanding: the watchdog still fires
            assert drv.v == 0.0 and client.server_stats().watchdog_stops == 1


def test_second_client_is_refused_and_told_who_holds_control() -> None:
    with serving(lockstep=False, speed=5.0) as node:
        a, pos_a = _watch(node.endpoints[0])
        b, pos_b = _watch(node.endpoints[0])
        try:
            pos_a.set_speed(0.2, 0.0)
            a.read()
            a.read()
            with pytest.raises(ControlHeld, match=f"held by .*client {a.client_id}") as err:
                pos_b.set_speed(-0.2, 0.0)  # its first command asks for control: refused, naming A
            assert err.value.holder == a.client_id
            assert b.server_stats().refused_takes == 1 and b.holds == []
            with pytest.raises(ControlHeld, match=a.client_id):
                pos_b.set_speed(-0.2, 0.0)  # the next command says so at once too
            with pytest.raises(ControlHeld, match="held by"):
                pos_b.take_control()
            for _ in range(3):
                a.read()
            assert pos_a.xspeed > 0.0  # A's robot kept A's speed
            pos_a.release_control()
            pos_b.take_control()  # now it is free
            for _ in range(100):  # bounded; a loaded machine may take a few steps
                pos_b.set_speed(0.1, 0.0)
                b.read()
                if pos_b.xspeed == pytest.approx(0.1):
                    break
            assert pos_b.xspeed == pytest.approx(0.1)
        finally:
            b.close()
            a.close()


def test_lockstep_steps_only_by_the_holder() -> None:
    with serving() as node:
        a, pos_a = _watch(node.endpoints[0])
        b, _ = _watch(node.endpoints[0])
        try:
            pos_a.set_speed(0.2, 0.0)  # a takes control
            a.reset(0)
            a.read()
            for _ in range(5):  # the frames a's steps made so far, as they reach b
                b.read()
                if b.seq == a.seq:
                    break
            assert b.seq == a.seq
            seq, steps = a.seq, a.server_stats().steps
            got: list[int | None] = []
            reader = threading.Thread(target=lambda: (b.read(), got.append(b.seq)))
            reader.start()  # b holds nothing: its read() waits for the next step a makes
            time.sleep(0.5)
            assert not got and a.server_stats().steps == steps  # b moved nothing
            pos_a.set_speed(0.2, 0.0)
            a.read()
            reader.join(timeout=10)
            assert a.seq == seq + 1 and got == [a.seq]  # b saw a's step, as a /clock follower does
            assert a.server_stats().refused_steps == 0
        finally:
            b.close()
            a.close()


@pytest.mark.slow
def test_a_killed_controller_loses_control_and_its_robot_stops() -> None:
    # kill -9 runs no handler in aisc: the server sees its liveliness token go, stops the
    # robot and frees it for the next controller (the watchdog is off to show it is not that).
    with serving(lockstep=False, speed=1.0, cmd_timeout_s=0.0) as node:
        proc = subprocess.Popen(
            [sys.executable, "-m", "ais.client.cli", "run", "idiotypic", "--connect", node.endpoints[0],
             "--robot", "pioneer", "--progress-every", "1"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
        watcher, pos = _watch(node.endpoints[0])
        try:
            assert proc.stdout is not None
            for line in proc.stdout:
                if line.startswith("t="):
                    break
            moving = False
            for _ in range(30):
                watcher.read()
                moving = moving or abs(pos.xspeed) > 0 or abs(pos.yawspeed) > 0
            assert moving
            assert node.control.holders  # aisc holds control
            proc.send_signal(signal.SIGKILL)
            proc.wait(timeout=30)
            deadline = time.monotonic() + 15.0
            while (pos.xspeed != 0.0 or pos.yawspeed != 0.0) and time.monotonic() < deadline:
                watcher.read()
            assert pos.xspeed == 0.0 and pos.yawspeed == 0.0
            assert not node.control.holders
            pos.take_control()  # free for the next controller
        finally:
            if proc.poll() is None:
                proc.kill()
            watcher.close()


def test_a_second_aisc_run_is_refused_with_the_holder_named() -> None:
    with serving() as node:
        holder, pos = _watch(node.endpoints[0])
        try:
            pos.take_control()
            p = subprocess.run(
                [sys.executable, "-m", "ais.client.cli", "run", "idiotypic", "--connect", node.endpoints[0],
                 "--robot", "pioneer", "--max-time", "5"],
                capture_output=True, text=True, timeout=120,
            )
            assert p.returncode == 2, p.stderr
            assert f"is held by" in p.stderr and holder.client_id in p.stderr and "Traceback" not in p.stderr
        finally:
            holder.close()
