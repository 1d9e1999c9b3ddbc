"""Evaluation workers: each owns one lockstep server and one client, reused across evaluations.

``workers == 1`` runs the evaluator in this process. Otherwise the evaluations go to a
:class:`~ais.client.worker_pool.WorkerPool` (``spawn`` processes, one Evaluator each), so the
populations' evaluations spread over the cores evenly. Because an evaluation is a pure
function of its job, which worker runs it does not matter.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import partial

from ais.client.ga.jobs import EvalJob, EvalResult, EvalSettings
from ais.client.worker_pool import TaskFailed, WorkerDied, WorkerPool


def _evaluate(ev, job: EvalJob) -> EvalResult:
    """One job on a pool process's Evaluator (a module function: the pool pickles it)."""
    return ev.evaluate(job)


class EvalPool:
    """Runs batches of evaluations on ``workers`` evaluators; use as a context manager.

    ``evaluator_kwargs`` go to every :class:`~ais.client.ga.evaluate.Evaluator` (picklable).
    """

    def __init__(self, settings: EvalSettings, workers: int, **evaluator_kwargs) -> None:
        from ais.client.ga.evaluate import Evaluator

        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.settings = settings
        self.workers = workers
        self._pool = WorkerPool(workers, partial(Evaluator, settings, **evaluator_kwargs))

    def run(self, jobs: Sequence[EvalJob],
            on_result: Callable[[EvalResult], None] | None = None) -> list[EvalResult]:
        """Evaluate every job; results in job order. ``on_result`` sees each as it finishes."""
        got: dict[tuple[int, int, int], EvalResult] = {}
        try:
            for _, r in self._pool.unordered(_evaluate, jobs):
                got[(r.pop, r.generation, r.robot)] = r
                if on_result:
                    on_result(r)
        except WorkerDied as exc:
            raise RuntimeError(f"evaluation worker died (exit code {exc.exit_code})") from None
        except TaskFailed as exc:
            job = exc.item
            where = (" to start" if exc.starting
                     else f" on population {job.pop + 1} generation {job.generation} robot {job.robot}")
            err = RuntimeError(f"evaluation worker failed{where}: {exc.reason}")
            err.add_note(exc.remote_traceback)  # the worker's traceback, for a bug report
            raise err from None
        return [got[(j.pop, j.generation, j.robot)] for j in jobs]

    def close(self) -> None:
        """Stop the workers (each closes its client and server) and wait for them."""
        self._pool.close()

    def __enter__(self) -> "EvalPool":
        return self

    def __exit__(self, exc_type, *exc) -> None:
        if exc_type is None:
            self._pool.close()
        else:
            self._pool.abort()  # after an error or Ctrl-C: jobs not yet taken are dropped
