"""aisd's Zenoh front-end: the server core (``core.py``) behind the key layout of ``ais.proto.keys``.

The node declares the keys, receives, hands what arrives to its :class:`DeviceServer` and
puts what the core returns; the policy (who may command, the watchdog, stepping, requests)
is the core's, which runs the same without Zenoh (``ais.client.inproc``).

Threading: one thread (the one that runs :meth:`Node.serve`) owns the core and so the host
and its drivers. Everything clients put under the prefix (commands, step requests) lands in
one Zenoh FIFO channel that this thread reads in arrival order, so a command received before
a step request is applied before that step. Queries arrive through a short callback that
queues the query and drops a session-local "wake" sample into the same FIFO, so they too are
answered (then dropped) in arrival order by the owning thread. The real-time ticker and
:meth:`Node.stop` wake it the same way.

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
import os
import queue
import secrets
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import zenoh

from ais.proto import Ack, encode
from ais.proto.cpus import available_cpus, check_cpu, keep_threads_off, move_this_thread_off, pin_this_thread
from ais.proto.sim import WorldInfo
from ais.proto.transport import DEFAULT_LISTEN, open_session, session_config
from ais.server.core import DEFAULT_HOLD_TIMEOUT_S, DeviceServer, NodeStats, StepOut
from ais.server.host import DeviceHost
from ais.server.ros2_bridge import Ros2Bridge
from ais.server.watchdog import DEFAULT_TIMEOUT_S

__all__ = ["INBOX_CAPACITY", "LOCKSTEP_SPIN_S", "Node", "NodeStats"]

LOCKSTEP_SPIN_S = 0.001  # [s] how long the lockstep loop polls before a blocking wait
log = logging.getLogger("ais.server")

# Inbox routes (identity-compared in the hot loop) and wake-up reasons.
_CMD, _STEP, _WAKE = "cmd", "step", "wake"
_W_QUERY, _W_TICK, _W_STOP, _W_CLIENT, _W_ROS2 = b"query", b"tick", b"stop", b"client", b"ros2"
INBOX_CAPACITY = 4096  # samples; a full inbox blocks the senders (BLOCK), it never drops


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

    __slots__ = ("pub", "matched", "_listener")

    def __init__(self, pub: zenoh.Publisher) -> None:
        self.pub = pub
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


class _Closer:
    """Something closed with the declarations (undeclared in reverse order at close)."""

    __slots__ = ("undeclare",)

    def __init__(self, close: Callable[[], None]) -> None:
        self.undeclare = close


class Node:
    """A device host served on Zenoh: data out, commands and requests in.

    Build it on a :class:`DeviceHost` (the node makes its :class:`DeviceServer` core), or on
    a core with ``core=``; :meth:`open` it (session and declarations), then run :meth:`serve`
    on the thread that will own the core; :meth:`stop` (from any thread) ends it cleanly.
    The node closes the core (and so the drivers) when it closes.
    """

    def __init__(
        self,
        host: DeviceHost | None = None,
        *,
        core: DeviceServer | None = None,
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
        hold_timeout_s: float = DEFAULT_HOLD_TIMEOUT_S,
        ros2_domain: int | None = None,
    ) -> None:
        if (host is None) == (core is None):
            raise TypeError("Node: give a host or a core, not both")
        self.core = core if core is not None else DeviceServer(
            host, lockstep=lockstep, speed=speed, prefix=prefix, cmd_timeout_s=cmd_timeout_s,  # type: ignore[arg-type]
            hold_timeout_s=hold_timeout_s)
        self.keys = self.core.keys
        self.cpu = None if cpu is None else check_cpu(cpu)
        self._cpus = available_cpus() if cpu is not None else set()  # before anything is pinned
        self._conf = session_config(
            mode="router",
            listen=list(listen),
            connect=list(connect) or None,
            multicast=multicast,
            config_file=config_file,
        )
        self._express_data = express_data
        self._listen = list(listen)
        self._queries: queue.SimpleQueue[tuple[str, zenoh.Query]] = queue.SimpleQueue()
        self._routes: dict[str, tuple[str, Any]] = {}
        # Only this session puts here (a random key, so no client can wake the loop).
        self._wake_key = f"{self.keys.prefix}/sim/wake/{secrets.token_hex(8)}"
        self._inbox: Any = None
        self._stopping = threading.Event()
        self._tick_pending = False
        self._session: zenoh.Session | None = None
        self._decls: list[Any] = []  # undeclared in reverse order at close
        self._data_pubs: dict[Any, _Outlet] = {}
        self._clock_pub: _Outlet | None = None
        self._frame_pub: zenoh.Publisher | None = None
        self._client_events: queue.SimpleQueue[tuple[bool, str]] = queue.SimpleQueue()
        # ``ros2_domain`` given: the robots are on the ROS 2 graph too (ais.server.ros2_bridge).
        self.ros2: Ros2Bridge | None = None
        if ros2_domain is not None:
            self.ros2 = Ros2Bridge(self.core, domain=ros2_domain)
            self.core.ros2_counters = self.ros2.stats
        self._closed = False

    # ---- what the core holds, for operators and tests ------------------------------------

    @property
    def host(self) -> DeviceHost:
        """The hosted drivers."""
        return self.core.host

    @property
    def stats(self) -> NodeStats:
        """The core's counters."""
        return self.core.stats

    @property
    def control(self) -> Any:
        """The core's control table."""
        return self.core.control

    @property
    def watchdog(self) -> Any:
        """The core's command watchdog."""
        return self.core.watchdog

    @property
    def lockstep(self) -> bool:
        """True if the world advances one period per step request."""
        return self.core.lockstep

    @property
    def speed(self) -> float:
        """The real-time multiple."""
        return self.core.speed

    @property
    def period_s(self) -> float:
        """[s] time per step (the world's control period, or the drivers' data period)."""
        return self.core.period_s

    def world_info(self) -> WorldInfo:
        """What ``sim/req/info`` answers."""
        return self.core.world_info()

    # ---- life cycle -------------------------------------------------------------------

    def open(self) -> "Node":
        """Open the router session and declare publishers, subscribers, queryables, tokens."""
        if self._session is not None:
            return self
        self._session = open_session(self._conf)
        try:
            self._declare()
            self._publish(self.core.start())  # a world that cannot sample fails here, before "ready"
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
            self.core.close()  # stops every base first; a failing driver does not block shutdown
        finally:
            self._undeclare_and_close()

    # ---- main loops ---------------------------------------------------------------------

    def _serve_loop(self) -> None:
        recv, try_recv, routes, core = self._inbox.recv, self._inbox.try_recv, self._routes, self.core
        # Lockstep: poll (yielding) for a while before blocking, since a blocking wait lets the
        # vCPU idle and the next step then runs on cold caches (docs/benchmarks.md, "Polling").
        # Real time has nothing to gain.
        spin_s = LOCKSTEP_SPIN_S if self.lockstep else 0.0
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
            route = routes.get(str(sample.key_expr))
            if route is None:
                continue  # a key under the prefix that is not ours to serve
            kind, target = route
            if kind is _CMD:
                att = sample.attachment  # the holder's grant, if the sender has one
                core.command(target, sample.payload.to_bytes(), att.to_bytes() if att is not None else b"")
            elif kind is _STEP:
                att = sample.attachment
                out = core.step(sample.payload.to_bytes(), att.to_bytes() if att is not None else b"")
                if out is not None:
                    self._publish(out)
            else:
                why = sample.payload.to_bytes()
                if why == _W_QUERY:
                    try:
                        key, query = self._queries.get_nowait()  # one wake-up per query, in order
                    except queue.Empty:
                        continue
                    self._on_query(key, query)
                elif why == _W_TICK:
                    self._tick_pending = False
                    self._publish(core.tick())
                elif why == _W_CLIENT:
                    core.client_event(*self._client_events.get_nowait())
                elif why == _W_ROS2 and self.ros2 is not None:
                    self.ros2.drain()

    def _serve_realtime(self) -> None:
        sched = self.core.schedule
        assert sched is not None
        ticker = threading.Thread(target=self._tick_forever, args=(sched,), name="aisd-ticker", daemon=True)
        ticker.start()
        try:
            self._serve_loop()
        finally:
            self._stopping.set()
            ticker.join(timeout=5.0)

    def _tick_forever(self, sched: Any) -> None:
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

    # ---- publishing -----------------------------------------------------------------------

    def _publish(self, out: StepOut) -> None:
        """Put one step: each device's data (where somebody listens), the tick, then the frame."""
        t0 = time.perf_counter()
        pubs = self._data_pubs
        data, clock, frame = out.payloads()
        for addr, payload in data.items():
            pub = pubs.get(addr)
            if pub is not None:
                pub.put(payload)
        if not out.refused:
            self._clock_pub.put(clock)  # type: ignore[union-attr]
        self._frame_pub.put(frame)  # type: ignore[union-attr]  # last: the whole step
        if self.ros2 is not None and not out.refused:
            self.ros2.publish(out)
        if out.advanced:  # a step, not a sample at open or reset
            self.core.stats.step_busy_s += time.perf_counter() - t0

    # ---- requests ---------------------------------------------------------------------

    def _on_query(self, key: str, query: zenoh.Query) -> None:
        """Answer on the queryable's own key (concrete, even when the get used a wildcard)."""
        with query:  # dropping the query finalises the client's get
            payload, att = query.payload, query.attachment
            reply, publish = self.core.request(key, payload.to_bytes() if payload is not None else b"",
                                               att.to_bytes() if att is not None else b"")
            if publish is not None:
                self._publish(publish)
            try:
                query.reply(key, reply)
            except Exception as exc:  # a get whose selector our key does not satisfy, a client gone
                log.debug("reply on %s: %s", key, exc)

    def _refuse_pending(self) -> None:
        """Answer queries still queued at shutdown, so no client waits for its timeout."""
        while True:
            try:
                key, query = self._queries.get_nowait()
            except queue.Empty:
                return
            with query:
                try:
                    query.reply(key, encode(Ack(ok=False, error="aisd is shutting down")))
                except Exception as exc:  # the client may be gone
                    log.debug("refusing %s: %s", query.key_expr, exc)

    # ---- declarations -----------------------------------------------------------------

    def _declare(self) -> None:
        s, k, core = self._session, self.keys, self.core
        assert s is not None
        block = zenoh.CongestionControl.BLOCK  # control loops need every sample
        remote = zenoh.Locality.REMOTE  # our own puts never come back into the inbox

        def keep(obj: Any) -> Any:
            self._decls.append(obj)
            return obj

        def on_query(query: zenoh.Query, key: str) -> None:
            self._queries.put((key, query))
            self._wake(_W_QUERY)

        # The one inbox: every put under the prefix, in arrival order.
        self._inbox = keep(s.declare_subscriber(f"{k.prefix}/**", zenoh.handlers.FifoChannel(INBOX_CAPACITY)))
        self._routes = {k.sim_step: (_STEP, None), self._wake_key: (_WAKE, None)}
        self._routes.update({key: (_CMD, target) for key, target in core.cmd_keys.items()})
        for addr in core.devices:
            self._data_pubs[addr] = keep(_Outlet(s.declare_publisher(
                k.data(addr), congestion_control=block, express=self._express_data, allowed_destination=remote)))
            keep(s.liveliness().declare_token(k.device_token(addr)))
        for key in core.requests:
            keep(s.declare_queryable(key, _direct(lambda q, key=key: on_query(q, key)), complete=True))
        # Per-device data and the tick are not express: they queue in the current batch and
        # the express frame, put last, sends that batch at once (order kept within a priority).
        self._clock_pub = keep(_Outlet(s.declare_publisher(
            k.sim_clock, congestion_control=block, express=self._express_data, allowed_destination=remote)))
        self._frame_pub = keep(s.declare_publisher(
            k.sim_frame, congestion_control=block, express=True, allowed_destination=remote))

        def on_client(sample: zenoh.Sample) -> None:  # on Zenoh's thread: hand over, in order
            self._client_events.put((sample.kind == zenoh.SampleKind.PUT, str(sample.key_expr)))
            self._wake(_W_CLIENT)

        keep(s.liveliness().declare_subscriber(k.client_tokens, _direct(on_client), history=True))
        if self.ros2 is not None:
            self.ros2.open(s, lambda: self._wake(_W_ROS2))
            keep(_Closer(self.ros2.close))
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
