"""rmw_zenoh's names: topic key expressions, liveliness tokens, the QoS string, GIDs.

All from ros2/rmw_zenoh: docs/design.md ("Topic and Service name mapping to Zenoh key
expressions", "Graph Cache") at 2feea92b2e423b74ae2a4c0171c56ac851db45af and
rmw_zenoh_cpp/src/detail/liveliness_utils.cpp (TopicInfo, Entity, qos_to_keyexpr) at
3411fdec149fe0c932f24d4d79ef908eb81d7482. Strings only: no Zenoh session is needed here.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from enum import IntEnum

import xxhash

ADMIN_SPACE = "@ros2_lv"  # liveliness_utils.cpp ADMIN_SPACE: a hermetic Zenoh namespace
GID_BYTES = 16  # RMW_GID_STORAGE_SIZE in Jazzy's rmw; design.md: "currently always 16"
_MSGTYPE = re.compile(r"^([A-Za-z][A-Za-z0-9_]*)/(msg|srv)/([A-Za-z][A-Za-z0-9_]*)$")


class Reliability(IntEnum):
    """rmw_qos_reliability_policy_e (ros2/rmw rmw/types.h)."""

    SYSTEM_DEFAULT = 0
    RELIABLE = 1
    BEST_EFFORT = 2


class Durability(IntEnum):
    """rmw_qos_durability_policy_e (ros2/rmw rmw/types.h)."""

    SYSTEM_DEFAULT = 0
    TRANSIENT_LOCAL = 1
    VOLATILE = 2


class History(IntEnum):
    """rmw_qos_history_policy_e (ros2/rmw rmw/types.h)."""

    SYSTEM_DEFAULT = 0
    KEEP_LAST = 1
    KEEP_ALL = 2


@dataclass(frozen=True)
class Qos:
    """The QoS policies a token carries (deadline, lifespan and liveliness: always the defaults)."""

    reliability: Reliability = Reliability.RELIABLE
    durability: Durability = Durability.VOLATILE
    history: History = History.KEEP_LAST
    depth: int = 10


# rclcpp's default (rmw_qos_profile_default: reliable, volatile, keep last 10) and its
# sensor-data profile (best effort, keep last 5), the two profiles ROS tools use for these topics.
DEFAULT_QOS = Qos()
SENSOR_QOS = Qos(reliability=Reliability.BEST_EFFORT, depth=5)
# rmw_zenoh's own defaults (qos.cpp): a field equal to these is left empty in the string.
_RMW_ZENOH_DEFAULT = Qos(Reliability.RELIABLE, Durability.VOLATILE, History.KEEP_LAST, 42)


def qos_keyexpr(qos: Qos) -> str:
    """The compact QoS chunk of a token: ``<rel>:<dur>:<hist>,<depth>:<deadline s>,<ns>:
    <lifespan s>,<ns>:<liveliness>,<lease s>,<ns>``, each field empty when it is rmw_zenoh's
    default (liveliness_utils.cpp qos_to_keyexpr). rclcpp's default profile gives ``::,10:,:,:,,``."""
    d = _RMW_ZENOH_DEFAULT

    def field(value: int, default: int) -> str:
        return "" if value == default else str(int(value))

    return (f"{field(qos.reliability, d.reliability)}:{field(qos.durability, d.durability)}:"
            f"{field(qos.history, d.history)},{field(qos.depth, d.depth)}:,:,:,,")


def dds_type_name(msgtype: str) -> str:
    """A ROS type as its CDR/DDS name: ``geometry_msgs/msg/Twist`` -> ``geometry_msgs::msg::dds_::Twist_``."""
    m = _MSGTYPE.match(msgtype)
    if m is None:
        raise ValueError(f"ROS type {msgtype!r}: expected <package>/msg/<Name>, e.g. geometry_msgs/msg/Twist")
    pkg, kind, name = m.groups()
    return f"{pkg}::{kind}::dds_::{name}_"


def _strip_slashes(name: str) -> str:
    """One leading and one trailing slash off, as liveliness_utils.cpp strip_slashes does."""
    if name.startswith("/"):
        name = name[1:]
    if name.endswith("/"):
        name = name[:-1]
    return name


def check_topic(topic: str) -> str:
    """A fully qualified ROS topic name (``/pioneer/odom``), or ValueError saying what is wrong."""
    if not re.fullmatch(r"(/[A-Za-z_][A-Za-z0-9_]*)+", topic or ""):
        raise ValueError(f"ROS topic {topic!r}: expected a fully qualified name such as /pioneer/odom"
                         " (tokens of letters, digits and _, not starting with a digit)")
    return topic


def topic_key(domain: int, topic: str, dds_type: str, type_hash: str) -> str:
    """``<domain_id>/<fully_qualified_name>/<type_name>/<type_hash>`` (design.md), e.g.
    ``0/chatter/std_msgs::msg::dds_::String_/RIHS01_df66...``."""
    return f"{int(domain)}/{_strip_slashes(topic)}/{dds_type}/{type_hash}"


def mangle(name: str) -> str:
    """A name with each ``/`` replaced by ``%`` (liveliness_utils.cpp mangle_name)."""
    return name.replace("/", "%")


def node_token(domain: int, zid: str, nid: int, name: str, *, namespace: str = "/", enclave: str = "/") -> str:
    """A node's liveliness token: ``@ros2_lv/<domain>/<zid>/<nid>/<nid>/NN/<enclave>/<ns>/<name>``."""
    return f"{ADMIN_SPACE}/{int(domain)}/{zid}/{nid}/{nid}/NN/{mangle(enclave)}/{mangle(namespace)}/{mangle(name)}"


def entity_token(domain: int, zid: str, nid: int, eid: int, kind: str, node: str, topic: str, dds_type: str,
                 type_hash: str, qos: Qos, *, namespace: str = "/", enclave: str = "/") -> str:
    """A publisher's (``MP``) or subscription's (``MS``) token: the node's chunks, then the
    mangled topic, the type name, the type hash and the QoS string (design.md, "Graph Cache")."""
    if kind not in ("MP", "MS", "SS", "SC"):
        raise ValueError(f"entity kind {kind!r}: one of MP, MS, SS, SC")
    return (f"{ADMIN_SPACE}/{int(domain)}/{zid}/{nid}/{eid}/{kind}/{mangle(enclave)}/{mangle(namespace)}/"
            f"{mangle(node)}/{mangle(topic)}/{mangle(dds_type)}/{mangle(type_hash)}/{qos_keyexpr(qos)}")


def gid_of(token: str) -> bytes:
    """The entity's GID: XXH3-128 of its token, low 64 bits then high 64, each little-endian
    (liveliness_utils.cpp Entity::Entity memcpy of low64 then high64 on a little-endian host).

    rmw_zenoh hashes with its own copy of XXH3 (simplified_xxhash3.cpp); this uses the xxhash
    library's XXH3_128 with seed 0, which that copy is a reduction of."""
    return xxhash.xxh3_128_intdigest(token.encode()).to_bytes(GID_BYTES, "little")
