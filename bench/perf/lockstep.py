"""Lockstep benchmark: engine alone, closed loop over tcp, and raw Zenoh round trips, side by side.

    python bench/perf/lockstep.py [--rounds 5] [--steps 400] [--trial-s 900] [--world W2]
                                  [--quick] [--json [FILE]]

(a) Engine.command() + step() + sample() + task_bodies() in-process (the node's engine
    work per step): simulated s per wall s.
(b) aisd in its own process, lockstep over tcp loopback; the client does read() + set_speed
    per step with position2d, sonar and blobfinder proxies. Each round is one whole trial of
    ``--trial-s`` simulated seconds (the paper's 900 s limit: 9000 steps), and "x real time"
    is that trial's simulated time over its wall time, as a user running a trial sees it.
(p) the same with ``aisd serve --cpu N`` (N: the last CPU): the engine thread alone on one CPU,
    every other thread of both processes off it (``aisc run --cpu`` does this).
(i) (b)'s loop on the in-process transport (``PlayerClient.in_process``): the server core in the
    client's own process, one core, no Zenoh.
(t) the main job's trial (``aisc run idiotypic``: W2, seed 0, the shipped genes and params), whole,
    on the in-process transport and over Zenoh (a lockstep aisd child process), one after the
    other in each round, each in its own warm process: "x real time" is the trial's simulated
    time over its wall time. The in-process part then runs the trial once more with timers, for
    its own work per step: the engine's and the AIS's (main module and robot module), the floor
    the rest of the step (client, core, transport, proxies) sits on.
(c) Raw Zenoh ping-pong between two processes over tcp loopback, 64 B, as zenoh-python's
    z_ping/z_pong do it: the pong echoes in its callback, the ping waits in recv().
(d) For reference, (b)'s message pattern in plain Zenoh with no engine and no codec: the client
    puts one step request (with a command) and polls for the answer as PlayerClient does; the
    far side's main thread polls one FIFO channel as aisd does, puts 3 data samples and a
    clock tick that nobody subscribes to, then the frame.

The parts run interleaved in rounds (this 2-vCPU VM's speed drifts with other load), and the
ratios are taken per round. Each part runs in its own process, as a user's ``aisc run`` does,
and only one runs at a time: a client process that also hosted the other parts' sessions and
engine, running them between its rounds, took 341 against 265 us a step (interleaved, ten
rounds each). Why whole trials: after the loop has waited (as it does while the other parts
run) its first few hundred steps are slower: with --cpu, rounds of 400 steps gave a p90
step of 398-679 us (eight runs), whole trials 277-385 us (three runs). The lockstep overhead
is the median step minus the engine time of those same steps, as aisd measured it (``sim/req/stats``), over the
ping-pong of the same round. Also the server's own time per step and its resident memory
(VmRSS), a machine-speed reference per round, and the median step of each 300-step stretch
of the trials: within one trial these went from 202 to 642 us on this VM, so the fastest
stretch shows what the loop does while the host leaves it alone. ``--quick``: one round of 50
steps, 5 s trials, (t) stopped at 5 s, and no (p).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time

import zenoh

from ais.client import BlobfinderProxy, PlayerClient, Position2dProxy, SonarProxy
from ais.client.embedded import EmbeddedServer, free_tcp_port
from ais.proto.cpus import available_cpus, keep_threads_off
from ais.proto.position2d import Position2dCmd
from ais.proto.transport import open_session, session_config
from harness import Record, add_options, apply_quick, cpu_reference, interleave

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
        from ais.drivers.description import resolve_robot
        from ais.drivers.sim.engine import Engine, RobotSlot
        from ais.drivers.sim.layout_builder import build_layout
        from ais.drivers.sim.world_schema import load_world

        wf = load_world(world)
        self.eng = Engine(build_layout(wf, 0), [RobotSlot("pioneer", resolve_robot("pioneer"))], seed=0,
                          period_s=wf.period_s)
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
            eng.task_bodies()
            per.append(time.perf_counter() - t0)
        return per


class ClosedLoop:
    """(b) a client in this process, aisd in its own, lockstep over tcp loopback; (p) with
    ``cpu``; (i) with ``inproc``, the server core in this process."""

    def __init__(self, world: str, cpu: int | None = None, inproc: bool = False) -> None:
        self.cpu, self.cpus = cpu, available_cpus()
        if inproc:
            self.server = None
            self.client = PlayerClient.in_process(world, ["pioneer"], seed=0, timeout_s=10.0)
        else:
            self.server = EmbeddedServer(world, ["pioneer"], lockstep=True, seed=0, cpu=cpu)
            self.client = PlayerClient(self.server.endpoint, timeout_s=10.0)
        self.pos = Position2dProxy(self.client, robot="pioneer")
        self.pos.take_control()  # in lockstep the holder steps the world
        self.sonar = SonarProxy(self.client, robot="pioneer")
        self.blob = BlobfinderProxy(self.client, robot="pioneer")
        self.k = 0
        if cpu is not None:
            keep_threads_off(cpu, self.cpus)  # as aisc run --cpu does, for this whole process
        self.run(50)

    def run(self, n: int) -> tuple[list[float], float, float, float]:
        """n steps; returns (per-step times, wall time of all n, aisd's engine and busy time
        per step) [s]."""
        client, pos, sonar, blob, per = self.client, self.pos, self.sonar, self.blob, []
        before = client.server_stats()
        start = time.perf_counter()
        for _ in range(n):
            t0 = time.perf_counter()
            client.read()
            _ = (pos.x, pos.y, pos.yaw, pos.stall, sonar.ranges.min(), blob.count)  # what a controller reads
            pos.set_speed(*_cmd(self.k))
            per.append(time.perf_counter() - t0)
            self.k += 1
        wall = time.perf_counter() - start
        after = client.server_stats()
        steps = after.steps - before.steps
        return (per, wall, (after.step_engine_s - before.step_engine_s) / steps,
                (after.step_busy_s - before.step_busy_s) / steps)

    def close(self) -> float:
        """Stop; returns the server's VmRSS [KiB] (in process: this process's)."""
        rss = _vm_rss_kib(self.server.pid if self.server is not None else os.getpid())
        self.client.close()
        if self.server is not None:
            self.server.stop()
        return rss


class MainTrial:
    """(t) the main job's trial, on a warm server of its own (``transport`` inproc or zenoh)."""

    def __init__(self, transport: str, max_time_s: float | None = None) -> None:
        from ais.client.embedded import open_embedded
        from ais.client.trial import TrialSpec, run_trial

        self._run_trial = run_trial
        self.spec = TrialSpec(robot="pioneer", controller="idiotypic", seed=0, max_time_s=max_time_s)
        self.emb = open_embedded("W2", ["pioneer"], seed=0, transport=transport)
        self.inproc = transport == "inproc"
        run_trial(self.emb.client, self.spec)  # warm: numba's kernels, the caches

    def run(self) -> dict:
        t0 = time.perf_counter()
        r = self._run_trial(self.emb.client, self.spec)
        wall = time.perf_counter() - t0
        out = {"wall": wall, "sim_s": r.time_s, "steps": r.steps, "summary": [r.time_s, r.collisions, r.selections]}
        if self.inproc:
            out["floor"] = self.floor()
        return out

    def floor(self) -> dict:
        """The same trial again, timing its own work per step [s]: the engine's (its command,
        step, sample and task_bodies calls) and the AIS's (its main module's step, and its robot
        module's read and set_speed). The timer around each call adds about 0.34 us to it
        (measured around a no-op method), part of which the timer counts; the plain run above
        has no timers."""
        from ais.client.controller.main import MainModule
        from ais.client.controller.robot import RobotModule
        from ais.drivers.sim.engine import Engine

        spent = {"engine": 0.0, "main": 0.0, "robot": 0.0}
        pc = time.perf_counter
        timed_calls = [(Engine, name, "engine") for name in ("command", "step", "sample", "task_bodies")]
        timed_calls += [(MainModule, "step", "main"), (RobotModule, "read", "robot"), (RobotModule, "set_speed", "robot")]
        originals = [getattr(cls, name) for cls, name, _ in timed_calls]
        for (cls, name, label), f in zip(timed_calls, originals):

            def timed(*a, _f=f, _label=label, **k):
                t = pc()
                try:
                    return _f(*a, **k)
                finally:
                    spent[_label] += pc() - t
            setattr(cls, name, timed)
        try:
            r = self._run_trial(self.emb.client, self.spec)
        finally:
            for (cls, name, _), f in zip(timed_calls, originals):
                setattr(cls, name, f)
        return {k: v / r.steps for k, v in spent.items()}

    def close(self) -> dict:
        self.emb.close()
        return {}


