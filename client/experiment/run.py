"""One experiment run: open the database, plan the trials, run the missing ones, store each.

Resuming is running the same settings again: trials stored as ``ok`` are skipped, missing and
``error`` ones run. Each result is committed as it arrives, in this process only.
"""

from __future__ import annotations

import hashlib

import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from ais.client.controller.genes import GeneticSequence
from ais.client.experiment.plan import ExperimentSettings, PlannedTrial, plan_trials
from ais.client.experiment.runner import TrialTask, run_tasks
from ais.client.experiment.store import Store, TrialRecord
from ais.client.controller.params import ControllerParams
from ais.client.controller.profile import RobotProfile, profile_text
from ais.client.trial import TrialSpec


class Progress(Protocol):
    """What the runner tells a progress display."""

    def start(self, plan: Sequence[PlannedTrial], done: set[tuple[str, str, int]]) -> None: ...

    def advance(self, rec: TrialRecord) -> None: ...


@dataclass
class RunSummary:
    """What one ``aisc experiment`` run did (``--json`` prints it)."""

    experiment: str
    db: str
    created: bool
    planned: int
    already_done: int
    ran: int = 0
    ok: int = 0
    errors: int = 0
    stored_ok: int = 0  # in the database after this run
    wall_s: float = 0.0
    workers: int = 0
    scheduler: str | None = None
    completed: dict[str, int] = field(default_factory=dict)  # "world/controller" -> completed trials (this run)
    error_messages: list[str] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        """Plain values for json.dumps."""
        return dict(self.__dict__)


def profile_digest(profile: RobotProfile | None) -> str:
    """sha256 of a profile's canonical text ('' for None: the robot's own default profile)."""
    return "" if profile is None else hashlib.sha256(profile_text(profile).encode()).hexdigest()


def run_experiment(
    db: str | Path,
    settings: ExperimentSettings,
    genes: GeneticSequence,
    *,
    new: str | None = None,
    workers: int = 1,
    scheduler: str | None = None,
    progress: Progress | None = None,
    params: ControllerParams | None = None,
    transport: str = "inproc",
    profile: RobotProfile | None = None,
) -> RunSummary:
    """Run every planned trial not yet stored as ok; returns the summary. ``transport``: how
    local workers reach their servers ("inproc" or "zenoh"; the results are the same)."""
    if genes.digest() != settings.genes_digest:
        raise ValueError("the genes do not match the settings' genes_digest")
    if (params.digest() if params is not None else "") != settings.params_digest:
        raise ValueError("the controller params do not match the settings' params_digest")
    if profile_digest(profile) != settings.profile_digest:
        raise ValueError("the robot profile does not match the settings' profile_digest")
    w0 = time.perf_counter()
    with Store(db) as store:
        name, created = store.open_experiment(settings, new)
        plan = plan_trials(settings)
        done = store.done_keys(name)
        todo = [p for p in plan if p.key not in done]
        summary = RunSummary(experiment=name, db=str(db), created=created, planned=len(plan),
                             already_done=len(plan) - len(todo), workers=0 if scheduler else workers,
                             scheduler=scheduler)
        tasks = [TrialTask(experiment=name, world=p.world, pair=p.pair, world_seed=p.world_seed,
                           spec=TrialSpec(robot=settings.robot, controller=p.controller, genes=genes,
                                          params=params, profile=profile, max_time_s=settings.max_time_s,
                                          seed=p.controller_seed, reset=False),
                           genes_digest=settings.genes_digest, params_digest=settings.params_digest)
                 for p in todo]
        if progress is not None:
            progress.start(plan, done)
        completed: Counter[str] = Counter()
        if tasks:
            for rec, world_map in run_tasks(tasks, workers=workers, scheduler=scheduler, transport=transport):
                store.put(rec)
                if world_map is not None:
                    store.put_map(name, rec.world, rec.world_seed, world_map)
                summary.ran += 1
                if rec.status == "ok":
                    summary.ok += 1
                    completed[f"{rec.world}/{rec.controller}"] += int(bool(rec.completed))
                else:
                    summary.errors += 1
                    summary.error_messages.append(f"{rec.world} {rec.controller} pair {rec.pair}: {rec.error}")
                if progress is not None:
                    progress.advance(rec)
        summary.stored_ok = store.count(name, "ok")
        summary.completed = dict(sorted(completed.items()))
    summary.wall_s = round(time.perf_counter() - w0, 3)
    return summary
