"""The ``ros2`` driver: a differential-drive robot on a ROS 2 graph, hosted by aisd.

aisd reaches the robot over rmw_zenoh's wire (``ais.proto.ros2``): it subscribes the robot
file's ``[ros2]`` odometry topic (``nav_msgs/Odometry``) and one ``sensor_msgs/Range`` topic
per range sensor, and publishes ``geometry_msgs/Twist`` on its cmd_vel topic, as a ROS 2
node ``/aisd_ros2`` with its liveliness tokens. The ranger poses, limits and the drive's
bounds are the robot file's (``[[rangers]]``, ``[drive]``), so a controller sees the same
geometry as for the simulated robot. Devices: position2d 0 and each listed range array.

Options (``aisd serve --driver ros2``): ``connect``, the Zenoh router of the ROS 2 graph
(``--ros-connect``, default ``tcp/127.0.0.1:7447``, where ``ros2 run rmw_zenoh_cpp
rmw_zenohd`` listens); ``domain``, the ROS_DOMAIN_ID (``--ros-domain``, default the robot
file's ``domain_id``). The driver's session is a Zenoh client of that router.

Faults: no odometry (or no Range from every sensor) within ``stale_s`` fails the device; its
data is left out and commands raise DeviceFailed until messages flow again. Messages of the
wrong type or type hash, or malformed CDR, are counted (:attr:`Ros2Robots.counters`), logged
and dropped. ROS 2 bases have no motor power: ``motor_power`` off sends a zero Twist and
holds later commands at zero until it is on again.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydantic import BaseModel

from ais.drivers.base import Data, DeviceFailed, Driver, HostedDriver, Request, RobotSpec, standard_requests
from ais.drivers.description import RangerSpec
from ais.drivers.geometry import position2d_geom, ranger_geom
from ais.drivers.hardware import check_options
from ais.drivers.kinematics import clamp_setpoint
from ais.proto.bodies import body_maker
from ais.proto.codec import Body
from ais.proto.common import DeviceAddr, Interface, Pose2d
from ais.proto.ir import IrData
from ais.proto.position2d import MotorState, Position2dCmd, Position2dData
from ais.proto.ros2 import messages as m
from ais.proto.ros2.graph import Received, RosNode, RosPublisher
from ais.proto.ros2.names import SENSOR_QOS
from ais.proto.sim import RobotInfo
from ais.proto.sonar import SonarData
from ais.proto.transport import open_session, session_config

log = logging.getLogger("ais.drivers.ros2")
DRIVER_NAME = "ros2"
DEFAULT_ROUTER = "tcp/127.0.0.1:7447"  # rmw_zenohd's default listen port (rmw_zenoh docs/design.md)
_POSITION2D, _SONAR, _IR = body_maker(Position2dData), body_maker(SonarData), body_maker(IrData)


@dataclass
class _Ranges:
    addr: DeviceAddr
    spec: RangerSpec
    topics: list[str]
    ranges: np.ndarray  # [m] newest per sensor, NaN until heard
    seen: np.ndarray  # wall time of each sensor's newest Range


@dataclass
class _Robot:
    spec: RobotSpec
    pos: DeviceAddr
    odom_topic: str
    cmd: RosPublisher | None = None
    odom: tuple[float, ...] | None = None  # raw x, y, yaw, vx, vy, va
    odom_seen: float = 0.0
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)  # set_odom: reported = offset o raw
    motors: bool = True
    rangers: list[_Ranges] = field(default_factory=list)


def _compose(t: tuple[float, float, float], x: float, y: float, a: float) -> tuple[float, float, float]:
    c, s = math.cos(t[2]), math.sin(t[2])
    return t[0] + c * x - s * y, t[1] + s * x + c * y, math.remainder(t[2] + a, math.tau)


class Ros2Robots(HostedDriver):
    """The robots of one ``ros2`` driver, on one Zenoh session and one ROS 2 node."""

    def __init__(self, robots: Sequence[RobotSpec], options: Mapping[str, Any] | None) -> None:
        opts = check_options(DRIVER_NAME, options, {"connect": str, "domain": int}, ())
        descs = [r.description for r in robots]
        missing = [r.name for r in robots if r.description.ros2 is None]
        if missing:
            raise ValueError(f"ros2 driver: robot(s) {', '.join(missing)} have no [ros2] section in their robot file")
        domain = int(opts.get("domain", descs[0].ros2.domain_id))  # type: ignore[union-attr]
        self.period_s_ = min(d.ros2.period_s for d in descs)  # type: ignore[union-attr]
        self.counters: Counter = Counter()
        self._lock = threading.Lock()
        self._warned: Counter = Counter()
        self._robots: list[_Robot] = []
        self._geoms: dict[DeviceAddr, BaseModel] = {}
        self.session = open_session(session_config(mode="client", connect=[opts.get("connect", DEFAULT_ROUTER)],
                                                   use_env=False))
        try:
            self.node = RosNode(self.session, "aisd_ros2", domain=domain)
            for r in robots:
                self._robots.append(self._open_robot(r))
        except BaseException:
            self.close()
            raise
        log.info("ros2 driver: %s on ROS domain %d via %s", ", ".join(r.name for r in robots), domain,
                 opts.get("connect", DEFAULT_ROUTER))

    def _open_robot(self, spec: RobotSpec) -> _Robot:
        d, ros = spec.description, spec.description.ros2
        assert ros is not None
        name = spec.name
        r = _Robot(spec, DeviceAddr(robot=name, interface=Interface.POSITION2D, index=0),
                   ros.odom_topic.replace("{robot}", name))
        self._geoms[r.pos] = position2d_geom(d)
        for t in ros.rangers:
            rs = next(x for x in d.rangers if (x.interface, x.index) == (t.interface, t.index))
            addr = DeviceAddr(robot=name, interface=Interface(rs.interface), index=rs.index)
            rg = _Ranges(addr, rs, t.names(name, rs.count), np.full(rs.count, np.nan), np.zeros(rs.count))
            r.rangers.append(rg)
            self._geoms[addr] = ranger_geom(rs)
            for i, topic in enumerate(rg.topics):
                self.node.subscription(topic, m.RANGE, lambda s, rg=rg, i=i: self._on_range(rg, i, s), SENSOR_QOS)
        self.node.subscription(r.odom_topic, m.ODOMETRY, lambda s, r=r: self._on_odom(r, s))
        r.cmd = self.node.publisher(ros.cmd_vel_topic.replace("{robot}", name), m.TWIST)
        return r

    # ---- what the robot sends (Zenoh threads) -----------------------------------------------

    def _bad(self, kind: str, text: str) -> None:
        self.counters[kind] += 1
        self._warned[kind] += 1
        if self._warned[kind] in (1, 10, 100) or self._warned[kind] % 1000 == 0:
            log.warning("ros2 driver: %s; dropped (%d %s so far)", text, self.counters[kind], kind)

    def _decode(self, s: Received, msgtype: str, topic: str) -> Any | None:
        want = m.wire_type(msgtype)
        if (s.dds_type, s.type_hash) != want:
            self._bad("wrong_type", f"{topic}: type {s.dds_type} {s.type_hash}, expected {want[0]} {want[1]}")
            return None
        try:
            return m.decode(s.payload, msgtype, where=topic)
        except m.CdrError as exc:
            self._bad("malformed", str(exc))
            return None

    def _on_odom(self, r: _Robot, s: Received) -> None:
        o = self._decode(s, m.ODOMETRY, r.odom_topic)
        if o is None:
            return
        p, tw = o.pose.pose, o.twist.twist
        vals = (p.position.x, p.position.y, m.quaternion_yaw(p.orientation), tw.linear.x, tw.linear.y, tw.angular.z)
        if not all(math.isfinite(v) for v in vals):
            self._bad("non_finite", f"{r.odom_topic}: non-finite odometry {vals}")
            return
        with self._lock:
            r.odom, r.odom_seen = vals, time.monotonic()
        self.counters["odometry"] += 1

    def _on_range(self, rg: _Ranges, i: int, s: Received) -> None:
        msg = self._decode(s, m.RANGE, rg.topics[i])
        if msg is None:
            return
        v, lo, hi = msg.range, rg.spec.min_range_m, rg.spec.max_range_m
        if math.isnan(v):
            self._bad("non_finite", f"{rg.topics[i]}: range NaN")
            return
        # REP 117: +Inf is "nothing detected" (our max range), -Inf "too close" (our min range).
        with self._lock:
            rg.ranges[i], rg.seen[i] = min(max(v, lo), hi), time.monotonic()
        self.counters["ranges"] += 1

    # ---- the host's side ------------------------------------------------------------------

    @property
    def robots(self) -> list[RobotInfo]:
        """Every robot with its base and range arrays, reported with the ros2 driver."""
        return [RobotInfo(name=r.spec.name, platform=r.spec.description.platform, driver=DRIVER_NAME,
                          devices=[r.pos] + [g.addr for g in r.rangers]) for r in self._robots]

    @property
    def period_s(self) -> float:
        """[s] the robot files' sampling period (the fastest)."""
        return self.period_s_

    def _robot(self, addr: DeviceAddr) -> _Robot:
        for r in self._robots:
            if r.spec.name == addr.robot:
                return r
        raise ValueError(f"no device {addr} here")

    def faults(self) -> dict[DeviceAddr, str]:
        """Devices whose topics are silent (never heard, or nothing for ``stale_s``)."""
        now, out = time.monotonic(), {}
        with self._lock:
            for r in self._robots:
                stale = r.spec.description.ros2.stale_s  # type: ignore[union-attr]
                if r.odom is None or now - r.odom_seen > stale:
                    out[r.pos] = (f"{r.spec.name}: no nav_msgs/Odometry on {r.odom_topic}"
                                  f" {'yet' if r.odom is None else f'for {now - r.odom_seen:.1f} s'}")
                for g in r.rangers:
                    silent = [t for t, v, seen in zip(g.topics, g.ranges, g.seen) if np.isnan(v) or now - seen > stale]
                    if silent:
                        out[g.addr] = f"{r.spec.name}: no sensor_msgs/Range for {stale:g} s on {', '.join(silent[:3])}" + (
                            f" and {len(silent) - 3} more" if len(silent) > 3 else "")
        return out

    def command_type(self, addr: DeviceAddr) -> type[BaseModel] | None:
        """position2d takes velocity commands; range arrays none."""
        return Position2dCmd if any(addr == r.pos for r in self._robots) else None

    def _send(self, r: _Robot, vx: float, va: float) -> None:
        assert r.cmd is not None
        r.cmd.put_cdr(m.encode(m.twist(vx, 0.0, va), m.TWIST))

    def command(self, addr: DeviceAddr, msg: BaseModel) -> None:
        """A Twist for the set-point, clamped to the drive's bounds (zero while motors are off)."""
        r = self._robot(addr)
        if addr != r.pos or not isinstance(msg, Position2dCmd):
            raise ValueError(f"{addr} takes no command")
        reason = self.faults().get(addr)
        if reason is not None and not (msg.vx == 0.0 and msg.va == 0.0):  # a stop always goes out
            raise DeviceFailed(reason)
        drive = r.spec.description.drive
        vx, va = clamp_setpoint(msg.vx, msg.va, drive.max_speed_mps, drive.max_yaw_rate_radps, who=str(addr))
        on = r.motors and msg.state is MotorState.ON
        self._send(r, vx if on else 0.0, va if on else 0.0)

    def _motor_power(self, r: _Robot, on: bool) -> None:
        r.motors = on
        if not on:
            self._send(r, 0.0, 0.0)

    def _set_odometry(self, r: _Robot, pose: Pose2d) -> None:
        with self._lock:
            if r.odom is None:
                raise DeviceFailed(f"{r.spec.name}: no odometry yet on {r.odom_topic}")
            x, y, a = r.odom[:3]
        ta = pose.yaw - a
        c, s = math.cos(ta), math.sin(ta)
        r.offset = (pose.x - (c * x - s * y), pose.y - (s * x + c * y), ta)

    def requests(self, addr: DeviceAddr) -> dict[str, Request]:
        """geom, motor_power, set_odom, reset_odom (position2d); geom (range arrays)."""
        r = self._robot(addr)
        return standard_requests(addr, geom=lambda a: self._geoms[a], set_motor_power=lambda on: self._motor_power(r, on),
                                 set_odometry=lambda p: self._set_odometry(r, p))

    def release_control(self, addr: DeviceAddr) -> None:
        """A zero Twist when the controlling client lets go; never raises."""
        try:
            self._send(self._robot(addr), 0.0, 0.0)
        except Exception as exc:
            log.warning("ros2 driver: releasing %s: %s", addr, exc)

    def sample(self, stamp: Body) -> dict[DeviceAddr, Data]:
        """The newest odometry (with the set_odom offset) and ranges, leaving failed devices out."""
        failed = self.faults()
        out: dict[DeviceAddr, Data] = {}
        with self._lock:
            for r in self._robots:
                if r.pos not in failed and r.odom is not None:
                    x, y, a = _compose(r.offset, *r.odom[:3])
                    out[r.pos] = (Position2dData, _POSITION2D(stamp=stamp, px=x, py=y, pa=a, vx=r.odom[3],
                                                              vy=r.odom[4], va=r.odom[5], stall=False))
                for g in r.rangers:
                    if g.addr not in failed:
                        ranges = g.ranges.tolist()
                        if g.addr.interface is Interface.IR:
                            out[g.addr] = (IrData, _IR(stamp=stamp, ranges=ranges, raw=ranges))
                        else:
                            out[g.addr] = (SonarData, _SONAR(stamp=stamp, ranges=ranges))
        return out

    def close(self) -> None:
        """Stop every base (zero Twist), undeclare the node, close the session."""
        for r in self._robots:
            if r.cmd is not None:
                try:
                    self._send(r, 0.0, 0.0)
                except Exception as exc:
                    log.debug("ros2 driver: stopping %s: %s", r.spec.name, exc)
        node = getattr(self, "node", None)
        if node is not None:
            node.close()
        self.session.close()


class Ros2Driver(Driver):
    """Entry point ``ros2``: robots on a ROS 2 graph (rmw_zenoh); no world."""

    name = DRIVER_NAME
    owns_world = False

    def open(self, robots: Sequence[RobotSpec], *, world: str | None = None, seed: int = 0,
             options: Mapping[str, Any] | None = None) -> HostedDriver:
        """Join the ROS 2 graph and subscribe each robot's topics."""
        if world is not None:
            raise ValueError("the ros2 driver drives robots on a ROS 2 graph: it takes no world")
        if not robots:
            raise ValueError("the ros2 driver: no robot given")
        return Ros2Robots(robots, options)
