"""The Zenoh transport: PlayerClient's link to an aisd server anywhere on the network.

The transport opens a Zenoh session in client mode, announces the client (a liveliness token
with its id and a label naming the program), waits (bounded) for the server's token, and
subscribes to the server's frames (``sim/frame``): one sample per world step holding its
clock tick and the data of every device. A lockstep step is one sample each way: a StepReq
carrying the held commands, the Frame that answers it.

Channels, not Python callbacks: a callback takes the GIL on Zenoh's network thread for every
sample and must then wake the reading thread; a channel is filled without Python and wakes
the reader once. A small watchdog thread bounds every wait: it drops a session-local empty
sample into the frame ring when a wait outlives ``timeout_s`` or the server's token goes.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TypeVar

import zenoh
from pydantic import BaseModel

from ais.client.errors import RequestFailed, ServerLost, ServerNotFound, ServerTimeout
from ais.client.transport import FrameData, OnBad
from ais.proto import DecodeError, DeviceAddr, KeyLayout, decode, encode
from ais.proto.sim import Clock, Frame, step_payload
from ais.proto.transport import config_file_in_use, open_session, session_config

M = TypeVar("M", bound=BaseModel)

_BLOCK = zenoh.CongestionControl.BLOCK
_FRAME_RING = 64  # frames kept for read(); older ones are of no use to anybody
_LOCAL = zenoh.Locality.SESSION_LOCAL


def _wire(cmd: bytes | BaseModel) -> bytes:
    """A command's payload (a message is encoded here, where it leaves the process)."""
    return cmd if isinstance(cmd, (bytes, bytearray)) else encode(cmd)


