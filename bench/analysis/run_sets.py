"""Each solution set of a genetic sequence alone (RL-only, one set), as the GA evaluates it.

    python bench/analysis/run_sets.py [--genes FILE] [--world E] [--robot epuck] [--seeds 1 2 3]
        [--max-time 120] [--quick]

Per set and seed: completed, time, the periods spent per antigen 1-8, selections and
collisions; at the end the share of periods per antigen over all runs (how often the
evolution world presents each antigen, hence how much each score can learn). ``--quick``: seed
1, 5 s runs.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ais.client.controller.genes import GeneticSequence, default_genes_path, read_genes
from ais.client.trial import TrialSpec, run_embedded_trial
from common import add_quick, apply_quick


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--genes", type=Path)
    ap.add_argument("--world", default="E")
    ap.add_argument("--robot", default="epuck")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--max-time", type=float, default=120.0)
    add_quick(ap, "seed 1, 5 s runs")
    a = apply_quick(ap.parse_args(argv), seeds=[1], max_time=5.0)
    seq = read_genes(a.genes or default_genes_path())
    total = np.zeros(8)
    done = 0
    for i, s in enumerate(seq.sets):
        one = GeneticSequence(sets=(s,))
        for seed in a.seeds:
            spec = TrialSpec(robot=a.robot, controller="rl", genes=one, seed=seed, max_time_s=a.max_time)
            r = run_embedded_trial(a.world, a.robot, spec)
            total += r.antigen_periods
            done += r.completed
            print(f"set {i + 1} seed {seed}: {'done' if r.completed else 'FAIL'} {r.time_s:6.1f} s,"
                  f" periods per antigen {r.antigen_periods}, {r.selections} selections, {r.collisions} collisions",
                  flush=True)
    print(f"{done} of {seq.n * len(a.seeds)} runs completed; share of periods per antigen 1-8:"
          f" {np.round(total / total.sum(), 3).tolist()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
