"""Running an experiment's trials: on local worker processes or on a Dask cluster.

A :class:`TrialTask` is everything one trial needs (picklable, no paths a remote worker would
not have: the genes travel as values). A :class:`TrialWorker` keeps one lockstep server (a
core in its own process by default, or an aisd child process) and one client and runs task
after task on them, rebuilding the world for each with ``reset(world
seed)``; a task of another world replaces the server (a server serves one world), which the
plan's world-major order makes rare. A trial's result depends only on its task, so which
worker ran it, what it ran before and whether the run was resumed do not change it.

Local workers are the processes of a :class:`~ais.client.worker_pool.WorkerPool` (``spawn``,
each with its TrialWorker); with one worker the trials run in this process. With a Dask
scheduler the tasks are submitted to the cluster and every Dask worker thread keeps its own
TrialWorker.
Either way the results come back to the one process that writes the database.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace
from importlib import metadata
from typing import Any

from ais.client.experiment.store import TrialRecord
from ais.client.trial import TrialSpec, run_trial
from ais.client.worker_pool import TaskFailed, WorkerDied, WorkerPool

TRAJECTORY_STEP_S = 1.0  # [s] stored trajectory: one point per this much simulated time, and the last
_IN_FLIGHT = 2  # tasks queued per local worker at a time
_START_TRIES = 3  # server starts per world before the trial counts as an error


def package_version() -> str:
    """The installed ais-robotics version (recorded with every trial)."""
    try:
        return metadata.version("ais-robotics")
    except metadata.PackageNotFoundError:
        return "unknown"


@dataclass(frozen=True)
class TrialTask:
    """One planned trial: the trial unit's spec and where the trial sits in its experiment.

    ``spec.seed`` is the controller seed and ``spec.reset`` is False: the worker resets the
    world with ``world_seed`` itself, so the pair's scenario and the controller's randomness
    come from two seeds. ``spec.genes`` holds the sequence itself (a remote worker may not
    have the file).
    """

    experiment: str
    world: str
    pair: int
    world_seed: int
    spec: TrialSpec
    genes_digest: str
    params_digest: str = ""
    server_timeout_s: float = 30.0

    @property
    def controller(self) -> str:
        """The controller the trial runs."""
        return self.spec.controller

    @property
    def robot(self) -> str:
        """The platform the world's server simulates."""
        return self.spec.robot

    @property
    def key(self) -> tuple[str, str, int]:
        """(world, controller, pair)."""
        return (self.world, self.controller, self.pair)

    def record(self, status: str, **values: Any) -> TrialRecord:
        """A TrialRecord of this task with the measured ``values``."""
        return TrialRecord(
            experiment=self.experiment, world=self.world, controller=self.controller, pair=self.pair,
            robot=self.robot, world_seed=self.world_seed, controller_seed=self.spec.seed,
            genes_digest=self.genes_digest, params_digest=self.params_digest, status=status,
            version=package_version(), **values,
        )


def subsample(trajectory: Sequence[tuple[float, float, float]], step_s: float = TRAJECTORY_STEP_S
              ) -> list[tuple[float, float, float]]:
    """One (t, x, y) point per ``step_s`` of simulated time, plus the last; mm resolution."""
    out: list[tuple[float, float, float]] = []
    next_t = 0.0
    for t, x, y in trajectory:
        if t + 1e-9 >= next_t:
            out.append((round(t, 3), round(x, 3), round(y, 3)))
            next_t = (math.floor(t / step_s + 1e-9) + 1) * step_s
    if trajectory and (not out or out[-1][0] < round(trajectory[-1][0], 3)):
        t, x, y = trajectory[-1]
        out.append((round(t, 3), round(x, 3), round(y, 3)))
    return out


Outcome = tuple[TrialRecord, "dict[str, Any] | None"]  # the record, and the scenario's map if known


