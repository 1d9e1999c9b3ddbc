"""A ROS 2 participant for the tests, written from rmw_zenoh's documented format alone.

It uses zenoh, rosbags, struct and xxhash, and nothing of this project's ROS 2 code
(ais.proto.ros2), so a test that passes through it checks the project against the format
as ros2/rmw_zenoh documents it (docs/design.md at 2feea92b2e423b74ae2a4c0171c56ac851db45af:
``<domain_id>/<fully_qualified_name>/<type_name>/<type_hash>`` keys; the attachment of int64
LE sequence number, int64 LE ns timestamp, 1-byte GID length 16, 16 GID bytes).
"""

from __future__ import annotations

import struct
import threading
import time
from collections.abc import Callable
from typing import Any

import xxhash
import zenoh
from rosbags.typesys import Stores, get_typestore

TS = get_typestore(Stores.ROS2_JAZZY)


def dds(msgtype: str) -> str:
    """``pkg/msg/Name`` -> ``pkg::msg::dds_::Name_``."""
    pkg, kind, name = msgtype.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


def key(domain: int, topic: str, msgtype: str, type_hash: str | None = None) -> str:
    """The topic's key expression (design.md)."""
    return f"{domain}/{topic.strip('/')}/{dds(msgtype)}/{type_hash or TS.hash_rihs01(msgtype)}"


def attachment(seq: int, gid: bytes) -> bytes:
    """rmw_zenoh's 33-byte attachment."""
    return struct.pack("<qqB", seq, time.time_ns(), 16) + gid


def parse_attachment(raw: bytes | None) -> tuple[int, int, bytes]:
    """(sequence number, timestamp ns, GID) of a 33-byte attachment (AssertionError otherwise)."""
    assert raw is not None and len(raw) == 33, raw
    seq, ts, n = struct.unpack_from("<qqB", raw)
    assert n == 16
    return seq, ts, raw[17:]


def gid_of(token: str) -> bytes:
    """XXH3-128 of a token, low 64 bits then high 64, little-endian (liveliness_utils.cpp)."""
    h = xxhash.xxh3_128_intdigest(token.encode())
    return (h & (2**64 - 1)).to_bytes(8, "little") + (h >> 64).to_bytes(8, "little")


class Peer:
    """A zenoh session playing ROS 2 nodes: publish and subscribe in rmw_zenoh's format."""

    def __init__(self, *, connect: str | None = None, listen: str | None = None, domain: int = 0) -> None:
        conf = zenoh.Config()
        conf.insert_json5("mode", '"client"' if connect else '"router"')
        if connect:
            conf.insert_json5("connect/endpoints", f'["{connect}"]')
        if listen:
            conf.insert_json5("listen/endpoints", f'["{listen}"]')
        conf.insert_json5("scouting/multicast/enabled", "false")
        self.session = zenoh.open(conf)
        self.domain = domain
        self.cond = threading.Condition()
        self.got: dict[str, list[tuple[Any, tuple[int, int, bytes], str]]] = {}
        self._decls: list[Any] = []
        self._seq: dict[bytes, int] = {}

    def subscribe(self, topic: str, msgtype: str) -> None:
        """Collect ``topic``'s messages (deserialised with rosbags) in ``self.got[topic]``."""
        self.got[topic] = []

        def on(sample: zenoh.Sample) -> None:
            msg = TS.deserialize_cdr(sample.payload.to_bytes(), msgtype)
            att = sample.attachment
            with self.cond:
                self.got[topic].append((msg, parse_attachment(att.to_bytes() if att else None), str(sample.key_expr)))
                self.cond.notify_all()

        self._decls.append(self.session.declare_subscriber(key(self.domain, topic, msgtype), on))

    def wait(self, pred: Callable[[], bool], timeout_s: float = 10.0) -> bool:
        """Wait until ``pred()`` (under the lock) holds; whether it did."""
        with self.cond:
            return self.cond.wait_for(pred, timeout_s)

    def put(self, topic: str, msgtype: str, payload: bytes, *, gid: bytes = b"\x07" * 16,
            att: bytes | None | bool = True, type_hash: str | None = None) -> None:
        """Put raw CDR on ``topic`` with the next attachment of ``gid`` (``att``: bytes to send
        instead, None for none)."""
        seq = self._seq[gid] = self._seq.get(gid, 0) + 1
        a = attachment(seq, gid) if att is True else att
        self.session.put(key(self.domain, topic, msgtype, type_hash), payload, attachment=a)

    def publish(self, topic: str, msgtype: str, msg: Any, **kw: Any) -> None:
        """Put ``msg`` serialised by rosbags."""
        self.put(topic, msgtype, bytes(TS.serialize_cdr(msg, msgtype)), **kw)

    def tokens(self) -> list[str]:
        """Every ROS 2 liveliness token of the domain now."""
        return [str(r.ok.key_expr) for r in self.session.liveliness().get(f"@ros2_lv/{self.domain}/**", timeout=5.0)
                if r.ok is not None]

    def close(self) -> None:
        """Undeclare and close the session."""
        for d in self._decls:
            d.undeclare()
        self.session.close()


def twist(vx: float, va: float, vy: float = 0.0) -> Any:
    """A geometry_msgs/Twist."""
    V = TS.types["geometry_msgs/msg/Vector3"]
    return TS.types["geometry_msgs/msg/Twist"](linear=V(x=vx, y=vy, z=0.0), angular=V(x=0.0, y=0.0, z=va))
