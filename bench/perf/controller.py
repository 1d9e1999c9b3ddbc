"""Benchmark: the controller's own cost per step (RobotModule.read + MainModule.step), no world.

    python bench/perf/controller.py [--steps 8053] [--rounds 5] [--repeat 2] [--controller idiotypic]
                                    [--against PYTHON] [--quick] [--json [FILE]]

First it records what the proxies held at each of the first ``--steps`` steps of the main
job's trial (W2, a Pioneer, seed 0, the shipped genes and params, on an in-process lockstep
server, driven by the controller being measured): the sonar ranges, the blobfinder's blobs
and image size, the odometric pose, the stall flag and the clock. Then, per round, it replays
that sequence ``--repeat`` times through a fresh RobotModule (on plain objects that hold the
recorded values, as the unit tests drive it) and a fresh MainModule of the same seed, and
times ``read`` (with the three attribute stores that put the step's plain objects in place)
and ``step``: microseconds per step of each and of both. The world is not stepped, so the
figure is the controller alone, the part of a lockstep step that is neither the engine nor
the transport. Each round also times the reference loop (harness.cpu_reference).

Wall time and this thread's CPU time are both kept: on a shared machine the CPU time is the
steadier. The replay's outputs (every (v, w), the selections and e) are hashed into a
digest: two checkouts that print the same digest computed the same set-points bit for bit.

``--against PYTHON``: the same measurement by another interpreter (one with another checkout
installed, e.g. the code before a change; it records its own frames in a worker process),
one round each in turn (the other first in odd rounds), and the ratio this / other per round
and its median (wall, CPU, and each in units of its own round's reference loop), and of the
least round of each: the machine is shared, so only ratios measured side by side mean
anything. ``--quick``: 100 steps, one round, one repeat.
"""

from __future__ import annotations

import argparse
import gc
import hashlib
import json
import statistics
import struct
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from harness import Record, add_options, apply_quick, cpu_reference, interleave

WORLD, ROBOT, SEED = "W2", "pioneer", 0


class _Plain:
    """A proxy-like object: the attributes RobotModule reads, nothing else."""

    def __init__(self, **values: Any) -> None:
        self.__dict__.update(values)


def record(steps: int, controller: str) -> tuple[list[dict[str, Any]], Any]:
    """The proxies' values at each of the first ``steps`` steps of the main job's trial, and the
    bound trial (profile, limits, params, target colour) to replay them with."""
    import numpy as np

    from ais.client import PlayerClient
    from ais.client.controller.main import MainModule
    from ais.client.trial.bind import bind
    from ais.client.trial.spec import TrialSpec, load_genes

    spec = TrialSpec(robot=ROBOT, controller=controller, seed=SEED)  # type: ignore[arg-type]
    out: list[dict[str, Any]] = []
    with PlayerClient.in_process(WORLD, [ROBOT], seed=SEED) as client:
        b = bind(client, spec)
        b.position.take_control()
        b.position.set_motor_enable(True)
        main = MainModule(load_genes(None), b.profile, b.limits, kind=spec.controller, params=b.params,
                          rng=np.random.default_rng(SEED))
        io = b.io
        for _ in range(steps):
            client.read()
            ts = client.task_state(b.robot.name)
            if ts is not None and ts.complete:
                break
            bf, p = io.blobfinder, io.position
            out.append({
                "time_s": float(client.time_s),
                "ranges": io.ranger.ranges.copy(),
                "blobs": list(bf.blobs) if bf is not None else [],
                "width": bf.width if bf is not None else 0,
                "height": bf.height if bf is not None else 0,
                "x": p.x, "y": p.y, "yaw": p.yaw, "stall": p.stall,
            })
            v, w = main.step(io.read(client.time_s))
            io.set_speed(v, w)
        io.stop()
    return out, b


