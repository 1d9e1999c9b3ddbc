"""``aisc replay``: a recording published again on its keys, as if the robot were live.

As Player's readlog driver does for a log, a replay stands in for the server: it announces
the recorded server's liveliness tokens (``@server`` and every device of the recorded world
info), answers ``sim/req/info`` (in real-time mode, since a recording cannot be stepped),
``sim/req/map`` and each device's ``req/geom`` with the recorded replies, refuses what it
cannot do (reset, odometry, motor power) with an Ack naming the file, and publishes every
recorded sample on its key with the bytes it had. So PlayerClient, its proxies, ``aisc echo``
and ``aisc view`` connect to it as to aisd. Commands and step requests in the recording are
inputs to a server and are not published unless asked (``inputs=True``).

Timing: ``wall`` keeps the recorded arrival times (log_time); ``sim`` paces by the world's
simulated time, each step's samples going out together with its frame (the natural pace of
a lockstep recording, whose wall times are those of a world run as fast as the CPU allows);
``auto`` picks ``sim`` for a lockstep recording and ``wall`` otherwise. ``speed`` N plays N
times faster; 0 plays as fast as the subscribers take it.

As ``ros2 bag play`` does: ``start_s`` skips the first seconds of play time (the replies
recorded before it still answer requests), ``topics`` publishes only the keys matching one of
its key expressions (``pioneer/sonar/0``, ``sim/*``, ``**/data``), and ``loop`` plays the
recording again from its start (or ``start_s``) until stopped.
"""

from __future__ import annotations

import re
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import msgpack

from ais.client.bus import Bus, Publisher
from ais.client.tools.mcapfile import KIND_REPLY, Recorded, RecordingError, RecordingInfo, read_recording
from ais.proto import Ack, KeyLayout, decode, encode
from ais.proto.sim import TimeMode, WorldInfo

ClockMode = Literal["auto", "wall", "sim"]


def _frame_time(payload: bytes) -> float | None:
    try:
        clock = msgpack.unpackb(msgpack.unpackb(payload)["b"]["clock"])
        return float(clock["b"]["time_s"])
    except Exception:
        return None


def timed(records: Iterator[Recorded], mode: Literal["wall", "sim"], frame_key: str) -> Iterator[tuple[float, Recorded]]:
    """(play time [s] from the start, message) for each recorded message, in file order.

    ``sim``: every message up to and including a frame goes out at that frame's simulated
    time; time that runs backwards (a reset) adds nothing.
    """
    if mode == "wall":
        first: int | None = None
        for rec in records:
            first = rec.log_ns if first is None else first
            yield max(0.0, (rec.log_ns - first) / 1e9), rec
        return
    held: list[Recorded] = []
    play, last_sim = 0.0, None
    for rec in records:
        held.append(rec)
        if rec.key == frame_key and rec.kind != KIND_REPLY:
            t = _frame_time(rec.payload)
            if t is not None:
                if last_sim is not None and t > last_sim:
                    play += t - last_sim
                last_sim = t
            for h in held:
                yield play, h
            held.clear()
    for h in held:
        yield play, h


@dataclass
class ReplayPlan:
    """What the first pass over a recording found."""

    info: RecordingInfo
    world: WorldInfo | None
    replies: dict[str, bytes]  # request key -> first recorded reply
    messages: int
    duration_s: float  # [s] play time at speed 1
    clock: Literal["wall", "sim"]


def plan(path: str | Path, clock: ClockMode = "auto") -> ReplayPlan:
    """Read the recording once: its prefix, first replies, world info, length and timing."""
    info = RecordingInfo()
    replies: dict[str, bytes] = {}
    first_log = last_log = None
    for rec in read_recording(path, info=info):
        if rec.kind == KIND_REPLY:
            replies.setdefault(rec.key, rec.payload)
        first_log = rec.log_ns if first_log is None else first_log
        last_log = rec.log_ns
    keys = KeyLayout(info.prefix)
    world = None
    raw = replies.get(keys.sim_req("info"))
    if raw is not None:
        world = decode(raw, WorldInfo, key=f"{path}: {keys.sim_req('info')}")
    if first_log is None:
        raise RecordingError(f"recording {path}: holds no messages")
    mode: Literal["wall", "sim"]
    if clock == "auto":
        mode = "sim" if world is not None and world.mode is TimeMode.LOCKSTEP else "wall"
    elif clock in ("wall", "sim"):
        mode = clock
    else:
        raise ValueError(f"--clock {clock!r}: choose auto, wall or sim")
    duration = 0.0
    messages = 0
    for t, _ in timed(read_recording(path), mode, keys.sim_frame):
        duration, messages = t, messages + 1
    return ReplayPlan(info=info, world=world, replies=replies, messages=messages, duration_s=duration, clock=mode)


def key_matcher(exprs: list[str] | None, prefix: str) -> "re.Pattern[str] | None":
    """A pattern matching the full keys of Zenoh key expressions ``exprs`` (below ``prefix``
    or full; ``*`` one segment, ``**`` any number; a device path means its data key);
    None matches everything."""
    if not exprs:
        return None
    from ais.client.tools.keys import resolve_key

    keys = KeyLayout(prefix)
    alts = []
    for expr in exprs:
        rel = resolve_key(expr, keys, None)
        parts = []
        for seg in f"{prefix}/{rel}".split("/"):
            parts.append("(?:[^/]+(?:/[^/]+)*)?" if seg == "**" else "[^/]+" if seg == "*" else re.escape(seg))
        alts.append("/".join(parts).replace("/(?:[^/]+(?:/[^/]+)*)?", "(?:/[^/]+)*"))
    return re.compile("^(?:" + "|".join(alts) + ")$")


