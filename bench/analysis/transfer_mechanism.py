"""Why the transferred Pioneer collides: what ran when collisions came, under named variants.

    python bench/analysis/transfer_mechanism.py [--worlds W1 W2 W3 W4] [--seeds 101 102 103]
        [--controllers idiotypic rl] [--params calibrated] [--variants today transfer rear-flanks]
        [--workers 2] [--json] [--quick]

Each variant is one robot profile; every (world, seed, controller) runs under each, on the
in-process transport (lockstep, the world reset with the seed). Per variant it prints the
trials completed, the median collision presentations (selections for antigens 6-8) and
physical contacts per trial, and for the presentations and the contacts which behaviour type
was running when they came (type 5 = turning backwards), with the median forward speed the
robot had at a contact and the antigen the type-5 behaviours had been selected for.

Variants: ``today`` the shipped pioneer-sim (zeta 1.575, the paper's Stage value); ``transfer``
the measured pioneer-sim-transfer (aisc calibrate-transfer: zeta 1); ``rear-flanks``
transfer with sonars 8, 9, 14 and 15 (the rear flanks) moved from right/left into rear, a
counterfactual of the paper's grouping (section 4); ``wide`` transfer with tau1 0.30 m (the
paper's real-world value). The seeds are not any document's experiment seeds. ``--quick``:
one 10 s idiotypic trial of ``today`` in W1.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import statistics
from collections import Counter

from common import add_quick, apply_quick

VARIANTS = ("today", "transfer", "rear-flanks", "wide")


def variant_profile(name: str):
    """The robot profile of a named variant."""
    from ais.client.controller.profile import resolve_profile

    if name == "today":
        return resolve_profile("pioneer-sim")
    base = resolve_profile("pioneer-sim-transfer")
    if name == "transfer":
        return base
    if name == "rear-flanks":
        return base.with_overrides(**{"distance.right": [4, 5, 6, 7], "distance.left": [0, 1, 2, 3],
                                      "distance.rear": [8, 9, 10, 11, 12, 13, 14, 15], "name": "rear-flanks"})
    if name == "wide":
        return base.with_overrides(**{"distance.obstacle_threshold": 0.30, "name": "wide"})
    raise ValueError(f"unknown variant {name!r}: choose from {', '.join(VARIANTS)}")


def run_one(job: tuple[str, str, str, int, object, float | None]) -> dict:
    """One trial, recording what ran at each collision presentation and each contact."""
    from ais.client.controller.main import MainModule
    from ais.client.controller.params import resolve_params
    from ais.client.embedded import open_embedded
    from ais.client.trial import TrialSpec, run_trial

    variant, world, controller, seed, params_name, max_time_s = job
    at_presentation: Counter[int] = Counter()  # behaviour type running when a collision antigen came
    type5_for: Counter[str] = Counter()  # antigens that type-5 behaviours were selected for
    at_contact: Counter[int] = Counter()
    v_at_contact: list[float] = []

    def running_type(main: MainModule) -> int | None:
        """Behaviour type (Table 1) of the gene in control: the chosen set's, for the antigen
        it was selected for (``Selection.m``)."""
        sel = main.running
        return None if sel is None else main.genes.sets[sel.chosen][sel.m].T

    class Recording(MainModule):
        def step(self, perc):
            before, prev = self.selections, running_type(self)
            out = super().step(perc)
            if self.selections > before:  # this period selected a behaviour for self.antigen
                antigen = self.antigen
                if antigen.is_collision and prev is not None:
                    at_presentation[prev] += 1
                if running_type(self) == 5:
                    type5_for[antigen.name.lower()] += 1
            return out

    last = {"contacts": 0}

    def on_step(t, perc, main, ts) -> None:
        if ts is None:
            return
        if ts.contacts > last["contacts"] and main.running is not None:
            at_contact[running_type(main)] += ts.contacts - last["contacts"]
            w = main.last_wheels
            v_at_contact.append(0.5 * (w.left + w.right) if w is not None else 0.0)
        last["contacts"] = ts.contacts

    params = resolve_params(None if params_name == "paper" else params_name)
    spec = TrialSpec(robot="pioneer", controller=controller, seed=seed, params=params, profile=variant_profile(variant),
                     max_time_s=max_time_s)
    with open_embedded(world, ["pioneer"], seed=seed) as emb:
        r = run_trial(emb.client, spec, main_factory=Recording, on_step=on_step)
    return {"variant": variant, "world": world, "controller": controller, "seed": seed, "completed": r.completed,
            "time_s": r.time_s, "presentations": r.collisions, "contacts": r.contacts,
            "at_presentation": dict(at_presentation), "at_contact": dict(at_contact), "type5_for": dict(type5_for),
            "v_at_contact": v_at_contact}


def summarise(rows: list[dict]) -> dict:
    """The variant's figures over its trials."""
    pres, cont, t5for = Counter(), Counter(), Counter()
    vs: list[float] = []
    for r in rows:
        pres.update({int(k): v for k, v in r["at_presentation"].items()})
        cont.update({int(k): v for k, v in r["at_contact"].items()})
        t5for.update(r["type5_for"])
        vs += r["v_at_contact"]
    out = {"trials": len(rows), "completed": sum(r["completed"] for r in rows)}
    for ctrl in ("idiotypic", "rl"):
        sub = [r for r in rows if r["controller"] == ctrl]
        if sub:
            out[f"{ctrl}_presentations_median"] = statistics.median(r["presentations"] for r in sub)
            out[f"{ctrl}_contacts_median"] = statistics.median(r["contacts"] for r in sub)
            out[f"{ctrl}_completed"] = f"{sum(r['completed'] for r in sub)}/{len(sub)}"
    out["presentations_while_type5"] = f"{pres[5]}/{sum(pres.values())}"
    out["contacts_while_type5"] = f"{cont[5]}/{sum(cont.values())}"
    out["type5_selected_for"] = dict(t5for.most_common(4))
    out["median_wheel_speed_at_contact_psi"] = statistics.median(vs) if vs else None
    return out


def main() -> None:
    """Run the variants side by side and print one block each."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--worlds", nargs="+", default=["W1", "W2", "W3", "W4"])
    ap.add_argument("--seeds", type=int, nargs="+", default=[101, 102, 103])
    ap.add_argument("--controllers", nargs="+", default=["idiotypic", "rl"])
    ap.add_argument("--params", default="calibrated", help="shipped params name or file ('paper' for the defaults)")
    ap.add_argument("--variants", nargs="+", default=["today", "transfer", "rear-flanks"], choices=VARIANTS)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    add_quick(ap, "one 10 s idiotypic trial of 'today' in W1, seed 101")
    a = apply_quick(ap.parse_args(), worlds=["W1"], seeds=[101], controllers=["idiotypic"], variants=["today"],
                    workers=1)
    max_time_s = 10.0 if a.quick else None
    jobs = [(v, w, c, s, a.params, max_time_s)
            for v in a.variants for w in a.worlds for s in a.seeds for c in a.controllers]
    with mp.get_context("spawn").Pool(a.workers) as pool:
        rows = pool.map(run_one, jobs, chunksize=1)
    result = {v: summarise([r for r in rows if r["variant"] == v]) for v in a.variants}
    if a.json:
        print(json.dumps({"args": vars(a), "variants": result, "trials": rows}))
        return
    print(f"worlds {' '.join(a.worlds)}, seeds {' '.join(map(str, a.seeds))}, params {a.params}")
    for v, s in result.items():
        print(f"\n{v}:")
        for k, val in s.items():
            print(f"  {k}: {val}")


if __name__ == "__main__":
    main()