def _plain_proxies(frames: list[dict[str, Any]]) -> list[tuple[_Plain, _Plain, _Plain]]:
    """(position, sonar, blobfinder) plain objects per step; the ranges read-only, as the proxy's
    (and as its tuple of floats, which is what the robot module reads)."""
    out = []
    for f in frames:
        r = f["ranges"]
        r.flags.writeable = False
        out.append((_Plain(x=f["x"], y=f["y"], yaw=f["yaw"], stall=f["stall"]), _Plain(ranges=r, range_values=tuple(r.tolist())),
                    _Plain(blobs=f["blobs"], width=f["width"], height=f["height"])))
    return out


def replay(frames: list[dict[str, Any]], b: Any, controller: str, repeat: int) -> dict[str, Any]:
    """Time ``read`` and ``step`` over the recorded steps, ``repeat`` times; [us] per step."""
    import numpy as np

    from ais.client.controller.main import MainModule
    from ais.client.controller.robot import RobotModule
    from ais.client.trial.spec import load_genes

    plain = _plain_proxies(frames)
    times = [f["time_s"] for f in frames]
    genes = load_genes(None)
    t_read = t_step = c_read = c_step = 0.0
    digest = hashlib.sha256()
    for k in range(repeat):
        pos0, sonar0, bf0 = plain[0]
        io = RobotModule(profile=b.profile, position=pos0, ranger=sonar0, blobfinder=bf0,
                         target_color=b.io.target_color)
        main = MainModule(genes, b.profile, b.limits, kind=controller, params=b.params,  # type: ignore[arg-type]
                          rng=np.random.default_rng(SEED))
        percs = []
        gc.collect()
        c0, t0 = time.thread_time(), time.perf_counter()
        for (pos, sonar, bf), t in zip(plain, times):
            io.position, io.ranger, io.blobfinder = pos, sonar, bf
            percs.append(io.read(t))
        c1, t1 = time.thread_time(), time.perf_counter()
        out = [main.step(perc) for perc in percs]
        c2, t2 = time.thread_time(), time.perf_counter()
        t_read += t1 - t0
        t_step += t2 - t1
        c_read += c1 - c0
        c_step += c2 - c1
        if k == 0:
            for v, w in out:
                digest.update(struct.pack("<dd", v, w))
            digest.update(f"{main.selections} {main.network.differences} {main.collisions}".encode())
    us = 1e6 / (len(frames) * repeat)
    return {"read_us": t_read * us, "step_us": t_step * us, "total_us": (t_read + t_step) * us,
            "cpu_read_us": c_read * us, "cpu_step_us": c_step * us, "cpu_total_us": (c_read + c_step) * us,
            "steps": len(frames), "selections": main.selections, "digest": digest.hexdigest()[:16]}


def _measure(frames: list[dict[str, Any]], b: Any, args: argparse.Namespace) -> dict[str, Any]:
    row = replay(frames, b, args.controller, args.repeat)
    row["reference_ms"] = cpu_reference(10) * 1e3
    return row


class _Other:
    """This script under ``--against``'s interpreter, as a worker process that has recorded its
    own frames and replays them once per ``go`` line (so a round costs no start-up)."""

    def __init__(self, args: argparse.Namespace) -> None:
        cmd = [args.against, str(Path(__file__).resolve()), "--steps", str(args.steps), "--repeat",
               str(args.repeat), "--controller", args.controller, "--worker"]
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        self.root = self._line()["ready"]

    def _line(self) -> dict[str, Any]:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            if line.startswith("{"):
                return json.loads(line)
        raise SystemExit(f"the --against worker exited ({self.proc.wait()})")

    def __call__(self) -> dict[str, Any]:
        assert self.proc.stdin is not None
        self.proc.stdin.write("go\n")
        self.proc.stdin.flush()
        return self._line()

    def close(self) -> None:
        if self.proc.stdin is not None:
            self.proc.stdin.close()
        self.proc.wait(timeout=60)