FRAME = b"f" * 670  # the size of a W2 Pioneer frame (3 devices and the tick)
STEP = b"s" * 60  # the size of a StepReq carrying one velocity command


def far_end(endpoint: str) -> None:
    """The other process of (c) and (d)."""
    with open_session(session_config(mode="router", listen=[endpoint])) as s:
        remote = zenoh.Locality.REMOTE
        pong = s.declare_publisher("bench/pong", congestion_control=BLOCK, express=True)
        data = [s.declare_publisher(f"bench/pat/d{i}", congestion_control=BLOCK, allowed_destination=remote)
                for i in range(4)]
        frame = s.declare_publisher("bench/pat/frame", congestion_control=BLOCK, express=True,
                                    allowed_destination=remote)
        echo = s.declare_subscriber("bench/ping", _cb(lambda smp: pong.put(smp.payload.to_bytes())))
        inbox = s.declare_subscriber("bench/pat/in/**", zenoh.handlers.FifoChannel(256))
        print("ready", flush=True)
        sample, try_recv, clock = b"d" * 150, inbox.try_recv, time.perf_counter
        while True:
            smp = try_recv()
            until = clock() + 0.001  # aisd's LOCKSTEP_SPIN_S
            while smp is None and clock() < until:
                os.sched_yield()
                smp = try_recv()
            if smp is None:
                smp = inbox.recv()
            key = str(smp.key_expr)
            if key.endswith("/quit"):
                break
            if key.endswith("/step"):
                for p in data:
                    p.put(sample)
                frame.put(FRAME)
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
        self.frame = self.s.declare_subscriber("bench/pat/frame", zenoh.handlers.RingChannel(64))
        self.ping = self.s.declare_publisher("bench/ping", congestion_control=BLOCK, express=True)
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
        per, try_recv, clock = [], self.frame.try_recv, time.perf_counter
        for _ in range(n):
            t0 = clock()
            self.step.put(STEP)
            until = t0 + 0.002  # PlayerClient's LOCKSTEP_SPIN_S
            smp = try_recv()
            while smp is None and clock() < until:
                os.sched_yield()
                smp = try_recv()
            if smp is None:
                self.frame.recv()
            per.append(clock() - t0)
        return per

    def close(self) -> None:
        self.s.put("bench/pat/in/quit", b"")
        for x in (self.pong, self.frame, self.ping, self.step):
            x.undeclare()
        self.s.close()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


