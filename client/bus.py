"""Raw key access for tools: subscribe, publish raw payloads, answer requests, list tokens.

PlayerClient speaks frames and proxies; tools (``aisc echo``, ``record``, ``replay``, ``view``)
need the keys themselves: every sample under a key expression with its key, payload bytes and
time, payloads put back on their keys, liveliness tokens. Applications under client/ never
import zenoh, so this is the library's small raw API for them.

    with Bus("tcp/127.0.0.1:7447") as bus, bus.subscribe("**") as sub:
        for sample in sub.take(10):
            print(sample.key, len(sample.payload))

Subscriptions are Zenoh FIFO channels (filled without Python on Zenoh's threads, no sample
dropped: a full channel makes Zenoh hold the link, and BLOCK puts wait). A blocking ``recv``
on a Zenoh channel cannot be interrupted or closed from another thread, so ``recv`` polls
``try_recv`` with a short, growing sleep (0.2 to 5 ms): a tool's reading loop can time out,
be stopped and answer Ctrl-C. PlayerClient's hot path does not go through here.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import zenoh

from ais.client.errors import RequestFailed, ServerNotFound, ServerTimeout
from ais.proto import KeyLayout
from ais.proto.transport import DEFAULT_CONNECT, open_session, session_config

_BLOCK = zenoh.CongestionControl.BLOCK
DEFAULT_CAPACITY = 1 << 16  # samples a subscription holds before Zenoh holds the link


@dataclass(frozen=True, slots=True)
class RawSample:
    """One sample as it arrived: full key, payload bytes, and its times (Unix ns)."""

    key: str
    payload: bytes
    time_ns: int  # when this process took it off the channel
    publish_ns: int | None  # the router's timestamp of the sample, if it stamped it

    def rel(self, keys: KeyLayout) -> str:
        """The key below the prefix (``pioneer/sonar/0/data``), or the full key if not under it."""
        head = keys.prefix + "/"
        return self.key[len(head):] if self.key.startswith(head) else self.key


class Subscription:
    """Samples on one key expression, oldest first; a context manager that undeclares it."""

    def __init__(self, sub: zenoh.Subscriber, keyexpr: str) -> None:
        self._sub = sub
        self.keyexpr = keyexpr
        self._lock = threading.Lock()  # try_recv and undeclare must not overlap
        self._closed = False

    @property
    def closed(self) -> bool:
        """True once :meth:`close` ran."""
        return self._closed

    def try_recv(self) -> RawSample | None:
        """The next sample if one is waiting, else None (also once closed)."""
        with self._lock:
            if self._closed:
                return None
            sample = self._sub.try_recv()
        if sample is None:
            return None
        ts = sample.timestamp
        return RawSample(
            key=str(sample.key_expr),
            payload=sample.payload.to_bytes(),
            time_ns=time.time_ns(),
            publish_ns=ts.get_time_as_ntp64().as_nanos() if ts is not None else None,
        )

    def recv(self, timeout_s: float | None = None) -> RawSample | None:
        """The next sample; None after ``timeout_s`` (None: wait until one comes or close)."""
        deadline = None if timeout_s is None else time.monotonic() + max(0.0, timeout_s)
        pause = 0.0002
        while True:
            sample = self.try_recv()
            if sample is not None or self._closed:
                return sample
            if deadline is not None:
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                time.sleep(min(pause, left))
            else:
                time.sleep(pause)
            pause = min(pause * 2, 0.005)

    def take(self, n: int | None = None, *, timeout_s: float | None = None) -> Iterator[RawSample]:
        """Yield up to ``n`` samples (None: until closed); stop after ``timeout_s`` without one."""
        got = 0
        while n is None or got < n:
            sample = self.recv(timeout_s)
            if sample is None:
                return
            got += 1
            yield sample

    def close(self) -> None:
        """Undeclare the subscriber (idempotent); samples still queued are dropped."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            try:
                self._sub.undeclare()
            except Exception:
                pass  # the session is already closing

    def __enter__(self) -> "Subscription":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class Declared:
    """Something declared on the bus (a token, a queryable, a publisher); ``close`` undeclares it."""

    def __init__(self, obj: Any) -> None:
        self._obj = obj

    def close(self) -> None:
        """Undeclare it (idempotent)."""
        obj, self._obj = self._obj, None
        if obj is not None:
            try:
                obj.undeclare()
            except Exception:
                pass  # the session is already closing


