"""Worker processes for batch work: one pool, used by experiments, evolve and calibrate.

Each of those runs many independent tasks (trials, evaluations) on a worker object that is
expensive to make and cheap to reuse: a :class:`~ais.client.experiment.runner.TrialWorker` or
an :class:`~ais.client.ga.evaluate.Evaluator`, each holding a lockstep server and its client.
:class:`WorkerPool` runs ``fn(obj, item)`` for each task, where ``obj = make(*args)`` is made
once per worker process, at its first task, and closed when the process ends. With one worker
the object is made in this process and the tasks run here, one after the other, their
exceptions raised as they are.

With more, it is a :class:`concurrent.futures.ProcessPoolExecutor` whose processes are
started with ``spawn``, never ``fork``: Zenoh sessions (and their runtime threads) do not
survive a fork (Python's multiprocessing docs, "Contexts and start methods", on forking a
process that runs threads). Its initializer makes each worker

- ignore SIGINT: Ctrl-C reaches the whole process group and is the parent's to handle (it
  stops the pool: see :meth:`WorkerPool.abort`);
- end at once when its parent is gone, even in the middle of a task: nobody would read what
  it gives (``os._exit`` skips a Zenoh session's shutdown, which cannot hang then; an aisd
  child stops by itself once its parent has exited).

A task that raises in a worker comes back as :class:`TaskFailed` (the task, its exception and
the worker's traceback); a worker process that dies comes back as :class:`WorkerDied`.
"""

from __future__ import annotations

import atexit
import itertools
import multiprocessing as mp
import os
import signal
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Generic, Protocol, TypeVar

GRACE_S = 20.0  # [s] a stopped pool's running tasks may finish in this, then their processes end
_ORPHAN_POLL_S = 0.5


class Closeable(Protocol):
    """A worker object: what :class:`WorkerPool` makes once per process and closes at its end."""

    def close(self) -> None:
        """Release the object's server and client."""


S = TypeVar("S", bound=Closeable)
T = TypeVar("T")
R = TypeVar("R")


class WorkerStartFailed(RuntimeError):
    """The worker's object could not be made (its message is the error's ``Type: message``)."""


class TaskFailed(RuntimeError):
    """A task raised in a worker process. ``item`` is the task, ``error`` its exception (as
    unpickled here; ``str(self)`` is its message), ``reason`` ``"Type: message"``,
    ``remote_traceback`` the worker's traceback text and ``starting`` whether the worker's
    object could not be made (then ``error`` is a :class:`WorkerStartFailed`)."""

    def __init__(self, item: Any, error: BaseException) -> None:
        super().__init__(str(error))
        self.item = item
        self.error = error
        self.starting = isinstance(error, WorkerStartFailed)
        self.reason = str(error) if self.starting else f"{type(error).__name__}: {error}"
        cause = error.__cause__  # the executor attaches the worker's traceback as the cause
        self.remote_traceback = str(cause).strip().strip('"').strip() if cause is not None else ""


class WorkerDied(RuntimeError):
    """A worker process ended without a result (killed, or crashed in C); ``exit_code`` is its
    exit code where known (negative: the signal that ended it)."""

    def __init__(self, exit_code: int | None) -> None:
        super().__init__(f"a worker process died (exit code {exit_code})")
        self.exit_code = exit_code


# ---- the worker process's side -----------------------------------------------------------

_stop_event: Any = None  # set by the parent when the pool stops: skip what is still queued
_make: tuple[Callable[..., Any], tuple] | None = None
_obj: Any = None


def _orphan_watch(parent: Any) -> None:
    while parent.is_alive():
        time.sleep(_ORPHAN_POLL_S)
    os._exit(0)


def _init_worker(stop_event: Any, make: Callable[..., Any], args: tuple) -> None:
    global _stop_event, _make
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = mp.parent_process()
    if parent is not None:
        threading.Thread(target=_orphan_watch, args=(parent,), name="orphan-watch", daemon=True).start()
    _stop_event, _make = stop_event, (make, args)


def _close_obj() -> None:
    global _obj
    obj, _obj = _obj, None
    if obj is not None:
        obj.close()


def _call(fn: Callable[[Any, Any], Any], item: Any) -> Any:
    global _obj
    if _stop_event is not None and _stop_event.is_set():
        return None  # the pool is stopping: nobody reads this task's result
    if _obj is None:
        make, args = _make  # type: ignore[misc]
        try:
            _obj = make(*args)
        except Exception as exc:
            raise WorkerStartFailed(f"{type(exc).__name__}: {exc}") from exc
        atexit.register(_close_obj)  # a spawned worker ends through sys.exit: atexit runs
    return fn(_obj, item)


# ---- the parent's side -------------------------------------------------------------------

