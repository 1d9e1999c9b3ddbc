"""ROS 2 messages as CDR bytes, through ``rosbags``' ROS 2 Jazzy typestore.

The typestore gives the definitions, the CDR encoding (with its 4-byte encapsulation header,
``00 01 00 00`` for little-endian CDR) and the RIHS01 type hashes (REP-2016) that rmw_zenoh
puts in keys and tokens; nothing here serialises by hand. Builders make the messages aisd
publishes from plain numbers (SI units, as ROS uses: m, rad, s).
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

from ais.proto.ros2.names import dds_type_name

ODOMETRY = "nav_msgs/msg/Odometry"
RANGE = "sensor_msgs/msg/Range"
IMAGE = "sensor_msgs/msg/Image"
TF = "tf2_msgs/msg/TFMessage"
CLOCK = "rosgraph_msgs/msg/Clock"
TWIST = "geometry_msgs/msg/Twist"
STRING = "std_msgs/msg/String"


class CdrError(ValueError):
    """A payload that is not a CDR message of the expected type (names where and why)."""


@lru_cache(maxsize=1)
def typestore() -> Any:
    """rosbags' ROS 2 Jazzy typestore (built once; importing it costs ~0.1 s)."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


@lru_cache(maxsize=None)
def type_hash(msgtype: str) -> str:
    """``RIHS01_<64 hex>`` of ``msgtype`` in Jazzy (rosbags ``hash_rihs01``)."""
    return typestore().hash_rihs01(msgtype)


@lru_cache(maxsize=None)
def wire_type(msgtype: str) -> tuple[str, str]:
    """(DDS type name, RIHS01 hash): the two key chunks of a topic of ``msgtype``."""
    return dds_type_name(msgtype), type_hash(msgtype)


def encode(msg: Any, msgtype: str) -> bytes:
    """``msg`` as little-endian CDR with its encapsulation header."""
    return bytes(typestore().serialize_cdr(msg, msgtype))


def decode(raw: bytes, msgtype: str, *, where: str) -> Any:
    """CDR bytes as a ``msgtype`` message; CdrError naming ``where`` (a topic) and why."""
    if len(raw) < 4 or raw[0] != 0 or raw[1] not in (0, 1):
        raise CdrError(f"{where}: not a CDR payload: the encapsulation header is {bytes(raw[:4]).hex() or 'missing'}"
                       " (expected 00 01 for little-endian CDR, or 00 00)")
    try:
        return typestore().deserialize_cdr(raw, msgtype)
    except Exception as exc:  # rosbags raises struct.error, IndexError, UnicodeDecodeError, ...
        raise CdrError(f"{where}: malformed {msgtype} CDR ({len(raw)} bytes): {type(exc).__name__}: {exc}") from None


def _t(name: str) -> Any:
    return typestore().types[name]


def stamp(time_s: float) -> Any:
    """builtin_interfaces/Time of ``time_s`` [s] (seconds and nanoseconds, never negative)."""
    ns = max(0, round(time_s * 1e9))
    return _t("builtin_interfaces/msg/Time")(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_s(t: Any) -> float:
    """[s] of a builtin_interfaces/Time."""
    return t.sec + t.nanosec * 1e-9


def header(time_s: float, frame_id: str) -> Any:
    """std_msgs/Header."""
    return _t("std_msgs/msg/Header")(stamp=stamp(time_s), frame_id=frame_id)


def yaw_quaternion(yaw: float) -> Any:
    """geometry_msgs/Quaternion of a rotation by ``yaw`` [rad] about z."""
    return _t("geometry_msgs/msg/Quaternion")(x=0.0, y=0.0, z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0))


def quaternion_yaw(q: Any) -> float:
    """[rad] the yaw of a geometry_msgs/Quaternion (rotation about z; roll and pitch ignored)."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _vec(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> Any:
    return _t("geometry_msgs/msg/Vector3")(x=float(x), y=float(y), z=float(z))


def twist(vx: float, vy: float, va: float) -> Any:
    """geometry_msgs/Twist: ``vx``, ``vy`` [m/s] in the robot frame, ``va`` [rad/s] about z."""
    return _t(TWIST)(linear=_vec(vx, vy), angular=_vec(z=va))


def odometry(time_s: float, frame: str, child: str, x: float, y: float, yaw: float, vx: float, vy: float,
             va: float) -> Any:
    """nav_msgs/Odometry: pose in ``frame``, twist in ``child`` (the robot frame), no covariance."""
    import numpy as np

    pose = _t("geometry_msgs/msg/Pose")(position=_t("geometry_msgs/msg/Point")(x=float(x), y=float(y), z=0.0),
                                        orientation=yaw_quaternion(yaw))
    zeros = np.zeros(36, dtype=np.float64)
    return _t(ODOMETRY)(
        header=header(time_s, frame), child_frame_id=child,
        pose=_t("geometry_msgs/msg/PoseWithCovariance")(pose=pose, covariance=zeros),
        twist=_t("geometry_msgs/msg/TwistWithCovariance")(twist=twist(vx, vy, va), covariance=zeros.copy()))


def transform(time_s: float, parent: str, child: str, x: float, y: float, yaw: float) -> Any:
    """geometry_msgs/TransformStamped of ``child`` in ``parent``."""
    tf = _t("geometry_msgs/msg/Transform")(translation=_vec(x, y), rotation=yaw_quaternion(yaw))
    return _t("geometry_msgs/msg/TransformStamped")(header=header(time_s, parent), child_frame_id=child, transform=tf)


def tf_message(transforms: list[Any]) -> Any:
    """tf2_msgs/TFMessage of ``transforms``."""
    return _t(TF)(transforms=transforms)


def range_msg(time_s: float, frame: str, *, infrared: bool, fov_rad: float, min_m: float, max_m: float,
              range_m: float) -> Any:
    """sensor_msgs/Range of one sensor (ULTRASOUND, or INFRARED with ``infrared``); variance 0: unknown."""
    cls = _t(RANGE)
    return cls(header=header(time_s, frame), radiation_type=cls.INFRARED if infrared else cls.ULTRASOUND,
               field_of_view=float(fov_rad), min_range=float(min_m), max_range=float(max_m), range=float(range_m),
               variance=0.0)


def clock(time_s: float) -> Any:
    """rosgraph_msgs/Clock at ``time_s`` [s]."""
    return _t(CLOCK)(clock=stamp(time_s))


def image(time_s: float, frame: str, width: int, height: int, encoding: str, pixels: bytes) -> Any:
    """sensor_msgs/Image: row-major from the top-left, no row padding (``rgb8`` or ``mono8``)."""
    import numpy as np

    channels = {"rgb8": 3, "mono8": 1}[encoding]
    return _t(IMAGE)(header=header(time_s, frame), height=int(height), width=int(width), encoding=encoding,
                     is_bigendian=0, step=int(width) * channels, data=np.frombuffer(pixels, dtype=np.uint8))
