"""Lockstep benchmark: engine alone, closed loop over tcp, and raw Zenoh round trips, side by side.

    python bench/bench_lockstep.py [--rounds 5] [--steps 400] [--world W2]

(a) Engine.command() + step() + sample() + task_states() in-process: simulated s per wall s.
(b) aisd in its own process, lockstep over tcp loopback; the client does read() + set_speed
    per step with position2d, sonar and blobfinder proxies: x real time.
(c) Raw Zenoh ping-pong between two processes over tcp loopback, 64 B, as zenoh-python's
    z_ping/z_pong do it: the pong echoes in its callback, the ping waits in recv().
(d) For reference, (b)'s message pattern in plain Zenoh with no engine and no codec: the client
    puts a command and a step; the far side's main thread takes them from one FIFO channel
    and puts 3 data samples and a clock tick; the client waits for the tick in recv().

The parts run interleaved in rounds (this 2-vCPU VM's speed drifts with other load), and
the ratio is taken per round. Prints the lockstep overhead (b - a) and its ratio to (c), the
server's own time per step, and its resident memory (VmRSS).
"""

from __future__ import annotations

import argparse
import math
import os
import re
import statistics
import subprocess
import sys
import time

import zenoh

from ais.client import BlobfinderProxy, PlayerClient, Position2dProxy, SonarProxy
from ais.client.embedded import EmbeddedServer, free_tcp_port
from ais.proto.position2d import Position2dCmd
from ais.proto.transport import open_session, session_config

BLOCK = zenoh.CongestionControl.BLOCK
PAYLOAD = b"x" * 64


def _cb(fn) -> zenoh.handlers.Callback:
    return zenoh.handlers.Callback(fn, indirect=False)


def _cmd(k: int) -> tuple[float, float]:
    """A wandering set-point so the robot meets walls, turns and the camera sees things."""
    return 0.4, 0.8 * math.sin(0.05 * k)