def _med(xs: list[float]) -> float:
    return statistics.median(xs)


WINDOW = 300  # steps (in W2 30 s simulated, about 0.1 s wall): the host's load changes on this scale


def _windows(per: list[float]) -> list[float]:
    """Median step of each run of WINDOW consecutive steps."""
    return [_med(per[i:i + WINDOW]) for i in range(0, len(per) - WINDOW + 1, WINDOW)]


PARTS = ("engine", "loop", "pinned", "raw", "inproc", "trial-inproc", "trial-zenoh")


def part_child(kind: str, world: str, steps: int, cpu: int | None, trial_s: float, quick: bool = False) -> None:
    """One part in this process: a JSON line of results per 'go' line on stdin.

    (a), (c), (d) run ``steps`` each round; the closed loops one trial of ``trial_s``
    simulated seconds, in steps of the world's own control period; (t) the whole main
    trial (``quick``: stopped at ``trial_s``).
    """
    if kind == "engine":
        eng = EngineLoop(world)
        run = lambda: {"a": eng.run(steps), "a_idle": eng.run(steps // 4, idle_s=0.0005)}  # noqa: E731
        close = lambda: eng.eng.close() or {}  # noqa: E731
    elif kind.startswith("trial-"):
        trial = MainTrial(kind.removeprefix("trial-"), max_time_s=trial_s if quick else None)
        run, close = trial.run, trial.close
    elif kind in ("loop", "pinned", "inproc"):
        loop = ClosedLoop(world, cpu=cpu if kind == "pinned" else None, inproc=kind == "inproc")
        trial_steps = max(1, round(trial_s / loop.client.period_s))

        def run() -> dict:
            per, wall, e, busy = loop.run(trial_steps)
            return {"per": per, "wall": wall, "engine": e, "busy": busy, "period": loop.client.period_s}

        close = lambda: {"rss_kib": loop.close()}  # noqa: E731
    else:
        raw = RawZenoh()
        run = lambda: {"c": raw.ping_pong(steps), "d": raw.pattern(steps)}  # noqa: E731
        close = lambda: raw.close() or {}  # noqa: E731
    print("ready", flush=True)
    try:
        for line in sys.stdin:
            if line.strip() != "go":
                break
            print(json.dumps(run()), flush=True)
    finally:
        print(json.dumps(close()), flush=True)


class Part:
    """A part running in its own process (see :func:`part_child`)."""

    def __init__(self, kind: str, world: str, steps: int, cpu: int | None, trial_s: float,
                 quick: bool = False) -> None:
        cmd = [sys.executable, __file__, "--part", kind, "--world", world, "--steps", str(steps),
               "--trial-s", str(trial_s)]
        if cpu is not None:
            cmd += ["--cpu", str(cpu)]
        if quick:
            cmd.append("--quick")
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        if self.proc.stdout.readline().strip() != "ready":  # type: ignore[union-attr]
            raise RuntimeError(f"bench part {kind!r} did not start")

    def _say(self, line: str) -> dict:
        self.proc.stdin.write(line + "\n")  # type: ignore[union-attr]
        self.proc.stdin.flush()  # type: ignore[union-attr]
        return json.loads(self.proc.stdout.readline())  # type: ignore[union-attr]

    def run(self) -> dict:
        """One round of this part."""
        return self._say("go")

    def close(self) -> dict:
        """Stop the part; returns what it reports at the end."""
        out = self._say("stop")
        self.proc.wait(timeout=60)
        return out


def _spread(xs: list[float]) -> str:
    srt = sorted(xs)
    pct = "  ".join(f"p{q} {srt[min(len(srt) - 1, int(len(srt) * q / 100))] * 1e6:.0f}" for q in (10, 50, 90, 99))
    return f"{pct}  max {srt[-1] * 1e6:.0f}"


def _round_record(row: dict) -> dict:
    """One round's figures for the JSON record (medians, not every step's time)."""
    out = {"ref_ms": row["ref"] * 1e3, "a_median_us": _med(row["a"]) * 1e6,
           "a_idle_median_us": _med(row["a_idle"]) * 1e6}
    for name in ("b", "p", "i"):
        if name in row:
            out.update({f"{name}_x_real_time": len(row[name]) * row["period"] / row[f"{name}_wall"],
                        f"{name}_median_step_us": _med(row[name]) * 1e6, f"{name}_engine_us": row[f"{name}_eng"] * 1e6})
    out.update({"b_busy_us": row["b_busy"] * 1e6, "t_inproc_x_real_time": row["ti"], "t_zenoh_x_real_time": row["tz"],
                "t_summary": row["ti_summary"], "t_same_result": row["ti_summary"] == row["tz_summary"],
                "c_median_us": _med(row["c"]) * 1e6, "d_median_us": _med(row["d"]) * 1e6})
    out.update({f"t_floor_{k}_us": v * 1e6 for k, v in row["floor"].items()})
    return out


def main() -> None:
    """Run (a)-(d) and (p) interleaved and print the comparison."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--steps", type=int, default=400, help="steps of (a) and pings of (c), (d) per round")
    ap.add_argument("--trial-s", type=float, default=900.0,
                    help="[s] simulated time of the (b) and (p) trial each round (the paper's 900 s limit)")
    ap.add_argument("--world", default="W2")
    ap.add_argument("--far-end", metavar="ENDPOINT", help=argparse.SUPPRESS)
    ap.add_argument("--part", choices=PARTS, help=argparse.SUPPRESS)
    ap.add_argument("--cpu", type=int, help=argparse.SUPPRESS)
    add_options(ap)
    args = apply_quick(ap.parse_args(), rounds=1, steps=50, trial_s=5.0)
    if args.far_end:
        far_end(args.far_end)
        return
    if args.part:
        part_child(args.part, args.world, args.steps, args.cpu, args.trial_s, args.quick)
        return
    rec = Record(__file__, args)
    print(f"lockstep benchmark: one Pioneer (16 sonars, 80x60 camera) in {args.world}; {args.rounds} rounds of"
          f" (a) {args.steps} steps, (b) and (p) a {args.trial_s:g} s trial, (c) and (d) {args.steps} round trips;"
          f" {os.cpu_count()} cpus")
    cpu = max(available_cpus()) if len(available_cpus()) > 1 and not args.quick else None
    eng, raw = (Part(kind, args.world, args.steps, None, args.trial_s, args.quick) for kind in ("engine", "raw"))
    loop = Part("loop", args.world, args.steps, None, args.trial_s, args.quick)
    inproc = Part("inproc", args.world, args.steps, None, args.trial_s, args.quick)
    pinned = Part("pinned", args.world, args.steps, cpu, args.trial_s, args.quick) if cpu is not None else None
    t_in, t_zen = (Part(f"trial-{t}", args.world, args.steps, None, args.trial_s, args.quick)
                   for t in ("inproc", "zenoh"))
    rows: list[dict] = []
    # The parts take turns in this order, one round each (the harness's interleave).
    parts = {"ref": cpu_reference, "engine": eng.run, "loop": loop.run, "raw": raw.run}
    if pinned is not None:
        parts["pinned"] = pinned.run
    parts.update({"inproc": inproc.run, "ti": t_in.run, "tz": t_zen.run})

    def one_round(r: int, got: dict) -> None:
        row = {"ref": got["ref"], **got["engine"]}
        b = got["loop"]
        row.update(b=b["per"], b_wall=b["wall"], b_eng=b["engine"], b_busy=b["busy"], period=b["period"])
        row.update(got["raw"])
        if pinned is not None:
            p = got["pinned"]
            row.update(p=p["per"], p_wall=p["wall"], p_eng=p["engine"])
        i = got["inproc"]
        row.update(i=i["per"], i_wall=i["wall"], i_eng=i["engine"])
        for name in ("ti", "tz"):
            row.update({name: got[name]["sim_s"] / got[name]["wall"], f"{name}_summary": got[name]["summary"]})
        row["floor"] = got["ti"]["floor"]
        rows.append(row)
        rec.rounds.append(_round_record(row))
        line = (f"  round {r + 1}: ref {row['ref'] * 1e3:.2f} ms  a {_med(row['a']) * 1e6:3.0f}"
                f"  b {len(row['b']) * row['period'] / row['b_wall']:4.0f} x (median step {_med(row['b']) * 1e6:3.0f},"
                f" engine {row['b_eng'] * 1e6:3.0f})")
        if pinned is not None:
            line += (f"  p {len(row['p']) * row['period'] / row['p_wall']:4.0f} x (median step"
                     f" {_med(row['p']) * 1e6:3.0f}, engine {row['p_eng'] * 1e6:3.0f})")
        line += f"  i {len(row['i']) * row['period'] / row['i_wall']:4.0f} x"
        line += f"  t {row['ti']:4.0f} x in process, {row['tz']:4.0f} x zenoh"
        line += f"  c {_med(row['c']) * 1e6:3.0f}  d {_med(row['d']) * 1e6:3.0f} us"
        print(line, flush=True)

    try:
        interleave(parts, args.rounds, each=one_round)
    finally:
        rss = loop.close()["rss_kib"]
        inproc.close(), t_in.close(), t_zen.close()
        if pinned is not None:
            pinned.close()
        raw.close()
        eng.close()
    period = rows[0]["period"]
    A = [x for row in rows for x in row["a"]]
    C = [x for row in rows for x in row["c"]]
    a, c = _med(A), _med(C)
    print(f"(a) engine alone:     {a * 1e6:6.0f} us/step median = {period / a:.0f} x real time"
          f" (mean {statistics.fmean(A) * 1e6:.0f} us = {period / statistics.fmean(A):.0f} x, run between the other"
          f" parts); with 0.5 ms idle between steps {_med([x for row in rows for x in row['a_idle']]) * 1e6:.0f} us"
          " (cold caches, as in the loop)")
    for name, label in (("b", "(b) closed loop tcp:"), ("p", f"(p) b with --cpu {cpu}:"), ("i", "(i) b in process:")):
        if name not in rows[0]:
            continue
        xs = [len(row[name]) * period / row[f"{name}_wall"] for row in rows]
        steps = [x for row in rows for x in row[name]]
        eng_s = _med([row[f"{name}_eng"] for row in rows])
        over = [(_med(row[name]) - row[f"{name}_eng"]) / _med(row["c"]) for row in rows]
        rec.ratio(f"{name} lockstep overhead / ping-pong", [_med(row["c"]) for row in rows],
                  [_med(row[name]) - row[f"{name}_eng"] for row in rows])
        rec.results[f"{name}_x_real_time"] = _med(xs)
        rec.results[f"{name}_median_step_us"] = _med(steps) * 1e6
        print(f"{label:22s} a {args.trial_s:g} s trial ({len(rows[0][name])} steps) in {_med([row[f'{name}_wall'] for row in rows]):.2f} s wall ="
              f" {_med(xs):.0f} x real time (median of rounds; rounds {', '.join(f'{x:.0f}' for x in xs)})"
              + ("   [target >= 400x]" if name == "b" else ""))
        print(f"    median step {_med(steps) * 1e6:.0f} us ({period / _med(steps):.0f} x), engine in it {eng_s * 1e6:.0f} us;"
              f" step spread over {len(steps)} steps [us]: {_spread(steps)}")
        wins = sorted(w for row in rows for w in _windows(row[name]))
        if wins:
            print(f"    median step of each {WINDOW}-step stretch [us]: fastest {wins[0] * 1e6:.0f}"
                  f" ({period / wins[0]:.0f} x), median {_med(wins) * 1e6:.0f}, slowest {wins[-1] * 1e6:.0f}"
                  f" ({len(wins)} stretches; they move with the shared host's load)")
        print(f"    lockstep overhead (median step - engine) / ping-pong: {_med(over):.2f} x"
              f" (rounds {', '.join(f'{x:.2f}' for x in over)})" + ("   [target <= 1.5x]" if name == "b" else ""))
    ti, tz = [row["ti"] for row in rows], [row["tz"] for row in rows]
    same = all(row["ti_summary"] == row["tz_summary"] for row in rows)
    rec.ratio("t in process / zenoh", tz, ti)
    rec.results.update({"a_median_us": a * 1e6, "t_inproc_x_real_time": _med(ti), "t_zenoh_x_real_time": _med(tz),
                        "t_same_result": same, "c_median_us": c * 1e6, "server_rss_mib": rss / 1024})
    print(f"(t) the main job's W2 trial: in process {_med(ti):.0f} x real time (rounds {', '.join(f'{x:.0f}' for x in ti)}),"
          f" over zenoh {_med(tz):.0f} x (rounds {', '.join(f'{x:.0f}' for x in tz)}); ratio"
          f" {_med([a / b for a, b in zip(ti, tz)]):.2f} x; same result on both: {same}   [target in process >= 1500x]")
    fl = {k: _med([row["floor"][k] for row in rows]) for k in ("engine", "main", "robot")}
    rec.results.update({f"t_floor_{k}_us": v * 1e6 for k, v in fl.items()})
    own, all_own = fl["engine"] + fl["main"], fl["engine"] + fl["main"] + fl["robot"]
    print(f"    its own work in the in-process trial, per step (medians of the rounds): engine {fl['engine'] * 1e6:.0f} us"
          f" + the AIS's main module {fl['main'] * 1e6:.0f} us = {own * 1e6:.0f} us ({period / own:.0f} x);"
          f" + its robot module {fl['robot'] * 1e6:.0f} us = {all_own * 1e6:.0f} us ({period / all_own:.0f} x);"
          f" 1500x is {period / 1500 * 1e6:.1f} us a step")
    print(f"    in aisd per (b) step (medians of the rounds): engine {_med([row['b_eng'] for row in rows]) * 1e6:.0f} us,"
          f" engine + decode + encode + puts {_med([row['b_busy'] for row in rows]) * 1e6:.0f} us")
    print(f"(c) zenoh ping-pong:  {c * 1e6:6.0f} us median (mean {statistics.fmean(C) * 1e6:.0f},"
          f" p99 {sorted(C)[int(len(C) * 0.99)] * 1e6:.0f}), 64 B, tcp loopback")
    print(f"(d) b's message pattern in plain zenoh (no engine, no codec):"
          f" {_med([x for row in rows for x in row['d']]) * 1e6:.0f} us median")
    print(f"server resident memory (VmRSS): {rss / 1024:.1f} MiB")
    refs = [row["ref"] for row in rows]
    print(f"machine speed (ref, a fixed Python loop, per round): {min(refs) * 1e3:.2f}-{max(refs) * 1e3:.2f} ms")
    rec.finish(args.json)


if __name__ == "__main__":
    main()
