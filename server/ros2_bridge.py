"""aisd on the ROS 2 graph (``aisd serve --ros2``): its robots as rmw_zenoh topics.

The bridge is a ROS 2 node (``/aisd``) on the node's own Zenoh session. Per robot it
publishes ``nav_msgs/Odometry`` on ``/<robot>/odom``, ``tf2_msgs/TFMessage`` on ``/tf``
(odom -> base_link, and base_link -> each range sensor's frame), one ``sensor_msgs/Range``
per sonar or IR sensor on ``/<robot>/<sonar|ir>/range_<i>``, ``sensor_msgs/Image`` on
``/<robot>/camera/image_raw`` when the server serves a camera, and ``rosgraph_msgs/Clock`` on
``/clock`` when it hosts a world (stamps are then simulated time, for ``use_sim_time``;
without a world they are wall-clock time). It subscribes ``geometry_msgs/Twist`` on
``/<robot>/cmd_vel``. Wire format: ``ais.proto.ros2``.

Control: each ROS 2 publisher (told apart by the source GID of its attachment) is one more
client of the server core, with its own id, label and grant in the ControlTable. A valid
Twist while nobody holds the base takes control for that publisher; while it holds, its
Twists are commands with its grant, under the same watchdog and hold timeout as any client
(the watchdog's stop ends its control; its next Twist takes it again if the base is free);
a Twist while another client holds the base is refused, counted and logged, and so is
one in lockstep (only the client that steps the world drives it there). When the
publisher's liveliness token goes, it is a client gone: the base stops and is free.

Threading: Zenoh threads only queue what arrives and wake the node's owner thread, which
checks, decodes and applies it (:meth:`Ros2Bridge.drain`) and publishes each step
(:meth:`Ros2Bridge.publish`), so the core stays single-threaded. Bad input (a wrong type
or type hash, a missing or malformed attachment, malformed CDR, a non-finite Twist) is
counted per kind, logged at a limited rate, and dropped.
"""

from __future__ import annotations

import logging
import math
import queue
import secrets
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import zenoh

from ais.proto import encode as ais_encode
from ais.proto.common import DeviceAddr, Interface
from ais.proto.control import client_id_of
from ais.proto.position2d import MotorPowerReq, MotorState, Position2dCmd
from ais.proto.ranger import RangerGeom, RangerGeomReq
from ais.proto.ros2 import messages as m
from ais.proto.ros2.attachment import Attachment, AttachmentError
from ais.proto.ros2.graph import Received, RosNode, RosPublisher
from ais.proto.ros2.names import ADMIN_SPACE, SENSOR_QOS, gid_of
from ais.server.core import CmdTarget, DeviceServer, StepOut

log = logging.getLogger("ais.server")
MAX_ROS_CLIENTS = 64  # ROS publishers remembered at once (a GID spray cannot grow the table)
COUNTER_KINDS = ("twists", "refused_twists", "wrong_type", "bad_attachment", "malformed", "non_finite")


@dataclass
class _Ranger:
    addr: DeviceAddr
    infrared: bool
    geom: RangerGeom
    frames: list[str]
    pubs: list[RosPublisher]


@dataclass
class _Robot:
    name: str
    odom_frame: str
    base_frame: str
    pos: DeviceAddr | None = None
    target: CmdTarget | None = None
    cmd_topic: str = ""
    odom: RosPublisher | None = None
    rangers: list[_Ranger] = field(default_factory=list)
    camera: tuple[DeviceAddr, RosPublisher, str] | None = None


@dataclass
class _RosClient:
    """A ROS 2 publisher of Twists as a client of the core: its secret, public id, label, grant."""

    secret: str
    cid: str
    label: str
    grant: bytes = b""