def _vm_rss_kib(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return float(line.split()[1])
    return math.nan


class EngineLoop:
    """(a) the engine alone, driven as the node drives it per step."""

    def __init__(self, world: str) -> None:
        from ais.server.engine import Engine
        from ais.server.slots import make_slots
        from ais.server.world_build import build_layout
        from ais.server.world_file import load_world

        wf = load_world(world)
        self.eng = Engine(build_layout(wf, 0), make_slots(["pioneer"]), seed=0, period_s=wf.period_s)
        self.k = 0
        self.run(50)  # warm up

    def run(self, n: int, idle_s: float = 0.0) -> list[float]:
        eng, per = self.eng, []
        for _ in range(n):
            vx, va = _cmd(self.k)
            self.k += 1
            if idle_s:
                time.sleep(idle_s)  # the server waits like this between steps in the loop
            t0 = time.perf_counter()
            eng.command("pioneer", Position2dCmd(vx=vx, va=va))
            eng.step()
            eng.sample()
            eng.task_states()
            per.append(time.perf_counter() - t0)
        return per


class ClosedLoop:
    """(b) a client in this process, aisd in its own, lockstep over tcp loopback."""

    def __init__(self, world: str) -> None:
        self.server = EmbeddedServer(world, ["pioneer"], lockstep=True, seed=0)
        self.client = PlayerClient(self.server.endpoint, timeout_s=10.0)
        self.pos = Position2dProxy(self.client, robot="pioneer")
        self.sonar = SonarProxy(self.client, robot="pioneer")
        self.blob = BlobfinderProxy(self.client, robot="pioneer")
        self.k = 0
        self.run(50)

    def run(self, n: int) -> list[float]:
        client, pos, sonar, blob, per = self.client, self.pos, self.sonar, self.blob, []
        for _ in range(n):
            t0 = time.perf_counter()
            client.read()
            _ = (pos.x, pos.y, pos.yaw, pos.stall, sonar.ranges.min(), blob.count)  # what a controller reads
            pos.set_speed(*_cmd(self.k))
            per.append(time.perf_counter() - t0)
            self.k += 1
        return per

    def close(self) -> tuple[float, float, int]:
        """Stop; returns (server VmRSS [KiB], server's own mean step time [s], steps)."""
        rss = _vm_rss_kib(self.server.pid)
        seq = self.client.seq or 0
        self.client.close()
        self.server.stop()
        busy = math.nan
        for line in self.server.log:
            m = re.search(r"stopped after \d+ steps \((\d+) us each.*?(\d+) us of it in the engine", line)
            if m:
                busy = float(m.group(1)) * 1e-6
                print(f"    server: {m.group(1)} us per step busy, {m.group(2)} us of it in the engine")
        return rss, busy, seq


def far_end(endpoint: str) -> None:
    """The other process of (c) and (d)."""
    with open_session(session_config(mode="router", listen=[endpoint])) as s:
        pong = s.declare_publisher("bench/pong", congestion_control=BLOCK, express=True)
        data = [s.declare_publisher(f"bench/pat/d{i}", congestion_control=BLOCK) for i in range(3)]
        clock = s.declare_publisher("bench/pat/clock", congestion_control=BLOCK, express=True)
        echo = s.declare_subscriber("bench/ping", _cb(lambda smp: pong.put(smp.payload.to_bytes())))
        inbox = s.declare_subscriber("bench/pat/in/**", zenoh.handlers.FifoChannel(256))
        print("ready", flush=True)
        sample = b"d" * 150
        while True:
            smp = inbox.recv()
            key = str(smp.key_expr)
            if key.endswith("/quit"):
                break
            if key.endswith("/step"):
                for p in data:
                    p.put(sample)
                clock.put(smp.payload.to_bytes())
        echo.undeclare()
        inbox.undeclare()


class RawZenoh:
    """(c) ping-pong and (d) the lockstep pattern against :func:`far_end` in a child process."""

    def __init__(self) -> None:
        ep = f"tcp/127.0.0.1:{free_tcp_port()}"
        self.proc = subprocess.Popen([sys.executable, __file__, "--far-end", ep], stdout=subprocess.PIPE, text=True)
        assert self.proc.stdout is not None and self.proc.stdout.readline().strip() == "ready"
        self.s = open_session(session_config(mode="client", connect=[ep]))
        self.pong = self.s.declare_subscriber("bench/pong", zenoh.handlers.FifoChannel(16))
        self.clock = self.s.declare_subscriber("bench/pat/clock", zenoh.handlers.RingChannel(16))
        self.data = [self.s.declare_subscriber(f"bench/pat/d{i}", zenoh.handlers.RingChannel(1)) for i in range(3)]
        self.ping = self.s.declare_publisher("bench/ping", congestion_control=BLOCK, express=True)
        self.cmd = self.s.declare_publisher("bench/pat/in/cmd", congestion_control=BLOCK)
        self.step = self.s.declare_publisher("bench/pat/in/step", congestion_control=BLOCK, express=True)
        self.ping_pong(100), self.pattern(100)

    def ping_pong(self, n: int) -> list[float]:
        per, recv = [], self.pong.recv
        for _ in range(n):
            t0 = time.perf_counter()
            self.ping.put(PAYLOAD)
            recv()
            per.append(time.perf_counter() - t0)
        return per

    def pattern(self, n: int) -> list[float]:
        per, recv = [], self.clock.recv
        for _ in range(n):
            t0 = time.perf_counter()
            self.cmd.put(b"c" * 70)
            self.step.put(b"s" * 30)
            recv()
            for d in self.data:
                d.try_recv()
            per.append(time.perf_counter() - t0)
        return per

    def close(self) -> None:
        self.s.put("bench/pat/in/quit", b"")
        for x in (self.pong, self.clock, *self.data, self.ping, self.cmd, self.step):
            x.undeclare()
        self.s.close()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


def _med(xs: list[float]) -> float:
    return statistics.median(xs)


def main() -> None:
    """Run (a)-(d) interleaved and print the comparison."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--steps", type=int, default=400, help="steps (and pings) per part per round")
    ap.add_argument("--world", default="W2")
    ap.add_argument("--far-end", metavar="ENDPOINT", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.far_end:
        far_end(args.far_end)
        return
    print(f"lockstep benchmark: one Pioneer (16 sonars, 80x60 camera) in {args.world};"
          f" {args.rounds} rounds x {args.steps} per part; {os.cpu_count()} cpus")
    eng, loop, raw = EngineLoop(args.world), ClosedLoop(args.world), RawZenoh()
    A, A_idle, B, C, D, ratios = [], [], [], [], [], []
    try:
        for r in range(args.rounds):
            a = eng.run(args.steps)
            a_idle = eng.run(args.steps // 4, idle_s=0.0005)
            b = loop.run(args.steps)
            c = raw.ping_pong(args.steps)
            d = raw.pattern(args.steps)
            ratio = (_med(b) - _med(a)) / _med(c)
            ratios.append(ratio)
            print(f"  round {r + 1}: a {_med(a) * 1e6:5.0f}  b {_med(b) * 1e6:5.0f}  c {_med(c) * 1e6:5.0f}"
                  f"  d {_med(d) * 1e6:5.0f} us (medians);  (b - a) / c = {ratio:.2f}")
            A += a
            A_idle += a_idle
            B += b
            C += c
            D += d
    finally:
        rss, busy, seq = loop.close()
        raw.close()
        eng.eng.close()
    period = 0.1
    a, b, c, d = _med(A), _med(B), _med(C), _med(D)
    print(f"(a) engine alone:     {a * 1e6:6.0f} us/step median (mean {statistics.fmean(A) * 1e6:.0f})"
          f" = {period / statistics.fmean(A):6.0f} x real time;"
          f" with 0.5 ms idle between steps {_med(A_idle) * 1e6:.0f} us (cold caches, as in the loop)")
    print(f"(b) closed loop tcp:  {b * 1e6:6.0f} us/step median (mean {statistics.fmean(B) * 1e6:.0f})"
          f" = {period / statistics.fmean(B):6.0f} x real time (median {period / b:.0f} x)   [target >= 400x]")
    print(f"    server's own time per step (engine + encode + put): {busy * 1e6:.0f} us over {seq} steps")
    print(f"(c) zenoh ping-pong:  {c * 1e6:6.0f} us median (mean {statistics.fmean(C) * 1e6:.0f},"
          f" p99 {sorted(C)[int(len(C) * 0.99)] * 1e6:.0f}), 64 B, tcp loopback")
    print(f"(d) b's message pattern in plain zenoh (no engine, no codec): {d * 1e6:.0f} us median")
    print(f"lockstep overhead (b - a): {(b - a) * 1e6:.0f} us = {(b - a) / c:.2f} x ping-pong"
          f" (per-round ratios {', '.join(f'{x:.2f}' for x in ratios)})   [target <= 1.5x]")
    print(f"  of which the pattern itself (d - c): {(d - c) * 1e6:.0f} us;"
          f" our code and the engine's cold start (b - a - d): {(b - a - d) * 1e6:.0f} us")
    print(f"server resident memory (VmRSS): {rss / 1024:.1f} MiB")


if __name__ == "__main__":
    main()
