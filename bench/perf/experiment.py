"""Benchmark: the paper's full reproduction on this machine, and the experiment's worker speed-up.

    python bench/perf/experiment.py [--workers 1 2] [--rounds 1] [--runs 30] [--worlds W1 W2 W3 W4]
                                    [--seed 1] [--genes FILE] [--out DIR] [--keep] [--quick] [--json [FILE]]

Runs what a user runs, as separate ``aisc`` commands:
1. ``aisc evolve --seed SEED --out DIR/genes.txt --json`` (skipped with ``--genes``),
2. ``aisc experiment --world W1 ... --runs 30 --genes DIR/genes.txt --db DIR/results_wN.sqlite
   --workers N --json`` once per ``--workers`` value, one after the other (side by side in one
   benchmark run, each into its own database, so each runs every trial); ``--rounds R`` repeats
   that sequence R times, so a change in the shared machine's load shows as a spread,
3. ``aisc report --db DIR/results_wN.sqlite --out DIR/report_wN`` for the last one.

Prints the wall time of each step, the speed-up of every workers value over the first, whether
every run stored the same results (it must: a trial depends only on its seeds), the full
reproduction's wall time (evolve + the experiment with the last workers value + report) against
the issue's 5-minute target, and the machine's load before and after with a machine-speed
reference (a fixed pure-Python loop, 0.75-0.80 ms on this machine when it is quiet).
``--quick``: the shipped genes (no evolution; bench/perf/evolve.py times that), one pair of
10 s trials in W1 on one worker, and the report.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from harness import Record, add_options, apply_quick, machine_line, pair_scaling
from harness import machine as machine_now

TARGET_S = 300.0
SPEEDUP_TARGET = 1.8
_RESULT_COLUMNS = ("world", "controller", "pair", "world_seed", "controller_seed", "completed", "time_s",
                   "collisions", "contacts", "idiotypic_difference_rate", "selections", "antigen_periods", "trajectory")


def machine() -> str:
    """Load average and the reference loop, for the record."""
    return machine_line(machine_now())


def aisc(*args: str) -> tuple[float, dict]:
    """Run one aisc command; (wall seconds, its --json object)."""
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "ais.client.cli", *args], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise SystemExit(f"aisc {' '.join(args)} failed ({p.returncode}): {p.stderr.strip()[-2000:]}")
    return wall, json.loads(p.stdout.strip().splitlines()[-1])


def results(db: Path) -> list[tuple]:
    """Every trial's results (no timings), sorted, to compare runs."""
    with sqlite3.connect(db) as c:
        return sorted(c.execute(f"SELECT {', '.join(_RESULT_COLUMNS)} FROM trials WHERE status = 'ok'").fetchall())


