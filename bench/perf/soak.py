"""Soak: an aisd under several clients' sustained commands and data reads for minutes.

    python bench/perf/soak.py [--duration 180] [--robots 3] [--observers 2] [--speed 5]
                              [--sample-every 10] [--churn-every 2] [--quick] [--json [FILE]]

One real-time aisd (an embedded server on a free 127.0.0.1 port, world W1, ``--robots``
Pioneers) and, each in its own spawned process: one controller per robot (read every frame,
command a new wander speed every step), ``--observers`` clients that only read every frame,
and one client that connects, reads a few frames and leaves every ``--churn-every`` seconds
(liveliness tokens, control tables and sessions come and go). Nothing leaves loopback; the
run ends after ``--duration`` seconds.

Every ``--sample-every`` seconds the main process samples the server's resident memory
(VmRSS from /proc), its thread count, and its counters (``sim/req/stats``): steps, commands,
mean wall time of a step (engine, encoding and puts) over the interval; and each client
process's VmRSS. At the end it fits a line to the second half of each series and prints
whether anything grows without bound: a series counts as growing when its fitted rise over
the second half exceeds both 5 % of its level and an absolute floor (2 MB of memory, 25 us
of step time, one thread), so noise and one-off allocations at start-up do not count. It
exits 1 when something grows. ``--quick``: 3 s, one controller, one observer, churn every
1.5 s, a sample a second (too short for a verdict: it exits 0 whatever it says).
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import os
import random
import statistics
import sys
import time
from dataclasses import dataclass, field

from harness import Record, add_options, apply_quick


def rss_mb(pid: int) -> float:
    """[MB] resident memory of a process (VmRSS), NaN if it is gone."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except FileNotFoundError:
        pass
    return math.nan


def threads(pid: int) -> int:
    """Threads of a process now (0 if it is gone)."""
    try:
        return len(os.listdir(f"/proc/{pid}/task"))
    except FileNotFoundError:
        return 0


def controller(endpoint: str, robot: str, stop: "mp.Event", counts: "mp.Array", slot: int) -> None:
    """Drive one robot until ``stop``: a read and a command every step (a slow random wander)."""
    from ais.client import PlayerClient, Position2dProxy

    rng = random.Random(slot)
    with PlayerClient(endpoint, timeout_s=20.0) as client:
        pos = Position2dProxy(client, robot=robot)
        pos.set_motor_enable(True)
        v, w = 0.2, 0.0
        while not stop.is_set():
            client.read()
            if rng.random() < 0.1:
                v, w = rng.uniform(-0.2, 0.3), rng.uniform(-0.5, 0.5)
            pos.set_speed(v, w)
            counts[slot] += 1
        pos.set_speed(0.0, 0.0)


def observer(endpoint: str, robots: list[str], stop: "mp.Event", counts: "mp.Array", slot: int) -> None:
    """Read every frame (every robot's base and sonars) until ``stop``; command nothing."""
    from ais.client import PlayerClient, Position2dProxy, SonarProxy

    with PlayerClient(endpoint, timeout_s=20.0) as client:
        proxies = [(Position2dProxy(client, robot=r), SonarProxy(client, robot=r)) for r in robots]
        while not stop.is_set():
            client.read()
            for pos, sonar in proxies:
                _ = (pos.x, pos.y, pos.xspeed, sonar.ranges)
            counts[slot] += 1


def churner(endpoint: str, robot: str, every_s: float, stop: "mp.Event", counts: "mp.Array", slot: int) -> None:
    """Connect, read five frames, leave; again every ``every_s`` until ``stop``."""
    from ais.client import PlayerClient, Position2dProxy

    while not stop.wait(every_s):
        with PlayerClient(endpoint, timeout_s=20.0) as client:
            pos = Position2dProxy(client, robot=robot)
            for _ in range(5):
                client.read()
                _ = pos.x
        counts[slot] += 1


@dataclass
class Sample:
    """One look at the server and the clients."""

    t_s: float
    server_rss_mb: float
    server_threads: int
    steps: int
    commands: int
    step_us: float  # mean wall time of a step over the interval since the last sample
    steps_per_s: float
    client_rss_mb: list[float] = field(default_factory=list)


def fit_rise(ts: list[float], ys: list[float]) -> float:
    """The rise of a least-squares line through (ts, ys) from its first to its last t."""
    pts = [(t, y) for t, y in zip(ts, ys) if not math.isnan(y)]
    if len(pts) < 3:
        return 0.0
    tm = statistics.fmean(t for t, _ in pts)
    ym = statistics.fmean(y for _, y in pts)
    den = sum((t - tm) ** 2 for t, _ in pts)
    slope = sum((t - tm) * (y - ym) for t, y in pts) / den if den else 0.0
    return slope * (pts[-1][0] - pts[0][0])