class TrialWorker:
    """One lockstep server (for one world at a time) and one client, reused across trials.

    ``transport``: "inproc" (the server core in this process) or "zenoh" (an aisd child
    process); a trial's result is the same on either.
    """

    def __init__(self, transport: str = "inproc") -> None:
        from ais.client.embedded import check_transport

        self.transport = check_transport(transport)
        self._embedded: Any = None
        self._world: tuple[str, str] | None = None  # (world, robot) the server runs

    def _ensure(self, task: TrialTask) -> Any:
        if self._world != (task.world, task.robot):
            self.close()
            from ais.client.embedded import open_embedded

            self._embedded = open_embedded(task.world, [task.robot], seed=task.world_seed, transport=self.transport,
                                           timeout_s=task.server_timeout_s, start_tries=_START_TRIES)
            self._world = (task.world, task.robot)
        return self._embedded.client

    def run(self, task: TrialTask) -> Outcome:
        """Run one task; a trial that raises comes back as an error record (and a fresh server next)."""
        w0 = time.perf_counter()
        try:
            client = self._ensure(task)
            client.reset(task.world_seed)
            world_map = _world_map(client)
            r = run_trial(client, replace(task.spec, reset=False))  # the spec's seed: the controller's only
            if r.world_seed != task.world_seed:
                raise RuntimeError(f"the server ran world seed {r.world_seed}, not the pair's {task.world_seed}")
        except Exception as exc:
            self.close()  # the server or connection may be broken: start afresh for the next task
            msg = " ".join(f"{type(exc).__name__}: {exc}".split())
            return task.record("error", error=msg, wall_s=time.perf_counter() - w0), None
        rec = task.record(
            "ok", platform=r.platform, profile=r.profile, completed=bool(r.completed),
            time_s=float(r.time_s if r.completed else r.time_limit_s), run_time_s=float(r.time_s),
            time_limit_s=float(r.time_limit_s), collisions=int(r.collisions), contacts=int(r.contacts),
            idiotypic_difference_rate=float(r.idiotypic_difference_rate), selections=int(r.selections),
            antigen_periods=list(r.antigen_periods), trajectory=subsample(r.trajectory),
            trajectory_length_m=float(r.trajectory_length_m), steps=int(r.steps), stop_reason=r.stop_reason,
            wall_s=time.perf_counter() - w0,
        )
        return rec, world_map

    def close(self) -> None:
        """Close the client, then the server."""
        embedded, self._embedded, self._world = self._embedded, None, None
        if embedded is not None:
            embedded.close()


def _world_map(client: Any) -> dict[str, Any] | None:
    """The scenario's geometry as the server describes it, or None if it does not (an older
    server without ``sim/req/map``, or a world that cannot describe itself)."""
    from ais.client.errors import RequestFailed, ServerTimeout

    try:
        return client.world_map().model_dump(mode="json")
    except (RequestFailed, ServerTimeout):
        return None


# ---- local workers -----------------------------------------------------------------------

def _run_on(worker: TrialWorker, task: TrialTask) -> Outcome:
    """One task on a pool process's TrialWorker (a module function: the pool pickles it)."""
    return worker.run(task)


def run_local(tasks: Sequence[TrialTask], workers: int, transport: str = "inproc") -> Iterator[Outcome]:
    """Run the tasks on ``workers`` local workers; yields each outcome as it finishes."""
    if workers < 1:
        raise ValueError(f"--workers {workers}: must be >= 1")
    n = 1 if len(tasks) <= 1 else min(workers, len(tasks))
    # A few tasks in flight per worker, not all of them: what is queued is lost work when the
    # run stops.
    with WorkerPool(n, TrialWorker, (transport,)) as pool:
        done = 0
        try:
            for _, outcome in pool.unordered(_run_on, tasks, in_flight=_IN_FLIGHT * n):
                done += 1
                yield outcome
        except WorkerDied as exc:
            raise RuntimeError(f"a trial worker died (exit code {exc.exit_code}); {len(tasks) - done} trials"
                               " not run: rerun the same command to resume") from None
        except TaskFailed as exc:  # a bug outside the trial (TrialWorker.run records the trial's own)
            err = RuntimeError(f"trial worker failed on {exc.item.key}: {exc.reason}")
            err.add_note(exc.remote_traceback)
            raise err from None


# ---- the Dask path -----------------------------------------------------------------------

def run_on_cluster(tasks: Sequence[TrialTask], scheduler: str, *, connect_timeout_s: float = 30.0
                   ) -> Iterator[Outcome]:
    """Run the tasks on the Dask cluster at ``scheduler``; yields each outcome as it finishes."""
    from ais.client.experiment import cluster

    yield from cluster.run(tasks, scheduler, connect_timeout_s=connect_timeout_s)


def run_tasks(tasks: Sequence[TrialTask], *, workers: int = 1, scheduler: str | None = None,
              transport: str = "inproc") -> Iterator[Outcome]:
    """Local workers, or the Dask cluster at ``scheduler`` if given (each Dask worker thread
    runs its trials in process)."""
    if scheduler:
        return run_on_cluster(tasks, scheduler)
    return run_local(tasks, workers, transport)

