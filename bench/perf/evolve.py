"""Benchmark: the full LTL evolution (5 populations x 10 e-pucks in world E) on this machine.

    python bench/perf/evolve.py [--workers 3] [--seed 1] [--generations 10] [--time-limit 120]
                                [--populations 5] [--size 10] [--out /tmp/bench_genes.txt]
                                [--quick] [--json [FILE]]

Runs ``evolve`` (the same function ``aisc evolve`` calls: every evaluation a lockstep aisd
trial through the middleware) once per ``--workers`` value and prints wall seconds,
evaluations and world steps per second, generations per population and how each converged.
The paper's evolution took about 20 minutes in Webots; the target here is under 180 s.
Several ``--workers`` values (e.g. ``--workers 1 2 3``) are measured side by side, with their
ratio to the first. ``--quick``: one population of 2, one generation of 5 s runs, 1 worker.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from ais.client.ga.evolve import EvolveConfig, canonical_command, evolve
from ais.client.ga.jobs import EvalSettings
from harness import Record, add_options, apply_quick

TARGET_S = 180.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--workers", type=int, nargs="+", default=[(os.cpu_count() or 1) + 1])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--populations", type=int, default=5)
    ap.add_argument("--size", type=int, default=10)
    ap.add_argument("--generations", type=int, default=EvolveConfig.model_fields["generations"].default)
    ap.add_argument("--time-limit", type=float, default=EvalSettings.model_fields["time_limit_s"].default)
    ap.add_argument("--out", type=Path, default=None, help="genes file (default: a temporary one)")
    add_options(ap)
    args = apply_quick(ap.parse_args(), workers=[1], populations=1, size=2, generations=1, time_limit=5.0)
    rec = Record(__file__, args)

    cfg = EvolveConfig(populations=args.populations, size=args.size, generations=args.generations, seed=args.seed,
                       eval=EvalSettings(time_limit_s=args.time_limit))
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}")
    print(f"config: {args.populations} x {args.size}, cap {args.generations} generations, "
          f"time limit {args.time_limit:g} s, seed {args.seed}")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for w in args.workers:
            out = args.out or Path(tmp) / f"genes_w{w}.txt"
            t0 = time.perf_counter()
            s = evolve(cfg, out, workers=w, header=f"Evolved by: {canonical_command(cfg, out.name)}")
            wall = time.perf_counter() - t0
            rows.append((w, wall, s))
            rec.rounds.append({"workers": w, "wall_s": wall, **s.to_json()})
            print(json.dumps({"workers": w, **s.to_json()}))
            sim_s = s.run_steps * 0.1  # world E's control period
            print(
                f"workers {w}: {wall:7.1f} s wall, {s.run_evaluations} evaluations ({s.run_evaluations / wall:.2f}/s),"
                f" {s.run_steps} steps ({s.run_steps / wall:,.0f} steps/s = {sim_s / wall:,.0f} x real time),"
                f" {s.eval_seconds / max(s.run_evaluations, 1):.2f} s per evaluation in a worker;"
                f" generations {s.generations}, converged by {s.converged_by};"
                f" target {TARGET_S:.0f} s: {'met' if wall < TARGET_S else 'NOT met'}"
            )
    if len(rows) > 1:
        base = rows[0][1]
        for w, wall, _ in rows:
            print(f"workers {w}: wall {wall:.1f} s, ratio to workers {rows[0][0]}: {wall / base:.2f}")
        for w, wall, _ in rows[1:]:
            rec.ratio(f"wall workers {w} / workers {rows[0][0]}", [base], [wall])
    rec.results = {"wall_s": {str(w): wall for w, wall, _ in rows}, "target_s": TARGET_S}
    rec.finish(args.json)


if __name__ == "__main__":
    main()
