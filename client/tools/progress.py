"""A rich progress bar with an ETA on stderr, for the long commands (off with --json or
when stderr is not a terminal)."""

from __future__ import annotations

import sys
from typing import Any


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

    def update(self, done: float, detail: str = "") -> None:
        """Move the bar to ``done``."""
        if self._progress is not None:
            self._progress.update(self._task, completed=done, detail=detail)

    def close(self) -> None:
        """Stop drawing (idempotent)."""
        if self._progress is not None:
            self._progress.stop()
            self._progress = None

    def __enter__(self) -> "Bar":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
