"""aisd's Zenoh node: the device host (``host.py``) behind the key layout of ``ais.proto.keys``.

Threading: one thread (the one that runs :meth:`Node.serve`) owns the host and its drivers. Everything
clients put under the prefix (commands, step requests) lands in one Zenoh FIFO channel that
this thread reads in arrival order, so a command received before a step request is applied
before that step. Queries arrive through a short callback that queues the query and drops a
session-local "wake" sample into the same FIFO, so they too are answered (then dropped) in
arrival order by the owning thread. The real-time ticker and :meth:`Node.stop` wake it the
same way.

Why a Zenoh channel and not Python callbacks feeding a queue.Queue: a channel is filled
without Python and wakes the owner once, where a callback takes the GIL on Zenoh's thread and
then hands over again (measured in docs/benchmarks.md).

Per step the node publishes each device's data, then the Clock tick, then the Frame that
carries those same payloads in one sample: a client that sees the tick or the frame has that
step's data. PlayerClient reads frames, so a lockstep step is one sample each way (a StepReq
carrying the held commands, a Frame back), and the per-device keys and the tick are put only
while somebody subscribes to them (Zenoh matching status). Lockstep (only with a driver that
owns a world) advances one period per StepReq; real time steps every ``period_s / speed``
seconds on a monotonic schedule.
"""

from __future__ import annotations

import logging
import math
import os
import queue
import secrets
import threading
import time
from collections.abc import Callable, Sequence
import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import zenoh
from pydantic import BaseModel

from ais.drivers.base import Request
from ais.proto import Ack, DecodeError, DeviceAddr, Interface, KeyLayout, decode, encode
from ais.proto.codec import pack
from ais.proto.control import ControlReq, ControlState
from ais.proto.position2d import MotorState
from ais.proto.cpus import available_cpus, check_cpu, keep_threads_off, move_this_thread_off, pin_this_thread
from ais.proto.sim import (
    InfoReq,
    MapReq,
    ResetReq,
    ResetTaskReq,
    ServerStats,
    StatsReq,
    StepReq,
    TimeMode,
    WorldInfo,
    WorldMap,
    clock_payload,
    frame_payload,
)
from ais.proto.transport import DEFAULT_LISTEN, open_session, session_config
from ais.server.clock import RateLimitedLog, Schedule
from ais.server.control import ControlTable
from ais.server.host import STOP, DeviceHost
from ais.server.watchdog import DEFAULT_TIMEOUT_S, CommandWatchdog


LOCKSTEP_SPIN_S = 0.001  # [s] how long the lockstep loop polls before a blocking wait
log = logging.getLogger("ais.server")

# Inbox routes (identity-compared in the hot loop) and wake-up reasons.
_CMD, _STEP, _WAKE = "cmd", "step", "wake"
_W_QUERY, _W_TICK, _W_STOP, _W_CLIENT = b"query", b"tick", b"stop", b"client"
INBOX_CAPACITY = 4096  # samples; a full inbox blocks the senders (BLOCK), it never drops

Handler = Callable[[bytes, str], BaseModel]


def _direct(fn: Callable[[Any], None]) -> zenoh.handlers.Callback:
    """Run a query callback on the Zenoh thread that received the query.

    zenoh-python's default runs each callback on its own Python thread, which loses the order
    between keys: the query's wake-up could land in the inbox behind a command sent after it.
    """
    return zenoh.handlers.Callback(fn, indirect=False)


class _Outlet:
    """A publisher that puts only while some subscriber matches its key.

    PlayerClient reads frames, so most per-device keys and the tick have nobody listening,
    and a put to nobody still costs time in the lockstep loop.
    """

    __slots__ = ("pub", "path", "matched", "_listener")

    def __init__(self, pub: zenoh.Publisher, path: str = "") -> None:
        self.pub = pub
        self.path = path  # the device path that keys this device's data in a Frame
        self.matched = True  # until the listener below knows better: never drop a sample
        # Listener first, then the status: a change in between is reported by the listener.
        self._listener = pub.declare_matching_listener(zenoh.handlers.Callback(self._on_matching, indirect=False))
        self.matched = bool(pub.matching_status.matching)

    def _on_matching(self, status: zenoh.MatchingStatus) -> None:
        self.matched = bool(status.matching)

    def put(self, payload: bytes) -> None:
        """Put ``payload`` if anybody receives it."""
        if self.matched:
            self.pub.put(payload)

    def undeclare(self) -> None:
        """Undeclare the listener and the publisher."""
        self._listener.undeclare()
        self.pub.undeclare()