def _worker(frames: list[dict[str, Any]], b: Any, args: argparse.Namespace) -> None:
    print(json.dumps({"ready": _root(), "steps": len(frames)}), flush=True)
    for line in sys.stdin:
        if line.strip() == "go":
            print(json.dumps(_measure(frames, b, args)), flush=True)


def _root() -> str:
    import ais.proto

    return str(Path(ais.proto.__file__).resolve().parents[1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=8053, help="steps of the main job's trial to record (it ends"
                    " at 8053)")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--repeat", type=int, default=2, help="replays of the recorded steps per round")
    ap.add_argument("--controller", choices=["idiotypic", "rl"], default="idiotypic")
    ap.add_argument("--against", default=None, metavar="PYTHON",
                    help="also measure under this interpreter (another checkout), in turns")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)  # --against's side
    add_options(ap)
    args = apply_quick(ap.parse_args(), steps=100, rounds=1, repeat=1)
    t0 = time.perf_counter()
    frames, b = record(args.steps, args.controller)
    if args.worker:
        _worker(frames, b, args)
        return
    rec = Record(__file__, args)
    print(f"this: {_root()}", flush=True)
    print(f"recorded {len(frames)} steps of {args.controller} on {ROBOT} in {WORLD} (seed {SEED}) in"
          f" {time.perf_counter() - t0:.1f} s", flush=True)
    parts: dict[str, Any] = {"this": lambda: _measure(frames, b, args)}
    other = None
    if args.against:
        other = parts["other"] = _Other(args)
        print(f"other: {other.root} ({args.against})", flush=True)

    def show(k: int, row: dict[str, dict[str, Any]]) -> None:
        for name, r in row.items():
            print(f"round {k + 1} {name}: read {r['read_us']:.1f} + step {r['step_us']:.1f} = {r['total_us']:.1f}"
                  f" us/step wall, {r['cpu_total_us']:.1f} CPU (reference {r['reference_ms']:.2f} ms,"
                  f" digest {r['digest']})", flush=True)

    try:
        rec.rounds = interleave(parts, args.rounds, alternate=True, each=show)
    finally:
        if other is not None:
            other.close()
    keys = ("read_us", "step_us", "total_us", "cpu_read_us", "cpu_step_us", "cpu_total_us", "reference_ms")
    for name in parts:
        res = rec.results[name] = {key: statistics.median(r[name][key] for r in rec.rounds) for key in keys}
        res["min_total_us"] = min(r[name]["total_us"] for r in rec.rounds)
        res["digest"] = rec.rounds[-1][name]["digest"]
        print(f"{name}: median read {res['read_us']:.1f} + step {res['step_us']:.1f} = {res['total_us']:.1f} us/step"
              f" wall (least {res['min_total_us']:.1f}), {res['cpu_total_us']:.1f} CPU, over {len(frames)} steps"
              f" ({rec.rounds[-1][name]['selections']} selections); reference loop {res['reference_ms']:.2f} ms")
    if other is not None:
        for clock, key in (("wall", "total_us"), ("CPU", "cpu_total_us")):
            for unit, per_ref in (("", False), (" per reference", True)):
                name = f"this / other {clock}{unit}"

                def value(r: dict[str, Any], key: str = key, per_ref: bool = per_ref) -> float:
                    return r[key] / r["reference_ms"] if per_ref else r[key]

                med = rec.ratio(name, [value(r["other"]) for r in rec.rounds], [value(r["this"]) for r in rec.rounds])
                per = rec.ratios[name]["per_round"]
                print(f"{name:34s} per round {', '.join(f'{x:.2f}' for x in per)} (median {med:.2f})")
        least = rec.results["this"]["min_total_us"] / rec.results["other"]["min_total_us"]
        rec.results["least_ratio"] = least
        same = rec.results["this"]["digest"] == rec.results["other"]["digest"]
        print(f"this / other, least of each: {least:.2f}; outputs {'identical' if same else 'DIFFER'}"
              " (digest of every (v, w), the selections and e)")
    rec.finish(args.json)


if __name__ == "__main__":
    main()
