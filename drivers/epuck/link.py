"""The client side of the e-puck serial protocol: speeds out, proximity, steps and images in.

:meth:`EpuckLink.connect` opens the port (115200 baud), lets the WELCOME greeting go by and
asks for the version until a ``v,`` line answers. Each transaction holds the link's lock
(write, then read the reply), so a polling thread and the host's commands can share it.
With ``binary`` (the default) speeds, proximity, speeds and step counters go as binary
chains, one round trip for everything a control period needs (:meth:`poll`); without it,
the same commands go as ASCII lines. The camera image (-'I', RGB565) is binary only.

Proximity readings stay raw (higher = closer) and become ranges through the robot
description's IR lookup table inverted (:mod:`ais.drivers.ir_table`), the same table the
simulated e-puck reads. Odometry and the measured velocity come from the step counters
(-'Q', int16, unwrapped): -'E' answers the speeds last *commanded*, not measured ones
(gctronic/e-puck-library program/BTcom/BTcom.c: case 'E' sends the ``speedl``/``speedr``
variables that case 'D' stored; case 'Q' sends ``e_get_steps_left/right()``).

BTcom has no framing: a reply is a count of bytes, and a binary chain's answers go out
together once its closing 0 has arrived (BTcom.c: ``e_send_uart1_char(buffer, i)`` after
``while(c)``). A reply cut by a stall leaves its rest in flight, and every later read would
be out of step. So a reply that does not come whole within ``timeout_s``, or bytes waiting
behind a whole one, make the link *resynchronise*: wait until the line has been quiet for
``quiet_s``, drop what came, send a 0 (it ends a binary chain the robot may still be reading;
in ASCII mode BTcom ignores it: only ``c > 0`` starts a line) and an ASCII V, and wait for
the ``v,`` line. The log says so. GCtronic's own driver waits much longer for a reply; the
default ``timeout_s`` of 2 s rides out the sub-second stalls of a Bluetooth link.

A read or write that fails (the port vanished) raises :class:`EpuckLinkLost`; the driver then
reconnects with :meth:`reconnect`.
"""

from __future__ import annotations

import logging
import math
import struct
import threading
import time
from dataclasses import dataclass

import numpy as np
import serial

from ais.drivers.description import RangerSpec
from ais.drivers.epuck import protocol as pr
from ais.drivers.ir_table import distance_from_raw
from ais.drivers.kinematics import clamp_setpoint

log = logging.getLogger("ais.drivers.epuck")


class EpuckError(ConnectionError):
    """The e-puck cannot be reached or answered out of protocol; the message names the port."""


class EpuckLinkLost(EpuckError):
    """The port itself failed (closed, vanished): the link must be opened again."""


@dataclass(frozen=True)
class EpuckReading:
    """One poll: proximity, step counters, wheel speeds and the odometric pose it gives."""

    raw: np.ndarray  # 8 proximity readings [counts]
    ranges_m: np.ndarray  # the same through the lookup table [m]
    steps: tuple[int, int]  # step counters (int16) left, right
    speeds: tuple[int, int]  # wheel speeds last commanded [steps/s] (-'E' is not a measurement)
    pose: tuple[float, float, float]  # odometric x [m], y [m], yaw [rad]
    vx: float  # [m/s] measured: step counts over time
    va: float  # [rad/s] measured: step counts over time


