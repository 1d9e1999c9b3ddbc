"""How collisions are counted, and why there are so many: per trial, the collision antigens'
onsets, their presentations (selections made for antigens 6-8), the periods they lasted and
the physical contacts, and for every contact what the sonar showed just before it.

    python bench/analysis/collisions.py [--worlds W1 W2 W3 W4] [--seeds 1 2 3] [--controllers idiotypic rl]
        [--params FILE] [--workers 2] [--quick]

A contact onset is "unseen" when no obstacle or collision antigen (3-8) was presented in the
1 s before it (the sonar cones missed what the body hit), "seen late" when one was but the
robot still hit, and "escaping" when the antigen was already a collision when it began.
``--quick``: one 10 s idiotypic trial in W1.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import statistics
import sys
from pathlib import Path

from common import add_quick, apply_quick


def run_one(job: tuple[str, str, int, object, float | None]) -> dict:
    """One trial with a per-step record of antigens and contacts."""
    from ais.client.controller.main import MainModule
    from ais.client.embedded import open_embedded
    from ais.client.trial import TrialSpec, run_trial

    world, controller, seed, params, max_time_s = job
    steps: list[tuple[float, int, int, float]] = []  # (t, antigen 1-8, contacts so far, v)
    last_v = [0.0]

    class Recording(MainModule):
        def step(self, perc):
            v, w = super().step(perc)
            last_v[0] = v
            return v, w

    def on_step(t, perc, main, ts) -> None:
        steps.append((t, int(main.antigen), int(ts.contacts) if ts is not None else -1, last_v[0]))

    spec = TrialSpec(robot="pioneer", controller=controller, seed=seed, params=params,  # type: ignore[arg-type]
                     max_time_s=max_time_s)
    with open_embedded(world, ["pioneer"], seed=seed) as emb:  # in process: the same trial as over Zenoh
        r = run_trial(emb.client, spec, main_factory=Recording, on_step=on_step)
    unseen = late = escaping = 0
    speeds = []
    for k in range(1, len(steps)):
        if steps[k][2] > steps[k - 1][2]:  # a contact began in this period
            window = [a for t, a, _, _ in steps[max(0, k - 10):k]]
            if steps[k - 1][1] >= 6:
                escaping += 1
            elif any(a >= 3 for a in window):
                late += 1
            else:
                unseen += 1
            speeds.append(steps[k - 1][3])
    return {"world": world, "controller": controller, "seed": seed, "completed": r.completed, "time_s": r.time_s,
            "onsets": r.collision_onsets, "presentations": r.collisions,
            "periods": sum(r.antigen_periods[5:8]), "contacts": r.contacts, "unseen": unseen, "late": late,
            "escaping": escaping, "v_at_contact": statistics.median(speeds) if speeds else None,
            "obstacle_periods": sum(r.antigen_periods[2:5])}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--worlds", nargs="+", default=["W1", "W2", "W3", "W4"])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--controllers", nargs="+", default=["idiotypic", "rl"])
    ap.add_argument("--params", type=Path)
    ap.add_argument("--workers", type=int, default=2)
    add_quick(ap, "one 10 s idiotypic trial in W1, seed 1")
    a = apply_quick(ap.parse_args(argv), worlds=["W1"], seeds=[1], controllers=["idiotypic"], workers=1)
    max_time_s = 10.0 if a.quick else None
    from ais.client.controller.params import resolve_params

    params = resolve_params(a.params)
    jobs = [(w, c, s, params, max_time_s) for w in a.worlds for c in a.controllers for s in a.seeds]
    with mp.get_context("spawn").Pool(a.workers) as pool:
        rows = pool.map(run_one, jobs, chunksize=1)
    print(f"{'world':5s} {'ctrl':9s} {'seed':>4s} {'t [s]':>6s} {'onsets':>6s} {'present.':>8s} {'periods':>7s}"
          f" {'contacts':>8s} {'unseen':>6s} {'late':>5s} {'escap.':>6s} {'v [m/s]':>7s}")
    for r in rows:
        v = "-" if r["v_at_contact"] is None else f"{r['v_at_contact']:.2f}"
        print(f"{r['world']:5s} {r['controller']:9s} {r['seed']:4d} {r['time_s']:6.1f} {r['onsets']:6d}"
              f" {r['presentations']:8d} {r['periods']:7d} {r['contacts']:8d} {r['unseen']:6d} {r['late']:5d}"
              f" {r['escaping']:6d} {v:>7s}")
    tot = {k: sum(r[k] for r in rows) for k in ("onsets", "presentations", "periods", "contacts", "unseen", "late",
                                                  "escaping")}
    print(f"totals over {len(rows)} trials: {tot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
