"""A whole `aisc run idiotypic` trial on the emulated Pioneer, as a user runs one: three real
processes (`aisd emulate pioneer --world W3`, `aisd serve --driver p2os --device PTY`,
`aisc run idiotypic --connect ...`), P2OS bytes over a real pty, Zenoh over tcp loopback.
Real time: the trial is 20 s (--max-time)."""

from __future__ import annotations

import json
import select
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from netutil import free_endpoint

BIN = Path(sys.executable).parent


def _start(*args: str, stdout=subprocess.PIPE) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "ais.server", *args], stdout=stdout,
                            stderr=subprocess.PIPE, text=True)


def _first_line(proc: subprocess.Popen, timeout_s: float) -> str:
    r, _, _ = select.select([proc.stdout], [], [], timeout_s)
    assert r, "no output from the emulator"
    return proc.stdout.readline().strip()


def _wait_stderr(proc: subprocess.Popen, text: str, timeout_s: float) -> list[str]:
    """stderr lines up to the one containing ``text`` (the server logs 'ready:' once serving)."""
    lines: list[str] = []
    while True:
        r, _, _ = select.select([proc.stderr], [], [], timeout_s)
        assert r, f"no {text!r} from {proc.args}: {lines}"
        line = proc.stderr.readline()
        assert line, f"{proc.args} ended: {lines}"
        lines.append(line)
        if text in line:
            return lines


def _stop(proc: subprocess.Popen) -> tuple[int, str]:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    return proc.returncode, err


@pytest.mark.slow
def test_idiotypic_trial_on_the_emulated_pioneer_through_the_p2os_driver() -> None:
    emu = _start("emulate", "pioneer", "--world", "W3", "--seed", "2")
    serve = None
    try:
        pty = _first_line(emu, 120)
        assert pty.startswith("/dev/pts/"), pty
        endpoint = free_endpoint()
        serve = _start("serve", "--robot", "pioneer", "--driver", "p2os", "--device", pty, "--listen", endpoint,
                       stdout=subprocess.DEVNULL)
        _wait_stderr(serve, "ready:", 120)
        run = subprocess.run(
            [str(BIN / "aisc"), "run", "idiotypic", "--connect", endpoint, "--max-time", "20",
             "--target-color", "0xFF0000", "--timeout", "60", "--json"],
            capture_output=True, text=True, timeout=180,
        )
        assert run.returncode == 0, run.stderr + run.stdout
        result = json.loads(run.stdout.strip().splitlines()[-1])
        # The controller chose the real robot's profile from what the server reported.
        assert result["profile"] == "pioneer-real" and result["world"] is None
        assert result["stop_reason"] == "time_limit" and result["time_s"] >= 20.0
        assert result["steps"] > 100 and result["selections"] >= 1
        assert result["trajectory_length_m"] > 1.0  # odometry from the SIPs: the robot moved
        code, err = _stop(serve)
        serve = None
        assert code == 0, err
    finally:
        if serve is not None:
            _stop(serve)
        code, emu_err = _stop(emu)
    assert code == 0, emu_err
    # aisd's shutdown sent STOP and CLOSE to the robot; the robot never had to halt itself.
    assert "CLOSE: motors off, SIPs stopped" in emu_err, emu_err
    assert "robot halted" not in emu_err


def test_a_drive_through_aisd_serve_across_the_counter_wrap_keeps_a_continuous_pose() -> None:
    # The robot's 15-bit XPOS starts 0.2 m short of the wrap (32767 -> 0): the run forward crosses
    # it, the run back crosses it again. aisd serve is a real process on the pty; the client reads
    # every frame and checks that no step of the pose jumps.
    import math

    from ais.client import PlayerClient, Position2dProxy
    from ais.drivers.description import resolve_robot
    from ais.drivers.p2os.emulator import P2OSEmulator
    from ais.drivers.robot_backend import KinematicBackend

    pioneer = resolve_robot("pioneer")
    backend = KinematicBackend(pioneer, start=(1.0, 2.0, 0.0), walls=[[0, 0, 8, 0], [8, 0, 8, 4], [8, 4, 0, 4], [0, 4, 0, 0]])
    with P2OSEmulator(backend, odom_origin_mm=(32567, 0)) as emu:
        endpoint = free_endpoint()
        serve = _start("serve", "--robot", "pioneer", "--driver", "p2os", "--device", emu.path, "--listen", endpoint,
                       stdout=subprocess.DEVNULL)
        try:
            lines = _wait_stderr(serve, "ready:", 120)
            assert any("p3dx-sh" in ln for ln in lines), lines  # the log names the model
            with PlayerClient(endpoint, timeout_s=10.0) as client:
                pos = Position2dProxy(client, robot="pioneer")
                pos.set_motor_enable(True)
                runs: list[list[float]] = []
                for v, frames in ((0.5, 12), (0.0, 3), (-0.5, 12), (0.0, 3)):
                    runs.append([])
                    for _ in range(frames):
                        pos.set_speed(v, 0.0)
                        client.read()
                        runs[-1].append(pos.x)
                for _ in range(5):
                    client.read()
                xs = [x for r in runs for x in r]
                steps = [b - a for a, b in zip(xs, xs[1:])]
                # A frame may be late on a loaded machine (several SIPs between reads), but a
                # wrong unwrap jumps by 32.768 m: no step may come near that, and each run is
                # monotonic in the direction driven.
                assert max(abs(s) for s in steps) < 0.5, steps
                assert all(b >= a - 1e-9 for a, b in zip(runs[0], runs[0][1:])), runs[0]
                assert all(b <= a + 1e-9 for a, b in zip(runs[2], runs[2][1:])), runs[2]
                assert max(xs) > 0.3  # crossed the wrap going forward (0.2 m ahead)
                true_dx = backend.true_pose()[0] - 1.0
                assert pos.x == pytest.approx(true_dx, abs=0.003) and math.isfinite(pos.yaw)
            code, err = _stop(serve)
            serve = None
            assert code == 0, err
        finally:
            if serve is not None:
                _stop(serve)
