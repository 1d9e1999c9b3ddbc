"""Where the page's messages come from: a live server (:class:`LiveSource`) or a recording
(:class:`RecordingSource`)."""

from __future__ import annotations

import bisect
import threading
import time
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from ais.client.bus import Bus
from ais.client.errors import ClientError
from ais.client.tools.mcapfile import KIND_REPLY, RecordingInfo, read_recording
from ais.client.tools.messages import DecodeError, decode_payload
from ais.client.tools.replay import timed
from ais.client.tools.view.scene import (
    TRAIL_EVERY_S,
    frame_message,
    frame_pose,
    history_point,
    state_body,
    world_message,
)
from ais.proto import Interface, KeyLayout, decode, encode
from ais.proto.position2d import GeomReq, Position2dGeom
from ais.proto.ranger import RangerGeom, RangerGeomReq
from ais.proto.sim import Frame, InfoReq, MapReq, WorldInfo, WorldMap

TRAIL_CAP = 20000  # points kept per robot


class _Trails:
    """Ground-truth trail points per robot, one per TRAIL_EVERY_S of simulated time."""

    def __init__(self) -> None:
        self.points: dict[str, list[list[float]]] = {}
        self._last_t: dict[str, float] = {}

    def add(self, t: float, poses: dict[str, tuple[float, float]]) -> dict[str, list[list[float]]]:
        new: dict[str, list[list[float]]] = {}
        for name, (x, y) in poses.items():
            last = self._last_t.get(name)
            if last is None or t < last or t - last >= TRAIL_EVERY_S - 1e-9:
                if last is not None and t < last:
                    self.points[name] = []  # a reset: a new trail
                self._last_t[name] = t
                pts = self.points.setdefault(name, [])
                pts.append([round(t, 3), x, y])
                del pts[:-TRAIL_CAP]
                new.setdefault(name, []).append([round(t, 3), x, y])
        return new


class LiveSource:
    """Follows a server through a Bus: its world (at start and after each reset), its frames
    and the controllers' states. ``take()`` hands the broadcaster what is new."""

    def __init__(self, bus: Bus) -> None:
        self.bus = bus
        self.keys = bus.keys
        self._frames = bus.subscribe("sim/frame")
        self._states = bus.subscribe("*/ais/state")
        self._lock = threading.Lock()
        self._world: dict[str, Any] | None = None
        self._world_new = False
        self._frame: dict[str, Any] | None = None  # for the broadcaster, handed out once
        self._latest: dict[str, Any] | None = None  # for a page that connects now
        self._trail_new: dict[str, list[list[float]]] = {}
        self._states_now: dict[str, dict[str, Any]] = {}
        self.history: dict[str, list[dict[str, Any]]] = {}  # per robot: every controller state seen
        self.trails = _Trails()
        self._stop = threading.Event()
        self.error: str | None = None
        self._thread = threading.Thread(target=self._run, name="aisc-view-live", daemon=True)
        self._thread.start()

    def _request(self, rel: str, req: BaseModel, expect: type[BaseModel]) -> Any:
        try:
            return decode(self.bus.request(rel, encode(req)), expect, key=self.bus.key(rel))
        except (ClientError, DecodeError):
            return None

    def _fetch_world(self) -> None:
        info = self._request("sim/req/info", InfoReq(), WorldInfo)
        world_map = self._request("sim/req/map", MapReq(), WorldMap)
        geoms: dict[str, BaseModel] = {}
        for robot in info.robots if info is not None else []:
            for addr in robot.devices:
                rel = self.keys.req(addr, "geom")[len(self.keys.prefix) + 1:]
                if addr.interface is Interface.POSITION2D:
                    g = self._request(rel, GeomReq(), Position2dGeom)
                elif addr.interface in (Interface.SONAR, Interface.IR):
                    g = self._request(rel, RangerGeomReq(), RangerGeom)
                else:
                    continue
                if g is not None:
                    geoms[str(addr)] = g
        with self._lock:
            self._world = world_message(info, world_map, geoms, live=True)
            self._world_new = True

    def _run(self) -> None:
        fetched = False
        while not self._stop.is_set():
            if not fetched:
                self._fetch_world()
                fetched = True
            newest = None
            reset = False
            while (s := self._frames.try_recv()) is not None:
                newest = s
                got = frame_pose(s.payload)
                if got is not None:
                    t, seq, poses = got
                    reset |= seq == 0
                    new = self.trails.add(t, poses)
                    with self._lock:
                        for name, pts in new.items():
                            self._trail_new.setdefault(name, []).extend(pts)
            while (s := self._states.try_recv()) is not None:
                got_state = state_body(s.payload, s.key)
                if got_state is not None:
                    self._states_now[got_state[0]] = got_state[1]
                    with self._lock:
                        hist = self.history.setdefault(got_state[0], [])
                        point = history_point(got_state[1])
                        if hist and point["t"] < hist[-1]["t"]:
                            hist.clear()  # a new trial
                        hist.append(point)
                        del hist[:-TRAIL_CAP]
            if reset:
                self._fetch_world()  # the world may have been rebuilt with another seed
            if newest is None:
                time.sleep(0.005)
                continue
            try:
                frame = decode(newest.payload, Frame, key=newest.key)
                msg = frame_message(frame, dict(self._states_now), key=newest.key)
            except DecodeError as exc:
                self.error = str(exc)
                continue
            with self._lock:
                self._frame = self._latest = msg

    def initial(self) -> tuple[dict[str, Any], dict[str, Any] | None] | None:
        """(world message with the whole trail so far, newest frame) for a page that just
        connected; None until the world is known."""
        with self._lock:
            if self._world is None:
                return None
            return {**self._world, "trails": {k: list(v) for k, v in self.trails.points.items()},
                    "history": {k: list(v) for k, v in self.history.items()}}, self._latest

    def take(self) -> tuple[dict[str, Any] | None, dict[str, Any] | None]:
        """(world message if it changed, newest frame message with the trail points since the
        last take) — each handed out once."""
        with self._lock:
            world = self._world if self._world_new else None
            self._world_new = False
            frame, self._frame = self._frame, None
            if frame is not None:
                frame = {**frame, "trail": self._trail_new}
                self._trail_new = {}
        if world is not None:
            with self._lock:
                world = {**world, "trails": {k: list(v) for k, v in self.trails.points.items()},
                         "history": {k: list(v) for k, v in self.history.items()}}
        return world, frame

    def close(self) -> None:
        """Stop following (the Bus stays open for its owner to close)."""
        self._stop.set()
        self._thread.join(5)
        self._frames.close()
        self._states.close()


