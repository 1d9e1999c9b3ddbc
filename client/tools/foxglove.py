"""Foxglove's view of a recording: wire samples turned into Foxglove's well-known schemas.

Foxglove decodes protobuf and JSON (with a JSON Schema), not our msgpack envelopes, so a
recording also carries, beside the wire bytes, channels Foxglove shows as they are:

``/tf``                    foxglove.FrameTransform  ``world`` -> ``<robot>`` (ground truth; on a
                           server without a world ``odom`` -> ``<robot>`` from odometry)
``/<robot>/pose``          foxglove.PoseInFrame     ground truth in ``world`` (worlds only)
``/<robot>/odom``          foxglove.PoseInFrame     odometry in ``odom``
``/world``                 foxglove.SceneUpdate     walls, markers, block and goal zone (at the
                           start and after each reset)
``/<robot>/sonar/<i>``     foxglove.SceneUpdate     one cone per transducer, its range long, in
``/<robot>/ir/<i>``                                 the robot's frame
``/<robot>/blobfinder/<i>/annotations``  foxglove.ImageAnnotations  a box and a label per blob
``/<robot>/camera/<i>``    foxglove.RawImage        ``rgb8`` (when the server sends images)
``/<robot>/<iface>/<i>/data``, ``/<robot>/task``, ``/<robot>/ais/state``, ``.../cmd``
                           JSON with the message's JSON Schema (units in the field
                           descriptions), for Foxglove's plots and raw message panels

The protobuf messages and their schemas are the ``foxglove-sdk`` package's own classes.

Time: a lockstep world runs as fast as the CPU allows, so its wall times say nothing; there
every message's log time is the world's simulated time (a reset carries on from where the
time stood, so trials follow each other on one timeline). In real time log times are the
wall-clock times the samples arrived.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from typing import Any, NamedTuple

import foxglove.messages as fm
import msgpack
from pydantic import BaseModel

from ais.client.tools.messages import DecodeError, decode_payload, message_types
from ais.proto import KeyLayout
from ais.proto.blobfinder import BlobfinderData
from ais.proto.camera import CameraData
from ais.proto.codec import SCHEMA_VERSION, dump, from_body, message_name
from ais.proto.controller import ControllerState
from ais.proto.ir import IrData
from ais.proto.position2d import Position2dData
from ais.proto.ranger import RangerGeom
from ais.proto.sim import SegmentKind, StepReq, TaskState, TimeMode, WorldInfo, WorldMap
from ais.proto.sonar import SonarData

MESSAGE_ENCODING_PROTOBUF = "protobuf"
MESSAGE_ENCODING_JSON = "json"
KIND_FOXGLOVE = "foxglove"

WORLD_FRAME, ODOM_FRAME = "world", "odom"
_LINE_M = {SegmentKind.WALL: 0.03, SegmentKind.OBSTACLE: 0.03, SegmentKind.BLOCK: 0.03, SegmentKind.MARKER: 0.08}

Sink = Callable[[str, str, str, str, bytes, bytes, int], None]
"""(topic, message encoding, schema name, schema encoding, schema data, message, log ns)."""


class _Blob(NamedTuple):
    left: int
    right: int
    top: int
    bottom: int
    color: int
    area: int


def _envelope(payload: Any) -> tuple[str, dict[str, Any]] | None:
    """(type name, body) of a wire envelope of this schema version, unvalidated; None if it is not one."""
    if not isinstance(payload, (bytes, bytearray)):
        return None
    try:
        env = msgpack.unpackb(payload, raw=False)
    except Exception:  # msgpack raises several unrelated types
        return None
    if not isinstance(env, dict) or env.get("v") != SCHEMA_VERSION or not isinstance(env.get("t"), str) \
            or not isinstance(env.get("b"), dict):
        return None
    return env["t"], env["b"]


def _body(payload: Any, name: str) -> dict[str, Any] | None:
    """The body of an envelope of type ``name``, or None."""
    env = _envelope(payload)
    return env[1] if env is not None and env[0] == name else None


def _ts(ns: int) -> fm.Timestamp:
    return fm.Timestamp(ns // 1_000_000_000, ns % 1_000_000_000)


def _yaw_q(yaw: float) -> fm.Quaternion:
    return fm.Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw))


def _color(rgb: int, a: float = 1.0) -> fm.Color:
    return fm.Color(r=((rgb >> 16) & 0xFF) / 255, g=((rgb >> 8) & 0xFF) / 255, b=(rgb & 0xFF) / 255, a=a)


def _pose(x: float, y: float, yaw: float, z: float = 0.0) -> fm.Pose:
    return fm.Pose(position=fm.Vector3(x=x, y=y, z=z), orientation=_yaw_q(yaw))


def _inline_refs(node: Any, defs: dict[str, Any]) -> Any:
    """The schema with every ``#/$defs/X`` reference replaced by X (Foxglove's plot panel
    lists the fields of an inlined schema; our messages are not recursive)."""
    if isinstance(node, dict):
        ref = node.get("$ref")
        if isinstance(ref, str) and ref.startswith("#/$defs/"):
            target = dict(defs[ref[len("#/$defs/"):]])
            rest = {k: v for k, v in node.items() if k != "$ref"}
            return _inline_refs({**target, **rest}, defs)
        return {k: _inline_refs(v, defs) for k, v in node.items()}
    if isinstance(node, list):
        return [_inline_refs(v, defs) for v in node]
    return node


def json_schema(cls: type[BaseModel]) -> dict[str, Any]:
    """The JSON Schema of a message's JSON body, references inlined (units in descriptions)."""
    schema = cls.model_json_schema(mode="serialization")
    defs = schema.pop("$defs", {})
    out = _inline_refs(schema, defs)
    out["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    return out


class FoxgloveChannels:
    """Turns the wire samples and replies of a recording into Foxglove messages for ``sink``.

    Feed it every reply (:meth:`reply`) and sample (:meth:`sample`) in arrival order; it asks
    nothing of the server (the recorder's replies give the world, its map and the ranger
    geometry). :meth:`log_ns` is the log time of a message arriving now, for the wire
    channels to share the timeline.
    """

    def __init__(self, sink: Sink, *, prefix: str = "ais") -> None:
        self._sink = sink
        self.keys = KeyLayout(prefix)
        self.lockstep: bool | None = None  # unknown until the world info is seen
        self.world: WorldInfo | None = None
        self.geoms: dict[str, RangerGeom] = {}  # device path -> its geometry
        self._offset_s = 0.0  # simulated time of the trials before the last reset
        self._last_t: float | None = None
        self._period_s = 0.1
        self._now_ns = 0  # log time of the newest frame (lockstep)
        self._schemas: dict[str, tuple[str, str, bytes]] = {}
        self._json_schemas: dict[type, tuple[str, str, bytes]] = {}
        self._types: dict[str, type[BaseModel] | None] = {}
        self.messages = 0
        self.skipped = 0  # samples that did not decode (kept in the wire channels only)

    # ---- time ------------------------------------------------------------------------

    def log_ns(self, wall_ns: int) -> int:
        """The log time of a message that arrived at ``wall_ns``: simulated in lockstep."""
        return self._now_ns if self.lockstep else wall_ns

    def _frame_time(self, t: float, wall_ns: int) -> int:
        if not self.lockstep:
            return wall_ns
        if self._last_t is not None and t < self._last_t:  # a reset: carry on after the last trial
            self._offset_s += self._last_t + self._period_s
        self._last_t = t
        self._now_ns = max(self._now_ns, round((self._offset_s + t) * 1e9))
        return self._now_ns

    # ---- output ----------------------------------------------------------------------

    def _proto(self, topic: str, msg: Any, log_ns: int) -> None:
        name = type(msg).__name__
        schema = self._schemas.get(name)
        if schema is None:
            s = type(msg).get_schema()
            schema = self._schemas[name] = (s.name, s.encoding, bytes(s.data))
        self._sink(topic, MESSAGE_ENCODING_PROTOBUF, *schema, msg.encode(), log_ns)
        self.messages += 1

    def _json(self, topic: str, msg: BaseModel, log_ns: int) -> None:
        self._json_body(topic, type(msg), dump(msg), log_ns)

    def _json_body(self, topic: str, cls: type[BaseModel], body: Any, log_ns: int) -> None:
        """A message as JSON from its body (``cls`` gives the schema); a body JSON cannot
        carry (NaN, infinities, bytes) is skipped and counted."""
        schema = self._json_schemas.get(cls)
        if schema is None:
            # A registered message by its wire name; a part of one (TaskState, of a Clock) by its class's.
            name = message_name(cls) if cls in message_types().values() else cls.__name__
            schema = self._json_schemas[cls] = (name, "jsonschema", json.dumps(json_schema(cls)).encode())
        try:
            data = json.dumps(body, allow_nan=False, separators=(",", ":")).encode()
        except (TypeError, ValueError):
            self.skipped += 1
            return
        self._sink(topic, MESSAGE_ENCODING_JSON, *schema, data, log_ns)
        self.messages += 1

    # ---- input -----------------------------------------------------------------------

    def reply(self, key: str, payload: bytes, wall_ns: int) -> None:
        """A reply the recorder asked for: world info, map or a ranger's geometry."""
        try:
            msg = decode_payload(payload, key=key)
        except DecodeError:
            self.skipped += 1
            return
        if isinstance(msg, WorldInfo):
            self.world = msg
            self.lockstep = msg.mode is TimeMode.LOCKSTEP
            self._period_s = msg.period_s
        elif isinstance(msg, WorldMap):
            self._world_scene(msg, self.log_ns(wall_ns))
        elif isinstance(msg, RangerGeom):
            rel = key[len(self.keys.prefix) + 1:]
            self.geoms[rel.split("/req/")[0]] = msg

    def sample(self, key: str, payload: bytes, wall_ns: int) -> None:
        """A published sample: frames, controller states and step requests are converted (a
        frame carries every device's data of its step, so the per-device keys add nothing)."""
        if key == self.keys.sim_frame:
            self._frame(key, payload, wall_ns)
        elif key.endswith("/ais/state") or key == self.keys.sim_step or key.endswith("/cmd"):
            try:
                msg = decode_payload(payload, key=key)
            except DecodeError:
                self.skipped += 1
                return
            now = self.log_ns(wall_ns)
            rel = key[len(self.keys.prefix):]
            if isinstance(msg, ControllerState):
                self._json(rel, msg, now)
            elif isinstance(msg, StepReq):
                for path, cmd in msg.commands.items():
                    try:
                        self._json(f"/{path}/cmd", decode_payload(cmd, key=f"{key} ({path})"), now)
                    except DecodeError:
                        self.skipped += 1
            else:
                self._json(rel, msg, now)

    def _frame(self, key: str, payload: bytes, wall_ns: int) -> None:
        # Bodies straight from msgpack, validated but never turned into models and dumped
        # again: this runs for every frame of a trial on the recorder's thread (8053 frames
        # for the README's trial; the model round trip took five times as long). A body that
        # is not what its type says is skipped and counted, never written.
        got = _body(payload, "sim.frame")
        clock = _body(got["clock"], "sim.clock") if got is not None and isinstance(got.get("clock"), bytes) else None
        if got is None or clock is None or not isinstance(got.get("data"), dict):
            self.skipped += 1
            return
        if clock.get("refused"):
            return  # the world did not move
        try:
            now = self._frame_time(float(clock["time_s"]), wall_ns)
            tasks = dict(clock.get("tasks") or {})
        except (KeyError, TypeError, ValueError):
            self.skipped += 1
            return
        ts = _ts(now)
        for robot, task in tasks.items():
            try:
                from_body(TaskState, task)
                p = task["pose"]
                x, y, yaw = float(p["x"]), float(p["y"]), float(p["yaw"])
            except (KeyError, TypeError, ValueError):
                self.skipped += 1
                continue
            self._proto("/tf", fm.FrameTransform(timestamp=ts, parent_frame_id=WORLD_FRAME, child_frame_id=robot,
                                                 translation=fm.Vector3(x=x, y=y, z=0.0), rotation=_yaw_q(yaw)), now)
            self._proto(f"/{robot}/pose", fm.PoseInFrame(timestamp=ts, frame_id=WORLD_FRAME, pose=_pose(x, y, yaw)), now)
            self._json_body(f"/{robot}/task", TaskState, task, now)
        for path, data in got["data"].items():
            try:
                self._device(str(path), data, now, has_world=bool(tasks))
            except (KeyError, TypeError, ValueError, IndexError, AttributeError):
                self.skipped += 1

    def _device(self, path: str, payload: bytes, now: int, *, has_world: bool) -> None:
        env = _envelope(payload)
        if env is None:
            self.skipped += 1
            return
        name, b = env
        cls = message_types().get(name) if name not in self._types else self._types[name]
        self._types[name] = cls
        if cls is None:
            self.skipped += 1
            return
        from_body(cls, b)  # validated (ValueError: skipped), so no channel carries what its schema refuses
        robot = path.split("/", 1)[0]
        ts = _ts(now)
        if cls is CameraData:
            bpp = 3 if b["format"] == "rgb8" else 1
            w, h, img = int(b["width"]), int(b["height"]), bytes(b["image"])
            if len(img) != w * h * bpp:
                raise ValueError("image size")
            self._proto(f"/{path}", fm.RawImage(timestamp=ts, frame_id=f"{robot}/camera", width=w, height=h,
                                                encoding=b["format"], step=w * bpp, data=img), now)
            return  # bytes: no JSON view
        self._json_body(f"/{path}/data", cls, b, now)
        if cls is Position2dData:
            px, py, pa = float(b["px"]), float(b["py"]), float(b["pa"])
            self._proto(f"/{robot}/odom", fm.PoseInFrame(timestamp=ts, frame_id=ODOM_FRAME, pose=_pose(px, py, pa)), now)
            if not has_world:  # no ground truth: the robot's frame hangs off its odometry
                self._proto("/tf", fm.FrameTransform(
                    timestamp=ts, parent_frame_id=ODOM_FRAME, child_frame_id=robot,
                    translation=fm.Vector3(x=px, y=py, z=0.0), rotation=_yaw_q(pa)), now)
        elif cls is SonarData or cls is IrData:
            geom = self.geoms.get(path)
            if geom is not None:
                self._proto(f"/{path}", self._cones(path, robot, geom, [float(r) for r in b["ranges"]], ts), now)
        elif cls is BlobfinderData:
            self._proto(f"/{path}/annotations", self._blob_boxes(b["blobs"], ts), now)

    # ---- drawings --------------------------------------------------------------------

    def _world_scene(self, m: WorldMap, now: int) -> None:
        ts = _ts(now)
        lines = []
        for kind in SegmentKind:
            pts, cols = [], []
            for (x1, y1, x2, y2), k, rgb in zip(m.segments_m, m.kinds, m.colors):
                if k is kind:
                    pts += [fm.Point3(x=x1, y=y1, z=0.0), fm.Point3(x=x2, y=y2, z=0.0)]
                    cols += [_color(rgb)] * 2
            if pts:
                lines.append(fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineList, thickness=_LINE_M[kind],
                                              points=pts, colors=cols, pose=_pose(0, 0, 0, 0.01)))
        cubes = [fm.CubePrimitive(pose=_pose(0.5 * m.size_m[0], 0.5 * m.size_m[1], 0.0, -0.01),
                                  size=fm.Vector3(x=m.size_m[0], y=m.size_m[1], z=0.001), color=_color(m.floor_color))]
        if m.zone_m is not None:
            x0, y0, x1, y1 = m.zone_m
            cubes.append(fm.CubePrimitive(pose=_pose(0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.0, 0.005),
                                          size=fm.Vector3(x=x1 - x0, y=y1 - y0, z=0.01), color=_color(0x30C050, 0.4)))
        cylinders = []
        if m.block_center_m is not None:
            bx, by = m.block_center_m
            cylinders.append(fm.CylinderPrimitive(pose=_pose(bx, by, 0.0, 0.05), size=fm.Vector3(
                x=2 * max(m.block_reach_m, 0.05), y=2 * max(m.block_reach_m, 0.05), z=0.01),
                bottom_scale=1.0, top_scale=1.0, color=_color(0xFF0000, 0.25)))
        entity = fm.SceneEntity(timestamp=ts, frame_id=WORLD_FRAME, id="world", lines=lines, cubes=cubes,
                                cylinders=cylinders, texts=[fm.TextPrimitive(
                                    pose=_pose(0.0, m.size_m[1] + 0.2, 0.0), billboard=True, font_size=14.0,
                                    scale_invariant=True, color=_color(0xFFFFFF), text=f"world {m.world}")])
        self._proto("/world", fm.SceneUpdate(entities=[entity]), now)

    def _cones(self, path: str, robot: str, geom: RangerGeom, ranges: list[float], ts: fm.Timestamp) -> fm.SceneUpdate:
        half = 0.5 * geom.fov_rad
        pts = []
        for pose, r in zip(geom.poses, ranges):
            r = min(max(r, 0.0), geom.max_range_m)
            pts.append(fm.Point3(x=pose.x, y=pose.y, z=0.05))
            for a in (pose.yaw - half, pose.yaw + half):
                pts.append(fm.Point3(x=pose.x + r * math.cos(a), y=pose.y + r * math.sin(a), z=0.05))
        entity = fm.SceneEntity(timestamp=ts, frame_id=robot, id=path, frame_locked=True, triangles=[
            fm.TriangleListPrimitive(points=pts, color=_color(0x40A0FF, 0.35))])
        return fm.SceneUpdate(entities=[entity])

    def _blob_boxes(self, blobs: list[dict[str, Any]], ts: fm.Timestamp) -> fm.ImageAnnotations:
        boxes, labels = [], []
        for d in blobs:
            b = _Blob(int(d["left"]), int(d["right"]), int(d["top"]), int(d["bottom"]), int(d["color"]), int(d["area"]))
            corners = [(b.left, b.top), (b.right + 1, b.top), (b.right + 1, b.bottom + 1), (b.left, b.bottom + 1)]
            boxes.append(fm.PointsAnnotation(timestamp=ts, type=fm.PointsAnnotationType.LineLoop,
                                             points=[fm.Point2(x=float(x), y=float(y)) for x, y in corners],
                                             outline_color=_color(b.color), thickness=1.0))
            labels.append(fm.TextAnnotation(timestamp=ts, position=fm.Point2(x=float(b.left), y=float(b.top) - 1.0),
                                            text=f"0x{b.color:06X} {b.area} px", font_size=8.0,
                                            text_color=_color(0xFFFFFF), background_color=_color(0x000000, 0.6)))
        return fm.ImageAnnotations(points=boxes, texts=labels)
