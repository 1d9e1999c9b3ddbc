"""The worker pool: one object per process reused, order kept, errors and deaths reported."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest

from ais.client.worker_pool import TaskFailed, WorkerDied, WorkerPool


class Counter:
    """A worker object: counts its tasks; closing it leaves a file named by its pid."""

    def __init__(self, mark_dir: str = "", fail: bool = False) -> None:
        if fail:
            raise ValueError("no server for this world")
        self.mark_dir = mark_dir
        self.n = 0

    def close(self) -> None:
        if self.mark_dir:
            Path(self.mark_dir, f"closed-{os.getpid()}").write_text(str(self.n))


def count(obj: Counter, item: int) -> tuple[int, int, int]:
    obj.n += 1
    time.sleep(0.01 * (item % 3))  # finish out of order
    return item, os.getpid(), obj.n


def fail_on_3(obj: Counter, item: int) -> int:
    if item == 3:
        raise KeyError(f"item {item}")
    return item


def die_on_2(obj: Counter, item: int) -> int:
    if item == 2:
        os.kill(os.getpid(), signal.SIGKILL)
    time.sleep(0.5)
    return item


def sleep_s(obj: Counter, seconds: float) -> float:
    time.sleep(seconds)
    return seconds


def test_in_order_with_one_object_per_process_closed_at_its_end(tmp_path: Path) -> None:
    with WorkerPool(2, Counter, (str(tmp_path),)) as pool:
        assert not pool.in_process
        got = list(pool.imap(count, range(12)))
        assert [g[0] for g in got] == list(range(12))
        by_pid: dict[int, list[int]] = {}
        for _, pid, n in got:
            by_pid.setdefault(pid, []).append(n)
        assert os.getpid() not in by_pid and 1 <= len(by_pid) <= 2
        assert all(sorted(ns) == list(range(1, len(ns) + 1)) for ns in by_pid.values())  # reused, never remade
        seen = sorted(i for i, _ in pool.unordered(lambda_free_identity, range(7), in_flight=2))
        assert seen == list(range(7))
    closed = {int(p.name.split("-")[1]): int(p.read_text()) for p in tmp_path.glob("closed-*")}
    assert set(closed) >= set(by_pid)  # every worker closed its object when it ended


def lambda_free_identity(obj: Counter, item: int) -> int:
    return item


def test_one_worker_runs_here_and_raises_as_the_task_raised(tmp_path: Path) -> None:
    pool = WorkerPool(1, Counter, (str(tmp_path),))
    with pytest.raises(KeyError):
        with pool:
            assert pool.in_process
            assert [(i, pid) for i, pid, _ in pool.imap(count, range(3))] == [(i, os.getpid()) for i in range(3)]
            list(pool.imap(fail_on_3, range(5)))
    assert (tmp_path / f"closed-{os.getpid()}").exists()


def test_a_task_error_names_the_task_with_the_workers_traceback() -> None:
    with pytest.raises(TaskFailed) as info:
        with WorkerPool(2, Counter) as pool:
            list(pool.imap(fail_on_3, range(6)))
    exc = info.value
    assert exc.item == 3 and not exc.starting and isinstance(exc.error, KeyError)
    assert exc.reason == "KeyError: 'item 3'" and "fail_on_3" in exc.remote_traceback


def test_an_object_that_cannot_be_made_fails_its_first_task_as_starting() -> None:
    with pytest.raises(TaskFailed) as info:
        with WorkerPool(2, Counter, ("", True)) as pool:
            list(pool.unordered(count, range(4)))
    assert info.value.starting and info.value.reason == "ValueError: no server for this world"


def test_a_worker_that_dies_is_reported_with_its_exit_code() -> None:
    with pytest.raises(WorkerDied) as info:
        with WorkerPool(2, Counter) as pool:
            list(pool.unordered(die_on_2, range(6), in_flight=4))
    assert info.value.exit_code == -signal.SIGKILL


def test_abort_drops_queued_tasks_and_ends_running_ones_after_the_grace() -> None:
    pool = WorkerPool(2, Counter, grace_s=1.0)
    it = pool.unordered(sleep_s, [0.0, 60.0, 60.0, 60.0, 60.0])
    assert next(it) == (0.0, 0.0)
    t0 = time.monotonic()
    pool.abort()
    assert time.monotonic() - t0 < 10  # not the 60 s tasks, nor the queued ones
    # The executor's thread reaps its workers too: is_alive() may read True for a moment.
    deadline = time.monotonic() + 5
    while any(p.is_alive() for p in pool._procs.values()) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(p.is_alive() for p in pool._procs.values())