class RecordingSource:
    """A recording loaded for the page: its steps in play time, worlds, states and trails."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        info = RecordingInfo()
        records = list(read_recording(self.path, info=info))
        self.keys = KeyLayout(info.prefix)
        self.times: list[float] = []
        self._frames: list[bytes] = []
        self._states: list[dict[str, dict[str, Any]]] = []
        self._world_of: list[int] = []
        self.worlds: list[dict[str, Any]] = []
        replies: dict[str, bytes] = {}
        states: dict[str, dict[str, Any]] = {}
        self.history: dict[str, list[dict[str, Any]]] = {}
        trails = _Trails()
        world_dirty = True
        for t, rec in timed(iter(records), "sim", self.keys.sim_frame):
            if rec.kind == KIND_REPLY:
                replies[rec.key] = rec.payload
                world_dirty = True
                continue
            if rec.key.endswith("/ais/state"):
                got = state_body(rec.payload, rec.key)
                if got is not None:
                    states = {**states, got[0]: got[1]}
                    # Plotted against play time, so that the page shows what happened up to now.
                    self.history.setdefault(got[0], []).append({**history_point(got[1]), "play_t": t})
                continue
            if rec.key != self.keys.sim_frame:
                continue
            if world_dirty or not self.worlds:
                self.worlds.append(self._world_from(replies))
                world_dirty = False
            got_pose = frame_pose(rec.payload)
            if got_pose is not None:
                trails.add(t, got_pose[2])
            self.times.append(t)
            self._frames.append(rec.payload)
            self._states.append(states)
            self._world_of.append(len(self.worlds) - 1)
        if not self.times:
            raise ValueError(f"recording {self.path}: holds no frames (sim/frame) to show")
        self.duration_s = self.times[-1]
        self.trails = {name: [[t, x, y] for t, x, y in pts] for name, pts in trails.points.items()}

    def _world_from(self, replies: dict[str, bytes]) -> dict[str, Any]:
        k = self.keys

        def get(key: str) -> Any:
            raw = replies.get(key)
            if raw is None:
                return None
            try:
                return decode_payload(raw, key=key)
            except DecodeError:
                return None

        info = get(k.sim_req("info"))
        world_map = get(k.sim_req("map"))
        geoms = {}
        for key in replies:
            if key.endswith("/req/geom"):
                g = get(key)
                if g is not None:
                    geoms["/".join(key[len(k.prefix) + 1:].split("/")[:3])] = g
        return world_message(info if isinstance(info, WorldInfo) else None,
                             world_map if isinstance(world_map, WorldMap) else None, geoms, live=False)

    def index_at(self, t: float) -> int:
        """The step shown at play time ``t`` (the last one at or before it)."""
        return max(0, bisect.bisect_right(self.times, t + 1e-9) - 1)

    def world(self, i: int) -> dict[str, Any]:
        """The world message in force at step ``i``, with the recording's length and trails."""
        return {**self.worlds[self._world_of[i]], "duration": self.duration_s, "trails": self.trails,
                "history": self.history, "recording": self.path.name, "world_index": self._world_of[i]}

    def world_index(self, i: int) -> int:
        """Which world step ``i`` belongs to (changes at a reset)."""
        return self._world_of[i]

    def frame(self, i: int) -> dict[str, Any]:
        """The frame message of step ``i``."""
        frame = decode(self._frames[i], Frame, key=f"{self.path.name}: {self.keys.sim_frame}")
        return {**frame_message(frame, self._states[i]), "play_t": self.times[i], "index": i}
