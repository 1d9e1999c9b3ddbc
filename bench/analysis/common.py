"""What the research scripts share: one sweep trial, the sweep table's row, ``--quick``.

The scripts import it as ``from common import ...``: run as ``python bench/analysis/X.py``
the script's own folder is ``sys.path[0]``. Only public names of the ais package are used.
"""

from __future__ import annotations

import argparse
import statistics
from typing import Any, NamedTuple


class SweepTrial(NamedTuple):
    """One trial of a sweep: where, which controller, its seed, params and genes."""

    world: str
    controller: str
    seed: int
    params: Any  # ControllerParams
    genes: Any = None  # a genes file, or None for the shipped genes
    max_time_s: float | None = None  # None: the world's limit


def run_sweep_trial(job: SweepTrial | tuple) -> dict:
    """Run one embedded lockstep Pioneer trial; the figures a sweep row needs.

    Returns world, controller, completed, t (task time, a failure at the world's limit), e
    (the idiotypic difference rate) and c (collision presentations). An aisd that did not
    start (a busy machine) is tried again, twice.
    """
    from ais.client.trial import TrialSpec, run_embedded_trial

    world, controller, seed, params, genes, max_time_s = SweepTrial(*job)
    spec = TrialSpec(robot="pioneer", controller=controller, seed=seed, params=params, genes=genes,  # type: ignore
                     max_time_s=max_time_s)
    for attempt in range(3):
        try:
            r = run_embedded_trial(world, "pioneer", spec)
            break
        except RuntimeError as exc:
            if "did not start" not in str(exc) or attempt == 2:
                raise
    return {"world": world, "controller": controller, "completed": r.completed,
            "t": r.time_s if r.completed else r.time_limit_s, "e": r.idiotypic_difference_rate,
            "c": r.collisions}


SWEEP_HEADER = ("| setting | mean e (idiotypic) | median t idiotypic [s] | median t RL-only [s] |"
                " median collisions idiotypic / RL-only | completed |")


def sweep_row(name: str, rows: list[dict]) -> str:
    """One Markdown row of a sweep's table (:data:`SWEEP_HEADER`) from a setting's trials."""
    idio = [r for r in rows if r["controller"] == "idiotypic"]
    rl = [r for r in rows if r["controller"] == "rl"]
    done = sum(r["completed"] for r in rows)
    return (f"| {name} | {statistics.mean(r['e'] for r in idio):.3f} |"
            f" {statistics.median(r['t'] for r in idio):.1f} | {statistics.median(r['t'] for r in rl):.1f} |"
            f" {statistics.median(r['c'] for r in idio):g} / {statistics.median(r['c'] for r in rl):g} |"
            f" {done}/{len(rows)} |")


def add_quick(ap: argparse.ArgumentParser, what: str) -> None:
    """Add ``--quick``: ``what`` the script then runs (tiny sizes: seconds, a smoke test)."""
    ap.add_argument("--quick", action="store_true", help=f"a smoke test in seconds, not a result: {what}")


def apply_quick(args: argparse.Namespace, **sizes: Any) -> argparse.Namespace:
    """With ``--quick``, set the given options to their tiny sizes (whatever was given)."""
    if getattr(args, "quick", False):
        for name, value in sizes.items():
            setattr(args, name, value)
    return args