class Publisher(Declared):
    """Raw payloads onto one key (reliable: blocks rather than drops when the link is full)."""

    def __init__(self, pub: zenoh.Publisher, key: str) -> None:
        super().__init__(pub)
        self.key = key
        self._pub = pub

    def put(self, payload: bytes) -> None:
        """Publish ``payload`` as it is."""
        self._pub.put(payload)


RequestHandler = Callable[[str, bytes], bytes | None]
"""(full key, request payload) -> reply payload, or None to send no reply."""


class Bus:
    """A Zenoh session for raw key access under one ``prefix``.

    Client mode connects to ``connect`` (an aisd router); ``listen`` with ``mode="router"``
    makes this process the router others connect to (``aisc replay``). Key arguments are
    below the prefix (``sim/clock``, ``pioneer/sonar/0/data``, ``**``). Raises
    ServerNotFound if the session cannot be opened.
    """

    def __init__(
        self,
        connect: str | Sequence[str] | None = DEFAULT_CONNECT,
        *,
        prefix: str = "ais",
        listen: Sequence[str] | None = None,
        mode: str = "client",
        config_file: str | Path | None = None,
        timeout_s: float = 5.0,
        use_env: bool = True,
        _session: zenoh.Session | None = None,
    ) -> None:
        if not timeout_s > 0:
            raise ValueError(f"timeout_s {timeout_s!r}: must be > 0")
        self.keys = KeyLayout(prefix)
        self.timeout_s = float(timeout_s)
        self.endpoints = [connect] if isinstance(connect, str) else list(connect or [])
        self._owned = _session is None
        self._decls: list[Declared | Subscription] = []
        self._closed = False
        if _session is not None:
            self._session = _session
            return
        try:
            conf = session_config(
                mode=mode,  # type: ignore[arg-type]
                listen=list(listen) if listen is not None else None,
                connect=self.endpoints or None,
                config_file=config_file,
                use_env=use_env,
            )
            self._session = open_session(conf)
        except ConnectionError as exc:
            raise ServerNotFound(f"no zenoh router at {', '.join(self.endpoints) or '?'}: {exc}") from None

    @classmethod
    def attach(cls, client: Any) -> "Bus":
        """A Bus on a PlayerClient's own session (so its puts keep order with the client's);
        closing it undeclares what it declared and leaves the session to the client."""
        return cls(None, prefix=client.keys.prefix, timeout_s=client.timeout_s, _session=client._session)

    def key(self, rel: str) -> str:
        """The full key of ``rel`` (a key or key expression below the prefix)."""
        rel = rel.strip("/")
        if not rel:
            raise ValueError("key: empty (give a key below the prefix, e.g. sim/clock)")
        return f"{self.keys.prefix}/{rel}"

    def _keep(self, obj: Any) -> Any:
        self._decls.append(obj)
        return obj

    def subscribe(self, rel: str = "**", *, capacity: int = DEFAULT_CAPACITY) -> Subscription:
        """Every sample on the key expression ``rel`` below the prefix, from now on."""
        keyexpr = self.key(rel)
        try:
            sub = self._session.declare_subscriber(keyexpr, zenoh.handlers.FifoChannel(capacity))
        except Exception as exc:
            raise ValueError(f"key expression {keyexpr!r}: {exc}") from None
        return self._keep(Subscription(sub, keyexpr))

    def publisher(self, rel: str, *, express: bool = False) -> Publisher:
        """A reliable publisher of raw payloads on the key ``rel`` below the prefix."""
        key = self.key(rel)
        try:
            pub = self._session.declare_publisher(key, congestion_control=_BLOCK, express=express)
        except Exception as exc:
            raise ValueError(f"key {key!r}: {exc}") from None
        return self._keep(Publisher(pub, key))

    def put(self, rel: str, payload: bytes) -> None:
        """Publish one raw payload on ``rel`` (reliable)."""
        self._session.put(self.key(rel), payload, congestion_control=_BLOCK)

    def request(self, rel: str, payload: bytes = b"", *, timeout_s: float | None = None) -> bytes:
        """The first reply's payload to a get on ``rel``; ServerTimeout if none comes,
        RequestFailed if the replier answered with an error."""
        key = self.key(rel)
        timeout = self.timeout_s if timeout_s is None else max(0.01, timeout_s)
        for reply in self._session.get(key, payload=payload, timeout=timeout):
            if reply.ok is None:
                raise RequestFailed(f"{key}: {reply.err.payload.to_string()}")
            return reply.ok.payload.to_bytes()
        raise ServerTimeout(f"no reply to '{key}' within {timeout:g} s")

    def serve(self, rel: str, handler: RequestHandler) -> Declared:
        """Answer gets on the key expression ``rel`` with ``handler`` (run on Zenoh's thread:
        keep it short). A handler that raises answers with an error reply naming it."""

        def on_query(query: zenoh.Query) -> None:
            with query:  # dropping the query finalises the get
                key = str(query.key_expr)
                raw = query.payload.to_bytes() if query.payload is not None else b""
                try:
                    reply = handler(key, raw)
                except Exception as exc:
                    query.reply_err(f"{key}: {type(exc).__name__}: {exc}")
                    return
                if reply is not None:
                    query.reply(key, reply)

        q = self._session.declare_queryable(self.key(rel), zenoh.handlers.Callback(on_query, indirect=False))
        return self._keep(Declared(q))

    def declare_token(self, rel: str) -> Declared:
        """Announce a liveliness token ``rel`` below the prefix (``@server``, ``@dev/...``)."""
        return self._keep(Declared(self._session.liveliness().declare_token(self.key(rel))))

    def tokens(self, rel: str = "@dev/**", *, timeout_s: float | None = None) -> list[str]:
        """The full keys of the liveliness tokens alive on ``rel``, sorted."""
        timeout = self.timeout_s if timeout_s is None else timeout_s
        found = set()
        for reply in self._session.liveliness().get(self.key(rel), timeout=timeout):
            if reply.ok is not None:
                found.add(str(reply.ok.key_expr))
        return sorted(found)

    def wait_for_token(self, rel: str = "@server", *, timeout_s: float | None = None) -> bool:
        """True once a liveliness token on ``rel`` is alive (bounded by ``timeout_s``)."""
        seen = threading.Event()

        def on_token(sample: zenoh.Sample) -> None:
            if sample.kind == zenoh.SampleKind.PUT:
                seen.set()

        sub = self._session.liveliness().declare_subscriber(
            self.key(rel), zenoh.handlers.Callback(on_token, indirect=False), history=True
        )
        try:
            return seen.wait(self.timeout_s if timeout_s is None else timeout_s)
        finally:
            sub.undeclare()

    def wait_for_subscriber(self, rel: str = "**", *, timeout_s: float | None = None) -> bool:
        """True once some subscriber elsewhere matches the key expression ``rel`` (bounded)."""
        matched = threading.Event()

        def on_status(status: zenoh.MatchingStatus) -> None:
            if status.matching:
                matched.set()

        pub = self._session.declare_publisher(self.key(rel))
        try:
            listener = pub.declare_matching_listener(zenoh.handlers.Callback(on_status, indirect=False))
            if pub.matching_status.matching:
                matched.set()
            try:
                return matched.wait(self.timeout_s if timeout_s is None else timeout_s)
            finally:
                listener.undeclare()
        finally:
            pub.undeclare()

    def close(self) -> None:
        """Undeclare everything declared here, then close the session if this Bus opened it."""
        if self._closed:
            return
        self._closed = True
        for obj in reversed(self._decls):
            obj.close()
        self._decls.clear()
        if self._owned:
            self._session.close()

    def __enter__(self) -> "Bus":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Bus({', '.join(self.endpoints)!r}, prefix={self.keys.prefix!r})"



def server_bus(connect: str | Sequence[str], *, prefix: str = "ais", timeout_s: float = 5.0,
               config_file: str | Path | None = None) -> Bus:
    """A Bus connected to ``connect`` on which an aisd server (or a replay) is announced;
    ServerNotFound (naming the endpoint and prefix) if none is within ``timeout_s``.
    ``config_file``: a Zenoh JSON5 file (TLS, user/password), else ``$ZENOH_CONFIG``."""
    bus = Bus(connect, prefix=prefix, timeout_s=timeout_s, config_file=config_file)
    if not bus.wait_for_token("@server", timeout_s=timeout_s):
        bus.close()
        where = connect if isinstance(connect, str) else ", ".join(connect)
        raise ServerNotFound(
            f"no aisd server at {where}: nothing announced '{prefix}/@server' within {timeout_s:g} s (wrong --prefix?)"
        )
    return bus
