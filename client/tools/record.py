"""``aisc record``: every sample under the prefix into an MCAP file, on a thread of its own.

The file holds the wire bytes and, beside them, the trial in Foxglove's schemas (``format``
``both``, the default; ``foxglove`` or ``wire`` for one of the two: ``mcapfile``).

The recorder subscribes to ``<prefix>/**`` (so the server also puts the per-device keys and
the tick, which it skips while nobody listens), writes each sample's bytes as received, and
asks the server for its world info, map and device geometries at the start and after every
reset (a frame with seq 0), so that a replay can answer those requests and a viewer can draw
the world. Liveliness tokens (``@dev``, ``@server``) are not samples: a replay rebuilds them
from the recorded world info.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from pathlib import Path

import msgpack

from ais.client.bus import Bus, RawSample, Subscription
from ais.client.errors import ClientError
from ais.client.tools.mcapfile import KIND_REPLY, RecordingWriter
from ais.proto import DecodeError, Interface, decode, encode
from ais.proto.position2d import GeomReq
from ais.proto.ranger import RangerGeomReq
from ais.proto.sim import InfoReq, MapReq, WorldInfo

log = logging.getLogger("ais.client.tools")


def frame_seq(payload: bytes) -> int | None:
    """The world step (seq) of a Frame payload, without validating the rest (None if bad)."""
    try:
        clock = msgpack.unpackb(msgpack.unpackb(payload)["b"]["clock"])
        return int(clock["b"]["seq"])
    except Exception:
        return None


class Recorder:
    """Records a Bus's prefix into ``out`` until :meth:`stop`; a context manager.

    ``on_sample(sample)`` (optional) is called after each sample is written (progress).
    """

    def __init__(self, bus: Bus, out: str | Path, *, source: str = "",
                 on_sample: Callable[[RawSample], None] | None = None, format: str = "both") -> None:
        self.bus = bus
        self.keys = bus.keys
        self.writer = RecordingWriter(out, prefix=bus.keys.prefix, source=source, format=format)
        self._on_sample = on_sample
        self._sub: Subscription = bus.subscribe("**")
        self._frame_key = self.keys.sim_frame
        self._stop = threading.Event()
        self._cond = threading.Condition()
        self.last_seq: int | None = None
        self.frames = 0
        self.notes: list[str] = []  # requests the server did not answer
        self._snapshot_due = True
        self.snapshot_done = threading.Event()  # set after the first snapshot (answered or not)
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="aisc-record", daemon=True)
        self._thread.start()

    # ---- the world's description ---------------------------------------------------------

    def _ask(self, rel: str, payload: bytes) -> bytes | None:
        try:
            reply = self.bus.request(rel, payload)
        except (ClientError, ValueError) as exc:
            note = f"{self.bus.key(rel)}: {exc}"
            if note not in self.notes:
                self.notes.append(note)
                log.warning("not recorded: %s", note)
            return None
        self.writer.add(self.bus.key(rel), reply, time.time_ns(), kind=KIND_REPLY)
        return reply

    def snapshot(self) -> None:
        """Ask for and record the world info, map and every device's geometry now."""
        raw = self._ask("sim/req/info", encode(InfoReq()))
        if raw is None:
            return
        self._ask("sim/req/map", encode(MapReq()))
        try:
            info = decode(raw, WorldInfo, key=self.bus.key("sim/req/info"))
        except DecodeError as exc:  # recorded as it came; without it no device geometry is asked
            self.notes.append(f"device geometry: {exc}")
            log.warning("not recorded: device geometry: %s", exc)
            return
        for robot in info.robots:
            for addr in robot.devices:
                rel = self.keys.req(addr, "geom")[len(self.keys.prefix) + 1:]
                if addr.interface is Interface.POSITION2D:
                    self._ask(rel, encode(GeomReq()))
                elif addr.interface in (Interface.SONAR, Interface.IR):
                    self._ask(rel, encode(RangerGeomReq()))

    # ---- the loop ------------------------------------------------------------------------

    def _run(self) -> None:
        try:
            while True:
                if self._snapshot_due:
                    self._snapshot_due = False
                    self.snapshot()
                    self.snapshot_done.set()
                stopping = self._stop.is_set()
                sample = self._sub.try_recv() if stopping else self._sub.recv(0.05)
                if sample is None:
                    if stopping:
                        return  # stop asked and nothing left in the channel
                    continue
                self.writer.add(sample.key, sample.payload, sample.time_ns, sample.publish_ns)
                if sample.key == self._frame_key:
                    seq = frame_seq(sample.payload)
                    if seq == 0:
                        self._snapshot_due = True  # a reset: the world may have changed
                    with self._cond:
                        self.frames += 1
                        self.last_seq = seq
                        self._cond.notify_all()
                if self._on_sample is not None:
                    self._on_sample(sample)
        except BaseException as exc:  # reported by stop(); the thread must not die silently
            self._error = exc
            with self._cond:
                self._cond.notify_all()

    def wait_for_seq(self, seq: int, timeout_s: float = 10.0) -> bool:
        """True once the newest recorded frame is of world step ``seq`` or later (bounded
        wait; in real time the world goes on after the client's last read)."""
        with self._cond:
            return self._cond.wait_for(
                lambda: (self.last_seq is not None and self.last_seq >= seq) or self._error is not None, timeout_s)

    def stop(self) -> None:
        """Drain what has arrived, finish the file, undeclare the subscription."""
        self._stop.set()
        self._thread.join()
        self._sub.close()
        self.writer.finish()
        if self._error is not None:
            raise RuntimeError(f"recording {self.writer.path} failed: {self._error}") from self._error

    def __enter__(self) -> "Recorder":
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
