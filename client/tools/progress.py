"""A rich progress bar with an ETA on stderr, for the long commands (off with --json or
when stderr is not a terminal)."""

from __future__ import annotations

import sys
from typing import Any

_LIVE: list["Bar"] = []  # bars drawing now, newest last


class Bar:
    """One bar: ``update(done)`` of ``total``; a context manager that stops it."""

    def __init__(self, description: str, total: float, *, enabled: bool | None = None, unit: str = "") -> None:
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self._progress: Any = None
        if not self.enabled:
            return
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TaskProgressColumn, TextColumn, TimeElapsedColumn, TimeRemainingColumn

        self._progress = Progress(
            TextColumn("{task.description}"), BarColumn(), TaskProgressColumn(),
            TextColumn("{task.fields[detail]}"), TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
            console=Console(stderr=True), transient=False,
        )
        self._task = self._progress.add_task(description, total=max(total, 1e-9), detail="")
        self._unit = unit
        self._progress.start()
        _LIVE.append(self)

    def update(self, done: float, detail: str = "") -> None:
        """Move the bar to ``done``."""
        if self._progress is not None:
            self._progress.update(self._task, completed=done, detail=detail)

    def close(self) -> None:
        """Stop drawing (idempotent)."""
        if self._progress is not None:
            self._progress.stop()
            self._progress = None
            if self in _LIVE:
                _LIVE.remove(self)

    def print(self, line: str) -> None:
        """Print ``line`` above the bar (the bar redraws below it)."""
        if self._progress is not None:
            self._progress.console.print(line, markup=False, highlight=False, soft_wrap=True)

    def __enter__(self) -> "Bar":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def say(line: str) -> None:
    """Print a line of a command's output: on stdout, or, while a bar draws on the same
    terminal, above the bar (a plain write would land after the bar's text, mid-line)."""
    if _LIVE and sys.stdout.isatty():
        _LIVE[-1].print(line)
        return
    sys.stdout.write(line + "\n")
    sys.stdout.flush()