class Ros2Bridge:
    """The ROS 2 face of a :class:`DeviceServer` (see the module doc); open it on a session."""

    def __init__(self, core: DeviceServer, *, domain: int = 0, node_name: str = "aisd") -> None:
        self.core = core
        self.domain = domain
        self.node_name = node_name
        self.counters: Counter = Counter({k: 0 for k in COUNTER_KINDS})
        self.sim_time = core.host.world is not None
        self._inbox: queue.SimpleQueue[tuple[str, Any, Any]] = queue.SimpleQueue()
        self._clients: dict[bytes, _RosClient] = {}  # source GID -> client
        self._robots: list[_Robot] = []
        self._node: RosNode | None = None
        self._clock: RosPublisher | None = None
        self._tf: RosPublisher | None = None
        self._lv_sub: Any = None

    # ---- life cycle ----------------------------------------------------------------------

    def open(self, session: zenoh.Session, wake: Callable[[], None]) -> None:
        """Declare the node, its publishers and its cmd_vel subscriptions on ``session``;
        ``wake()`` (safe from any thread) makes the owner thread call :meth:`drain`."""
        self._wake = wake
        node = self._node = RosNode(session, self.node_name, domain=self.domain)
        robots = self.core.host.robots
        single = len(robots) == 1  # one robot: plain "odom"/"base_link", as ROS users expect
        for info in robots:
            pre = "" if single else f"{info.name}/"
            r = _Robot(info.name, f"{pre}odom", f"{pre}base_link")
            for addr in info.devices:
                self._add_device(node, r, addr, pre)
            self._robots.append(r)
        self._tf = node.publisher("/tf", m.TF)
        if self.sim_time:
            self._clock = node.publisher("/clock", m.CLOCK)
        self._lv_sub = session.liveliness().declare_subscriber(
            f"{ADMIN_SPACE}/{self.domain}/**", zenoh.handlers.Callback(self._on_token, indirect=False))
        log.info("ros2: node /%s in ROS domain %d (rmw_zenoh format); topics: %s", self.node_name, self.domain,
                 ", ".join(sorted({p.key.split("/", 1)[1].rsplit("/", 2)[0] for p in node.publishers}
                                  | {r.cmd_topic.lstrip("/") for r in self._robots if r.cmd_topic})))

    def _add_device(self, node: RosNode, r: _Robot, addr: DeviceAddr, pre: str) -> None:
        core = self.core
        if addr.interface is Interface.POSITION2D and r.pos is None:
            r.pos = addr
            r.odom = node.publisher(f"/{r.name}/odom", m.ODOMETRY)
            target = next((t for t in core.cmd_keys.values() if t.addr == addr), None)
            if target is not None:
                r.target = target
                r.cmd_topic = f"/{r.name}/cmd_vel"
                node.subscription(r.cmd_topic, m.TWIST, lambda s, r=r: self._queue("twist", r, s))
        elif addr.interface in (Interface.SONAR, Interface.IR):
            geom = core.host.requests(addr)["geom"].handle(RangerGeomReq())
            kind = addr.interface.value
            frames = [f"{pre}{kind}_{i}" for i in range(len(geom.poses))]
            pubs = [node.publisher(f"/{r.name}/{kind}/range_{i}", m.RANGE, SENSOR_QOS) for i in range(len(geom.poses))]
            r.rangers.append(_Ranger(addr, addr.interface is Interface.IR, geom, frames, pubs))
        elif addr.interface is Interface.CAMERA and r.camera is None:
            r.camera = (addr, node.publisher(f"/{r.name}/camera/image_raw", m.IMAGE, SENSOR_QOS), f"{pre}camera")

    def close(self) -> None:
        """Undeclare everything (the session is the node's, closed by it)."""
        if self._lv_sub is not None:
            try:
                self._lv_sub.undeclare()
            except Exception as exc:
                log.debug("ros2: undeclare liveliness subscriber: %s", exc)
            self._lv_sub = None
        if self._node is not None:
            self._node.close()
            self._node = None

    def stats(self) -> dict[str, int]:
        """The counters, with the messages published: what ``sim/req/stats`` reports as ``ros2``."""
        out = dict(self.counters)
        out["published"] = sum(p.published for p in (self._node.publishers if self._node else []))
        out["ros_clients"] = len(self._clients)
        return out

    # ---- publishing (owner thread) ---------------------------------------------------------

    def publish(self, out: StepOut) -> None:
        """Publish one step's data (only to topics somebody subscribes to)."""
        t = out.time_s if self.sim_time else time.time()
        if self._clock is not None:
            self._clock.publish(lambda: m.clock(t))
        tfs: list[Any] = []
        want_tf = self._tf is not None and self._tf.matched
        for r in self._robots:
            got = out.bodies.get(r.pos) if r.pos is not None else None
            if got is not None:
                b = got[1]
                if r.odom is not None:
                    r.odom.publish(lambda b=b, r=r: m.odometry(t, r.odom_frame, r.base_frame, b["px"], b["py"], b["pa"],
                                                               b["vx"], b.get("vy", 0.0), b["va"]))
                if want_tf:
                    tfs.append(m.transform(t, r.odom_frame, r.base_frame, b["px"], b["py"], b["pa"]))
            for rg in r.rangers:
                got = out.bodies.get(rg.addr)
                if got is None:
                    continue
                ranges, g = got[1]["ranges"], rg.geom
                for i, pub in enumerate(rg.pubs):
                    pub.publish(lambda i=i: m.range_msg(t, rg.frames[i], infrared=rg.infrared, fov_rad=g.fov_rad,
                                                        min_m=g.min_range_m, max_m=g.max_range_m, range_m=ranges[i]))
                if want_tf:
                    tfs += [m.transform(t, r.base_frame, f, p.x, p.y, p.yaw) for f, p in zip(rg.frames, g.poses)]
            if r.camera is not None and (got := out.bodies.get(r.camera[0])) is not None:
                b = got[1]
                r.camera[1].publish(lambda b=b, r=r: m.image(t, r.camera[2], b["width"], b["height"], str(b["format"]),
                                                             b["image"]))
        if tfs:
            self._tf.publish(lambda: m.tf_message(tfs))  # type: ignore[union-attr]

    # ---- what arrives (Zenoh threads queue it, the owner thread drains it) -------------------

    def _queue(self, kind: str, what: Any, sample: Any) -> None:
        self._inbox.put((kind, what, sample))
        self._wake()

    def _on_token(self, sample: zenoh.Sample) -> None:
        """A ROS publisher that leaves is a client gone (its token's GID names it)."""
        if sample.kind == zenoh.SampleKind.DELETE and "/MP/" in str(sample.key_expr):
            self._queue("gone", gid_of(str(sample.key_expr)), None)

    def drain(self) -> None:
        """Handle everything queued (on the owner thread)."""
        while True:
            try:
                kind, what, sample = self._inbox.get_nowait()
            except queue.Empty:
                return
            if kind == "twist":
                self._on_twist(what, sample)
            elif kind == "gone":
                self._client_gone(what)

    def _bad(self, kind: str, text: str) -> None:
        self.counters[kind] += 1
        self.core.badlog.warning(f"ros2: {text}; dropped", kind=f"ros2-{kind}")

    def _on_twist(self, r: _Robot, s: Received) -> None:
        where = f"{r.cmd_topic} (key {s.key})"
        dds, h = m.wire_type(m.TWIST)
        if (s.dds_type, s.type_hash) != (dds, h):
            self._bad("wrong_type", f"{where}: type {s.dds_type} {s.type_hash}, expected {dds} {h}"
                                    " (geometry_msgs/msg/Twist of ROS 2 Jazzy)")
            return
        try:
            att = Attachment.decode(s.attachment)
        except AttachmentError as exc:
            self._bad("bad_attachment", f"{where}: {exc}")
            return
        try:
            tw = m.decode(s.payload, m.TWIST, where=where)
        except m.CdrError as exc:
            self._bad("malformed", str(exc))
            return
        vx, vy, va = tw.linear.x, tw.linear.y, tw.angular.z
        if not all(math.isfinite(v) for v in (vx, vy, va, tw.linear.z, tw.angular.x, tw.angular.y)):
            self._bad("non_finite", f"{where}: non-finite Twist linear {tw.linear.x, tw.linear.y, tw.linear.z}"
                                    f" angular {tw.angular.x, tw.angular.y, tw.angular.z}")
            return
        assert r.pos is not None and r.target is not None
        client = self._client(att.source_gid, r.cmd_topic)
        if not self._hold(r.pos, client):
            return
        if self.core.command(r.target, Position2dCmd(vx=vx, vy=vy, va=va), client.grant):
            self.counters["twists"] += 1

    def _client(self, gid: bytes, topic: str) -> _RosClient:
        c = self._clients.get(gid)
        if c is None:
            if len(self._clients) >= MAX_ROS_CLIENTS:  # forget publishers that hold nothing
                for g, old in list(self._clients.items()):
                    if old.cid not in self.core.control.holders.values():
                        self._client_gone(g)
            secret = secrets.token_hex(16)
            c = _RosClient(secret, client_id_of(secret), f"ros2 {topic} publisher {gid.hex()[:8]}")
            self._clients[gid] = c
            self.core.client_up(c.cid, c.label)
        return c

    def _hold(self, addr: DeviceAddr, c: _RosClient) -> bool:
        """Whether ``c`` holds ``addr`` now (taking it if it is free); a refusal is counted."""
        table = self.core.control
        holder = table.holder_of(addr)
        if holder == c.cid:
            return True
        if holder is None and self.core.lockstep:
            # Only a holder steps a lockstep world and a Twist carries no step: a ROS holder
            # would freeze it (its watchdog counts simulated time) until the hold timeout.
            self.counters["refused_twists"] += 1
            table.refused[str(addr)] += 1
            self.core.badlog.warning(f"ros2: Twist of {c.label} for {addr} refused: a lockstep world is driven by"
                                     " the client that steps it, not from ROS 2 (serve in real time to drive it"
                                     " from cmd_vel)", kind="ros2-refused")
            return False
        if holder is None:
            self.core.expire_silent_holders()
            got = table.take(addr, c.cid, c.secret)
            if got.granted:
                c.grant = got.grant.encode()
                log.info("ros2: %s took control of %s", c.label, addr)
                power = self.core.keys.req(addr, "motor_power")
                if power in self.core.requests:  # a real base's motors start off (Player's MOTOR_POWER)
                    self.core.request(power, ais_encode(MotorPowerReq(state=MotorState.ON)), c.grant)
                return True
            holder = table.holder_of(addr)
        self.counters["refused_twists"] += 1
        table.refused[str(addr)] += 1
        self.core.badlog.warning(f"ros2: Twist of {c.label} for {addr} refused: control is held by"
                                 f" {table.describe(holder)}", kind="ros2-refused")
        return False

    def _client_gone(self, gid: bytes) -> None:
        c = self._clients.pop(gid, None)
        if c is not None:
            self.core.client_down(c.cid, c.label)
