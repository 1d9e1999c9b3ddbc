"""The shared harness of the performance scripts: machine reference, rounds, JSON, ``--quick``.

Every script in bench/perf imports it as ``from harness import ...``: run as ``python
bench/perf/X.py`` (from any directory) the script's own folder is ``sys.path[0]``.

- :func:`cpu_reference`: a fixed pure-Python loop, timed: how fast this machine runs right
  now. The loop is the one every benchmark of docs/benchmarks.md printed (0.75-0.80 ms on the
  2-vCPU VM when it is quiet), so figures of different days stay comparable.
- :func:`interleave`: the parts of a comparison take turns, one round of each after the
  other (a shared VM's speed drifts from minute to minute, so two parts run far apart compare
  the machine, not the code); :func:`ratios` takes their ratio per round, and the median.
- :func:`add_options` gives a script ``--quick`` (tiny sizes, one round: it ends in seconds;
  tests/bench runs every script so, so none can rot) and ``--json [FILE]`` (the run's
  :class:`Record`: script, args, date, the reference and load average at start and end,
  per-round values, ratios and results; ``-`` or no value: one line on standard output,
  after the human-readable table).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from collections.abc import Callable, Mapping
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, TypeVar

T = TypeVar("T")

#: The keys of every record (tests/bench checks them).
RECORD_KEYS = ("script", "args", "date", "quick", "start", "end", "rounds", "ratios", "results")


def cpu_reference(n: int = 30) -> float:
    """[s] median time of a fixed pure-Python loop: how fast this machine runs right now.

    On a shared VM it moves by up to 2x from one second to the next, and the parts measured
    beside it move with it.
    """
    per = []
    for _ in range(n):
        t0 = time.perf_counter()
        _reference_round()
        per.append(time.perf_counter() - t0)
    return statistics.median(per)


def _reference_round() -> int:
    """One round of the reference loop (a call costs well under 0.1 % of it)."""
    acc = 0
    for i in range(20000):
        acc += i * i
    return acc


def _loop_seconds(seconds: float) -> int:
    """Rounds of the reference loop done in ``seconds`` of wall time (a worker process's job)."""
    end, k = time.perf_counter() + seconds, 0
    while time.perf_counter() < end:
        _reference_round()
        k += 1
    return k


def pair_scaling(seconds: float = 3.0) -> float:
    """How much more two CPU-bound processes do at once than one alone: this machine's own
    ceiling for a 1 -> 2 worker speed-up.

    Runs the reference loop for ``seconds`` in one process, then in two at once (spawned,
    like the worker pools), and returns the pair's rounds over the one's. On this project's VM
    it moved between about 1.2 and 2.0 within an hour (23 December: one busy vCPU ran the
    loop in 40-44 ms a million steps, two busy ones in about 70 ms each).
    """
    import multiprocessing as mp

    with mp.get_context("spawn").Pool(2) as pool:
        pool.map(_loop_seconds, [0.05, 0.05])  # both workers started before timing
        one = pool.apply(_loop_seconds, (seconds,))
        two = sum(pool.map(_loop_seconds, [seconds, seconds]))
    return two / one if one else float("nan")


def machine() -> dict[str, Any]:
    """The machine now: CPUs, load average (1, 5, 15 min) and the reference loop [s]."""
    return {"cpus": os.cpu_count(), "loadavg": list(os.getloadavg()), "reference_s": cpu_reference()}


def machine_line(m: dict[str, Any]) -> str:
    """``machine()`` as the scripts print it."""
    la = m["loadavg"]
    return f"load average {la[0]:.2f} {la[1]:.2f} {la[2]:.2f}, reference loop {m['reference_s'] * 1e3:.2f} ms"


def add_options(ap: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the harness's ``--quick`` and ``--json [FILE]`` to a script's parser."""
    ap.add_argument("--quick", action="store_true",
                    help="tiny sizes and one round, seconds in all: a smoke test, not a measurement")
    ap.add_argument("--json", nargs="?", const="-", default=None, metavar="FILE",
                    help="write the run's record (args, machine, rounds, ratios, results) as JSON to FILE;"
                         " '-' or no FILE: one line on standard output, last")
    return ap


def apply_quick(args: argparse.Namespace, **sizes: Any) -> argparse.Namespace:
    """With ``--quick``, set the given options to their tiny sizes (whatever was given)."""
    if getattr(args, "quick", False):
        for name, value in sizes.items():
            setattr(args, name, value)
    return args


def interleave(parts: Mapping[str, Callable[[], T]], rounds: int, *, alternate: bool = False,
               each: Callable[[int, dict[str, T]], None] | None = None) -> list[dict[str, T]]:
    """Run every part once per round, one after the other; one ``{part: value}`` per round.

    ``alternate``: odd rounds run the parts in reverse order, so no part always runs first.
    ``each(k, row)`` is called after round k (0-based), e.g. to print it as it comes.
    """
    out: list[dict[str, T]] = []
    names = list(parts)
    for k in range(rounds):
        order = names[::-1] if alternate and k % 2 else names
        row = {name: parts[name]() for name in order}
        row = {name: row[name] for name in names}  # the parts' own order, whatever ran first
        out.append(row)
        if each is not None:
            each(k, row)
    return out


def ratios(a: list[float], b: list[float]) -> tuple[list[float], float]:
    """b / a per round and their median (NaN without rounds)."""
    per = [y / x for x, y in zip(a, b)]
    return per, statistics.median(per) if per else float("nan")


class Record:
    """What a run measured, for ``--json``: made at the start, written by :meth:`finish`."""

    def __init__(self, script: str, args: argparse.Namespace) -> None:
        self.script = Path(script).name
        self._cwd = Path.cwd()  # a relative --json FILE is the caller's, even if the script changes directory
        self.args = {k: v for k, v in vars(args).items() if not k.startswith("_")}
        self.date = datetime.now(timezone.utc).isoformat(timespec="seconds")
        self.start = machine()
        self.rounds: list[dict[str, Any]] = []
        self.ratios: dict[str, dict[str, Any]] = {}
        self.results: dict[str, Any] = {}

    def ratio(self, name: str, a: list[float], b: list[float]) -> float:
        """Keep b / a per round under ``name``; returns their median."""
        per, med = ratios(a, b)
        self.ratios[name] = {"per_round": per, "median": med}
        return med

    def as_dict(self, end: dict[str, Any] | None = None) -> dict[str, Any]:
        """The record as a JSON-able dict (``end``: the machine at the end)."""
        return {"script": self.script, "args": self.args, "date": self.date, "quick": bool(self.args.get("quick")),
                "start": self.start, "end": end if end is not None else machine(), "rounds": self.rounds,
                "ratios": self.ratios, "results": self.results}

    def finish(self, target: str | None) -> None:
        """Write the record to ``target`` (a path, or ``-`` for standard output); None: nothing."""
        if target is None:
            return
        text = json.dumps(self.as_dict(), default=_plain)
        if target == "-":
            print(text, flush=True)
        else:
            (self._cwd / target).write_text(text + "\n")
            print(f"record: {target}", file=sys.stderr)


def _plain(x: Any) -> Any:
    """JSON for what json does not know: paths as text, numpy numbers as numbers."""
    if hasattr(x, "tolist"):
        return x.tolist()
    if hasattr(x, "__dict__"):
        return vars(x)
    return str(x)