class EpuckLink:
    """One serial connection to an e-puck running SerCom/BTcom."""

    def __init__(self, port: str, *, baud: int = pr.BAUD, wheel_radius_m: float = 0.0205, axle_m: float = 0.052,
                 ir: RangerSpec | None = None, binary: bool = True, timeout_s: float = 2.0, tries: int = 5,
                 quiet_s: float = 0.25) -> None:
        self.port = str(port)
        self.baud = int(baud)
        self.wheel_radius_m = float(wheel_radius_m)
        self.axle_m = float(axle_m)
        self.ir = ir
        self.binary = bool(binary)
        self.timeout_s = float(timeout_s)
        self.tries = int(tries)
        self.version = ""
        self.quiet_s = float(quiet_s)
        self.short_replies = 0  # transactions whose reply did not come whole (resynchronised)
        self.resyncs = 0  # resynchronisations that worked
        self.stale_bytes = 0  # bytes dropped while resynchronising
        self._ser: serial.Serial | None = None
        self._lock = threading.RLock()
        self._last_steps: tuple[int, int] | None = None
        self._last_t: float | None = None
        self._pose = [0.0, 0.0, 0.0]

    @property
    def is_open(self) -> bool:
        """Whether the port is open (it is closed after a lost link until :meth:`reconnect`)."""
        return self._ser is not None

    # ---- connection ---------------------------------------------------------------------

    def connect(self) -> str:
        """Open the port and wait for the robot to answer V; returns its version text."""
        try:
            self._ser = serial.Serial(self.port, self.baud, timeout=self.timeout_s, write_timeout=2.0)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise EpuckError(f"epuck: cannot open serial port {self.port}: {exc}") from None
        t0 = time.monotonic()
        for _ in range(self.tries):
            try:
                with self._lock:
                    # A 0 ends a binary chain the robot may be in; a lone CR any half line.
                    self._write(b"\x00\rV\r")
                    line = self._read_line_starting("v,", deadline=time.monotonic() + self.timeout_s)
            except EpuckLinkLost:
                self.close(stop=False)
                raise
            except EpuckError:
                line = None
            if line is not None:
                self.version = line[2:].strip()
                self._ser.reset_input_buffer()
                log.info("epuck: connected on %s (%s)", self.port, self.version)
                return self.version
        self.close(stop=False)
        raise EpuckError(
            f"epuck: no answer from an e-puck on {self.port} at {self.baud} baud ({self.tries} version requests"
            f" over {time.monotonic() - t0:.1f} s): is it on, paired and running the SerCom/BTcom firmware?"
        )

    def reconnect(self) -> str:
        """Drop the port (no word to the robot) and connect again; EpuckError if it does not answer."""
        self.close(stop=False)
        return self.connect()

    def _port(self) -> serial.Serial:
        if self._ser is None:
            raise EpuckLinkLost(f"serial link {self.port} is closed")
        return self._ser

    def _write(self, data: bytes) -> None:
        ser = self._port()
        try:
            ser.write(data)
        except (serial.SerialException, OSError, TypeError, AttributeError) as exc:
            raise EpuckLinkLost(f"serial link {self.port} failed: writing: {exc}") from None

    def _read(self, n: int) -> bytes:
        ser = self._port()
        try:
            return ser.read(n)
        except (serial.SerialException, OSError, TypeError, AttributeError) as exc:
            raise EpuckLinkLost(f"serial link {self.port} failed: reading: {exc}") from None

    def _waiting(self) -> int:
        try:
            return self._port().in_waiting
        except (serial.SerialException, OSError, TypeError, AttributeError) as exc:
            raise EpuckLinkLost(f"serial link {self.port} failed: {exc}") from None

    def _read_exact(self, n: int) -> bytes:
        data = self._read(n)
        if len(data) != n:
            self.short_replies += 1
            self._resync(f"{len(data)} of {n} reply bytes came within {self.timeout_s:g} s")
            raise EpuckError(f"epuck: {self.port} sent {len(data)} of {n} reply bytes within {self.timeout_s:g} s"
                             " (resynchronised)")
        return data

    def _check_in_step(self) -> None:
        """After a whole reply nothing should follow it: bytes behind it mean the replies and
        the reads are out of step (the tail of an earlier reply came late)."""
        n = self._waiting()
        if n:
            self._resync(f"{n} bytes were waiting behind a whole reply")
            raise EpuckError(f"epuck: {self.port} sent {n} bytes more than asked for (resynchronised)")

    def _drain(self, limit_s: float) -> int:
        """Read until the line has been quiet for quiet_s (at most limit_s); the bytes dropped."""
        ser = self._port()
        dropped, t_end = 0, time.monotonic() + limit_s
        old = ser.timeout
        try:
            ser.timeout = self.quiet_s
            while time.monotonic() < t_end:
                chunk = ser.read(4096)
                if not chunk:
                    break
                dropped += len(chunk)
        except (serial.SerialException, OSError, TypeError, AttributeError) as exc:
            raise EpuckLinkLost(f"serial link {self.port} failed: reading: {exc}") from None
        finally:
            if self._ser is not None:
                self._ser.timeout = old
        return dropped

    def _resync(self, why: str) -> None:
        """Bring replies and reads back in step (see the module's doc); EpuckError if the robot
        does not answer V."""
        t0 = time.monotonic()
        dropped = self._drain(4 * self.timeout_s)
        for _ in range(2):
            self._write(b"\x00\rV\r")
            line = self._read_line_starting("v,", deadline=time.monotonic() + self.timeout_s, anywhere=True)
            if line is not None:
                dropped += self._drain(self.quiet_s * 2)  # anything after the version line
                self.resyncs += 1
                self.stale_bytes += dropped
                log.warning("epuck: resynchronised with %s after a cut reply (%s; %d stale bytes dropped,"
                            " %.2f s)", self.port, why, dropped, time.monotonic() - t0)
                return
            dropped += self._drain(self.timeout_s)
        self.stale_bytes += dropped
        log.warning("epuck: %s: %s; no answer to V while resynchronising (%d bytes dropped)", self.port, why, dropped)
        raise EpuckError(f"epuck: {self.port} is out of step ({why}) and did not answer V")

    def _read_line_starting(self, prefix: str, *, deadline: float, anywhere: bool = False) -> str | None:
        ser = self._port()
        while time.monotonic() < deadline:
            try:
                raw = ser.readline()
            except (serial.SerialException, OSError, TypeError, AttributeError) as exc:
                raise EpuckLinkLost(f"serial link {self.port} failed: reading: {exc}") from None
            if not raw:
                continue
            line = raw.decode("ascii", "replace").strip("\r\n\x0c\x07 ")
            if anywhere and prefix in line:  # stale binary bytes may sit in front of it
                return line[line.index(prefix):]
            if line.startswith(prefix):
                return line
            if line.startswith("z,") and not anywhere:
                raise EpuckError(f"epuck: {self.port} refused the command: {line!r}")
        return None

    def _ascii(self, cmd: str, letter: str, count: int) -> list[int]:
        with self._lock:
            self._write((cmd + "\r").encode("ascii"))
            line = self._read_line_starting(letter.lower(), deadline=time.monotonic() + self.timeout_s)
        if line is None:
            self.short_replies += 1
            raise EpuckError(f"epuck: no '{letter.lower()}' reply to {cmd!r} on {self.port}")
        return pr.parse_reply(line, letter, count)

    def _chain(self, commands: list[tuple[str, tuple[int, ...]]], reply_len: int) -> bytes:
        with self._lock:
            self._write(pr.encode_chain(*commands))
            if not reply_len:
                return b""
            data = self._read_exact(reply_len)
            self._check_in_step()
            return data

    # ---- commands -----------------------------------------------------------------------

    def wheel_steps(self, v_mps: float, w_radps: float) -> tuple[int, int]:
        """(left, right) [steps/s] for a body velocity, bounded to +-1000 each (ValueError if
        not finite). The e-puck's clamp is per wheel: the body's speeds are not bounded first."""
        v, w = clamp_setpoint(v_mps, w_radps, who="epuck")
        return pr.wheel_steps(v, w, wheel_radius_m=self.wheel_radius_m, axle_m=self.axle_m)

    def set_speed(self, v_mps: float, w_radps: float) -> tuple[int, int]:
        """Send the wheel speeds for (v, w); returns them [steps/s]."""
        left, right = self.wheel_steps(v_mps, w_radps)
        if self.binary:
            self._chain([("D", (left, right))], 0)
        else:
            self._ascii(f"D,{left},{right}", "D", 0)
        return left, right

    def stop(self) -> None:
        """Both wheels to 0."""
        if self.binary:
            self._chain([("D", (0, 0))], 0)
        else:
            self._ascii("S", "S", 0)

    def proximity(self) -> np.ndarray:
        """The 8 raw proximity readings (higher = closer)."""
        if self.binary:
            return np.array(struct.unpack("<8h", self._chain([("N", ())], 16)), dtype=np.float64)
        return np.array(self._ascii("N", "N", pr.PROX_COUNT), dtype=np.float64)

    def ranges(self, raw: np.ndarray) -> np.ndarray:
        """Ranges [m] of raw readings through the description's lookup table."""
        if self.ir is None:
            raise ValueError("epuck link: no IR array in the robot description to turn raw readings into ranges")
        return distance_from_raw(self.ir, raw)

    def speeds(self) -> tuple[int, int]:
        """Wheel speeds [steps/s] as the robot reports them."""
        if self.binary:
            return struct.unpack("<hh", self._chain([("E", ())], 4))
        left, right = self._ascii("E", "E", 2)
        return left, right

    def step_counts(self) -> tuple[int, int]:
        """The step counters (int16)."""
        if self.binary:
            return struct.unpack("<hh", self._chain([("Q", ())], 4))
        left, right = self._ascii("Q", "Q", 2)
        return left, right

    def image(self) -> np.ndarray:
        """One camera image as (H, W, 3) uint8 RGB (binary -'I', RGB565)."""
        with self._lock:
            self._write(pr.encode_chain(("I", ())))
            mode, w, h = self._read_exact(3)
            if mode != pr.IMAGE_MODE_RGB565:
                self._resync(f"image mode {mode} where RGB565 (1) was expected")
                raise EpuckError(f"epuck: {self.port} sent image mode {mode}; only RGB565 (1) is understood")
            raw = self._read_exact(2 * w * h)
            self._check_in_step()
        return pr.rgb_from_565(raw, w, h)

    def poll(self, speed: tuple[float, float] | None = None) -> EpuckReading:
        """Proximity, step counters and speeds in one round trip (binary), and the odometry
        they give; ``speed`` (v [m/s], w [rad/s]) is sent first in the same chain."""
        if self.binary:
            cmds: list[tuple[str, tuple[int, ...]]] = [] if speed is None else [("D", self.wheel_steps(*speed))]
            data = self._chain(cmds + [("N", ()), ("Q", ()), ("E", ())], 16 + 4 + 4)
            vals = struct.unpack("<8h2h2h", data)
            raw = np.array(vals[:8], dtype=np.float64)
            steps, speeds = (vals[8], vals[9]), (vals[10], vals[11])
        else:
            if speed is not None:
                self.set_speed(*speed)
            raw = self.proximity()
            steps, speeds = self.step_counts(), self.speeds()
        v, w, pose = self._integrate(steps, time.monotonic())
        rng = self.ranges(raw) if self.ir is not None else np.zeros(0)
        return EpuckReading(raw=raw, ranges_m=rng, steps=steps, speeds=speeds, pose=pose, vx=v, va=w)

    def _integrate(self, steps: tuple[int, int], t: float) -> tuple[float, float, tuple[float, float, float]]:
        """Pose from the step counters, and the velocity they measured since the last poll."""
        v = w = 0.0
        if self._last_steps is not None and self._last_t is not None:
            per = pr.STEP_RAD * self.wheel_radius_m
            dl = (((steps[0] - self._last_steps[0] + 0x8000) & 0xFFFF) - 0x8000) * per
            dr = (((steps[1] - self._last_steps[1] + 0x8000) & 0xFFFF) - 0x8000) * per
            ds, da = 0.5 * (dl + dr), (dr - dl) / self.axle_m
            x, y, a = self._pose
            mid = a + 0.5 * da  # the chord of the arc points at the mid heading
            self._pose = [x + ds * math.cos(mid), y + ds * math.sin(mid), math.remainder(a + da, 2 * math.pi)]
            dt = t - self._last_t
            if dt > 1e-3:
                v, w = ds / dt, da / dt
        self._last_steps, self._last_t = steps, t
        return v, w, (self._pose[0], self._pose[1], self._pose[2])

    def set_odometry(self, x: float, y: float, yaw: float) -> None:
        """Make the odometric pose read (x, y, yaw) from now on."""
        self._pose = [float(x), float(y), float(yaw)]

    def close(self, *, stop: bool = True) -> None:
        """Stop the wheels (best effort) and release the port (safe to call twice)."""
        if self._ser is None:
            return
        if stop:
            try:
                with self._lock:
                    self.stop()
            except (EpuckError, serial.SerialException, OSError) as exc:
                log.warning("epuck: stopping the robot on %s: %s", self.port, exc)
        ser, self._ser = self._ser, None
        try:
            ser.close()
        except (serial.SerialException, OSError):
            pass
