"""Benchmark: completion rate and median time of the controller over seeds, per world.

    python bench/perf/trials.py [--worlds W1 W2 E] [--controllers idiotypic rl] [--seeds 10]
                                [--first-seed 1] [--workers 2] [--max-time 900] [--genes FILE]
                                [--params FILE] [--set network.k1=0.6 ...] [--per-trial]
                                [--quick] [--json [FILE]]

Every trial is what ``aisc run CONTROLLER --world W --robot R --seed S`` runs (default genes,
an embedded lockstep aisd, the world's time limit), the robot being the platform the world
file is scaled for (``robot =``: pioneer, or epuck for E). Seeds first-seed .. first-seed +
seeds - 1 give the controller's random choices and the world's layout. Trials run in
``--workers`` spawned processes (each also starts its own aisd).

Per world and controller it prints: completed k/n, the median time of the completed trials,
the median time over all trials with a failure counted at the limit, and the medians of
collisions (onsets of antigens 6-8), physical contacts and the idiotypic difference rate e.
``--json``: the summaries and every trial's figures in the run's record. ``--quick``: one 5 s
idiotypic trial in W1 on one worker.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import statistics
import time
from dataclasses import dataclass
from pathlib import Path

from harness import Record, add_options, apply_quick


@dataclass(frozen=True)
class Job:
    """One trial to run."""

    world: str
    robot: str
    controller: str
    seed: int
    max_time_s: float | None
    genes: str | None
    params: object = None  # ControllerParams or None (the defaults)


def run_job(job: Job) -> dict:
    """Run one embedded lockstep trial; its summary plus the final position, or an error record."""
    from ais.client.trial import TrialSpec, run_embedded_trial

    t0 = time.perf_counter()
    try:
        for attempt in range(3):
            try:
                spec = TrialSpec(robot=job.robot, controller=job.controller, seed=job.seed,  # type: ignore[arg-type]
                                 max_time_s=job.max_time_s, genes=job.genes, params=job.params)
                r = run_embedded_trial(job.world, job.robot, spec)
                break
            except RuntimeError as exc:  # an aisd that did not start (a busy machine): the trial never ran
                if "did not start" not in str(exc) or attempt == 2:
                    raise
                print(f"  {job.world} {job.controller} seed {job.seed}: {exc}; retrying", flush=True)
    except Exception as exc:  # noqa: BLE001 - reported per trial; an exception may not unpickle in the pool
        return {"error": f"{type(exc).__name__}: {exc}", "world": job.world, "controller": job.controller,
                "seed": job.seed}
    d = r.summary()
    d["final_xy"] = list(r.trajectory[-1][1:]) if r.trajectory else None
    d["wall_s"] = time.perf_counter() - t0
    return d


def _median(xs: list[float]) -> float | None:
    return statistics.median(xs) if xs else None


def summarise(rows: list[dict]) -> dict:
    """Completion rate and medians over the trials of one world and controller."""
    done = [r for r in rows if r["completed"]]
    return {
        "world": rows[0]["world"],
        "controller": rows[0]["controller"],
        "robot": rows[0]["platform"],
        "trials": len(rows),
        "completed": len(done),
        "completion_rate": len(done) / len(rows),
        "median_time_completed_s": _median([r["time_s"] for r in done]),
        "median_time_all_s": _median([r["time_s"] if r["completed"] else r["time_limit_s"] for r in rows]),
        "median_collisions": _median([r["collisions"] for r in rows]),
        "median_contacts": _median([r["contacts"] for r in rows]),
        "median_idiotypic_difference_rate": _median([r["idiotypic_difference_rate"] for r in rows]),
        "seeds_failed": sorted(r["seed"] for r in rows if not r["completed"]),
    }


def _fmt(v: float | None, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--worlds", nargs="+", default=["W1", "W2", "E"])
    ap.add_argument("--controllers", nargs="+", default=["idiotypic", "rl"], choices=["idiotypic", "rl"])
    ap.add_argument("--seeds", type=int, default=10, help="number of seeds per world and controller")
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--max-time", type=float, default=None, help="(s) trial limit (default: the world's)")
    ap.add_argument("--genes", type=Path, default=None, help="genetic sequence file (default: shipped)")
    ap.add_argument("--params", type=Path, default=None, help="controller params file (default: paper.toml's values)")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                    help="override params values, e.g. network.clip_p=false reward.eta=0.1")
    ap.add_argument("--per-trial", action="store_true", help="print one line per trial as it ends")
    add_options(ap)
    args = apply_quick(ap.parse_args(), worlds=["W1"], controllers=["idiotypic"], seeds=1, workers=1, max_time=5.0)
    rec = Record(__file__, args)

    from ais.drivers.sim.world_schema import load_world

    robots = {w: load_world(w).robot for w in args.worlds}
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    genes = str(args.genes) if args.genes else None
    from ais.client.controller.params import parse_override, resolve_params

    params = resolve_params(args.params)
    if args.set:
        params = params.with_values(dict(parse_override(x) for x in args.set))
    jobs = [Job(w, robots[w], c, s, args.max_time, genes, params)
            for w in args.worlds for c in args.controllers for s in seeds]
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}; {len(jobs)} trials, "
          f"{args.workers} workers, seeds {seeds.start}..{seeds.stop - 1}", flush=True)
    t0 = time.perf_counter()
    rows: list[dict] = []
    errors: list[dict] = []
    with mp.get_context("spawn").Pool(args.workers) as pool:
        for d in pool.imap_unordered(run_job, jobs):
            if "error" in d:
                errors.append(d)
                print(f"  {d['world']} {d['controller']} seed {d['seed']}: ERROR {d['error']}", flush=True)
                continue
            rows.append(d)
            if args.per_trial:
                xy = d["final_xy"]
                print(f"  {d['world']:3s} {d['controller']:9s} seed {d['seed']:3d}: "
                      f"{'done' if d['completed'] else 'FAIL'} {d['time_s']:6.1f} s, collisions {d['collisions']:3d}, "
                      f"contacts {d['contacts']:3d}, e {d['idiotypic_difference_rate']:.2f}, "
                      f"end ({xy[0]:.2f}, {xy[1]:.2f}), {d['wall_s']:.0f} s wall", flush=True)
    wall = time.perf_counter() - t0
    print(f"{'world':5s} {'controller':10s} {'robot':8s} {'done':>7s} {'med t done':>10s} {'med t all':>10s} "
          f"{'med coll':>8s} {'med cont':>8s} {'med e':>6s}  failed seeds")
    for w in args.worlds:
        for c in args.controllers:
            group = [r for r in rows if r["world"] == load_world(w).name and r["controller"] == c]
            if not group:
                print(f"{w:5s} {c:10s} no trial ran")
                continue
            s = summarise(group)
            rec.results.setdefault("summaries", []).append(s)
            print(f"{s['world']:5s} {c:10s} {s['robot']:8s} {s['completed']:3d}/{s['trials']:<3d} "
                  f"{_fmt(s['median_time_completed_s'], '10.1f')} {_fmt(s['median_time_all_s'], '10.1f')} "
                  f"{_fmt(s['median_collisions'], '8.1f')} {_fmt(s['median_contacts'], '8.1f')} "
                  f"{_fmt(s['median_idiotypic_difference_rate'], '6.2f')}  {s['seeds_failed']}")
    print(f"{len(jobs)} trials in {wall:.0f} s wall" + (f", {len(errors)} did not run (errors above)" if errors else ""))
    rec.rounds = rows
    rec.results.update({"wall_s": wall, "errors": errors})
    rec.finish(args.json)


if __name__ == "__main__":
    main()