class Replay:
    """Serves one recording on a Bus (normally a router that clients connect to).

    Build it (tokens and queryables are declared at once), then :meth:`run` publishes;
    :meth:`stop` from any thread ends a run. ``on_progress(play_s, duration_s)`` is called
    as the play time advances.
    """

    def __init__(self, path: str | Path, bus: Bus, *, speed: float = 1.0, clock: ClockMode = "auto",
                 inputs: bool = False, start_s: float = 0.0, topics: list[str] | None = None,
                 loop: bool = False) -> None:
        if not speed >= 0:
            raise ValueError(f"--speed {speed!r}: must be >= 0 (0: as fast as possible)")
        if not start_s >= 0:
            raise ValueError(f"--start {start_s!r}: must be >= 0 (seconds of play time to skip)")
        self.path = Path(path)
        self.plan = plan(self.path, clock)
        if self.plan.info.prefix != bus.keys.prefix:
            raise ValueError(
                f"recording {self.path} is under prefix {self.plan.info.prefix!r}, the bus under {bus.keys.prefix!r}"
            )
        self.bus = bus
        self.keys = bus.keys
        self.speed = float(speed)
        self.inputs = inputs
        if start_s >= self.plan.duration_s and start_s > 0:
            raise ValueError(f"--start {start_s:g}: the recording plays {self.plan.duration_s:.1f} s")
        self.start_s = float(start_s)
        self.loop = bool(loop)
        self._match = key_matcher(topics, bus.keys.prefix)
        self.passes = 0
        self._replies = dict(self.plan.replies)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._pubs: dict[str, Publisher] = {}
        self.published = 0
        self._announce()

    # ---- standing in for the server ----------------------------------------------------

    def _announce(self) -> None:
        world = self.plan.world
        if world is not None:
            for robot in world.robots:
                for addr in robot.devices:
                    self.bus.declare_token(self.keys.device_token(addr)[len(self.keys.prefix) + 1:])
        self.bus.serve("**", self._answer)
        self.bus.declare_token("@server")  # last: the stand-in is ready

    def _answer(self, key: str, _payload: bytes) -> bytes:
        with self._lock:
            reply = self._replies.get(key)
        if reply is None:
            return encode(Ack(ok=False, error=f"{key}: a replay of {self.path.name} cannot answer this request"))
        if key == self.keys.sim_req("info"):
            info = decode(reply, WorldInfo, key=key)
            speed = self.speed if self.speed > 0 else info.speed
            return encode(info.model_copy(update={"mode": TimeMode.REALTIME, "speed": speed}))
        return reply

    def _is_input(self, key: str) -> bool:
        return key == self.keys.sim_step or key.endswith("/cmd")

    def _publisher(self, key: str) -> Publisher:
        pub = self._pubs.get(key)
        if pub is None:
            pub = self._pubs[key] = self.bus.publisher(key[len(self.keys.prefix) + 1:])
        return pub

    # ---- playing -------------------------------------------------------------------------

    def wait_for_subscriber(self, timeout_s: float | None = None) -> bool:
        """True once something subscribes under the prefix (None: wait until stop)."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while not self._stop.is_set():
            step = 0.5 if deadline is None else min(0.5, deadline - time.monotonic())
            if step <= 0:
                return False
            if self.bus.wait_for_subscriber("**", timeout_s=step):
                return True
        return False

    def run(self, on_progress: Callable[[float, float], None] | None = None) -> int:
        """Publish the recording with its timing (again and again with ``loop``); returns the
        samples published."""
        while not self._stop.is_set():
            self._one_pass(on_progress)
            self.passes += 1
            if not self.loop:
                break
        return self.published

    def _one_pass(self, on_progress: Callable[[float, float], None] | None) -> None:
        start = time.monotonic()
        speed, skip, match = self.speed, self.start_s, self._match
        last_report = -1.0
        for t, rec in timed(read_recording(self.path), self.plan.clock, self.keys.sim_frame):
            if self._stop.is_set():
                break
            if rec.kind == KIND_REPLY:
                with self._lock:
                    self._replies[rec.key] = rec.payload  # the world after a reset
                continue
            if t < skip:
                continue
            if speed > 0:
                delay = start + (t - skip) / speed - time.monotonic()
                if delay > 0 and self._stop.wait(delay):
                    break
            if not self.inputs and self._is_input(rec.key):
                continue
            if match is not None and not match.match(rec.key):
                continue
            self._publisher(rec.key).put(rec.payload)
            self.published += 1
            if on_progress is not None and t != last_report:
                last_report = t
                on_progress(t, self.plan.duration_s)
        if on_progress is not None:
            on_progress(self.plan.duration_s, self.plan.duration_s)

    def stop(self) -> None:
        """End :meth:`run` and :meth:`wait_for_subscriber` (from any thread)."""
        self._stop.set()
