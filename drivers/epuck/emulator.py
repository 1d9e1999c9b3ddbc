"""The robot side of the e-puck serial protocol on a pseudo-terminal.

Greets with the SerCom WELCOME lines when it starts (a pty has no connect event, and
pyserial flushes what is waiting when it opens a port, so drivers never depend on it), answers ASCII lines and binary chains (see
``protocol``) from a :class:`~ais.drivers.robot_backend.RobotBackend`, and advances the
backend every ``tick_s`` of wall time. The step counters count the commanded steps (the
e-puck's wheels are stepper motors: there are no encoders, so a blocked robot counts on) and
wrap as int16. -'I' sends the backend's camera image resized to ``image_px`` (the e-puck's
default 40 x 40). An unknown binary command (whose argument length is unknown) makes the rest
of its chain be skipped up to the 0x00 that ends it. A 0 byte outside a chain is ignored, as
BTcom.c's main loop only starts an ASCII line on ``c > 0`` (gctronic/e-puck-library
program/BTcom/BTcom.c). -'E' answers the speeds last commanded (BTcom.c keeps ``speedl`` and
``speedr`` as 'D' set them); the firmware has no watchdog, so the wheels keep the last speed
whatever happens to the link.

Faults for tests: :meth:`cut_next_reply` sends half of the next reply, then holds the line
(everything it would send waits, in order) for ``stall_s``, as a Bluetooth link stalls;
:meth:`stall_link` holds it with no reply pending.
"""

from __future__ import annotations

import logging
import struct
import threading
import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from ais.drivers.epuck import protocol as pr
from ais.drivers.hardware import EmulatedFirmware
from ais.drivers.robot_backend import RobotBackend
from ais.drivers.serial_pty import PtyPort

log = logging.getLogger("ais.drivers.epuck")


@dataclass
class EpuckEmulatorStats:
    """What the emulated e-puck has received."""

    ascii: dict[str, int] = field(default_factory=dict)  # letter -> lines answered
    binary: dict[str, int] = field(default_factory=dict)  # letter -> binary commands run
    not_found: int = 0  # ASCII lines answered with z
    skipped_chains: int = 0  # binary chains cut short by an unknown command
    ticks: int = 0


def _wrap16(v: float) -> int:
    return ((int(round(v)) + 0x8000) & 0xFFFF) - 0x8000


