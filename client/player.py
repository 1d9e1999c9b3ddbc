"""PlayerClient: one connection to an aisd server, as libplayerc++'s PlayerClient is.

The client talks to its server through a transport (``ais.client.transport``): by default a
Zenoh session to an aisd anywhere on the network (``ais.client.transport_zenoh``), or a
server core in this same process (:meth:`PlayerClient.in_process`, ``ais.client.inproc``) for
batch work. Either way the server sends one frame per world step holding its clock tick and
the data of every device. :meth:`PlayerClient.read` takes the newest frame (real time) or the
frame that answers its step request (lockstep) and decodes the data of the devices that
proxies asked for, so after ``read()`` every proxy shows the same step. In lockstep a step is
one exchange: the step request carries the commands held since the last step, the frame
carries the whole step back.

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
import secrets
import socket
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel

from ais.client.errors import (
    ControlHeld,
    DeviceFault,
    LockstepIdle,
    RequestFailed,
    SchemaMismatch,
    ServerNotFound,
    ServerTimeout,
    UnknownDevice,
)
from ais.client.transport import BodySample, FrameData, Kept, StepClock, Transport
from ais.proto import SCHEMA_VERSION, Ack, DecodeError, DeviceAddr, KeyLayout, decode, encode
from ais.proto.codec import peek_type
from ais.proto.control import SECRET_BYTES, ControlReq, ControlState, client_id_of
from ais.proto.sim import (
    Clock,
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
)
from ais.proto.transport import DEFAULT_CONNECT

M = TypeVar("M", bound=BaseModel)


def client_label() -> str:
    """What this client announces itself as: program, pid and host, as one key segment."""
    prog = os.path.basename(sys.argv[0] or "python") or "python"
    raw = f"{prog}-{os.getpid()}@{socket.gethostname()}"
    return re.sub(r"[^A-Za-z0-9_.@\-]", "_", raw)[:80]


def new_identity() -> tuple[str, str]:
    """A fresh (secret, public id) for one client: the secret (hex) proves the id, its hash."""
    secret = secrets.token_hex(SECRET_BYTES)
    return secret, client_id_of(secret)


def _addr(path: str) -> DeviceAddr:
    robot, interface, index = path.split("/")
    return DeviceAddr(robot=robot, interface=interface, index=int(index))  # type: ignore[arg-type]


LOCKSTEP_SPIN_S = 0.002  # [s] default: how long a lockstep read() polls before a blocking wait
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
    ``transport``: an open transport to use instead of a Zenoh session (see :meth:`in_process`).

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
        transport: Transport | None = None,
    ) -> None:
        if not timeout_s > 0:
            raise ValueError(f"timeout_s {timeout_s!r}: must be > 0")
        if not spin_s >= 0:
            raise ValueError(f"spin_s {spin_s!r}: must be >= 0")
        self.spin_s = float(spin_s)
        self.keys = KeyLayout(prefix) if transport is None else transport.keys  # type: ignore[attr-defined]
        self.timeout_s = float(timeout_s)
        # device path -> (data key, type, where a bad payload is said to be)
        self._wanted: dict[str, tuple[str, type[BaseModel], str]] = {}
        self._view: dict[str, Kept] = {}  # data key -> what proxies read, set by read()/reset()
        self._clock: Clock | None = None  # the clock of that frame
        self.decode_errors = 0  # payloads from the server that failed to decode
        self.bad_frames: dict[str, int] = {}  # frames (or data in them) that failed, per kind
        # lockstep: cmd key -> (device path, payload or message)
        self._pending: dict[str, tuple[str, bytes | BaseModel]] = {}
        self._cmd_paths: dict[str, str] = {}  # cmd key -> device path
        self._closed = False
        self._step_id = random.SystemRandom().randrange(1, 2**31)  # distinct from other clients'
        self._held: dict[str, int] = {}  # device path -> server step its take_control was granted at
        self._grant = b""  # what the server granted this client: every command and step carries it
        if transport is None:
            from ais.client.transport_zenoh import ZenohTransport

            self._secret, self.client_id = new_identity()
            endpoints = [connect] if isinstance(connect, str) else list(connect)
            transport = ZenohTransport(endpoints, self.keys, client_id=self.client_id, label=client_label(),
                                       timeout_s=self.timeout_s, spin_s=self.spin_s, on_bad=self._bad,
                                       config_file=config_file, env_config=env_config)
        else:
            self._secret = getattr(transport, "secret", "")  # the transport's maker made the identity
            self.client_id = transport.client_id
        self._transport: Transport = transport
        self._where = transport.where
        try:
            try:
                self._info = self.request(self.keys.sim_req("info"), InfoReq(), WorldInfo)
            except ServerTimeout as exc:
                raise ServerNotFound(f"no aisd server at {self._where}: {exc}") from None
            if hasattr(transport, "express_commands"):
                transport.express_commands = self._info.mode is not TimeMode.LOCKSTEP  # type: ignore[attr-defined]
        except BaseException:
            self.close()
            raise

    @classmethod
    def in_process(
        cls,
        world: str,
        robots: Sequence[str] = ("pioneer",),
        *,
        seed: int = 0,
        prefix: str = "ais",
        timeout_s: float = 5.0,
    ) -> "PlayerClient":
        """A client on a lockstep server core of its own, in this process (no Zenoh, no
        second process): ``world`` built with ``seed``, one robot per entry of ``robots``
        (platform names or robot .toml files). Batch work's default; the results are those of
        a lockstep aisd reached over Zenoh."""
        from ais.client.inproc import client_on, open_core

        return client_on(open_core(world, robots, seed=seed, prefix=prefix), timeout_s=timeout_s,
                         where=f"in-process server of {world}")

    # ---- what the transport offers --------------------------------------------------------

    @property
    def endpoints(self) -> list[str]:
        """The endpoints a second session would connect to (empty for an in-process server)."""
        return list(self._transport.endpoints)

    @property
    def config_file(self) -> Path | None:
        """The Zenoh config file this client's session uses (None: none, or in process)."""
        return self._transport.config_file

    @property
    def in_process_server(self) -> bool:
        """True if the server is a core in this process (no Zenoh session to attach to)."""
        return self._transport.session is None

    @property
    def _session(self) -> Any:
        """The Zenoh session (for ais.client.bus.Bus.attach); None in process."""
        return self._transport.session

    # ---- receiving ----------------------------------------------------------------------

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

    def _adopt(self, frames: Sequence[FrameData]) -> None:
        """Make the newest frame's clock and the newest data of each wanted device in
        ``frames`` (oldest first) the proxies' view; a device a frame does not carry keeps
        its last value."""
        if len(frames) == 1:
            newest = frames[0].data  # lockstep, and real time at pace: nothing to merge
        else:
            newest = {}
            for frame in frames:
                newest.update(frame.data)
        view, wanted, decode_data = self._view, self._wanted, self._transport.decode_data
        for path, payload in newest.items():
            want = wanted.get(path)
            if want is not None:
                key, msg_type, where = want
                try:
                    view[key] = decode_data(payload, msg_type, where)
                except DecodeError as exc:
                    self._bad(exc)
        self._clock = frames[-1].clock

    def subscribe(self, addr: DeviceAddr, msg_type: type[BaseModel]) -> str:
        """Keep the newest ``msg_type`` data of ``addr`` from each frame; returns its data key."""
        key = self.keys.data(addr)
        path = str(addr)
        self._wanted.setdefault(path, (key, msg_type, f"{self.keys.sim_frame} (data of {path})"))
        return key

    def latest(self, key: str) -> BaseModel | None:
        """The data message on ``key`` in the frame of the last read() (None before any)."""
        kept = self._view.get(key)
        return kept.message() if kept.__class__ is BodySample else kept  # type: ignore[union-attr,return-value]

    def kept(self, key: str) -> Kept | None:
        """What this client keeps of ``key``'s data in the last read()'s frame: a new object
        per sample (proxies cache what they derive from it by its identity)."""
        return self._view.get(key)

    def fields(self, key: str) -> Mapping[str, Any] | None:
        """The fields of ``key``'s data in the last read()'s frame (None before any), for the
        proxies' getters: the validated message's values, or in process the driver's dumped
        body (numbers as the driver made them, nested messages as dicts)."""
        kept = self._view.get(key)
        if kept is None:
            return None
        return kept.fields if kept.__class__ is BodySample else kept.__dict__  # type: ignore[union-attr]

    # ---- the loop verbs ---------------------------------------------------------------

    def read(self) -> None:
        """Return when a fresh data set has arrived; then every proxy shows that step.

        Lockstep: sends a step request (with the commands held since the last one) and waits
        for the frame that answers it. Real time: takes the frames that came since the last
        read(), waiting for the next one if none came. Raises ServerTimeout, ServerLost or
        SchemaMismatch.
        """
        transport = self._transport
        lockstep = self._info.mode is TimeMode.LOCKSTEP
        if lockstep and self._held:
            self._step_id += 1
            pending, self._pending = self._pending, {}
            got = transport.step(self._step_id, dict(pending.values()), self._grant)
            clock = got.clock
            if clock.refused:
                raise self._held_error(clock, clock.refused)
            self._adopt((got,))
            self._check_control(clock)
            self._check_faults(clock)
            return
        # Real time, or lockstep holding nothing: the frames the world makes (in lockstep, the
        # ones its controlling client's steps make; a client holding nothing never steps it).
        frames = [f for f in transport.frames() if not f.clock.refused]
        if not frames:
            if lockstep:
                self._check_someone_steps()
            frames = [self._next_stepped(transport, "frame of the controlling client's next step" if lockstep
                                         else "frame")]
        self._adopt(frames)
        if self._held:
            self._check_control(frames[-1].clock)
        self._check_faults(frames[-1].clock)
        # A fresh data set means every proxy has data: a device that has not published yet
        # (a real driver's first sample may come late) is waited for, bounded by timeout_s.
        if len(self._view) < len(self._wanted):
            self._wait_first_data()

    def _check_faults(self, clock: Clock) -> None:
        """DeviceFault if a device this client reads or holds is failed on the server."""
        if not clock.faults:
            return
        mine = {p: why for p, why in clock.faults.items() if p in self._wanted or p in self._held}
        if mine:
            raise DeviceFault(f"aisd server at {self._where}: " + "; ".join(f"{p} failed: {why}" for p, why in
                                                                          sorted(mine.items())), faults=mine)

    @staticmethod
    def _next_stepped(transport: Transport, what: str) -> FrameData:
        """The next frame that is not another client's refused step."""
        while True:
            got = transport.next_frame(what)
            if not got.clock.refused:
                return got

    def _check_someone_steps(self) -> None:
        """LockstepIdle if no client holds control of this lockstep world (nothing will step it)."""
        control = self._clock.control if self._clock is not None else self._info.control
        if not control:
            control = self.world_info().control  # it may have been taken since
        if not control:
            raise LockstepIdle(
                f"aisd server at {self._where} runs in lockstep and no client holds control, so nothing steps"
                " its world: a client that holds no control only sees the steps of the one that does. Take"
                " control to step it (Position2dProxy.take_control(), or send a command: the library takes"
                " control first)"
            )

    def _wait_first_data(self) -> None:
        deadline = time.monotonic() + self.timeout_s
        while len(self._view) < len(self._wanted):
            if time.monotonic() > deadline:  # frames come, but without good data of some device
                missing = ", ".join(p for p, (key, _, _) in self._wanted.items() if key not in self._view)
                raise ServerTimeout(
                    f"aisd server at {self._where}: no valid data of {missing} within {self.timeout_s:g} s"
                )
            self._adopt((self._transport.next_frame("first data of every subscribed device"),))

    def _check_control(self, clock: Clock) -> None:
        """Raise ControlHeld if another client now holds a device this client held; forget a
        device whose control ended (the watchdog, a reset of the server), so that the next
        command takes it again."""
        me = self.client_id
        others: dict[str, str] = {}  # device path -> the client that holds it now
        lost = []
        for path, since in self._held.items():
            if clock.seq <= since:
                continue  # clocks up to the grant's step still show the old holder
            holder = clock.control.get(path)
            if holder is None:
                lost.append(path)
            elif holder != me:
                others[path] = holder
        for path in [*lost, *others]:
            del self._held[path]
        if not self._held:
            self._grant = b""
        for path, holder in others.items():
            raise self._held_error(clock, f"control of {path} is held by client {holder}; this client's"
                                          " commands to it are refused", path)

    def _held_error(self, clock: Clock, why: str, path: str = "") -> ControlHeld:
        holder = clock.control.get(path) if path else next(iter(clock.control.values()), None)
        return ControlHeld(f"aisd server at {self._where}: {why}", device=path, holder=holder)

    def take_control(self, addr: DeviceAddr) -> ControlState:
        """Take control of a commandable device; ControlHeld names the holder if it is taken.

        The reply's grant, which only this client receives, goes with every later command,
        step and state-changing request of this client (``ais.proto.control``).
        """
        state = self.request(self.keys.req(addr, "control"),
                             ControlReq(client=self.client_id, take=True, proof=self._secret), ControlState,
                             flush=False)
        if not state.granted:
            if state.holder is not None and state.holder != self.client_id:
                who = f"{state.holder_label} (client {state.holder})" if state.holder_label else f"client {state.holder}"
                why = f"control of {addr} is held by {who}"
            else:
                why = f"control of {addr} refused: {state.why}"
            raise ControlHeld(f"aisd server at {self._where}: {why}", device=str(addr), holder=state.holder,
                              holder_label=state.holder_label)
        self._grant = state.grant.encode()
        self._held[str(addr)] = state.seq  # clocks up to this step still show the old holder
        return state

    def release_control(self, addr: DeviceAddr) -> ControlState:
        """Give up control of a device (the server stops it); other clients may then take it."""
        state = self.request(self.keys.req(addr, "control"), ControlReq(client=self.client_id, take=False),
                             ControlState)
        self._held.pop(str(addr), None)
        if not self._held:
            self._grant = b""
        return state

    @property
    def holds(self) -> list[str]:
        """The device paths this client holds control of (as far as it knows)."""
        return sorted(self._held)

    def _mismatch(self, version: int) -> SchemaMismatch:
        return SchemaMismatch(
            f"aisd server at {self._where} speaks wire schema version {version}, this client"
            f" speaks {SCHEMA_VERSION}: upgrade the older of the two",
            server_version=version,
            client_version=SCHEMA_VERSION,
        )

    def reset(self, seed: int | None = None) -> None:
        """Rebuild the world (``seed`` None keeps the server's); proxies then show step 0."""
        transport = self._transport
        transport.drain()  # older frames are of the old world
        self.request(self.keys.sim_req("reset"), ResetReq(seed=seed), Ack)
        # The server publishes the seq-0 frame before its Ack: it is here already.
        while True:
            got = transport.next_frame("step-0 frame after reset")
            if got.clock.seq == 0:
                break
        self._view.clear()  # nothing of the old world survives a reset
        self._held = dict.fromkeys(self._held, -1)  # step numbers start again; control is kept
        self._adopt((got,))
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
            got = self._transport.next_frame("frame after the task reset")
            if got.clock.seq > info.seq:
                break
        self._adopt((got,))
        return info

    # ---- requests and world state -----------------------------------------------------

    def request(self, key: str, msg: BaseModel, expect: type[M], *, timeout_s: float | None = None,
                flush: bool = True) -> M:
        """Send a request to a queryable (with this client's grant, if it holds one) and decode
        its reply as ``expect``.

        An ``Ack`` with ok=False raises RequestFailed; no reply raises ServerTimeout.
        """
        timeout = self.timeout_s if timeout_s is None else max(0.01, timeout_s)
        if flush:
            self._flush()  # commands sent before a request arrive before it
        return self._reply(self._transport.request(key, encode(msg), timeout, self._grant), expect, key)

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
        """Every device the server announces, sorted."""
        return sorted(self._transport.devices(), key=lambda a: (a.robot, a.interface.value, a.index))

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

    def task_done(self, robot: str) -> tuple[bool, float | None] | None:
        """(complete, complete_time_s) of the robot's task in the latest frame, None as for
        :meth:`task_state`: what a loop checks every step, without making a TaskState."""
        clock = self._clock
        if clock is None:
            return None
        if clock.__class__ is StepClock:
            return clock.task_done(robot)  # type: ignore[attr-defined]
        ts = clock.tasks.get(robot)
        return None if ts is None else (ts.complete, ts.complete_time_s)

    def task_xy(self, robot: str) -> tuple[float, float] | None:
        """(x, y) [m] of the robot's true pose in the latest frame, None as for
        :meth:`task_state`: what a trajectory samples, without making a TaskState."""
        clock = self._clock
        if clock is None:
            return None
        if clock.__class__ is StepClock:
            return clock.task_xy(robot)  # type: ignore[attr-defined]
        ts = clock.tasks.get(robot)
        return None if ts is None else (ts.pose.x, ts.pose.y)

    # ---- commands -------------------------------------------------------------------------

    def publisher(self, key: str) -> Any:
        """A raw Zenoh publisher on ``key`` of this client's session (express in real time,
        batched in lockstep); RequestFailed for an in-process server, which has no session."""
        return self._transport.publisher(key, express=not self.lockstep)  # type: ignore[attr-defined]

    def prepare_command(self, key: str) -> None:
        """Get ready to send commands on ``key`` (declares its publisher on a Zenoh session)."""
        if not self.in_process_server:
            self.publisher(key)

    def command(self, key: str, msg: BaseModel) -> None:
        """Send a command message on a device's cmd ``key``, as :meth:`send_command` sends a
        payload; it is encoded only if it leaves this process (an in-process server takes the
        validated message itself)."""
        self.send_command(key, msg)

    def send_command(self, key: str, payload: bytes | BaseModel) -> None:
        """Send an encoded command (or a command message) on a device's cmd ``key``.

        Real time: now. Lockstep: held until the next read() or request, newest per key
        (Player's replace rule); the world cannot move before the next step request anyway,
        so read() sends the held commands inside it, and a request sends them on their keys
        first. The first command to a device takes control of it (a request; ControlHeld if
        another client holds it). Raises ValueError if ``key`` is not a device's cmd key.
        """
        path = self._cmd_path(key)
        if path not in self._held:
            self.take_control(self.keys.parse_device_key(key)[0])
        if self._info.mode is TimeMode.LOCKSTEP:
            self._pending[key] = (path, payload)
        else:
            self._transport.put_command(key, payload, self._grant)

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
                self._transport.put_command(key, payload, self._grant)

    # ---- closing ------------------------------------------------------------------------

    def close(self) -> None:
        """Send held commands, release control (the server stops those bases), then close the
        transport (a Zenoh session, or the in-process server with its drivers)."""
        if self._closed:
            return
        try:
            self._flush()
            for path in list(self._held):
                self.release_control(_addr(path))
        except Exception:
            pass  # the server may be gone already
        self._closed = True
        self._wanted.clear()
        self._transport.close()

    def __enter__(self) -> "PlayerClient":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"PlayerClient({self._where!r}, prefix={self.keys.prefix!r})"