@dataclass
class NodeStats:
    """Counters a test or an operator can read."""

    steps: int = 0  # world steps taken since start (across resets)
    commands: int = 0  # velocity commands applied
    queries: int = 0  # requests answered
    decode_errors: int = 0  # payloads that failed ais.proto.decode
    bad_commands: int = 0  # decoded commands the engine refused (non-finite values, ...)
    ignored_steps: int = 0  # StepReq received in real-time mode
    step_busy_s: float = 0.0  # [s] wall time spent stepping and publishing (engine + encode + put)
    step_engine_s: float = 0.0  # [s] of which in the engine (physics, sensors, task)

    @property
    def mean_step_s(self) -> float:
        """[s] mean wall time of one step and its publishing."""
        return self.step_busy_s / self.steps if self.steps else 0.0

    @property
    def mean_engine_s(self) -> float:
        """[s] mean wall time of one step in the engine alone (no encoding, no puts)."""
        return self.step_engine_s / self.steps if self.steps else 0.0


class Node:
    """A device host served on Zenoh: data out, commands and requests in.

    Build it on a :class:`DeviceHost`, :meth:`open` it (session and declarations), then run
    :meth:`serve` on the thread that will own the host; :meth:`stop` (from any thread) ends
    it cleanly. The node closes the host (and so its drivers) when it closes.
    """

    def __init__(
        self,
        host: DeviceHost,
        *,
        lockstep: bool = False,
        speed: float = 1.0,
        prefix: str = "ais",
        listen: Sequence[str] = (DEFAULT_LISTEN,),
        connect: Sequence[str] = (),
        multicast: bool = False,
        config_file: str | Path | None = None,
        express_data: bool = False,
        cpu: int | None = None,
        cmd_timeout_s: float = DEFAULT_TIMEOUT_S,
    ) -> None:
        if not (isinstance(speed, (int, float)) and math.isfinite(speed) and speed > 0):
            raise ValueError(f"speed {speed!r}: the real-time multiple must be a number > 0")
        if lockstep and host.world is None:
            raise ValueError("--lockstep needs a driver that owns a world (e.g. sim); real robots run in real time")
        self.host = host
        self.keys = KeyLayout(prefix)
        self.lockstep = bool(lockstep)
        self.speed = float(speed)
        self.cpu = None if cpu is None else check_cpu(cpu)
        self._cpus = available_cpus() if cpu is not None else set()  # before anything is pinned
        self.stats = NodeStats()
        self._conf = session_config(
            mode="router",
            listen=list(listen),
            connect=list(connect) or None,
            multicast=multicast,
            config_file=config_file,
        )
        self._express_data = express_data
        self._listen = list(listen)
        self._queries: queue.SimpleQueue[tuple[Handler, zenoh.Query]] = queue.SimpleQueue()
        self._routes: dict[str, tuple[str, Any]] = {}
        # Only this session puts here (a random key, so no client can wake the loop).
        self._wake_key = f"{self.keys.prefix}/sim/wake/{secrets.token_hex(8)}"
        self._inbox: Any = None
        self._stopping = threading.Event()
        self._tick_pending = False
        self._session: zenoh.Session | None = None
        self._decls: list[Any] = []  # undeclared in reverse order at close
        self._data_pubs: dict[DeviceAddr, _Outlet] = {}
        # '<robot>/<interface>/<i>' -> (address, command type, cmd key)
        self._cmd_paths: dict[str, tuple[DeviceAddr, type[BaseModel], str]] = {}
        self._clock_pub: _Outlet | None = None
        self._frame_pub: zenoh.Publisher | None = None
        self._badlog = RateLimitedLog(log)
        self.control = ControlTable()
        # Lockstep counts simulated time, so a slow machine never trips it mid-trial.
        clock = (lambda: self.host.time_s) if self.lockstep else time.monotonic
        self.watchdog = CommandWatchdog(cmd_timeout_s, clock)
        self._client_events: queue.SimpleQueue[tuple[bool, str]] = queue.SimpleQueue()
        self._schedule: Schedule | None = None  # real time only
        self._closed = False

    # ---- life cycle -------------------------------------------------------------------

    @property
    def period_s(self) -> float:
        """[s] time per step (the world's control period, or the drivers' data period)."""
        return self.host.period_s

    def open(self) -> "Node":
        """Open the router session and declare publishers, subscribers, queryables, tokens."""
        if self._session is not None:
            return self
        self._session = open_session(self._conf)
        try:
            self._declare()
            self._publish(step_id=0)  # a world that cannot sample fails here, before "ready"
        except Exception:
            self._undeclare_and_close()
            raise
        return self

    def __enter__(self) -> "Node":
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def stop(self) -> None:
        """Ask :meth:`serve` to return (safe from any thread)."""
        self._stopping.set()
        self._wake(_W_STOP)

    def _wake(self, why: bytes) -> None:
        """Drop a wake-up into the inbox, behind everything that arrived before it."""
        session = self._session
        if session is not None:
            try:
                session.put(self._wake_key, why, allowed_destination=zenoh.Locality.SESSION_LOCAL)
            except Exception as exc:  # closing: the owner thread is leaving anyway
                log.debug("wake %s: %s", why, exc)

    def serve(self) -> None:
        """Run the world until :meth:`stop`; then stop the robots and close (always)."""
        self.open()
        try:
            if self.cpu is not None:
                # The engine thread gets its CPU to itself: Zenoh's threads (started at
                # open) and every other thread of the process move off it.
                keep_threads_off(self.cpu, self._cpus)
                pin_this_thread(self.cpu)
            if self.lockstep:
                self._serve_loop()
            else:
                self._serve_realtime()
        finally:
            self.close()

    def close(self) -> None:
        """Stop the robots, close the drivers, undeclare everything, close the session."""
        if self._closed:
            return
        self._closed = True
        try:
            self.host.close()  # stops every base first; a failing driver does not block shutdown
        finally:
            self._undeclare_and_close()
            self._badlog.flush()  # what the rate limit held back, per kind, is not lost

    # ---- main loops ---------------------------------------------------------------------

    def _serve_loop(self) -> None:
        recv, try_recv, routes, lockstep = self._inbox.recv, self._inbox.try_recv, self._routes, self.lockstep
        # Lockstep: poll (yielding) for a while before blocking, since a blocking wait lets the
        # vCPU idle and the next step then runs on cold caches (docs/benchmarks.md, "Polling").
        # Real time has nothing to gain.
        spin_s = LOCKSTEP_SPIN_S if lockstep else 0.0
        clock, yield_cpu = time.perf_counter, os.sched_yield
        while not self._stopping.is_set():
            sample = try_recv()
            if sample is None and spin_s > 0.0:
                until = clock() + spin_s
                while sample is None and clock() < until:
                    yield_cpu()
                    sample = try_recv()
            if sample is None:
                sample = recv()
            key = str(sample.key_expr)
            route = routes.get(key)
            if route is None:
                continue  # a key under the prefix that is not ours to serve
            kind, addr = route
            if kind is _CMD:
                att = sample.attachment  # the sender's client id (control ownership)
                self._on_cmd(*addr, sample.payload.to_bytes(), att.to_bytes() if att is not None else b"")
            elif kind is _STEP:
                if lockstep:
                    att = sample.attachment
                    self._on_step(sample.payload.to_bytes(), att.to_bytes() if att is not None else b"")
                else:
                    self.stats.ignored_steps += 1
                    self._badlog.warning("step request ignored: this server runs in real time")
            else:
                why = sample.payload.to_bytes()
                if why == _W_QUERY:
                    try:
                        item = self._queries.get_nowait()  # one wake-up per query, in order
                    except queue.Empty:
                        continue
                    self._on_query(*item)
                elif why == _W_TICK:
                    self._tick_pending = False
                    self._step(0)
                elif why == _W_CLIENT:
                    self._on_client_event(*self._client_events.get_nowait())

    def _serve_realtime(self) -> None:
        self._schedule = sched = Schedule(self.period_s / self.speed)
        ticker = threading.Thread(target=self._tick_forever, args=(sched,), name="aisd-ticker", daemon=True)
        ticker.start()
        try:
            self._serve_loop()
        finally:
            self._stopping.set()
            ticker.join(timeout=5.0)

    def _tick_forever(self, sched: Schedule) -> None:
        """Wake the owner thread at each deadline (skipping ticks it has not caught up with)."""
        if self.cpu is not None:
            move_this_thread_off(self.cpu, self._cpus)  # started by the pinned thread: leave it its CPU
        while not self._stopping.is_set():
            delay = sched.remaining()
            if delay > 0:
                self._stopping.wait(delay)
                continue
            if not self._tick_pending:
                self._tick_pending = True
                self._wake(_W_TICK)
            sched.advance()

    # ---- stepping and publishing -------------------------------------------------------

    def _step(self, step_id: int) -> None:
        t0 = time.perf_counter()
        for addr in self.watchdog.expired():
            self._stop_base(addr, f"no valid command for {self.watchdog.timeout_s:g} s")
        self.host.step()
        self._publish(step_id, t0)
        self.stats.step_busy_s += time.perf_counter() - t0
        self.stats.steps += 1

    def _publish(self, step_id: int, t0: float | None = None) -> None:
        host = self.host
        pubs = self._data_pubs
        # Bodies, packed without a model round trip: the drivers' own values (the sim
        # driver's are tested equal to the models' dumps), validated by whoever decodes them.
        bodies, tasks = host.sample_bodies(), host.task_bodies()
        if t0 is not None:
            self.stats.step_engine_s += time.perf_counter() - t0
        data = {}
        for addr, (cls, body) in bodies.items():
            out = pubs.get(addr)
            if out is not None:
                payload = data[out.path] = pack(cls, body)
                out.put(payload)
        clock = clock_payload(host.time_s, host.seq, step_id, tasks, self.control.wire)
        self._clock_pub.put(clock)  # type: ignore[union-attr]
        self._frame_pub.put(frame_payload(clock, data))  # type: ignore[union-attr]  # last: the whole step

    def _on_step(self, payload: bytes, client: bytes) -> None:
        try:
            req = decode(payload, StepReq, key=self.keys.sim_step)
        except DecodeError as exc:
            self._bad(exc)
            return
        if not self.control.step_allowed(client):
            self._refuse_step(req.step_id, client)
            return
        for path, payload in req.commands.items():
            target = self._cmd_paths.get(path)
            if target is None:
                self.stats.bad_commands += 1
                known = ", ".join(self._cmd_paths) or "none"
                self._badlog.warning(
                    f"step request on '{self.keys.sim_step}': command for {path!r} refused:"
                    f" no such device takes commands (these do: {known})"
                )
                continue
            self._on_cmd(*target, payload, client)
        self._step(req.step_id)

    def _refuse_step(self, step_id: int, client: bytes) -> None:
        """Answer a refused step with a frame that says why; the world does not move."""
        held = self.control.first_holder()
        who = self.control.describe(held[1]) if held is not None else "another client"
        why = (f"step refused: control of {held[0] if held else 'the world'} is held by {who};"
               " only the client holding control may step a lockstep world")
        self._badlog.warning(f"step request from {self.control.describe(client)} refused: {why}", kind="step-refused")
        host = self.host
        clock = clock_payload(host.time_s, host.seq, step_id, host.task_bodies(), self.control.wire, refused=why)
        self._frame_pub.put(frame_payload(clock, {}))  # type: ignore[union-attr]

    def _stop_base(self, addr: DeviceAddr, why: str) -> None:
        """Stop one base now (watchdog, its controller left); a failing driver is logged."""
        try:
            self.host.command(addr, STOP)
        except Exception as exc:
            log.warning("stopping %s (%s): %s", addr, why, exc)
            return
        self.watchdog.forget(addr)
        self._badlog.warning(f"{addr} stopped: {why}", kind="watchdog")

    def _on_client_event(self, up: bool, key: str) -> None:
        """A client's liveliness token came or went; a client that left loses control, and
        the bases it held stop at once."""
        parts = key.split("/")
        if len(parts) < 2:
            return
        client, label = parts[-2].encode(), parts[-1]
        if up:
            self.control.client_up(client, label)
            return
        for addr in self.control.client_down(client):
            self._stop_base(addr, f"its controller {label} (client {client.decode()}) disconnected")

    def _on_control(self, addr: DeviceAddr, req: ControlReq) -> ControlState:
        client = req.client.encode()
        ok = self.control.take(addr, client) if req.take else self.control.release(addr, client)
        holder = self.control.holder_of(addr)
        if req.take is False and ok:
            self._stop_base(addr, "its controller released control")
        return ControlState(
            device=str(addr), granted=ok, holder=holder.decode() if holder is not None else None,
            holder_label=self.control.labels.get(holder, "") if holder is not None else "", seq=self.host.seq,
        )

    def _on_cmd(
        self, addr: DeviceAddr, msg_type: type[BaseModel], key: str, payload: bytes, client: bytes = b""
    ) -> None:
        try:
            cmd = decode(payload, msg_type, key=key)
        except DecodeError as exc:
            self._bad(exc)
            return
        if not all(math.isfinite(v) for v in cmd.__dict__.values() if isinstance(v, float)):
            self.stats.bad_commands += 1
            self._badlog.warning(f"command on '{key}' refused: non-finite value in {cmd!r}")
            return
        if not self.control.command_allowed(addr, client):
            holder = self.control.holder_of(addr)
            why = (f"control is held by {self.control.describe(holder)}" if holder is not None
                   else "that client has disconnected")  # a late command of a departed client
            self._badlog.warning(f"command on '{key}' from {self.control.describe(client)} refused: {why}",
                                 kind="control-refused")
            return
        try:
            self.host.command(addr, cmd)
        except (ValueError, KeyError) as exc:
            self.stats.bad_commands += 1
            self._badlog.warning(f"command on '{key}' refused: {exc}")
            return
        self.stats.commands += 1
        if addr.interface is Interface.POSITION2D:
            self.watchdog.commanded(addr, cmd.state is not MotorState.OFF and (cmd.vx != 0.0 or cmd.vy != 0.0
                                                                                or cmd.va != 0.0))

    def _bad(self, exc: DecodeError) -> None:
        self.stats.decode_errors += 1
        self._badlog.warning(str(exc), kind=f"{exc.key}: {exc.kind}")  # e.g. one key's NaN speeds

    # ---- requests ---------------------------------------------------------------------

    def _on_query(self, handler: Handler, query: zenoh.Query) -> None:
        with query:  # dropping the query finalises the client's get
            key = str(query.key_expr)
            payload = query.payload
            raw = payload.to_bytes() if payload is not None else b""
            try:
                reply: BaseModel = handler(raw, key)
            except DecodeError as exc:
                self._bad(exc)
                reply = Ack(ok=False, error=str(exc))
            except Exception as exc:  # a driver's refusal goes back to the caller, not the log
                reply = Ack(ok=False, error=f"{key}: {type(exc).__name__}: {exc}")
            query.reply(key, encode(reply))
            self.stats.queries += 1

    def _refuse_pending(self) -> None:
        """Answer queries still queued at shutdown, so no client waits for its timeout."""
        while True:
            try:
                _, query = self._queries.get_nowait()
            except queue.Empty:
                return
            with query:
                try:
                    query.reply(str(query.key_expr), encode(Ack(ok=False, error="aisd is shutting down")))
                except Exception as exc:  # the client may be gone
                    log.debug("refusing %s: %s", query.key_expr, exc)

    @staticmethod
    def _handler(req: Request) -> Handler:
        def run(raw: bytes, key: str) -> BaseModel:
            return req.handle(decode(raw, req.type, key=key))

        return run

    def world_info(self) -> WorldInfo:
        """What ``sim/req/info`` answers: the world (if any), its mode, robots, devices and task."""
        return self.host.world_info(mode=TimeMode.LOCKSTEP if self.lockstep else TimeMode.REALTIME, speed=self.speed)

    def _on_stats(self, raw: bytes, key: str) -> ServerStats:
        decode(raw, StatsReq, key=key)
        return ServerStats(  # the wire form of NodeStats, the control table and the watchdog
            **dataclasses.asdict(self.stats), refused_commands=dict(self.control.refused),
            refused_steps=self.control.refused_steps, watchdog_stops=self.watchdog.stops,
            cmd_timeout_s=self.watchdog.timeout_s)

    def _on_info(self, raw: bytes, key: str) -> WorldInfo:
        decode(raw, InfoReq, key=key)  # the request carries nothing, but must be one
        return self.world_info()

    def _on_map(self, raw: bytes, key: str) -> WorldMap:
        decode(raw, MapReq, key=key)
        return self.host.world_map()

    def _reset(self, req: ResetReq) -> Ack:
        host = self.host
        seed = (host.world.seed if host.world is not None else 0) if req.seed is None else req.seed
        try:
            host.reset(seed)
        except Exception as exc:  # the world is as it was: say so and carry on
            return Ack(ok=False, error=f"reset with seed {seed}: {exc}")
        self.watchdog.clear()  # the rebuilt robots stand still
        self._publish(step_id=0)  # seq 0 data and tick go out before the Ack
        if self._schedule is not None:
            self._schedule.restart()
        return Ack()

    def _on_reset_task(self, raw: bytes, key: str) -> WorldInfo:
        """Start the task over where the robots stand; the reply is the info after it (its
        ``seq`` is the last step with the old task state: later frames carry the new one)."""
        decode(raw, ResetTaskReq, key=key)
        self.host.reset_task()
        return self.world_info()

    # ---- declarations -----------------------------------------------------------------

    def _declare(self) -> None:
        s, k = self._session, self.keys
        assert s is not None
        block = zenoh.CongestionControl.BLOCK  # control loops need every sample
        remote = zenoh.Locality.REMOTE  # our own puts never come back into the inbox

        def keep(obj: Any) -> Any:
            self._decls.append(obj)
            return obj

        def on_query(query: zenoh.Query, handler: Handler) -> None:
            self._queries.put((handler, query))
            self._wake(_W_QUERY)

        def queryable(key: str, handler: Handler) -> None:
            keep(s.declare_queryable(key, _direct(lambda q, h=handler: on_query(q, h)), complete=True))

        # The one inbox: every put under the prefix, in arrival order.
        self._inbox = keep(s.declare_subscriber(f"{k.prefix}/**", zenoh.handlers.FifoChannel(INBOX_CAPACITY)))
        self._routes = {k.sim_step: (_STEP, None), self._wake_key: (_WAKE, None)}
        for addr in self.host.devices:
            self._data_pubs[addr] = keep(_Outlet(s.declare_publisher(
                k.data(addr), congestion_control=block, express=self._express_data, allowed_destination=remote),
                path=str(addr)))
            cmd_type = self.host.command_type(addr)
            if cmd_type is not None:
                target = (addr, cmd_type, k.cmd(addr))
                self._routes[k.cmd(addr)] = (_CMD, target)
                self._cmd_paths[str(addr)] = target
            for name, req in self.host.requests(addr).items():
                queryable(k.req(addr, name), self._handler(req))
            if cmd_type is not None:  # the host, not the driver, decides who may command
                queryable(k.req(addr, "control"), self._handler(
                    Request(ControlReq, lambda r, a=addr: self._on_control(a, r))))
            keep(s.liveliness().declare_token(k.device_token(addr)))
        # Per-device data and the tick are not express: they queue in the current batch and
        # the express frame, put last, sends that batch at once (order kept within a priority).
        self._clock_pub = keep(_Outlet(s.declare_publisher(
            k.sim_clock, congestion_control=block, express=self._express_data, allowed_destination=remote)))
        self._frame_pub = keep(s.declare_publisher(
            k.sim_frame, congestion_control=block, express=True, allowed_destination=remote))
        queryable(k.sim_req("info"), self._on_info)
        queryable(k.sim_req("reset"), lambda raw, key: self._reset(decode(raw, ResetReq, key=key)))
        queryable(k.sim_req("reset_task"), self._on_reset_task)
        queryable(k.sim_req("stats"), self._on_stats)
        queryable(k.sim_req("map"), self._on_map)

        def on_client(sample: zenoh.Sample) -> None:  # on Zenoh's thread: hand over, in order
            self._client_events.put((sample.kind == zenoh.SampleKind.PUT, str(sample.key_expr)))
            self._wake(_W_CLIENT)

        keep(s.liveliness().declare_subscriber(k.client_tokens, _direct(on_client), history=True))
        keep(s.liveliness().declare_token(k.server_token))  # last: the server is ready

    def _undeclare_and_close(self) -> None:
        for obj in reversed(self._decls):
            try:
                obj.undeclare()
            except Exception as exc:  # the session may already be going down
                log.debug("undeclare %r: %s", obj, exc)
        self._decls.clear()
        self._data_pubs.clear()
        self._inbox = None
        self._refuse_pending()  # nothing new can arrive now
        if self._session is not None:
            session, self._session = self._session, None
            session.close()

    @property
    def endpoints(self) -> list[str]:
        """The endpoints this node listens on (as configured)."""
        return list(self._listen)
