"""Tables 3 and 4 of several protocol runs side by side, one row per world and run.

    python bench/analysis/protocol_summary.py DB [DB ...] [--compact [--contacts]]

Each DB is an ``aisc experiment`` database (one experiment each). Per world and run it prints
the idiotypic and RL-only median collision presentations and physical contacts, the fail
rates, and Table 4's p and A for time and for collisions (A > 0.5: the idiotypic robots did
better), with the paper's values in the last rows. ``--contacts`` (with ``--compact``) gives
physical contacts in place of the collision presentations: the paper's measure in its real
world, W4 (its p and A are then for contacts, against the paper's for its real collisions). Figures come from ais.client.experiment.tables,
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


def _n(v) -> str:
    """A median of counts: whole numbers without decimals, halves with one."""
    return "-" if v is None else f"{v:g}"


def _p(v) -> str:
    return "-" if v is None else "<.001" if v < 0.001 else f"{v:.3f}"


def _figures(db: Path) -> dict[str, dict]:
    with Store(db, create=False) as store:
        trials = store.trials(store.resolve(None))
    t3 = {(r["world"], r["controller"]): r for r in table3(trials)}
    out = {}
    for r in table4(trials):
        w = r["world"]
        i, rl = t3[(w, "idiotypic")], t3[(w, "rl")]
        out[w] = {"ci": _n(i["collisions_median"]), "cr": _n(rl["collisions_median"]),
                  "fi": _f(i["fail_percent"], 0), "fr": _f(rl["fail_percent"], 0),
                  "pt": _p(r["p_time"]), "at": _f(r["a_time"], 2), "ac": _f(r["a_collisions"], 2),
                  "ki": _n(i["contacts_median"]), "kr": _n(rl["contacts_median"]), "ak": _f(r["a_contacts"], 2)}
    return out


def compact(dbs: list[Path], *, contacts: bool = False) -> None:
    """Runs grouped by name without the seed; each cell lists the seeds' values."""
    groups: dict[str, list[Path]] = {}
    for db in dbs:
        groups.setdefault(db.stem.rsplit("_", 1)[0], []).append(db)
    figs = {g: [_figures(db) for db in v] for g, v in groups.items()}
    what = "contacts" if contacts else "coll."
    print(f"| World | runs | {what} med idio | {what} med RL | F % idio | F % RL | p time | A time | A {what} |")
    print("|---|---|---|---|---|---|---|---|---|")
    keys = ("ki", "kr", "fi", "fr", "pt", "at", "ak") if contacts else ("ci", "cr", "fi", "fr", "pt", "at", "ac")
    worlds = sorted({w for fs in figs.values() for f in fs for w in f})
    for w in worlds:
        for g, fs in figs.items():
            cells = [" / ".join(f[w][k] for f in fs) for k in keys]
            print(f"| {w} | {g} | " + " | ".join(cells) + " |")
        pi, pr, p4 = paper.TABLE3.get((w, "idiotypic")), paper.TABLE3.get((w, "rl")), paper.TABLE4.get(w)
        if pi and pr and p4:
            print(f"| {w} | paper | {_f(pi.collisions_median)} | {_f(pr.collisions_median)} | {_f(pi.fail_percent, 0)}"
                  f" | {_f(pr.fail_percent, 0)} | {_p(p4.p_time)} | {_f(p4.a_time, 2)} | {_f(p4.a_collisions, 2)} |")


def main() -> None:
    """Print the side-by-side table in Markdown."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dbs", nargs="+", type=Path)
    ap.add_argument("--compact", action="store_true",
                    help="one row per world and group of runs (DB names without their last '_<seed>'), seeds joined by '/'")
    ap.add_argument("--contacts", action="store_true",
                    help="with --compact: physical contacts in place of collision presentations")
    a = ap.parse_args()
    if a.contacts and not a.compact:
        ap.error("--contacts needs --compact")
    if a.compact:
        compact(a.dbs, contacts=a.contacts)
        return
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
