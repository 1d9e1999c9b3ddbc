"""Replay the immune network alone (no world): how e responds to b, k1, k2, phi and RL noise.

    python bench/analysis/replay_network.py [--genes FILE] [--selections 600] [--noise 0 0.02] [--seeds 5]
        [--spread] [--write FILE] [--quick]

Each replay presents ``--selections`` antigens drawn uniformly from 1-8 to an ImmuneNetwork
built from the genes and, after each selection, adds a normal draw of sd ``noise`` to the
chosen antibody's P (a stand-in for the reward, with no bias). It prints mean e over
``--seeds`` replays for each parameter value, one at a time around the paper's. ``--spread``
first replaces the scores so that every set holds the idiotope (the column minimum) in some
column: what an LTL phase with "strengths and weaknesses" in every set would give. ``--write``
writes those genes to a file instead (to run them in the worlds). ``--quick``: one replay of 50
selections per value, without noise.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

from ais.client.controller.genes import GeneticSequence, read_genes, default_genes_path
from ais.client.controller.network import ImmuneNetwork
from ais.client.controller.params import NetworkParams, parse_override
from common import add_quick, apply_quick

GRID = {
    "b": [50.0, 100.0, 200.0, 500.0, 1000.0],
    "k1": [0.3, 1.0, 3.0, 10.0, 30.0],
    "k2": [1.85, 5.0, 18.5, 50.0, 185.0],
    "phi": [25.0, 50.0, 100.0],
    "p_scale": [0.5, 2.0, 5.0],
    "select_after_update": [False],
    "clip_p": [False],
}


def spread_scores(seq: GeneticSequence, seed: int = 0) -> GeneticSequence:
    """The same behaviours with scores drawn so that column j's minimum is in set j mod n."""
    rng = np.random.default_rng(seed)
    sets = []
    for i, s in enumerate(seq.sets):
        row = []
        for j, g in enumerate(s):
            score = int(rng.integers(20, 35)) if j % seq.n == i else int(rng.integers(55, 100))
            row.append(dataclasses.replace(g, score=score))
        sets.append(tuple(row))
    return GeneticSequence(sets=tuple(sets), results=None)


def replay(seq: GeneticSequence, params: NetworkParams, *, selections: int, noise: float, seed: int) -> float:
    """e of one replay."""
    rng = np.random.default_rng(seed)
    net = ImmuneNetwork(seq, params, idiotypic=True, rng=np.random.default_rng(seed + 1000))
    for _ in range(selections):
        m = int(rng.integers(0, 8))
        sel = net.select(m)
        if noise > 0:
            net.reinforce(sel.chosen, m, float(rng.normal(0.0, noise)))
    return net.difference_rate


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--genes", type=Path, default=None)
    ap.add_argument("--selections", type=int, default=600)
    ap.add_argument("--noise", type=float, nargs="+", default=[0.0, 0.02])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--spread", action="store_true")
    ap.add_argument("--write", type=Path, default=None, help="write the (spread) genes to this file and stop")
    ap.add_argument("--set", nargs="*", default=[], help="network overrides key=value (e.g. clip_p=false)")
    add_quick(ap, "one replay of 50 selections per value, noise 0")
    a = apply_quick(ap.parse_args(argv), selections=50, seeds=1, noise=[0.0])
    seq = read_genes(a.genes or default_genes_path())
    if a.spread:
        seq = spread_scores(seq)
    if a.write is not None:  # e.g. to calibrate on them: aisc calibrate --genes FILE
        from ais.client.controller.genes import write_genes

        write_genes(a.write, seq.sets, seq.results)
        print(f"wrote {a.write}")
        return 0
    base = dict(parse_override(kv) for kv in a.set)
    base_p = NetworkParams(**base)
    net = ImmuneNetwork(seq, base_p, rng=np.random.default_rng(0))
    holders = sorted(set(np.argmax(net.I, axis=0).tolist()))
    best = sorted(set(np.argmax(net.P, axis=0).tolist()))
    print(f"genes: {'spread scores of ' if a.spread else ''}{a.genes or 'shipped'}; idiotope held by sets {holders};"
          f" column maxima (antigenic at the start) in sets {best}; overrides {base or 'none'}")
    for noise in a.noise:
        e0 = np.mean([replay(seq, base_p, selections=a.selections, noise=noise, seed=s) for s in range(a.seeds)])
        print(f"noise sd {noise}: paper's values e = {e0:.3f}")
        for name, values in GRID.items():
            es = []
            for v in values:
                p = base_p.model_copy(update={name: v})
                es.append(np.mean([replay(seq, p, selections=a.selections, noise=noise, seed=s)
                                   for s in range(a.seeds)]))
            print(f"  {name}: " + "  ".join(f"{v:g} -> {e:.3f}" for v, e in zip(values, es)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