def trial_walls(db: Path) -> dict[str, float]:
    """Sum of the trials' own wall seconds per world (where the workers' time went)."""
    with sqlite3.connect(db) as c:
        return dict(c.execute("SELECT world, SUM(wall_s) FROM trials GROUP BY world ORDER BY world").fetchall())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--rounds", type=int, default=1, help="repeat the workers sequence this many times")
    ap.add_argument("--runs", type=int, default=30)
    ap.add_argument("--worlds", nargs="+", default=["W1", "W2", "W3", "W4"])
    ap.add_argument("--seed", type=int, default=1, help="seed of the evolution and of the experiment")
    ap.add_argument("--genes", type=Path, default=None, help="use this genes file instead of evolving one")
    ap.add_argument("--out", type=Path, default=None, help="folder for genes, databases, report (default: temp)")
    ap.add_argument("--keep", action="store_true", help="keep the temporary folder")
    add_options(ap)
    args = apply_quick(ap.parse_args(), workers=[1], rounds=1, runs=1, worlds=["W1"])
    rec = Record(__file__, args)
    trial_sizes = ["--max-time", "10"] if args.quick else []  # --quick: the same commands at tiny sizes
    if args.quick and args.genes is None:
        from ais.client.controller.genes import default_genes_path

        args.genes = default_genes_path()

    out = args.out or Path(tempfile.mkdtemp(prefix="bench_experiment_"))
    out.mkdir(parents=True, exist_ok=True)
    print(f"machine: {os.cpu_count()} CPUs; before: {machine()}", flush=True)
    print(f"folder: {out}", flush=True)
    evolve_s = 0.0
    genes = args.genes
    if genes is None:
        genes = out / "genes.txt"
        evolve_s, ev = aisc("evolve", "--seed", str(args.seed), "--out", str(genes), "--json")
        print(f"1. aisc evolve --seed {args.seed}: {evolve_s:.1f} s wall, {ev.get('evaluations')} evaluations,"
              f" generations {ev.get('generations')}", flush=True)
    else:
        print(f"1. genes from {genes} (no evolution)", flush=True)
    worlds = [a for w in args.worlds for a in ("--world", w)]
    runs = []
    for r in range(args.rounds):
        for w in args.workers:
            db = out / f"results_w{w}_r{r + 1}.sqlite"
            for f in out.glob(f"{db.name}*"):
                f.unlink()
            wall, s = aisc("experiment", *worlds, "--runs", str(args.runs), "--genes", str(genes), "--seed",
                           str(args.seed), "--db", str(db), "--workers", str(w), "--json", *trial_sizes)
            runs.append((w, wall, s, db))
            rec.rounds.append({"round": r + 1, "workers": w, "wall_s": wall, "summary": s,
                               "trial_wall_s_per_world": trial_walls(db)})
            per_world = ", ".join(f"{k} {v:.0f} s" for k, v in trial_walls(db).items())
            print(f"2. round {r + 1}: aisc experiment --workers {w}: {wall:.1f} s wall, {s['ok']} trials ok,"
                  f" {s['errors']} errors; trial wall time per world (summed over workers): {per_world};"
                  f" {machine()}", flush=True)
    report_dir = out / f"report_w{runs[-1][0]}"
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "ais.client.cli", "report", "--db", str(runs[-1][3]), "--out",
                        str(report_dir), "--json"], capture_output=True, text=True)
    report_s = time.perf_counter() - t0
    if p.returncode != 0:
        raise SystemExit(f"aisc report failed: {p.stderr.strip()}")
    print(f"3. aisc report: {report_s:.1f} s wall, {len(json.loads(p.stdout)['files'])} files in {report_dir}")

    first = args.workers[0]
    for w in args.workers[1:]:
        name = f"speed-up workers {first} -> {w}"  # first's wall over w's, per round
        sp = rec.ratio(name, [x[1] for x in runs if x[0] == w], [x[1] for x in runs if x[0] == first])
        ratios = rec.ratios[name]["per_round"]
        spread = f" (rounds {', '.join(f'{x:.2f}' for x in ratios)})" if len(ratios) > 1 else ""
        print(f"speed-up workers {first} -> {w}: {sp:.2f} x{spread}"
              + (f"; target >= {SPEEDUP_TARGET} x: {'met' if sp >= SPEEDUP_TARGET else 'NOT met'}"
                 if (first, w) == (1, 2) else ""))
    extra: dict[str, float] = {}
    if 2 in args.workers:
        # The ceiling the machine itself sets: two CPU-bound processes at once against one.
        pair = pair_scaling(1.0 if args.quick else 3.0)
        extra["machine_pair_scaling"] = pair
        print(f"machine: two reference loops at once do {pair:.2f} x what one does alone (the ceiling"
              " of a 1 -> 2 worker speed-up here, now)")
    ref = results(runs[0][3])
    same = all(results(db) == ref for *_, db in runs[1:])
    print(f"same results in every run: {'yes' if same else 'NO'} ({len(ref)} trials)")
    full = evolve_s + runs[-1][1] + report_s
    what = "evolve + " if args.genes is None else "no evolve (--genes) + "
    print(f"full reproduction ({what}experiment --workers {runs[-1][0]} + report): {full:.1f} s"
          f" (target {TARGET_S:.0f} s: {'met' if full < TARGET_S else 'NOT met'})")
    print(f"after: {machine()}")
    rec.results = {"evolve_s": evolve_s, "report_s": report_s, "full_reproduction_s": full, "target_s": TARGET_S,
                   "same_results": same, "trials": len(ref), **extra}
    print((report_dir / "table3.md").read_text())
    print((report_dir / "table4.md").read_text())
    print((report_dir / "difference_rate.md").read_text())
    if args.out is None and not args.keep:
        shutil.rmtree(out)
    rec.finish(args.json)


if __name__ == "__main__":
    main()
