"""Trace the immune network through one trial: every selection's antigen, antigenic and chosen
set, P, P2, N and c of the presented column (docs/fidelity.md uses it).

    python bench/analysis/trace_network.py --world W3 --seed 5 [--controller idiotypic] [--params FILE]
        [--set network.clip_p=true ...] [--every 60] [--csv trace.csv] [--quick]

Prints, every ``--every`` simulated seconds, the network's state for antigen column 0 (target
unseen) and the running counts; ``--csv`` writes one row per selection. ``--quick``: the
first 10 s.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

from ais.client.controller.main import MainModule
from ais.client.controller.params import parse_override, resolve_params
from ais.client.embedded import open_embedded
from ais.client.trial import TrialSpec, run_trial
from common import add_quick, apply_quick


class TracingMain(MainModule):
    """The main module, recording every selection it makes (public attributes only)."""

    rows: list[dict]

    def __init__(self, *a, **kw) -> None:
        super().__init__(*a, **kw)
        self.rows = []

    def step(self, perc):
        before = self.selections
        out = super().step(perc)
        if self.selections > before:  # this period selected a behaviour: record the network then
            # P, N and c as the selection left them: in a step P changes only before it (the ended
            # behaviour's reward), N and c only in it, so these are the values it used and made.
            sel = self.running
            m, net = sel.m, self.network
            self.rows.append({
                "t": round(perc.time_s, 2), "m": m, "antigenic": sel.antigenic, "chosen": sel.chosen,
                "P": net.P[:, m].round(4).tolist(),
                "P2": None if sel.p2 is None else np.round(sel.p2, 4).tolist(),
                "N": net.N[:, m].round(1).tolist(), "c": net.c[:, m].round(3).tolist(),
                "type": self.genes.sets[sel.chosen][m].T,
            })
        return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--world", default="W3")
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--controller", default="idiotypic", choices=["idiotypic", "rl"])
    ap.add_argument("--params", type=Path)
    ap.add_argument("--genes", type=Path)
    ap.add_argument("--robot", default="pioneer")
    ap.add_argument("--every", type=float, default=60.0)
    ap.add_argument("--max-time", type=float)
    ap.add_argument("--csv", type=Path)
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="params overrides, e.g. network.clip_p=true")
    add_quick(ap, "the first 10 s, printed every 5 s")
    a = apply_quick(ap.parse_args(argv), max_time=10.0, every=5.0)
    made: list[TracingMain] = []

    def factory(*args, **kw):
        made.append(TracingMain(*args, **kw))
        return made[-1]

    params = resolve_params(a.params)
    if a.set:
        params = params.with_values(dict(parse_override(x) for x in a.set))
    spec = TrialSpec(robot=a.robot, controller=a.controller, genes=a.genes, params=params,
                     seed=a.seed, max_time_s=a.max_time)
    with open_embedded(a.world, [a.robot], seed=a.seed) as emb:  # in process: the same trial as over Zenoh
        res = run_trial(emb.client, spec, main_factory=factory)
    main_ = made[0]
    rows = main_.rows
    print(f"{a.controller} {a.world} seed {a.seed}: completed={res.completed} t={res.time_s:.1f} s"
          f" e={res.idiotypic_difference_rate:.3f} selections={res.selections} collisions={res.collisions}"
          f" contacts={res.contacts}")
    print("I (rows = sets, columns = antigens 1-8):")
    for i, row in enumerate(main_.network.I.astype(int)):
        print(f"  set {i}: {row.tolist()}")
    next_t = a.every
    for r in rows:
        if r["t"] + 1e-9 >= next_t:
            done = [x for x in rows if x["t"] <= r["t"]]
            diff = sum(x["chosen"] != x["antigenic"] for x in done)
            print(f"t={r['t']:7.1f} m={r['m']} l={r['antigenic']} chosen={r['chosen']} (type {r['type']})"
                  f" P={r['P']} P2={r['P2']} N={r['N']} | e so far {diff}/{len(done)}")
            next_t += a.every
    if a.csv:
        with a.csv.open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