def verdict(name: str, ts: list[float], ys: list[float], floor: float, unit: str) -> tuple[bool, str]:
    """(growing?, a line) for the second half of a series."""
    half = len(ts) // 2
    t2, y2 = ts[half:], ys[half:]
    rise = fit_rise(t2, y2)
    level = statistics.fmean(y for y in y2 if not math.isnan(y)) if y2 else 0.0
    growing = rise > max(floor, 0.05 * abs(level))
    span = (t2[-1] - t2[0]) if len(t2) > 1 else 0.0
    return growing, (f"{name}: {level:.1f} {unit} over the second half, fitted rise {rise:+.1f} {unit}"
                     f" in its {span:.0f} s: {'GROWING' if growing else 'bounded'}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=180.0, help="(s) length of the run")
    ap.add_argument("--robots", type=int, default=3, help="Pioneers, one controller client each (W1 has 3 starts)")
    ap.add_argument("--observers", type=int, default=2, help="read-only clients")
    ap.add_argument("--speed", type=float, default=5.0, help="real-time multiple of the server")
    ap.add_argument("--sample-every", type=float, default=10.0, help="(s) between samples")
    ap.add_argument("--churn-every", type=float, default=2.0, help="(s) between connect-read-leave clients; 0: none")
    add_options(ap)
    a = apply_quick(ap.parse_args(), duration=3.0, robots=1, observers=1, sample_every=1.0, churn_every=1.5)
    rec = Record(__file__, a)
    if not (a.duration > 0 and a.sample_every > 0 and 1 <= a.robots <= 3 and a.observers >= 0 and a.speed > 0):
        ap.error("--duration and --sample-every > 0, --robots 1..3, --observers >= 0, --speed > 0")

    from ais.client import PlayerClient
    from ais.client.embedded import EmbeddedServer

    names = [f"r{i}" for i in range(a.robots)]
    args = [a for n in names for a in ("--name", n)]
    server = EmbeddedServer("W1", ["pioneer"] * a.robots, lockstep=False, speed=a.speed, args=args)
    ctx = mp.get_context("spawn")  # never fork a process that holds Zenoh sessions
    stop = ctx.Event()
    n_procs = a.robots + a.observers + (1 if a.churn_every > 0 else 0)
    counts = ctx.Array("q", n_procs, lock=False)
    procs = []
    for i, name in enumerate(names):
        procs.append(ctx.Process(target=controller, args=(server.endpoint, name, stop, counts, i), daemon=True))
    for j in range(a.observers):
        procs.append(ctx.Process(target=observer, args=(server.endpoint, names, stop, counts, a.robots + j),
                                 daemon=True))
    if a.churn_every > 0:
        procs.append(ctx.Process(target=churner, args=(server.endpoint, names[0], a.churn_every, stop, counts,
                                                       n_procs - 1), daemon=True))
    samples: list[Sample] = []
    print(f"soak: aisd pid {server.pid} on {server.endpoint}, W1 x{a.speed:g}, {a.robots} controllers,"
          f" {a.observers} observers, churn every {a.churn_every:g} s, {a.duration:g} s", flush=True)
    try:
        for p in procs:
            p.start()
        with PlayerClient(server.endpoint, timeout_s=20.0) as probe:
            t0 = time.monotonic()
            last = probe.server_stats()
            last_t = t0
            while True:
                now = time.monotonic()
                if now - t0 >= a.duration:
                    break
                time.sleep(min(a.sample_every, a.duration - (now - t0)))
                st = probe.server_stats()
                t = time.monotonic()
                dsteps = st.steps - last.steps
                step_us = (st.step_busy_s - last.step_busy_s) / dsteps * 1e6 if dsteps else math.nan
                s = Sample(t_s=t - t0, server_rss_mb=rss_mb(server.pid), server_threads=threads(server.pid),
                           steps=st.steps, commands=st.commands, step_us=step_us, steps_per_s=dsteps / (t - last_t),
                           client_rss_mb=[rss_mb(p.pid) for p in procs])
                samples.append(s)
                last, last_t = st, t
                dead = [p.pid for p in procs if not p.is_alive()]
                print(f"t={s.t_s:6.0f} s  aisd {s.server_rss_mb:6.1f} MB {s.server_threads:3d} threads"
                      f"  steps {s.steps:7d} ({s.steps_per_s:5.1f}/s)  step {s.step_us:6.0f} us"
                      f"  commands {s.commands:8d}  clients {' '.join(f'{m:.0f}' for m in s.client_rss_mb)} MB"
                      + (f"  DEAD clients {dead}" if dead else ""), flush=True)
            final = probe.server_stats()
    except BaseException:
        print("aisd's last log lines:\n  " + "\n  ".join(server.log[-15:]), flush=True)
        raise
    finally:
        stop.set()
        for p in procs:
            p.join(timeout=30)
            if p.is_alive():
                p.terminate()
        code = server.stop()
    loops = list(counts)
    ts = [s.t_s for s in samples]
    checks = [
        verdict("aisd VmRSS", ts, [s.server_rss_mb for s in samples], 2.0, "MB"),
        verdict("aisd step time", ts, [s.step_us for s in samples], 25.0, "us"),
        verdict("aisd threads", ts, [float(s.server_threads) for s in samples], 1.0, "threads"),
    ]
    for k in range(n_procs):
        checks.append(verdict(f"client {k} VmRSS", ts, [s.client_rss_mb[k] for s in samples], 2.0, "MB"))
    print(f"server: {final.steps} steps, {final.commands} commands, {final.decode_errors} bad payloads,"
          f" {sum(final.refused_commands.values())} refused commands, {final.watchdog_stops} watchdog stops;"
          f" exit code {code}")
    print(f"client loops: controllers {loops[:a.robots]}, observers {loops[a.robots:a.robots + a.observers]}"
          + (f", churn sessions {loops[-1]}" if a.churn_every > 0 else ""))
    for _, line in checks:
        print(line)
    growing = [line for g, line in checks if g]
    print("verdict: " + ("something grows: " + "; ".join(growing) if growing else "nothing grows without bound"))
    rec.rounds = [s.__dict__ for s in samples]
    rec.results = {"verdicts": [line for _, line in checks], "growing": bool(growing), "client_loops": loops,
                   "steps": final.steps, "commands": final.commands, "exit_code": code}
    rec.finish(a.json)
    return 1 if growing and not a.quick else 0


if __name__ == "__main__":
    sys.exit(main())
