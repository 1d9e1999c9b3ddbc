"""PlayerClient: one connection to an aisd server, as libplayerc++'s PlayerClient is.

The client opens a Zenoh session in client mode, waits (bounded) for the server's liveliness
token and its world info, and subscribes to the server's frames (``sim/frame``): one sample
per world step holding its clock tick and the data of every device, the same payloads the
server puts on the per-device keys. :meth:`PlayerClient.read` takes the newest frame (real
time) or the frame that answers its step request (lockstep) and decodes the data of the
devices that proxies asked for, so after ``read()`` every proxy shows the same step. In
lockstep a step is one sample each way: the StepReq carries the commands held since the last
step, the Frame carries the whole step back.

Channels, not Python callbacks: a callback takes the GIL on Zenoh's network thread for every
sample and must then wake the reading thread; a channel is filled without Python and wakes
the reader once. A small watchdog thread bounds every wait: it drops a session-local empty
sample into the frame ring when a wait outlives ``timeout_s`` or the server's token goes.

    with PlayerClient("tcp/127.0.0.1:7447") as client:
        pos = Position2dProxy(client, robot="pioneer")
        for _ in range(100):
            client.read()
            pos.set_speed(0.2, 0.0)
"""

from __future__ import annotations

import logging
import os
import random
import re
import socket
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TypeVar

import zenoh
from pydantic import BaseModel

from ais.client.errors import (
    ControlHeld,
    RequestFailed,
    SchemaMismatch,
    ServerLost,
    ServerNotFound,
    ServerTimeout,
    UnknownDevice,
)
from ais.proto import SCHEMA_VERSION, Ack, DecodeError, DeviceAddr, KeyLayout, decode, encode
from ais.proto.codec import peek_type
from ais.proto.control import ControlReq, ControlState
from ais.proto.sim import (
    Clock,
    Frame,
    InfoReq,
    MapReq,
    ResetReq,
    ResetTaskReq,
    ServerStats,
    StatsReq,
    TaskState,
    TimeMode,
    WorldInfo,
    WorldMap,
    step_payload,
)
from ais.proto.transport import DEFAULT_CONNECT, config_file_in_use, open_session, session_config

M = TypeVar("M", bound=BaseModel)


def client_label() -> str:
    """What this client announces itself as: program, pid and host, as one key segment."""
    prog = os.path.basename(sys.argv[0] or "python") or "python"
    raw = f"{prog}-{os.getpid()}@{socket.gethostname()}"
    return re.sub(r"[^A-Za-z0-9_.@\-]", "_", raw)[:80]

_BLOCK = zenoh.CongestionControl.BLOCK
_FRAME_RING = 64  # frames kept for read(); older ones are of no use to anybody
LOCKSTEP_SPIN_S = 0.002  # [s] default: how long a lockstep read() polls before a blocking wait
_LOCAL = zenoh.Locality.SESSION_LOCAL
log = logging.getLogger("ais.client")


