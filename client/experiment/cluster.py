"""Trials as tasks on a Dask distributed cluster (``pip install -e ".[cluster]"``).

Every Dask worker thread keeps its own :class:`~ais.client.experiment.runner.TrialWorker` (one
lockstep aisd child process and one client) in a per-process cache, so a server is started once
per worker thread and world, not once per trial; a worker plugin closes them when the Dask
worker shuts down (and each aisd also stops by itself when its worker process dies). The tasks'
results come back to the submitting process, which alone writes the database. Workers need
this package installed (the same version) and the worlds and robots the tasks name.
"""

from __future__ import annotations

import threading
import uuid
from collections.abc import Iterator, Sequence
from typing import Any

from ais.client.experiment.runner import Outcome, TrialTask, TrialWorker

_lock = threading.Lock()
_workers: dict[int, TrialWorker] = {}  # worker thread id -> its TrialWorker (in a Dask worker process)


def run_task(task: TrialTask) -> Outcome:
    """The Dask task: run one trial on this thread's cached TrialWorker."""
    tid = threading.get_ident()
    with _lock:
        worker = _workers.get(tid)
        if worker is None:
            worker = _workers[tid] = TrialWorker()
    return worker.run(task)


def close_workers() -> None:
    """Stop every cached TrialWorker of this process (their servers and clients)."""
    with _lock:
        workers = list(_workers.values())
        _workers.clear()
    for w in workers:
        try:
            w.close()
        except Exception:
            pass  # shutting down: a server that is already gone is fine


def _plugin() -> Any:
    from distributed import WorkerPlugin

    class TrialWorkerPlugin(WorkerPlugin):
        """Closes the worker's cached servers and clients when the Dask worker closes."""

        idempotent = True
        name = "ais-trial-workers"

        def teardown(self, worker: Any) -> None:
            close_workers()

    return TrialWorkerPlugin()


def _import_distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise RuntimeError('--scheduler needs Dask distributed: pip install -e ".[cluster]"') from None
    return distributed


def run(tasks: Sequence[TrialTask], scheduler: str, *, connect_timeout_s: float = 30.0) -> Iterator[Outcome]:
    """Submit every task to the scheduler; yield each outcome as it finishes (any order)."""
    distributed = _import_distributed()
    try:
        client = distributed.Client(scheduler, timeout=connect_timeout_s, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise ConnectionError(f"--scheduler {scheduler}: no Dask scheduler answered ({exc})") from None
    futures: list[Any] = []
    try:
        client.register_plugin(_plugin())
        run_id = uuid.uuid4().hex[:8]
        by_key: dict[str, TrialTask] = {}
        for i, t in enumerate(tasks):
            key = f"ais-trial-{run_id}-{i}-{t.world}-{t.controller}-{t.pair}"
            by_key[key] = t
            # Earlier tasks first (world-major plan order: a worker keeps its world's server).
            futures.append(client.submit(run_task, t, key=key, pure=False, priority=len(tasks) - i))
        for fut in distributed.as_completed(futures, loop=client.loop):
            try:
                yield fut.result()
            except Exception as exc:  # the task never ran to its end (e.g. its worker died)
                t = by_key[fut.key]
                yield t.record("error", error=" ".join(f"Dask task failed: {type(exc).__name__}: {exc}".split())), None
    finally:
        pending = [f for f in futures if not f.done()]
        if pending:
            client.cancel(pending)
        client.close()
