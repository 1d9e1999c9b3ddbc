"""Interleaved A/B of process-level settings for the lockstep closed loop.

    python bench/perf/lockstep_ab.py [--rounds 10] [--steps 300] [--quick] [--json [FILE]] VARIANT=ENV ...

Each VARIANT runs in its own client process with its own embedded lockstep aisd (W2, one
Pioneer), so settings read once per process (``ZENOH_RUNTIME``) can differ between them. ENV
is ``NAME:VALUE,NAME:VALUE`` or ``-`` for none; the name ``CPU`` gives the server ``--cpu``
and keeps the client off that CPU. The variants take turns, one round of ``--steps`` each
(this VM's speed drifts from minute to minute), and the median step of each round is printed.
``--quick``: one round of 20 steps (and, without variants, two identical ones, ``a=- b=-``).

    python bench/perf/lockstep_ab.py 'old=ZENOH_RUNTIME:(rx: (worker_threads: 2))' new=-
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import subprocess
import sys
import time

from harness import Record, add_options, apply_quick, interleave


def child(steps: int) -> None:
    """One variant: serve, connect, then run a round of steps per 'go' line on stdin."""
    from ais.client import BlobfinderProxy, PlayerClient, Position2dProxy, SonarProxy
    from ais.client.embedded import EmbeddedServer
    from ais.proto.cpus import available_cpus, keep_threads_off

    cpu = int(os.environ["CPU"]) if os.environ.get("CPU") else None
    cpus = available_cpus()
    with EmbeddedServer("W2", ["pioneer"], lockstep=True, seed=0, cpu=cpu) as server:
        if cpu is not None:
            keep_threads_off(cpu, cpus)
        with PlayerClient(server.endpoint) as client:
            pos = Position2dProxy(client, robot="pioneer")
            pos.take_control()  # in lockstep the holder steps the world
            sonar = SonarProxy(client, robot="pioneer")
            blob = BlobfinderProxy(client, robot="pioneer")
            k = 0

            def run(n: int) -> float:
                nonlocal k
                per = []
                for _ in range(n):
                    t0 = time.perf_counter()
                    client.read()
                    _ = (pos.x, pos.y, pos.yaw, pos.stall, sonar.ranges.min(), blob.count)
                    pos.set_speed(0.4, 0.8 * math.sin(0.05 * k))
                    k += 1
                    per.append(time.perf_counter() - t0)
                return statistics.median(per)

            run(200)
            print("ready", flush=True)
            for line in sys.stdin:
                if line.strip() != "go":
                    break
                print(f"{run(steps) * 1e6:.1f}", flush=True)


def _env(spec: str) -> dict[str, str]:
    if spec == "-":
        return {}
    items, depth, cur = [], 0, ""
    for ch in spec:  # split on commas outside parentheses: ZENOH_RUNTIME values hold commas
        depth += (ch == "(") - (ch == ")")
        if ch == "," and depth == 0:
            items.append(cur)
            cur = ""
        else:
            cur += ch
    items.append(cur)
    out = {}
    for item in items:
        name, sep, value = item.partition(":")
        if not sep or not name:
            raise SystemExit(f"variant setting {item!r}: expected NAME:VALUE")
        out[name] = value
    return out


def main() -> None:
    """Start the variants, interleave their rounds, print per-round and median steps."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("variants", nargs="*", metavar="VARIANT=ENV")
    ap.add_argument("--rounds", type=int, default=10)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    add_options(ap)
    args = apply_quick(ap.parse_args(), rounds=1, steps=20)
    if args.child:
        child(args.steps)
        return
    if args.quick and not args.variants:
        args.variants = ["a=-", "b=-"]
    rec = Record(__file__, args)
    if len(args.variants) < 2:
        ap.error("give at least two VARIANT=ENV")
    kids: dict[str, subprocess.Popen] = {}
    for spec in args.variants:
        name, sep, env = spec.partition("=")
        if not sep:
            ap.error(f"variant {spec!r}: expected NAME=ENV")
        base = {k: v for k, v in os.environ.items() if k not in ("ZENOH_RUNTIME", "CPU")}
        proc = subprocess.Popen(
            [sys.executable, __file__, "--child", "--steps", str(args.steps)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env={**base, **_env(env)},
        )
        assert proc.stdout is not None and proc.stdout.readline().strip() == "ready", name
        kids[name] = proc
    def one_round(proc: subprocess.Popen) -> float:
        assert proc.stdin is not None and proc.stdout is not None
        proc.stdin.write("go\n")
        proc.stdin.flush()
        return float(proc.stdout.readline())

    try:  # the variants take turns, one round each
        rec.rounds = interleave({name: (lambda proc=proc: one_round(proc)) for name, proc in kids.items()},
                                args.rounds)
    finally:
        for proc in kids.values():
            if proc.stdin is not None:
                proc.stdin.write("stop\n")
                proc.stdin.flush()
            proc.wait(timeout=60)
    rounds = {name: [row[name] for row in rec.rounds] for name in kids}
    for name, xs in rounds.items():
        print(f"{name}: median step {statistics.median(xs):.0f} us  (rounds: {' '.join(f'{x:.0f}' for x in xs)})")
    first = next(iter(rounds))
    for name, xs in rounds.items():
        rec.results[name] = {"median_step_us": statistics.median(xs)}
        if name != first:
            rec.ratio(f"{name} / {first}", rounds[first], xs)
    rec.finish(args.json)


if __name__ == "__main__":
    main()
