"""SIGTERM and SIGHUP end an ``aisc`` command as Ctrl-C does: the robot is told to stop first.

Python turns SIGINT into KeyboardInterrupt; a service manager's SIGTERM and a closed
terminal's SIGHUP would otherwise kill the process on the spot and leave a real-time robot
driving at its last set-point. Inside :func:`stop_on_signals` they raise :class:`Interrupted`
(a KeyboardInterrupt), so every ``finally`` that stops the robot and closes the session runs.
A process started with SIGINT ignored (a background job of a non-interactive shell, nohup)
would not even see Ctrl-C or ``kill -INT``; inside the block SIGINT raises KeyboardInterrupt
whatever disposition was inherited.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager

SIGNALS = tuple(s for s in (getattr(signal, "SIGTERM", None), getattr(signal, "SIGHUP", None)) if s is not None)


class Interrupted(KeyboardInterrupt):
    """A stop signal arrived; ``signum`` is which (exit with ``128 + signum``, as a shell does)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def exit_code(exc: KeyboardInterrupt) -> int:
    """128 + the signal number: 130 for Ctrl-C, 143 for SIGTERM, 129 for SIGHUP."""
    return 128 + (exc.signum if isinstance(exc, Interrupted) else signal.SIGINT)


@contextmanager
def stop_on_signals() -> Iterator[None]:
    """Within the block, SIGTERM and SIGHUP raise Interrupted in the main thread (once: a
    second one while the robot is being stopped is ignored, so the stop is not cut short),
    and SIGINT raises KeyboardInterrupt even if the process inherited it ignored."""

    def on_signal(signum: int, _frame: object) -> None:
        for s in SIGNALS:
            signal.signal(s, signal.SIG_IGN)
        raise Interrupted(signum)

    previous = {s: signal.signal(s, on_signal) for s in SIGNALS}
    if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
        previous[signal.SIGINT] = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
