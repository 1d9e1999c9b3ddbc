"""Tables 3 and 4 of several protocol runs side by side, one row per world and run.

    python bench/protocol_summary.py DB [DB ...] [--label-from-name]

Each DB is an ``aisc experiment`` database (one experiment each). Per world and run it prints
the idiotypic and RL-only median collision presentations and physical contacts, the fail
rates, and Table 4's p and A for time and for collisions (A > 0.5: the idiotypic robots did
better), with the paper's values in the last rows. Figures come from ais.client.experiment.tables,
the same functions ``aisc report`` uses.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ais.client.experiment import paper
from ais.client.experiment.store import Store
from ais.client.experiment.tables import table3, table4


def _f(v, d: int = 1) -> str:
    return "-" if v is None else f"{v:.{d}f}"


def _p(v) -> str:
    return "-" if v is None else "<.001" if v < 0.001 else f"{v:.3f}"


def main() -> None:
    """Print the side-by-side table in Markdown."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dbs", nargs="+", type=Path)
    a = ap.parse_args()
    print("| World | run | coll. med idio / RL | contacts med idio / RL | F % idio / RL | p time | A time"
          " | p coll. | A coll. | mean e |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    rows = []
    for db in a.dbs:
        with Store(db, create=False) as store:
            name = store.resolve(None)
            trials = store.trials(name)
        t3 = {(r["world"], r["controller"]): r for r in table3(trials)}
        t4 = {r["world"]: r for r in table4(trials)}
        for world in dict.fromkeys(w for w, _ in t3):
            i, r, s = t3.get((world, "idiotypic")), t3.get((world, "rl")), t4.get(world)
            es = [t.idiotypic_difference_rate for t in trials
                  if t.world == world and t.controller == "idiotypic" and t.status == "ok"]
            rows.append((world, db.stem, i, r, s, sum(es) / len(es) if es else None))
    for world, run, i, r, s, e in sorted(rows, key=lambda x: (x[0], x[1])):
        print(f"| {world} | {run} | {_f(i['collisions_median'])} / {_f(r['collisions_median'])}"
              f" | {_f(i['contacts_median'])} / {_f(r['contacts_median'])}"
              f" | {_f(i['fail_percent'], 0)} / {_f(r['fail_percent'], 0)}"
              f" | {_p(s['p_time'])} | {_f(s['a_time'], 2)} | {_p(s['p_collisions'])} | {_f(s['a_collisions'], 2)}"
              f" | {_f(100 * e if e is not None else None)} |")
    for world in sorted({x[0] for x in rows}):
        pi, pr, p4 = paper.TABLE3.get((world, "idiotypic")), paper.TABLE3.get((world, "rl")), paper.TABLE4.get(world)
        if pi and pr and p4:
            print(f"| {world} | paper | {_f(pi.collisions_median)} / {_f(pr.collisions_median)} | - |"
                  f" {_f(pi.fail_percent, 0)} / {_f(pr.fail_percent, 0)} | {_p(p4.p_time)} | {_f(p4.a_time, 2)}"
                  f" | {_p(p4.p_collisions)} | {_f(p4.a_collisions, 2)} | - |")


if __name__ == "__main__":
    main()