class PlayerClient:
    """A connection to one aisd server (``connect`` endpoint, key ``prefix``).

    Raises ServerNotFound if no server answers within ``timeout_s`` (saying why a refused
    connection may have failed: nothing listening, TLS, authentication), SchemaMismatch if its
    WorldInfo speaks another wire schema version. ``config_file``: a Zenoh JSON5 file laid
    under the options, as ``aisd serve --config`` takes (TLS, user/password); None takes the
    file named by ``$ZENOH_CONFIG`` if set, unless ``env_config`` is False (see
    ais.proto.transport for the precedence). ``spin_s``: in lockstep, how long read() polls
    for the answering frame (yielding the CPU between polls) before it blocks; 0 always blocks.

    A frame that does not decode (another sender's, another version's, garbage) is counted
    in ``decode_errors`` and ``bad_frames`` (per kind), logged once per kind, and skipped.
    """

    def __init__(
        self,
        connect: str | Sequence[str] = DEFAULT_CONNECT,
        *,
        prefix: str = "ais",
        timeout_s: float = 5.0,
        config_file: str | Path | None = None,
        spin_s: float = LOCKSTEP_SPIN_S,
        env_config: bool = True,
    ) -> None:
        if not timeout_s > 0:
            raise ValueError(f"timeout_s {timeout_s!r}: must be > 0")
        if not spin_s >= 0:
            raise ValueError(f"spin_s {spin_s!r}: must be >= 0")
        self.spin_s = float(spin_s)
        self.keys = KeyLayout(prefix)
        self.timeout_s = float(timeout_s)
        self.endpoints = [connect] if isinstance(connect, str) else list(connect)
        self._where = ", ".join(self.endpoints)
        # device path -> (data key, type, where a bad payload is said to be)
        self._wanted: dict[str, tuple[str, type[BaseModel], str]] = {}
        self._view: dict[str, BaseModel] = {}  # data key -> what proxies read, set by read()/reset()
        self._clock: Clock | None = None  # the clock of that frame
        self._server_up = threading.Event()
        self._lost = False
        self._wait: tuple[int, float] | None = None  # (id, monotonic start) of the blocked wait
        self._waits = 0
        self._timed_out = 0  # id of the last wait the watchdog gave up on
        self.decode_errors = 0  # payloads from the server that failed to decode
        self.bad_frames: dict[str, int] = {}  # frames (or data in them) that failed, per kind
        self._pubs: dict[str, zenoh.Publisher] = {}
        self._pending: dict[str, tuple[str, bytes]] = {}  # lockstep: cmd key -> (device path, payload)
        self._cmd_paths: dict[str, str] = {}  # cmd key -> device path
        self._closed = False
        self._step_id = random.SystemRandom().randrange(1, 2**31)  # distinct from other clients'
        self._commanded: set[str] = set()  # device paths this client has sent commands to
        self._others: dict[str, str] = {}  # of those, the ones another client held at the last read
        self._granted: dict[str, int] = {}  # device path -> server step its take_control was granted at
        self._watchdog: threading.Thread | None = None
        deadline = time.monotonic() + self.timeout_s
        try:
            # The file in use, for other sessions of this program (a recorder's) to use it too.
            self.config_file: Path | None = config_file_in_use(config_file, use_env=env_config)
            conf = session_config(mode="client", connect=self.endpoints, config_file=self.config_file, use_env=False)
            self._session = open_session(conf)
        except ConnectionError as exc:
            raise ServerNotFound(f"no aisd server at {self._where}: {exc}") from None
        # Who this client is to the server: every command and step carries the id, and the
        # token (id and a label naming the program) says it is still there.
        self.client_id = str(self._session.zid())
        self._cid = self.client_id.encode()
        try:
            self._connect(deadline)
        except BaseException:
            self.close()
            raise

    # ---- connection ---------------------------------------------------------------------

    def _connect(self, deadline: float) -> None:
        s, k = self._session, self.keys
        self._client_token = s.liveliness().declare_token(k.client_token(self.client_id, client_label()))
        self._token_sub = s.liveliness().declare_subscriber(
            k.server_token, zenoh.handlers.Callback(self._on_token, indirect=False), history=True
        )
        if not self._server_up.wait(max(0.0, deadline - time.monotonic())):
            raise ServerNotFound(
                f"no aisd server at {self._where}: the endpoint answers but no server announced"
                f" '{k.server_token}' within {self.timeout_s:g} s (wrong --prefix, or access control"
                " hides it from this user?)"
            )
        self._frame_sub = s.declare_subscriber(k.sim_frame, zenoh.handlers.RingChannel(_FRAME_RING))
        self._watchdog = threading.Thread(target=self._watch, name="aisc-watchdog", daemon=True)
        self._watchdog.start()
        try:
            self._info = self.request(k.sim_req("info"), InfoReq(), WorldInfo, timeout_s=deadline - time.monotonic())
        except ServerTimeout as exc:
            raise ServerNotFound(f"no aisd server at {self._where}: {exc}") from None
        self._step_pub = self._publisher(k.sim_step, express=True)

    def _publisher(self, key: str, *, express: bool) -> zenoh.Publisher:
        # One priority for commands and step requests, so the server gets them in send order.
        pub = self._pubs.get(key)
        if pub is None:
            pub = self._session.declare_publisher(key, congestion_control=_BLOCK, express=express)
            self._pubs[key] = pub
        return pub

    def _on_token(self, sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.PUT:
            self._server_up.set()
        else:
            self._lost = True
            self._poke()

    def _poke(self) -> None:
        """Wake a blocked read() with an empty, session-local sample in the frame ring."""
        try:
            self._session.put(self.keys.sim_frame, b"", allowed_destination=_LOCAL)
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

    # ---- receiving ----------------------------------------------------------------------

    def _decode_frame(self, payload: bytes) -> tuple[Clock, Frame] | None:
        """A frame and its clock, or None (counted) if either does not decode."""
        try:
            frame = decode(payload, Frame, key=self.keys.sim_frame)
            return decode(frame.clock, Clock, key=f"{self.keys.sim_frame} (its clock)"), frame
        except DecodeError as exc:
            self._bad(exc)
            return None

    def _poll_frame(self, spin_s: float) -> tuple[Clock, Frame] | None:
        """Poll for a valid frame for up to ``spin_s``, yielding the CPU between polls.

        Why: a lockstep answer comes within a few hundred microseconds, and a thread that
        blocks that long lets its vCPU idle, after which the client's code runs on cold
        caches (docs/benchmarks.md, "Polling"). The yield keeps Zenoh's network threads, and
        the server, running on this CPU.
        """
        try_recv, clock, yield_cpu = self._frame_sub.try_recv, time.perf_counter, os.sched_yield
        until = clock() + spin_s
        while clock() < until:
            sample = try_recv()
            if sample is None:
                yield_cpu()
                continue
            payload = sample.payload.to_bytes()
            if payload and (got := self._decode_frame(payload)) is not None:
                return got
            self._raise_if_broken()
        return None

    def _next_frame(self, what: str) -> tuple[Clock, Frame]:
        """Block for the next valid frame; raise ServerTimeout/ServerLost/SchemaMismatch."""
        recv = self._frame_sub.recv
        self._waits += 1
        me = self._waits
        self._wait = (me, time.monotonic())
        try:
            while True:
                self._raise_if_broken()
                payload = recv().payload.to_bytes()
                if not payload:  # the watchdog's or the token's poke
                    self._raise_if_broken()
                    if self._timed_out == me:
                        raise ServerTimeout(
                            f"aisd server at {self._where} stopped answering: no {what} within {self.timeout_s:g} s"
                        )
                    continue
                got = self._decode_frame(payload)
                if got is not None:
                    return got
        finally:
            self._wait = None

    def _bad(self, exc: DecodeError) -> None:
        """Count a frame (or data in one) that did not decode; log the first of each kind.

        Not raised: anybody may put on the frame key (a forged or foreign frame must not end
        this client); a server of another version is found by its WorldInfo at connect.
        """
        self.decode_errors += 1
        kind = f"{exc.key}: {exc.kind}"
        seen = self.bad_frames.get(kind, 0)
        self.bad_frames[kind] = seen + 1
        if not seen:
            log.warning("ignoring %s (later ones of this kind are counted in bad_frames, not logged)", exc)

    def _adopt(self, clock: Clock, frames: Sequence[Frame]) -> None:
        """Make ``clock`` and the newest data of each wanted device in ``frames`` (oldest
        first) the proxies' view; a device a frame does not carry keeps its last value."""
        if len(frames) == 1:
            newest = frames[0].data  # lockstep, and real time at pace: nothing to merge
        else:
            newest = {}
            for frame in frames:
                newest.update(frame.data)
        view, wanted = self._view, self._wanted
        for path, payload in newest.items():
            want = wanted.get(path)
            if want is not None:
                key, msg_type, where = want
                try:
                    view[key] = decode(payload, msg_type, key=where)
                except DecodeError as exc:
                    self._bad(exc)
        self._clock = clock

    def subscribe(self, addr: DeviceAddr, msg_type: type[BaseModel]) -> str:
        """Keep the newest ``msg_type`` data of ``addr`` from each frame; returns its data key."""
        key = self.keys.data(addr)
        path = str(addr)
        self._wanted.setdefault(path, (key, msg_type, f"{self.keys.sim_frame} (data of {path})"))
        return key

    def latest(self, key: str) -> BaseModel | None:
        """The data message on ``key`` in the frame of the last read() (None before any)."""
        return self._view.get(key)

    # ---- the loop verbs ---------------------------------------------------------------

    def read(self) -> None:
        """Return when a fresh data set has arrived; then every proxy shows that step.

        Lockstep: sends a StepReq (with the commands held since the last one) and waits for
        the Frame that answers it. Real time: takes the frames that came since the last
        read(), waiting for the next one if none came. Raises ServerTimeout, ServerLost or
        SchemaMismatch.
        """
        if self._info.mode is TimeMode.LOCKSTEP:
            self._step_id += 1
            sid = self._step_id
            pending, self._pending = self._pending, {}
            self._step_pub.put(step_payload(sid, dict(pending.values())), attachment=self._cid)
            what = f"frame for step request {sid}"
            while True:
                got = self._poll_frame(self.spin_s) if self.spin_s > 0 else None
                clock, frame = got if got is not None else self._next_frame(what)
                if clock.step_id == sid:
                    break
            if clock.refused:
                raise self._held_error(clock, clock.refused)
            self._adopt(clock, (frame,))
            if self._commanded:
                self._check_control(clock)
            return
        frames: list[Frame] = []
        clock: Clock | None = None
        while (sample := self._frame_sub.try_recv()) is not None:
            payload = sample.payload.to_bytes()
            if payload and (got := self._decode_frame(payload)) is not None:
                clock = got[0]
                frames.append(got[1])
        if clock is None:
            clock, frame = self._next_frame("frame")
            frames.append(frame)
        self._adopt(clock, frames)
        if self._commanded:
            self._check_control(clock)
        # A fresh data set means every proxy has data: a device that has not published yet
        # (a real driver's first sample may come late) is waited for, bounded by timeout_s.
        if len(self._view) < len(self._wanted):
            self._wait_first_data()

    def _wait_first_data(self) -> None:
        deadline = time.monotonic() + self.timeout_s
        while len(self._view) < len(self._wanted):
            if time.monotonic() > deadline:  # frames come, but without good data of some device
                missing = ", ".join(p for p, (key, _, _) in self._wanted.items() if key not in self._view)
                raise ServerTimeout(
                    f"aisd server at {self._where}: no valid data of {missing} within {self.timeout_s:g} s"
                )
            clock, frame = self._next_frame("first data of every subscribed device")
            self._adopt(clock, (frame,))

    def _check_control(self, clock: Clock) -> None:
        """Raise ControlHeld if another client holds a device this client commands."""
        me, others = self.client_id, self._others
        others.clear()
        for path in self._commanded:
            holder = clock.control.get(path)
            if holder is not None and holder != me and clock.seq > self._granted.get(path, -1):
                others[path] = holder
        for path, holder in others.items():
            raise self._held_error(clock, f"control of {path} is held by client {holder}; this client's"
                                          " commands to it are refused", path)

    def _held_error(self, clock: Clock, why: str, path: str = "") -> ControlHeld:
        holder = clock.control.get(path) if path else next(iter(clock.control.values()), None)
        return ControlHeld(f"aisd server at {self._where}: {why}", device=path, holder=holder)

    def take_control(self, addr: DeviceAddr) -> ControlState:
        """Take control of a commandable device; ControlHeld names the holder if it is taken."""
        state = self.request(self.keys.req(addr, "control"), ControlReq(client=self.client_id, take=True),
                             ControlState)
        if not state.granted:
            who = f"{state.holder_label} (client {state.holder})" if state.holder_label else f"client {state.holder}"
            raise ControlHeld(f"aisd server at {self._where}: control of {addr} is held by {who}",
                              device=str(addr), holder=state.holder, holder_label=state.holder_label)
        self._commanded.add(str(addr))
        self._others.pop(str(addr), None)
        self._granted[str(addr)] = state.seq  # clocks up to this step still show the old holder
        return state

    def release_control(self, addr: DeviceAddr) -> ControlState:
        """Give up control of a device (the server stops it); other clients may then take it."""
        state = self.request(self.keys.req(addr, "control"), ControlReq(client=self.client_id, take=False),
                             ControlState)
        self._commanded.discard(str(addr))
        return state

    def _raise_if_broken(self) -> None:
        if self._lost:
            raise ServerLost(f"aisd server at {self._where} went away (its liveliness token was dropped)")

    def _mismatch(self, version: int) -> SchemaMismatch:
        return SchemaMismatch(
            f"aisd server at {self._where} speaks wire schema version {version}, this client"
            f" speaks {SCHEMA_VERSION}: upgrade the older of the two",
            server_version=version,
            client_version=SCHEMA_VERSION,
        )

    def reset(self, seed: int | None = None) -> None:
        """Rebuild the world (``seed`` None keeps the server's); proxies then show step 0."""
        while self._frame_sub.try_recv() is not None:
            pass  # older frames are of the old world
        self.request(self.keys.sim_req("reset"), ResetReq(seed=seed), Ack)
        # The server publishes the seq-0 frame before its Ack: it is here already.
        while True:
            clock, frame = self._next_frame("step-0 frame after reset")
            if clock.seq == 0:
                break
        self._view.clear()  # nothing of the old world survives a reset
        self._granted.clear()  # step numbers start again
        self._adopt(clock, (frame,))
        self._info = self.request(self.keys.sim_req("info"), InfoReq(), WorldInfo)

    def reset_task(self) -> WorldInfo:
        """Start the world's task over where the robots stand (the world stays as it is: poses,
        layout, seed, time); returns the world info after it. Afterwards :meth:`task_state`
        shows the new task (real time: the first frame after the reset is taken now)."""
        info = self.request(self.keys.sim_req("reset_task"), ResetTaskReq(), WorldInfo)
        self._info = info
        if info.mode is TimeMode.LOCKSTEP:
            self._clock = None  # the next read()'s frame is the first with the new task state
            return info
        while True:  # frames up to info.seq still carry the old task state
            clock, frame = self._next_frame("frame after the task reset")
            if clock.seq > info.seq:
                break
        self._adopt(clock, (frame,))
        return info

    # ---- requests and world state -----------------------------------------------------

    def request(self, key: str, msg: BaseModel, expect: type[M], *, timeout_s: float | None = None) -> M:
        """Send a request to a queryable and decode its reply as ``expect``.

        An ``Ack`` with ok=False raises RequestFailed; no reply raises ServerTimeout.
        """
        timeout = self.timeout_s if timeout_s is None else max(0.01, timeout_s)
        self._flush()  # commands sent before a request arrive before it
        replies = self._session.get(key, payload=encode(msg), timeout=timeout)
        for reply in replies:
            if reply.ok is None:
                raise RequestFailed(f"{key}: {reply.err.payload.to_string()}")
            return self._reply(reply.ok.payload.to_bytes(), expect, key)
        self._raise_if_broken()
        raise ServerTimeout(f"no reply to '{key}' from aisd server at {self._where} within {timeout:g} s")

    def _reply(self, payload: bytes, expect: type[M], key: str) -> M:
        try:
            msg = decode(payload, expect, key=key)
        except DecodeError as exc:
            if exc.version is not None:
                raise self._mismatch(exc.version) from None
            if expect is not Ack and peek_type(payload) == "ack":
                msg = decode(payload, Ack, key=key)
                raise RequestFailed(f"{key}: {msg.error}") from None
            raise
        if isinstance(msg, Ack) and not msg.ok:
            raise RequestFailed(f"{key}: {msg.error}")
        return msg

    def devices(self) -> list[DeviceAddr]:
        """Every device the server announces (its liveliness tokens), sorted."""
        found: set[DeviceAddr] = set()
        for reply in self._session.liveliness().get(self.keys.device_tokens, timeout=self.timeout_s):
            if reply.ok is None:
                continue
            try:
                addr, _ = self.keys.parse_device_key(str(reply.ok.key_expr))
            except ValueError:
                continue  # a token we do not understand is not a device we can use
            found.add(addr)
        return sorted(found, key=lambda a: (a.robot, a.interface.value, a.index))

    def check_device(self, addr: DeviceAddr) -> None:
        """Raise UnknownDevice, listing what exists, unless the server offers ``addr``."""
        devices = self.devices()
        if addr in devices:
            return
        robots = sorted({d.robot for d in devices})
        if addr.robot not in robots:
            raise UnknownDevice(
                f"no robot {addr.robot!r} on aisd server at {self._where}: robots are {', '.join(robots) or 'none'}"
            )
        mine = ", ".join(f"{d.interface.value}:{d.index}" for d in devices if d.robot == addr.robot)
        raise UnknownDevice(f"robot {addr.robot!r} has no {addr.interface.value}:{addr.index}; its devices: {mine}")

    def world_info(self) -> WorldInfo:
        """The server's world description, asked now (time_s is the server's current time)."""
        self._info = self.request(self.keys.sim_req("info"), InfoReq(), WorldInfo)
        return self._info

    def world_map(self) -> WorldMap:
        """The world's geometry as built now (walls, obstacles, block, goal, starts), for plots.

        RequestFailed if the server hosts no world or its world does not describe itself.
        """
        return self.request(self.keys.sim_req("map"), MapReq(), WorldMap)

    def server_stats(self) -> ServerStats:
        """The server's counters: steps, commands, requests, refused payloads, step times."""
        return self.request(self.keys.sim_req("stats"), StatsReq(), ServerStats)

    @property
    def lockstep(self) -> bool:
        """True if the server advances one period per read()."""
        return self._info.mode is TimeMode.LOCKSTEP

    @property
    def period_s(self) -> float:
        """[s] simulated time per world step."""
        return self._info.period_s

    @property
    def time_s(self) -> float:
        """[s] server time of the frame the proxies show (world time at connect before any read)."""
        return self._clock.time_s if self._clock is not None else self._info.time_s

    @property
    def seq(self) -> int | None:
        """World step of the frame the proxies show; None before the first read()."""
        return self._clock.seq if self._clock is not None else None

    def task_state(self, robot: str) -> TaskState | None:
        """The robot's task progress in the latest frame (None before a read or if unknown)."""
        return self._clock.tasks.get(robot) if self._clock is not None else None

    # ---- commands -------------------------------------------------------------------------

    def publisher(self, key: str) -> zenoh.Publisher:
        """A publisher for commands on ``key`` (express in real time, batched in lockstep)."""
        return self._publisher(key, express=not self.lockstep)

    def send_command(self, key: str, payload: bytes) -> None:
        """Send an encoded command on a device's cmd ``key``.

        Real time: now. Lockstep: held until the next read() or request, newest per key
        (Player's replace rule); the world cannot move before the next StepReq anyway, so
        read() sends the held commands inside that StepReq, and a request sends them on
        their keys first. Raises ValueError if ``key`` is not a device's cmd key.
        """
        path = self._cmd_path(key)
        if path not in self._commanded:
            self._commanded.add(path)
        elif self._others:
            holder = self._others.get(path)
            if holder is not None:
                raise ControlHeld(f"aisd server at {self._where}: control of {path} is held by client {holder}",
                                  device=path, holder=holder)
        if self._info.mode is TimeMode.LOCKSTEP:
            self._pending[key] = (path, payload)
        else:
            self.publisher(key).put(payload, attachment=self._cid)

    def _cmd_path(self, key: str) -> str:
        path = self._cmd_paths.get(key)
        if path is None:
            addr, rest = self.keys.parse_device_key(key)
            if rest != "cmd":
                raise ValueError(f"key {key!r} is not a device's cmd key (<prefix>/<robot>/<interface>/<index>/cmd)")
            path = self._cmd_paths[key] = str(addr)
        return path

    def _flush(self) -> None:
        if self._pending:
            pending, self._pending = self._pending, {}
            for key, (_, payload) in pending.items():
                self.publisher(key).put(payload, attachment=self._cid)

    # ---- closing ------------------------------------------------------------------------

    def close(self) -> None:
        """Send held commands, undeclare subscribers and publishers, close the session."""
        if self._closed:
            return
        try:
            self._flush()
        except Exception:
            pass  # the session may be gone already
        self._closed = True
        for obj in [getattr(self, "_frame_sub", None), getattr(self, "_token_sub", None), *self._pubs.values(),
                    getattr(self, "_client_token", None)]:
            if obj is not None:
                try:
                    obj.undeclare()
                except Exception:
                    pass  # closing anyway
        self._wanted.clear()
        self._pubs.clear()
        if self._watchdog is not None:
            self._watchdog.join(timeout=1.0)
        self._session.close()

    def __enter__(self) -> "PlayerClient":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"PlayerClient({self._where!r}, prefix={self.keys.prefix!r})"
