"""A pseudo-terminal standing in for a robot's serial port, and the loop an emulator runs on it.

The emulator holds the master side; a driver opens the slave path (``/dev/pts/N``) as it
would open ``/dev/ttyUSB0``. The slave is put in raw mode at once and its descriptor kept
open, so bytes never echo back and the master never sees EIO while no driver has the port
open (between a driver's close and the next open).
"""

from __future__ import annotations

import os
import select
import termios
import threading
import time
import tty
from collections.abc import Callable


class PtyPort:
    """One pty pair: ``path`` for the driver, ``read``/``write`` on the master for the robot."""

    def __init__(self) -> None:
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)
        self.path = os.ttyname(self._slave)
        self._wake_r, self._wake_w = os.pipe()
        self._wlock = threading.Lock()
        self.closed = False

    def write(self, data: bytes) -> None:
        """Send bytes to the driver (whole, even when the pty buffer is briefly full)."""
        with self._wlock:
            view = memoryview(data)
            while view:
                n = os.write(self.master, view)
                view = view[n:]

    def read(self, timeout_s: float) -> bytes | None:
        """Bytes the driver sent, waiting at most timeout_s; b'' on timeout, None once woken to stop."""
        r, _, _ = select.select([self.master, self._wake_r], [], [], max(0.0, timeout_s))
        if self._wake_r in r:
            return None
        if self.master in r:
            try:
                return os.read(self.master, 4096)
            except OSError:  # the pty is going away
                return None
        return b""

    def wake(self) -> None:
        """Make a blocked :meth:`read` return None (to stop the loop)."""
        try:
            os.write(self._wake_w, b"x")
        except OSError:
            pass

    def close(self) -> None:
        """Close both sides."""
        if self.closed:
            return
        self.closed = True
        for fd in (self.master, self._slave, self._wake_r, self._wake_w):
            try:
                os.close(fd)
            except OSError:
                pass


class TickLoop:
    """Runs ``on_bytes`` for everything read and ``on_tick`` every ``period_s`` of wall time.

    Ticks keep a fixed schedule (a late tick does not shift the ones after it; after a long
    stall the schedule restarts from now rather than bursting).
    """

    def __init__(self, port: PtyPort, period_s: float, on_bytes: Callable[[bytes], None],
                 on_tick: Callable[[], None], name: str) -> None:
        self.port = port
        self.period_s = float(period_s)
        self._on_bytes, self._on_tick = on_bytes, on_tick
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self.error: BaseException | None = None
        self._hold_until = 0.0  # monotonic time until which nothing is read (a stalled line)

    def hold_reads(self, seconds: float) -> None:
        """Read nothing for ``seconds`` (the driver's bytes wait in the pty), ticking on: a
        stalled line in front of a robot whose clock keeps running."""
        self._hold_until = time.monotonic() + float(seconds)

    @property
    def holding(self) -> bool:
        """Whether reads are held now."""
        return time.monotonic() < self._hold_until

    def start(self) -> None:
        """Start the loop thread."""
        self._thread.start()

    def _run(self) -> None:
        try:
            nxt = time.monotonic() + self.period_s
            while not self._stop.is_set():
                if self.holding:
                    if self._stop.wait(max(0.0, min(nxt, self._hold_until) - time.monotonic())):
                        return
                    data = b""
                else:
                    data = self.port.read(nxt - time.monotonic())
                if data is None:
                    return
                if data:
                    self._on_bytes(data)
                now = time.monotonic()
                if now >= nxt:
                    self._on_tick()
                    nxt += self.period_s
                    if now - nxt > 5 * self.period_s:
                        nxt = now + self.period_s
        except BaseException as exc:  # kept for whoever joins the loop
            self.error = exc
            raise

    def stop(self) -> None:
        """Stop the loop and wait for its thread."""
        self._stop.set()
        self.port.wake()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=5.0)


_SPEEDS = {getattr(termios, f"B{b}"): b for b in (1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200, 230400)
           if hasattr(termios, f"B{b}")}


def line_baud(port: PtyPort) -> int | None:
    """The baud rate the driver's side of ``port`` is set to now (what the driver's
    tcsetattr asked for: a pty keeps it, so an emulator can refuse a mismatched rate), or
    None if it is not a standard rate or the pty is closed."""
    try:
        return _SPEEDS.get(termios.tcgetattr(port._slave)[4])
    except (termios.error, OSError):
        return None