class EpuckEmulator(EmulatedFirmware):
    """An emulated e-puck serving one pty; ``path`` is the port a driver opens."""

    def __init__(self, backend: RobotBackend, *, port: PtyPort | None = None, tick_s: float = 0.1,
                 image_px: tuple[int, int] = pr.DEFAULT_IMAGE_PX) -> None:
        super().__init__(backend, port, tick_s, "epuck-emulator")
        self.tick_s = float(tick_s)
        self.image_px = (int(image_px[0]), int(image_px[1]))
        pr.image_header(*self.image_px)  # refuses a size the header cannot carry
        self.stats = EpuckEmulatorStats()
        drive = backend.description.drive
        self._per_step_m = pr.STEP_RAD * drive.wheel_radius_m
        self.speeds = (0, 0)  # [steps/s] left, right
        self._counts = [0.0, 0.0]
        self._t_last: float | None = None  # wall time the body and counters were advanced to
        self.frozen = False  # tests: the robot's clock stands still (nothing moves or counts)
        self._line = bytearray()
        self._bin_active = False
        self._bin_skip = False
        self._bin_cmd: str | None = None
        self._bin_args = bytearray()
        self._cut: float | None = None  # stall [s] after half of the next reply
        self._held: bytearray | None = None  # what waits while the line is held
        self.cuts = 0  # replies cut so far

    def _greet(self) -> None:
        """Render the first image (its kernels compile or load too), then SerCom's WELCOME lines."""
        self.backend.camera_image()
        self.port.write(pr.WELCOME.encode("ascii"))

    def cut_next_reply(self, stall_s: float = 0.7) -> None:
        """Send half of the next reply, then nothing for ``stall_s``, then the rest and
        whatever else was answered meanwhile."""
        with self._cond:
            self._cut = float(stall_s)

    def stall_link(self, seconds: float) -> None:
        """Hold the line both ways for ``seconds``: nothing read, everything to send waits;
        the robot's clock runs on (its wheels keep their speeds: it has no watchdog)."""
        with self._cond:
            self._loop.hold_reads(float(seconds))
            self._hold(float(seconds))

    def _hold(self, seconds: float) -> None:
        if self._held is None:
            self._held = bytearray()
            timer = threading.Timer(seconds, self._release)
            timer.daemon = True
            timer.start()

    def _release(self) -> None:
        with self._cond:
            data, self._held = self._held, None
            if data and not self.port.closed:
                try:
                    self.port.write(bytes(data))
                except OSError:
                    pass
            self._cond.notify_all()

    def _send(self, out: bytes) -> None:
        if self._held is not None:
            self._held += out
            return
        if self._cut is not None and len(out) > 1:
            half = len(out) // 2
            self.port.write(out[:half])
            self.cuts += 1
            self._hold(self._cut)
            self._cut = None
            self._held += out[half:]  # type: ignore[operator]
            return
        self.port.write(out)

    @property
    def step_counts(self) -> tuple[int, int]:
        """The step counters as the robot reports them (int16)."""
        return _wrap16(self._counts[0]), _wrap16(self._counts[1])

    # ---- bytes in -----------------------------------------------------------------------

    def _on_bytes(self, data: bytes) -> None:
        with self._cond:
            out = bytearray()
            for b in data:
                self._feed(b, out)
            if out:
                self._send(bytes(out))
            self._cond.notify_all()

    def _feed(self, b: int, out: bytearray) -> None:
        if self._bin_active:
            self._feed_binary(b, out)
        elif b >= 0x80 and not self._line:
            self._bin_active = True
            self._feed_binary(b, out)
        elif b == 0:
            pass  # BTcom.c: neither c < 0 (binary) nor c > 0 (a line): nothing happens
        elif b in (0x0D, 0x0A):
            if self._line:
                line = self._line.decode("ascii", "replace")
                self._line.clear()
                out += (self._ascii(line) + "\r\n").encode("ascii")
        else:
            self._line.append(b)

    def _feed_binary(self, b: int, out: bytearray) -> None:
        if self._bin_skip:
            if b == 0:
                self._bin_skip = self._bin_active = False
            return
        if self._bin_cmd is None:
            if b == 0:
                self._bin_active = False  # the chain is over: back to ASCII lines
                return
            letter = pr.bin_letter(b)
            if b < 0x80 or letter not in pr.BIN_ARGS:
                self.stats.skipped_chains += 1
                self._bin_skip = True
                return
            self._bin_cmd = letter
            self._bin_args.clear()
        else:
            self._bin_args.append(b)
        if len(self._bin_args) == pr.BIN_ARGS[self._bin_cmd]:
            letter, self._bin_cmd = self._bin_cmd, None
            self.stats.binary[letter] = self.stats.binary.get(letter, 0) + 1
            out += self._binary(letter, bytes(self._bin_args))

    # ---- commands -----------------------------------------------------------------------

    def _catch_up(self) -> None:
        # Steppers count continuously: body and counters advance to now, not tick by tick,
        # so counts read between ticks (and velocities measured from them) are not quantised.
        now = time.monotonic()
        if self._t_last is not None and not self.frozen:
            dt = now - self._t_last
            if dt > 0.0:
                self.backend.advance(dt)
                self._counts[0] += self.speeds[0] * dt
                self._counts[1] += self.speeds[1] * dt
        self._t_last = now

    def _set_speeds(self, left: int, right: int) -> None:
        self._catch_up()  # the old speeds up to now
        self.speeds = (pr.clamp_steps(left), pr.clamp_steps(right))
        self.backend.set_wheels(self.speeds[0] * self._per_step_m, self.speeds[1] * self._per_step_m)

    def _prox(self) -> list[int]:
        raw = self.backend.read().ir_raw
        if raw is None:
            return [0] * pr.PROX_COUNT
        vals = [int(round(float(v))) for v in raw[: pr.PROX_COUNT]]
        return vals + [0] * (pr.PROX_COUNT - len(vals))

    def _image(self) -> bytes:
        w, h = self.image_px
        img = self.backend.camera_image()
        if img is None:
            img = np.zeros((h, w, 3), np.uint8)
        elif img.shape[:2] != (h, w):
            img = cv2.resize(img, (w, h), interpolation=cv2.INTER_NEAREST)
        return pr.image_header(w, h) + pr.rgb_to_565(img)

    def _ascii(self, line: str) -> str:
        try:
            letter, args = pr.parse_ascii(line)
        except ValueError:
            self.stats.not_found += 1
            return pr.NOT_FOUND
        reply: str | None = None
        if letter == "D" and len(args) == 2:
            self._set_speeds(args[0], args[1])
            reply = "d"
        elif letter == "N" and not args:
            reply = "n," + ",".join(map(str, self._prox()))
        elif letter == "E" and not args:
            reply = f"e,{self.speeds[0]},{self.speeds[1]}"
        elif letter == "Q" and not args:
            self._catch_up()
            ql, qr = self.step_counts
            reply = f"q,{ql},{qr}"
        elif letter == "S" and not args:
            self._set_speeds(0, 0)
            reply = "s"
        elif letter == "V":
            reply = "v," + pr.VERSION_TEXT
        if reply is None:
            self.stats.not_found += 1
            return pr.NOT_FOUND
        self.stats.ascii[letter] = self.stats.ascii.get(letter, 0) + 1
        return reply

    def _binary(self, letter: str, args: bytes) -> bytes:
        if letter == "D":
            self._set_speeds(*struct.unpack("<hh", args))
            return b""
        if letter == "S":
            self._set_speeds(0, 0)
            return b""
        if letter == "N":
            return struct.pack(f"<{pr.PROX_COUNT}h", *[max(-0x8000, min(0x7FFF, v)) for v in self._prox()])
        if letter == "E":
            return struct.pack("<hh", *self.speeds)
        if letter == "Q":
            self._catch_up()
            return struct.pack("<hh", *self.step_counts)
        return self._image()  # "I"

    # ---- the robot's clock --------------------------------------------------------------

    def _on_tick(self) -> None:
        with self._cond:
            self._catch_up()
            self.stats.ticks += 1
            self._cond.notify_all()