class ZenohTransport:
    """A Zenoh session to the aisd at ``connect`` under ``keys``; see the module docstring.

    Raises ServerNotFound if the session cannot open or no server announces itself within
    ``timeout_s``. ``spin_s``: in lockstep, how long a step polls for the answering frame
    (yielding the CPU between polls) before it blocks; 0 always blocks.
    """

    def __init__(
        self,
        connect: Sequence[str],
        keys: KeyLayout,
        *,
        client_id: str,
        label: str,
        timeout_s: float,
        spin_s: float,
        on_bad: OnBad,
        config_file: str | Path | None = None,
        env_config: bool = True,
    ) -> None:
        self.keys = keys
        self.timeout_s = timeout_s
        self.spin_s = spin_s
        self.endpoints = list(connect)
        self.where = ", ".join(self.endpoints)
        self._on_bad = on_bad
        self._server_up = threading.Event()
        self._lost = False
        self._wait: tuple[int, float] | None = None  # (id, monotonic start) of the blocked wait
        self._waits = 0
        self._timed_out = 0  # id of the last wait the watchdog gave up on
        self._pubs: dict[str, zenoh.Publisher] = {}
        self.express_commands = True  # real time: a command goes out at once; the client sets it
        self._closed = False
        self._watchdog: threading.Thread | None = None
        self._frame_sub: zenoh.Subscriber | None = None
        self._token_sub = self._client_token = None
        deadline = time.monotonic() + timeout_s
        try:
            # The file in use, for other sessions of this program (a recorder's) to use it too.
            self.config_file: Path | None = config_file_in_use(config_file, use_env=env_config)
            conf = session_config(mode="client", connect=self.endpoints, config_file=self.config_file, use_env=False)
            self.session = open_session(conf)
        except ConnectionError as exc:
            raise ServerNotFound(f"no aisd server at {self.where}: {exc}") from None
        self.client_id = client_id
        try:
            self._connect(deadline, label)
        except BaseException:
            self.close()
            raise

    # ---- connection ---------------------------------------------------------------------

    def _connect(self, deadline: float, label: str) -> None:
        s, k = self.session, self.keys
        self._client_token = s.liveliness().declare_token(k.client_token(self.client_id, label))
        self._token_sub = s.liveliness().declare_subscriber(
            k.server_token, zenoh.handlers.Callback(self._on_token, indirect=False), history=True
        )
        if not self._server_up.wait(max(0.0, deadline - time.monotonic())):
            raise ServerNotFound(
                f"no aisd server at {self.where}: the endpoint answers but no server announced"
                f" '{k.server_token}' within {self.timeout_s:g} s (wrong --prefix, or access control"
                " hides it from this user?)"
            )
        self._frame_sub = s.declare_subscriber(k.sim_frame, zenoh.handlers.RingChannel(_FRAME_RING))
        self._watchdog = threading.Thread(target=self._watch, name="aisc-watchdog", daemon=True)
        self._watchdog.start()
        self._step_pub = self.publisher(k.sim_step, express=True)

    def publisher(self, key: str, *, express: bool = True) -> zenoh.Publisher:
        """The publisher of ``key`` (declared once). One priority for commands and step
        requests, so the server gets them in send order."""
        pub = self._pubs.get(key)
        if pub is None:
            pub = self.session.declare_publisher(key, congestion_control=_BLOCK, express=express)
            self._pubs[key] = pub
        return pub

    def _on_token(self, sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.PUT:
            self._server_up.set()
        else:
            self._lost = True
            self._poke()

    def _poke(self) -> None:
        """Wake a blocked wait with an empty, session-local sample in the frame ring."""
        try:
            self.session.put(self.keys.sim_frame, b"", allowed_destination=_LOCAL)
        except Exception:
            pass  # closing: nobody is waiting

    def _watch(self) -> None:
        """Bound every blocking wait by timeout_s (checks a few times a second)."""
        period = min(0.05, self.timeout_s / 10)
        while not self._closed:
            time.sleep(period)
            wait = self._wait
            if wait is not None and time.monotonic() - wait[1] > self.timeout_s and self._timed_out != wait[0]:
                self._timed_out = wait[0]
                self._poke()

    def raise_if_broken(self) -> None:
        """Raise ServerLost once the server's liveliness token has gone."""
        if self._lost:
            raise ServerLost(f"aisd server at {self.where} went away (its liveliness token was dropped), or this"
                             " client's own link to it was lost (no answer for the 10 s lease: a stopped"
                             " process or a broken network)")

    # ---- frames -------------------------------------------------------------------------

    def _decode_frame(self, payload: bytes) -> FrameData | None:
        """A frame and its clock, or None (counted) if either does not decode."""
        try:
            frame = decode(payload, Frame, key=self.keys.sim_frame)
            return FrameData(decode(frame.clock, Clock, key=f"{self.keys.sim_frame} (its clock)"), frame.data)
        except DecodeError as exc:
            self._on_bad(exc)
            return None

    def _poll_frame(self, spin_s: float) -> FrameData | None:
        """Poll for a valid frame for up to ``spin_s``, yielding the CPU between polls.

        Why: a lockstep answer comes within a few hundred microseconds, and a thread that
        blocks that long lets its vCPU idle, after which the client's code runs on cold
        caches (docs/benchmarks.md, "Polling"). The yield keeps Zenoh's network threads, and
        the server, running on this CPU.
        """
        try_recv, clock, yield_cpu = self._frame_sub.try_recv, time.perf_counter, os.sched_yield  # type: ignore[union-attr]
        until = clock() + spin_s
        while clock() < until:
            sample = try_recv()
            if sample is None:
                yield_cpu()
                continue
            payload = sample.payload.to_bytes()
            if payload and (got := self._decode_frame(payload)) is not None:
                return got
            self.raise_if_broken()
        return None

    def next_frame(self, what: str) -> FrameData:
        """Block for the next valid frame; raise ServerTimeout/ServerLost."""
        recv = self._frame_sub.recv  # type: ignore[union-attr]
        self._waits += 1
        me = self._waits
        self._wait = (me, time.monotonic())
        try:
            while True:
                self.raise_if_broken()
                payload = recv().payload.to_bytes()
                if not payload:  # the watchdog's or the token's poke
                    self.raise_if_broken()
                    if self._timed_out == me:
                        raise ServerTimeout(
                            f"aisd server at {self.where} stopped answering: no {what} within {self.timeout_s:g} s"
                        )
                    continue
                got = self._decode_frame(payload)
                if got is not None:
                    return got
        finally:
            self._wait = None

    def step(self, step_id: int, commands: dict[str, bytes | BaseModel], grant: bytes) -> FrameData:
        """Put one StepReq (attached: the grant) and wait for the frame answering it."""
        wire = {path: _wire(cmd) for path, cmd in commands.items()}
        self._step_pub.put(step_payload(step_id, wire), attachment=grant)
        what = f"frame for step request {step_id}"
        spin = self.spin_s
        while True:
            got = self._poll_frame(spin) if spin > 0 else None
            if got is None:
                got = self.next_frame(what)
            if got.clock.step_id == step_id:
                return got

    def frames(self) -> list[FrameData]:
        """Every valid frame waiting in the ring, oldest first."""
        out: list[FrameData] = []
        try_recv = self._frame_sub.try_recv  # type: ignore[union-attr]
        while (sample := try_recv()) is not None:
            payload = sample.payload.to_bytes()
            if payload and (got := self._decode_frame(payload)) is not None:
                out.append(got)
        return out

    def drain(self) -> None:
        """Drop what the ring holds."""
        while self._frame_sub.try_recv() is not None:  # type: ignore[union-attr]
            pass

    def decode_data(self, data: bytes, msg_type: type[M], where: str) -> M:
        """Validate a device's payload as it came over the wire."""
        return decode(data, msg_type, key=where)

    # ---- commands and requests ----------------------------------------------------------

    def put_command(self, key: str, payload: bytes | BaseModel, grant: bytes) -> None:
        """Put a command (attached: the grant)."""
        self.publisher(key, express=self.express_commands).put(_wire(payload), attachment=grant)

    def request(self, key: str, payload: bytes, timeout_s: float, grant: bytes = b"") -> bytes:
        """A get on ``key`` (attached: the grant, if any): the first reply's payload."""
        for reply in self.session.get(key, payload=payload, timeout=timeout_s, attachment=grant or None):
            if reply.ok is None:
                raise RequestFailed(f"{key}: {reply.err.payload.to_string()}")
            return reply.ok.payload.to_bytes()
        self.raise_if_broken()
        raise ServerTimeout(f"no reply to '{key}' from aisd server at {self.where} within {timeout_s:g} s"
                            " (a server with access control answers nothing to a request this user may not make:"
                            " deploy/security.md)")

    def devices(self) -> list[DeviceAddr]:
        """Every device the server announces (its liveliness tokens)."""
        found: set[DeviceAddr] = set()
        for reply in self.session.liveliness().get(self.keys.device_tokens, timeout=self.timeout_s):
            if reply.ok is None:
                continue
            try:
                addr, _ = self.keys.parse_device_key(str(reply.ok.key_expr))
            except ValueError:
                continue  # a token we do not understand is not a device we can use
            found.add(addr)
        return list(found)

    # ---- closing ------------------------------------------------------------------------

    def close(self) -> None:
        """Undeclare subscribers, publishers and the token; close the session."""
        if self._closed:
            return
        self._closed = True
        for obj in [self._frame_sub, self._token_sub, *self._pubs.values(), self._client_token]:
            if obj is not None:
                try:
                    obj.undeclare()
                except Exception:
                    pass  # closing anyway
        self._pubs.clear()
        if self._watchdog is not None:
            self._watchdog.join(timeout=1.0)
        self.session.close()
