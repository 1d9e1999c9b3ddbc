"""A real-time trial on an emulated robot, as a user without a robot runs one, timed.

    python bench/perf/emulated_trial.py [--robot pioneer|epuck] [--world W3] [--seed 0]
                                        [--max-time 20] [--controller idiotypic] [--runs 1]
                                        [--quick] [--json [FILE]]

Per run, three processes as in deploy/real-robot.md: ``aisd emulate ROBOT --world W`` (the
firmware on a pty over the simulated world), ``aisd serve --robot ROBOT --driver D --device
PTY`` (the real hardware driver, no world) and ``aisc run CONTROLLER --connect ... --max-time
T --json``. Prints how long the emulator took to print its pty, the server to log "ready",
the trial's wall time, and the trial's result (profile, steps, selections, path from
odometry); then stops the server and the emulator with SIGTERM and reports their exit codes
and whether the robot got CLOSE (P2OS) before the emulator stopped. ``--quick``: one 2 s trial.
"""

from __future__ import annotations

import argparse
import json
import os
import select
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from harness import Record, add_options, apply_quick

HW = {"pioneer": ("p2os", "0xFF0000"), "epuck": ("epuck", "0x0000FF")}


def _endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def _line(stream, want: str, timeout_s: float) -> str:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        r, _, _ = select.select([stream], [], [], max(0.0, end - time.monotonic()))
        if not r:
            break
        line = stream.readline()
        if not line:
            break
        if want in line:
            return line.strip()
    raise SystemExit(f"bench: no {want!r} within {timeout_s:g} s")


def run_once(robot: str, world: str, seed: int, max_time: float, controller: str) -> dict:
    """One emulated trial; returns its timings and result."""
    driver, target = HW[robot]
    aisd = [sys.executable, "-m", "ais.server"]
    aisc = str(Path(sys.executable).parent / "aisc")
    t0 = time.monotonic()
    emu = subprocess.Popen(aisd + ["emulate", robot, "--world", world, "--seed", str(seed)],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    serve = None
    try:
        pty = _line(emu.stdout, "/dev/", 300)
        t_pty = time.monotonic() - t0
        ep = _endpoint()
        serve = subprocess.Popen(aisd + ["serve", "--robot", robot, "--driver", driver, "--device", pty,
                                         "--listen", ep], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        _line(serve.stderr, "ready:", 300)
        t_ready = time.monotonic() - t0
        t1 = time.monotonic()
        run = subprocess.run([aisc, "run", controller, "--connect", ep, "--max-time", str(max_time),
                              "--target-color", target, "--timeout", "60", "--json"],
                             capture_output=True, text=True, timeout=max_time + 300)
        t_run = time.monotonic() - t1
        if run.returncode != 0:
            raise SystemExit(f"bench: aisc failed ({run.returncode}): {run.stderr.strip()[-500:]}")
        result = json.loads(run.stdout.strip().splitlines()[-1])
    finally:
        codes = []
        for p in (serve, emu):
            if p is not None:
                p.send_signal(signal.SIGTERM)
                _, err = p.communicate(timeout=60)
                codes.append(p.returncode)
        emu_err = err if serve is not None else ""
    return {"pty_s": t_pty, "ready_s": t_ready, "trial_wall_s": t_run, "exit_codes": codes,
            "close_seen": "CLOSE: motors off" in emu_err, "result": result}


def main() -> None:
    """Parse the options, run, print."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robot", choices=sorted(HW), default="pioneer")
    ap.add_argument("--world", default=None, help="default W3 (pioneer), E (epuck)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--max-time", type=float, default=20.0)
    ap.add_argument("--controller", default="idiotypic", choices=["idiotypic", "rl"])
    ap.add_argument("--runs", type=int, default=1)
    add_options(ap)
    a = apply_quick(ap.parse_args(), max_time=2.0, runs=1)
    rec = Record(__file__, a)
    world = a.world or ("W3" if a.robot == "pioneer" else "E")
    with tempfile.TemporaryDirectory() as d:  # a clean working directory for the children
        os.chdir(d)
        for k in range(a.runs):
            r = run_once(a.robot, world, a.seed + k, a.max_time, a.controller)
            rec.rounds.append(r)
            res = r["result"]
            print(f"run {k + 1}: pty after {r['pty_s']:.1f} s, server ready after {r['ready_s']:.1f} s;"
                  f" {a.max_time:g} s trial took {r['trial_wall_s']:.1f} s wall: profile {res['profile']},"
                  f" {res['steps']} steps, {res['selections']} selections, e = {res['idiotypic_difference_rate']:.1%},"
                  f" path {res['trajectory_length_m']:.2f} m (odometry), stop {res['stop_reason']};"
                  f" exit codes serve/emulate {r['exit_codes']}"
                  + (f", CLOSE reached the robot: {r['close_seen']}" if a.robot == "pioneer" else ""))
    rec.finish(a.json)


if __name__ == "__main__":
    main()
