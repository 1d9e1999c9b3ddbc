"""Navigation thresholds tau1 (obstacle) and tau2 (collision) by trials in calibration worlds.

The paper tuned its T1 and T2 "by initial trial and error" (section 6). Here the trial and
error is a grid search with a stated objective, on worlds and seeds no experiment uses:

- every candidate (tau1, tau2) [m], tau2 < tau1, runs ``runs`` idiotypic trials in each
  calibration world (C1, C2 by default), with seeds derived under the name
  "calibrate-transfer", never an experiment's (each seed's layout is built once, and every
  candidate runs on it: a seeded placement in a cluttered world costs 0.1 s or more);
- a candidate is admissible when at least ``min_completion`` of its trials complete;
- among the admissible, the one with the fewest physical contacts per trial wins (ties: the
  shorter median time). Physical contacts, not collision antigens: the antigens are defined by
  tau2 itself, so counting them would reward a small tau2 that merely stops seeing them.

No candidate admissible: CalibrationError with what each one achieved; nothing is written.
"""

from __future__ import annotations

import hashlib
import json
import statistics
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from ais.client.calibrate.turning import CalibrationError
from ais.client.controller.genes import GeneticSequence
from ais.client.controller.params import ControllerParams
from ais.client.controller.profile import RobotProfile
from ais.client.worker_pool import TaskFailed, WorkerPool

SEED_BITS = 31
DEFAULT_TAU1_M = (0.15, 0.20, 0.25, 0.30, 0.40, 0.50)
DEFAULT_TAU2_M = (0.04, 0.08, 0.12)
DEFAULT_WORLDS = ("C1", "C2")


def transfer_seed(seed: int, world: str, k: int) -> int:
    """The seed of calibration trial k in a world (disjoint by name from experiments' seeds)."""
    text = json.dumps([int(seed), "calibrate-transfer", str(world), int(k)])
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "big") % (1 << SEED_BITS)


@dataclass(frozen=True)
class TrialOutcome:
    """What one calibration trial gave."""

    world: str
    seed: int
    completed: bool
    time_s: float  # [s] to completion, or the limit
    contacts: int
    collisions: int  # collision antigens presented (reported, not optimised)


@dataclass
class ThresholdCandidate:
    """One (tau1, tau2) and its trials."""

    tau1: float
    tau2: float
    trials: list[TrialOutcome]

    @property
    def completion(self) -> float:
        """Share of trials completed."""
        return sum(t.completed for t in self.trials) / len(self.trials)

    @property
    def contacts(self) -> float:
        """Mean physical contacts per trial."""
        return statistics.fmean(t.contacts for t in self.trials)

    @property
    def median_time_s(self) -> float:
        """Median trial time [s] (the limit for trials not completed)."""
        return statistics.median(t.time_s for t in self.trials)

    def line(self) -> str:
        """One line for progress and errors."""
        return (f"tau1 {self.tau1:.2f} m, tau2 {self.tau2:.2f} m: {self.completion:.0%} completed,"
                f" {self.contacts:.1f} contacts a trial, median {self.median_time_s:.0f} s")


def _run_seed(worker: Any, job: tuple) -> list[TrialOutcome]:
    """Every candidate's idiotypic trial on one (world, seed), on this process's lockstep server
    (``worker``, a TrialWorker): the seed's layout is built once for all of them."""
    from ais.client.experiment.runner import TrialTask
    from ais.client.trial import TrialSpec

    world, robot, seed, profiles, params, genes = job
    out = []
    for profile in profiles:
        spec = TrialSpec(robot=robot, controller="idiotypic", genes=genes, params=params, profile=profile,
                         seed=seed, reset=False)
        rec, _ = worker.run(TrialTask(experiment="calibrate-transfer", world=world, pair=0, world_seed=seed,
                                      spec=spec, genes_digest=""))
        if rec.status != "ok":
            raise CalibrationError(f"calibration trial in {world} with seed {seed}: {rec.error}")
        out.append(TrialOutcome(world=world, seed=seed, completed=bool(rec.completed), time_s=float(rec.time_s),
                                contacts=int(rec.contacts), collisions=int(rec.collisions)))
    return out


def search_thresholds(
    profile: RobotProfile,
    genes: GeneticSequence,
    params: ControllerParams | None,
    *,
    robot: str = "pioneer",
    worlds: Sequence[str] = DEFAULT_WORLDS,
    runs: int = 4,
    seed: int = 0,
    tau1_m: Sequence[float] = DEFAULT_TAU1_M,
    tau2_m: Sequence[float] = DEFAULT_TAU2_M,
    min_completion: float = 0.95,
    workers: int = 1,
    transport: str = "inproc",
    progress: Callable[[str], None] | None = None,
) -> tuple[ThresholdCandidate, list[ThresholdCandidate]]:
    """The best admissible candidate and every one measured (see the module doc)."""
    from ais.client.experiment.runner import TrialWorker

    if profile.distance.reading != "range_m":
        raise CalibrationError(f"profile {profile.name}: thresholds are searched in metres; its distance reading"
                               f" is {profile.distance.reading!r}")
    grid = [(t1, t2) for t1 in tau1_m for t2 in tau2_m if t2 < t1]
    if not grid:
        raise CalibrationError("no (tau1, tau2) with tau2 < tau1 in the grid")
    trials = [(w, transfer_seed(seed, w, k)) for w in worlds for k in range(runs)]
    profiles = [profile.with_overrides(**{"distance.obstacle_threshold": t1, "distance.collision_threshold": t2})
                for t1, t2 in grid]
    jobs = [(w, robot, s, profiles, params, genes) for w, s in trials]
    per_seed: list[list[TrialOutcome]] = []
    with WorkerPool(workers, TrialWorker, (transport,)) as pool:
        try:
            for (w, s), outs in zip(trials, pool.imap(_run_seed, jobs)):
                per_seed.append(outs)
                if progress:
                    progress(f"[{len(per_seed)}/{len(trials)}] {w} seed {s}: {sum(o.completed for o in outs)} of"
                             f" {len(outs)} candidates completed")
        except TaskFailed as exc:  # the trial's own exception, with the worker's traceback as its cause
            raise exc.error from exc.error.__cause__
    candidates = [ThresholdCandidate(tau1=t1, tau2=t2, trials=[outs[i] for outs in per_seed])
                  for i, (t1, t2) in enumerate(grid)]
    if progress:
        for c in candidates:
            progress(c.line())
    admissible = [c for c in candidates if c.completion >= min_completion]
    if not admissible:
        raise CalibrationError(
            f"no (tau1, tau2) completes {min_completion:.0%} of the calibration trials in {', '.join(worlds)}: "
            + "; ".join(c.line() for c in candidates))
    best = min(admissible, key=lambda c: (c.contacts, c.median_time_s, -c.tau1))
    return best, candidates
