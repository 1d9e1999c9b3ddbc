"""A ROS 2 node on a Zenoh session, as rmw_zenoh makes one: tokens, publishers, subscriptions.

``ros2 node list`` lists a node from its ``NN`` token and ``ros2 topic list`` a topic from
the ``MP``/``MS`` tokens, so each publisher and subscription declares its token beside its
Zenoh publisher or subscriber (ros2/rmw_zenoh rmw_zenoh_cpp/src/detail/rmw_publisher_data.cpp
and rmw_subscription_data.cpp). A publisher puts CDR with the attachment (sequence number
from 1, wall-clock timestamp, the GID hashed from its token) and skips the encoding while no
subscriber matches; a subscription takes every type on its topic (``<domain>/<topic>/*/*``)
so that a publisher of the wrong type or type hash is seen, counted and dropped, not missed.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import zenoh

from ais.proto.ros2.attachment import Attachment
from ais.proto.ros2.messages import encode, wire_type
from ais.proto.ros2.names import DEFAULT_QOS, Qos, check_topic, entity_token, gid_of, node_token, topic_key


@dataclass(frozen=True, slots=True)
class Received:
    """One sample on a subscription's topic, before any checking: its key chunks and bytes."""

    key: str
    dds_type: str
    type_hash: str
    payload: bytes
    attachment: bytes | None


class RosPublisher:
    """A ROS 2 publisher: a Zenoh publisher on the topic key, its token, sequence and GID."""

    def __init__(self, session: zenoh.Session, key: str, token: str, msgtype: str, qos: Qos) -> None:
        self.key, self.token, self.msgtype = key, token, msgtype
        self.gid = gid_of(token)
        self.seq = 0
        self.published = 0
        reliable = qos.reliability != 2
        self._pub = session.declare_publisher(
            key, congestion_control=zenoh.CongestionControl.DROP,
            reliability=zenoh.Reliability.RELIABLE if reliable else zenoh.Reliability.BEST_EFFORT)
        self.matched = True  # until the listener knows better
        self._listener = self._pub.declare_matching_listener(
            zenoh.handlers.Callback(self._on_matching, indirect=False))
        self.matched = bool(self._pub.matching_status.matching)
        self._token = session.liveliness().declare_token(token)

    def _on_matching(self, status: zenoh.MatchingStatus) -> None:
        self.matched = bool(status.matching)

    def put_cdr(self, payload: bytes) -> None:
        """Put CDR bytes with the next attachment."""
        self.seq += 1
        att = Attachment(self.seq, time.time_ns(), self.gid).encode()
        self._pub.put(payload, attachment=att)
        self.published += 1

    def publish(self, build: Callable[[], Any]) -> bool:
        """Build (only if somebody listens), encode and put a message; whether it went out."""
        if not self.matched:
            return False
        self.put_cdr(encode(build(), self.msgtype))
        return True

    def undeclare(self) -> None:
        """Undeclare the token, the listener and the publisher."""
        for obj in (self._token, self._listener, self._pub):
            try:
                obj.undeclare()
            except Exception:  # the session may already be going down
                pass


class RosNode:
    """A ROS 2 node named ``name`` in ``namespace`` on ``session``, in ROS domain ``domain``.

    Entities get ids 1, 2, ... as rmw_zenoh numbers a context's entities; the node is node 0
    of the session. :meth:`close` undeclares everything (the session stays open: its owner closes it).
    """

    def __init__(self, session: zenoh.Session, name: str, *, domain: int = 0, namespace: str = "/") -> None:
        if not (isinstance(domain, int) and 0 <= domain <= 232):
            raise ValueError(f"ROS domain {domain!r}: a ROS_DOMAIN_ID from 0 to 232")
        self.session, self.name, self.domain, self.namespace = session, name, domain, namespace
        self.zid = str(session.zid())
        self.nid = 0
        self._ids = itertools.count(1)
        self.token = node_token(domain, self.zid, self.nid, name, namespace=namespace)
        self._decls: list[Any] = [session.liveliness().declare_token(self.token)]
        self.publishers: list[RosPublisher] = []

    def _entity(self, kind: str, topic: str, msgtype: str, qos: Qos) -> tuple[str, str]:
        check_topic(topic)
        dds, h = wire_type(msgtype)
        token = entity_token(self.domain, self.zid, self.nid, next(self._ids), kind, self.name, topic, dds, h, qos,
                             namespace=self.namespace)
        return topic_key(self.domain, topic, dds, h), token

    def publisher(self, topic: str, msgtype: str, qos: Qos = DEFAULT_QOS) -> RosPublisher:
        """A publisher of ``msgtype`` on ``topic`` (a fully qualified name)."""
        key, token = self._entity("MP", topic, msgtype, qos)
        pub = RosPublisher(self.session, key, token, msgtype, qos)
        self.publishers.append(pub)
        return pub

    def subscription(self, topic: str, msgtype: str, on_sample: Callable[[Received], None],
                     qos: Qos = DEFAULT_QOS) -> str:
        """Subscribe ``on_sample`` (run on a Zenoh thread: keep it short) to every type on
        ``topic``; returns the key of ``msgtype`` on it."""
        key, token = self._entity("MS", topic, msgtype, qos)
        prefix = key.rsplit("/", 2)[0]

        def on(sample: zenoh.Sample) -> None:
            k = str(sample.key_expr)
            dds, h = k.rsplit("/", 2)[1:]
            att = sample.attachment
            on_sample(Received(k, dds, h, sample.payload.to_bytes(), att.to_bytes() if att is not None else None))

        self._decls.append(self.session.declare_subscriber(f"{prefix}/*/*", zenoh.handlers.Callback(on, indirect=False)))
        self._decls.append(self.session.liveliness().declare_token(token))
        return key

    def close(self) -> None:
        """Undeclare every publisher, subscription and token of this node."""
        for pub in self.publishers:
            pub.undeclare()
        self.publishers.clear()
        for obj in reversed(self._decls):
            try:
                obj.undeclare()
            except Exception:  # the session may already be going down
                pass
        self._decls.clear()