class WorkerPool(Generic[S]):
    """``workers`` processes, each with one ``make(*args)`` object, running tasks; see the
    module docstring. ``workers == 1`` runs everything in this process. Use as a context
    manager: leaving normally waits for the workers to close their objects; leaving on an
    exception (Ctrl-C included) stops them (:meth:`abort`)."""

    def __init__(self, workers: int, make: Callable[..., S], args: tuple = (), *, grace_s: float = GRACE_S) -> None:
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.workers = workers
        self.grace_s = float(grace_s)
        self._obj: S | None = None
        self._ex: ProcessPoolExecutor | None = None
        self._procs: dict[int, Any] = {}
        if workers == 1:
            self._obj = make(*args)
        else:
            ctx = mp.get_context("spawn")
            self._stop_event = ctx.Event()
            self._ex = ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init_worker,
                                           initargs=(self._stop_event, make, args))

    @property
    def in_process(self) -> bool:
        """Whether the tasks run in this process (one worker)."""
        return self._ex is None

    def imap(self, fn: Callable[[S, T], R], items: Iterable[T]) -> Iterator[R]:
        """``fn(obj, item)`` for every item, in the order of the items, each as soon as it and
        those before it are done (every item is queued at once)."""
        if self._ex is None:
            for item in items:
                yield fn(self._obj, item)  # type: ignore[arg-type]
            return
        futures = [(self._submit(fn, item), item) for item in items]
        for fut, item in futures:
            yield self._result(fut, item)

    def unordered(self, fn: Callable[[S, T], R], items: Iterable[T], *, in_flight: int | None = None
                  ) -> Iterator[tuple[T, R]]:
        """(item, ``fn(obj, item)``) as each finishes. ``in_flight`` bounds the tasks queued at
        a time (what is queued is lost work when the run stops); None queues every item."""
        if self._ex is None:
            for item in items:
                yield item, fn(self._obj, item)  # type: ignore[arg-type]
            return
        todo = iter(items)
        pending: dict[Future, T] = {}
        for item in itertools.islice(todo, in_flight):
            pending[self._submit(fn, item)] = item
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                item = pending.pop(fut)
                result = self._result(fut, item)
                for nxt in itertools.islice(todo, 1):
                    pending[self._submit(fn, nxt)] = nxt
                yield item, result

    def _submit(self, fn: Callable[[S, T], R], item: T) -> Future:
        try:
            fut = self._ex.submit(_call, fn, item)  # type: ignore[union-attr]
        except BrokenProcessPool as exc:  # a worker died since the last result was read
            raise WorkerDied(self._dead_exit_code()) from exc
        # The executor's own table of its processes (no public accessor before Python 3.14's
        # terminate_workers): kept for exit codes and for ending stuck workers in abort().
        self._procs.update(getattr(self._ex, "_processes", None) or {})
        return fut

    def _result(self, fut: Future, item: Any) -> Any:
        exc = fut.exception()  # waits; an interrupt of this wait is not the task's
        if exc is None:
            return fut.result()
        if isinstance(exc, BrokenProcessPool):
            raise WorkerDied(self._dead_exit_code()) from exc
        raise TaskFailed(item, exc) from exc

    def _dead_exit_code(self) -> int | None:
        # The executor terminates the other workers once one dies (SIGTERM): prefer another
        # code. Its thread may be reaping the dead one right now (then exitcode reads None for
        # a moment): wait a little for the codes.
        deadline = time.monotonic() + 2.0
        while True:
            codes = [p.exitcode for p in self._procs.values()]
            known = [c for c in codes if c is not None]
            other = [c for c in known if c != -signal.SIGTERM]
            if other or (known and len(known) == len(codes)) or time.monotonic() > deadline:
                return other[0] if other else (known[0] if known else None)
            time.sleep(0.05)

    def close(self) -> None:
        """Let the workers finish what is queued, close their objects and exit; wait for them."""
        if self._ex is not None:
            ex, self._ex = self._ex, None
            ex.shutdown(wait=True)
        self._close_local()

    def abort(self) -> None:
        """Stop now: queued tasks are dropped, running ones get ``grace_s`` to finish (their
        results are not read), then their processes are terminated. Never raises."""
        if self._ex is not None:
            ex, self._ex = self._ex, None
            self._stop_event.set()
            ex.shutdown(wait=False, cancel_futures=True)
            deadline = time.monotonic() + self.grace_s
            for p in self._procs.values():
                p.join(timeout=max(0.1, deadline - time.monotonic()))
            for p in self._procs.values():
                if p.is_alive():  # stuck in a dead server's call: last resort
                    p.terminate()
                    p.join(timeout=5)
        try:
            self._close_local()
        except Exception:
            pass

    def _close_local(self) -> None:
        obj, self._obj = self._obj, None
        if obj is not None:
            obj.close()

    def __enter__(self) -> "WorkerPool[S]":
        return self

    def __exit__(self, exc_type: object, *exc: object) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()
