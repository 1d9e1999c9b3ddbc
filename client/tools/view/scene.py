"""What the page draws, as JSON: a ``world`` message (map, robots' geometry) and ``frame``
messages (poses, ranges, blobs, task and controller state), from wire messages.

Shared by the live source and the recording player, so both pages draw the same thing.
"""

from __future__ import annotations

import base64
from typing import Any

import cv2
import msgpack
import numpy as np
from pydantic import BaseModel

from ais.client.tools.messages import DecodeError, decode_payload
from ais.proto.blobfinder import BlobfinderData
from ais.proto.camera import CameraData
from ais.proto.codec import dump
from ais.proto.controller import ControllerState
from ais.proto.ir import IrData
from ais.proto.position2d import Position2dData, Position2dGeom
from ais.proto.ranger import RangerGeom
from ais.proto.sim import Clock, Frame, WorldInfo, WorldMap
from ais.proto.sonar import SonarData

TRAIL_EVERY_S = 0.25  # [s] simulated time between trail points


def world_message(info: WorldInfo | None, world_map: WorldMap | None, geoms: dict[str, BaseModel],
                  *, live: bool, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """The page's ``world`` message; ``geoms``: device path -> Position2dGeom or RangerGeom."""
    robots: dict[str, Any] = {}
    if info is not None:
        for r in info.robots:
            robots[r.name] = {"platform": r.platform, "driver": r.driver, "body": None, "rangers": {}}
    for path, geom in geoms.items():
        robot, iface, index = path.split("/")
        entry = robots.setdefault(robot, {"platform": "?", "driver": "?", "body": None, "rangers": {}})
        if isinstance(geom, Position2dGeom):
            entry["body"] = {"size_x": geom.size_x, "size_y": geom.size_y,
                             "pose": [geom.pose.x, geom.pose.y, geom.pose.yaw]}
        elif isinstance(geom, RangerGeom):
            entry["rangers"][f"{iface}/{index}"] = {
                "poses": [[p.x, p.y, p.yaw] for p in geom.poses],
                "max_range_m": geom.max_range_m, "fov_rad": geom.fov_rad}
    msg: dict[str, Any] = {
        "type": "world", "live": live,
        "info": dump(info) if info is not None else None,
        "map": dump(world_map) if world_map is not None else None,
        "robots": robots,
    }
    if extra:
        msg.update(extra)
    return msg


def frame_pose(payload: bytes) -> tuple[float, int, dict[str, tuple[float, float]]] | None:
    """(time, seq, robot -> ground-truth x, y) of a Frame payload, unvalidated and cheap
    (for trail points from frames that are not drawn); None if it is not a frame."""
    try:
        clock = msgpack.unpackb(msgpack.unpackb(payload)["b"]["clock"])["b"]
        return float(clock["time_s"]), int(clock["seq"]), {
            name: (float(t["pose"]["x"]), float(t["pose"]["y"])) for name, t in clock["tasks"].items()}
    except Exception:
        return None


def frame_message(frame: Frame, states: dict[str, dict[str, Any]], *, key: str = "sim/frame") -> dict[str, Any]:
    """The page's ``frame`` message of one decoded Frame and the controllers' latest states."""
    clock = decode_payload(frame.clock, key=f"{key} clock")
    assert isinstance(clock, Clock)
    robots: dict[str, dict[str, Any]] = {}

    def entry(name: str) -> dict[str, Any]:
        return robots.setdefault(name, {"pose": None, "odom": None, "rangers": {}, "blobs": {}, "camera": {},
                                        "task": None, "ctl": states.get(name)})

    for name, task in clock.tasks.items():
        e = entry(name)
        e["pose"] = [task.pose.x, task.pose.y, task.pose.yaw]
        e["task"] = {"complete": task.complete, "complete_time_s": task.complete_time_s,
                     "contacts": task.contacts, "distance_m": task.distance_m}
    for path, payload in frame.data.items():
        robot, iface, index = path.split("/")
        try:
            msg = decode_payload(payload, key=f"{key} ({path})")
        except DecodeError:
            continue  # a bad device payload is not drawn; the rest of the frame is
        e = entry(robot)
        if isinstance(msg, Position2dData):
            e["odom"] = [msg.px, msg.py, msg.pa]
            e["vel"] = [msg.vx, msg.va]
            e["stall"] = msg.stall
            if e["pose"] is None:  # a robot without ground truth is drawn at its odometry
                e["pose"] = e["odom"]
        elif isinstance(msg, (SonarData, IrData)):
            e["rangers"][f"{iface}/{index}"] = list(msg.ranges)
        elif isinstance(msg, BlobfinderData):
            e["blobs"][f"{iface}/{index}"] = {"width": msg.width, "height": msg.height,
                                              "blobs": [dump(b) for b in msg.blobs]}
        elif isinstance(msg, CameraData):
            e["camera"][f"{iface}/{index}"] = camera_png(msg)
    for name, state in states.items():
        entry(name)["ctl"] = state
    return {"type": "frame", "t": clock.time_s, "seq": clock.seq, "robots": robots}


def state_body(payload: bytes, key: str) -> tuple[str, dict[str, Any]] | None:
    """(robot, body) of a ControllerState sample on ``<prefix>/<robot>/ais/state``."""
    try:
        msg = decode_payload(payload, key=key)
    except DecodeError:
        return None
    if not isinstance(msg, ControllerState):
        return None
    parts = key.split("/")
    return parts[-3], dump(msg)


def camera_png(msg: CameraData) -> dict[str, Any]:
    """A camera image for the page: its size and a PNG data URL (lossless, a few kB at 80 x 60)."""
    shape = (msg.height, msg.width, 3) if msg.format == "rgb8" else (msg.height, msg.width)
    img = np.frombuffer(msg.image, np.uint8).reshape(shape)
    ok, png = cv2.imencode(".png", cv2.cvtColor(img, cv2.COLOR_RGB2BGR) if img.ndim == 3 else img)
    url = "data:image/png;base64," + base64.b64encode(png.tobytes()).decode("ascii") if ok else ""
    return {"width": msg.width, "height": msg.height, "t": msg.stamp.time_s, "png": url}


def history_point(state: dict[str, Any]) -> dict[str, Any]:
    """What the page plots of one controller state: trial time, e, antigen, the chosen set,
    and per set the concentration, stimulation and suppression for the presented antigen."""
    return {"t": state["time_s"], "e": state["difference_rate"], "antigen": state["antigen"],
            "set": state.get("chosen_set"), "type": state.get("behaviour_type"),
            "c": state.get("concentrations") or [], "stim": state.get("stimulation") or [],
            "supp": state.get("suppression") or []}
