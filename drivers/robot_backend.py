"""The robot behind an emulated firmware: what the P2OS and e-puck emulators move and read.

An emulator speaks a robot's serial protocol; a :class:`RobotBackend` is the body and sensors
it reports on. Two kinds exist: :class:`KinematicBackend` here (a robot integrating its
commanded velocity in a room of straight walls, with ideal ray-cast sensors: quick, exact
and deterministic, for unit tests) and the simulated world's (drivers/sim), which moves a
robot in a real world file with physics and the simulator's own sensor models.

Units are SI: velocities [m/s], [rad/s], poses [m, m, rad], ranges [m]; IR raw readings in
the sensor's counts (e-puck: higher = closer).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np

from ais.drivers.description import CameraSpec, RangerSpec, RobotDescription
from ais.drivers.ir_table import raw_from_distance


@dataclass
class BackendReading:
    """What the firmware can know at one instant: encoders, stall, range sensors."""

    odom: tuple[float, float, float]  # [m, m, rad] pose integrated from the wheel encoders
    v_mps: float  # forward velocity the encoders measure
    w_radps: float  # yaw rate the encoders measure
    stall: bool  # the wheels push but the body does not move
    ranges: dict[str, np.ndarray] = field(default_factory=dict)  # interface -> ranges [m]
    ir_raw: np.ndarray | None = None  # raw IR counts when the robot has an IR array


class RobotBackend(ABC):
    """A robot body and its sensors, advanced by an emulator's clock."""

    description: RobotDescription

    @abstractmethod
    def set_velocity(self, v_mps: float, w_radps: float) -> None:
        """Body velocity set-point (the backend may bound it as the platform does)."""

    def set_wheels(self, left_mps: float, right_mps: float) -> None:
        """Wheel speed set-point, as a differential drive turns it into body velocity."""
        axle = self.description.drive.axle_m
        self.set_velocity(0.5 * (left_mps + right_mps), (right_mps - left_mps) / axle)

    @abstractmethod
    def advance(self, dt_s: float) -> None:
        """Move time on by dt_s seconds."""

    @abstractmethod
    def read(self) -> BackendReading:
        """Encoders, stall and range sensors now."""

    @abstractmethod
    def true_pose(self) -> tuple[float, float, float]:
        """Where the robot really is [m, m, rad] (tests and the emulator's log)."""

    def camera_image(self) -> np.ndarray | None:
        """The camera's (H, W, 3) uint8 RGB image now, or None without a camera."""
        return None

    def close(self) -> None:
        """Release whatever the backend holds."""


def _ray_hits(origins: np.ndarray, dirs: np.ndarray, seg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance along each ray to the nearest segment (inf when none) and that segment's index.

    origins, dirs: (N, 2); seg: (M, 4) x1 y1 x2 y2.
    """
    if len(seg) == 0:
        return np.full(len(origins), np.inf), np.full(len(origins), -1)
    p = seg[None, :, 0:2]
    e = seg[None, :, 2:4] - p
    o, d = origins[:, None, :], dirs[:, None, :]
    denom = d[..., 0] * e[..., 1] - d[..., 1] * e[..., 0]
    q = p - o
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (q[..., 0] * e[..., 1] - q[..., 1] * e[..., 0]) / denom
        u = (q[..., 0] * d[..., 1] - q[..., 1] * d[..., 0]) / denom
    ok = (np.abs(denom) > 1e-12) & (t > 0.0) & (u >= 0.0) & (u <= 1.0)
    t = np.where(ok, t, np.inf)
    idx = np.argmin(t, axis=1)
    return t[np.arange(len(origins)), idx], np.where(np.isfinite(t.min(axis=1)), idx, -1)


def box_walls(width_m: float, height_m: float) -> np.ndarray:
    """The four walls of a width x height room with a corner at the origin, as (4, 4) segments."""
    w, h = float(width_m), float(height_m)
    return np.array([[0, 0, w, 0], [w, 0, w, h], [w, h, 0, h], [0, h, 0, 0]], dtype=np.float64)


class KinematicBackend(RobotBackend):
    """A robot that integrates its commanded velocity exactly, in a room of straight walls.

    Sensors cast one ray each along their axis (no cone, no noise). The body is its bounding
    circle: a step that would bring it closer than that to a wall is not taken, and the
    robot reports a stall. Wall colours feed a plain column renderer for the camera (walls
    ``wall_height_m`` tall, grey floor and white sky).
    """

    def __init__(self, description: RobotDescription, *, walls: np.ndarray | None = None,
                 wall_rgb: list[int] | None = None, start: tuple[float, float, float] = (2.0, 2.0, 0.0),
                 wall_height_m: float = 0.5) -> None:
        self.description = description
        self.walls = box_walls(4.0, 4.0) if walls is None else np.asarray(walls, dtype=np.float64).reshape(-1, 4)
        self.wall_rgb = list(wall_rgb) if wall_rgb is not None else [0xB4B4B4] * len(self.walls)
        if len(self.wall_rgb) != len(self.walls):
            raise ValueError(f"KinematicBackend: {len(self.wall_rgb)} wall colours for {len(self.walls)} walls")
        self.wall_height_m = float(wall_height_m)
        self._pose = np.array(start, dtype=np.float64)
        self._odom = np.zeros(3)
        self._cmd = (0.0, 0.0)
        self._vel = (0.0, 0.0)
        self._stall = False
        self.time_s = 0.0
        self.radius_m = description.body.bounding_radius_m
        self._rangers: list[RangerSpec] = list(description.rangers)

    def set_velocity(self, v_mps: float, w_radps: float) -> None:
        """Body velocity set-point, clamped to the description's drive bounds."""
        dr = self.description.drive
        self._cmd = (max(-dr.max_speed_mps, min(dr.max_speed_mps, float(v_mps))),
                     max(-dr.max_yaw_rate_radps, min(dr.max_yaw_rate_radps, float(w_radps))))

    def _clear_of_walls(self, x: float, y: float) -> bool:
        s = self.walls
        p, e = s[:, 0:2], s[:, 2:4] - s[:, 0:2]
        ll = np.maximum((e * e).sum(axis=1), 1e-18)
        u = np.clip(((np.array([x, y]) - p) * e).sum(axis=1) / ll, 0.0, 1.0)
        near = p + u[:, None] * e
        return bool(np.all(np.hypot(near[:, 0] - x, near[:, 1] - y) > self.radius_m))

    def advance(self, dt_s: float) -> None:
        """Integrate the set-point over dt_s (exact arcs); a blocked step stalls the robot."""
        v, w = self._cmd
        x, y, a = self._pose
        if abs(w) > 1e-9:
            nx = x + v / w * (math.sin(a + w * dt_s) - math.sin(a))
            ny = y - v / w * (math.cos(a + w * dt_s) - math.cos(a))
        else:
            nx, ny = x + v * math.cos(a) * dt_s, y + v * math.sin(a) * dt_s
        moved = (nx, ny) != (x, y)
        self._stall = moved and not self._clear_of_walls(nx, ny)
        if self._stall:
            nx, ny = x, y  # the wheels turn (the encoders count on), the body stays
        self._pose[:] = (nx, ny, a + w * dt_s)
        # Encoders integrate the wheels whether or not the body moved, as a real robot's do.
        ox, oy, oa = self._odom
        if abs(w) > 1e-9:
            self._odom[:] = (ox + v / w * (math.sin(oa + w * dt_s) - math.sin(oa)),
                             oy - v / w * (math.cos(oa + w * dt_s) - math.cos(oa)), oa + w * dt_s)
        else:
            self._odom[:] = (ox + v * math.cos(oa) * dt_s, oy + v * math.sin(oa) * dt_s, oa)
        self._vel = (v, w)
        self.time_s += dt_s

    def _sensor_rays(self, spec: RangerSpec) -> tuple[np.ndarray, np.ndarray]:
        poses = np.array(spec.poses_m_deg, dtype=np.float64)
        x, y, a = self._pose
        c, s = math.cos(a), math.sin(a)
        ox = x + c * poses[:, 0] - s * poses[:, 1]
        oy = y + s * poses[:, 0] + c * poses[:, 1]
        yaw = a + np.radians(poses[:, 2])
        return np.stack([ox, oy], axis=1), np.stack([np.cos(yaw), np.sin(yaw)], axis=1)

    def read(self) -> BackendReading:
        """Encoders, stall and one ray per sensor."""
        ranges: dict[str, np.ndarray] = {}
        raw = None
        for spec in self._rangers:
            o, d = self._sensor_rays(spec)
            t, _ = _ray_hits(o, d, self.walls)
            dist = np.minimum(t, spec.max_range_m)
            ranges[spec.interface] = np.clip(dist, spec.min_range_m, spec.max_range_m)
            if spec.model == "ir_table":
                raw = raw_from_distance(spec, np.minimum(t, 1e3))
        ox, oy, oa = self._odom
        return BackendReading(odom=(float(ox), float(oy), math.remainder(float(oa), 2 * math.pi)),
                              v_mps=self._vel[0], w_radps=self._vel[1], stall=self._stall, ranges=ranges, ir_raw=raw)

    def true_pose(self) -> tuple[float, float, float]:
        """The body's pose in the room."""
        x, y, a = self._pose
        return float(x), float(y), math.remainder(float(a), 2 * math.pi)

    def place(self, x: float, y: float, yaw: float) -> None:
        """Put the body somewhere else (the encoders do not see it)."""
        self._pose[:] = (x, y, yaw)

    def camera_image(self) -> np.ndarray | None:
        """Walls as coloured columns over a grey floor and under a white sky."""
        cam: CameraSpec | None = self.description.camera
        if cam is None:
            return None
        w, h = cam.width_px, cam.height_px
        f = 0.5 * w / math.tan(0.5 * cam.fov_rad)
        cx, cy, cyaw = cam.pose_m_deg
        x, y, a = self._pose
        c, s = math.cos(a), math.sin(a)
        origin = np.array([x + c * cx - s * cy, y + s * cx + c * cy])
        off = np.arange(w) + 0.5 - 0.5 * w
        ang = a + math.radians(cyaw) - np.arctan2(off, f)  # column 0 looks furthest left
        dirs = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        t, idx = _ray_hits(np.repeat(origin[None], w, axis=0), dirs, self.walls)
        depth = t * np.cos(ang - a - math.radians(cyaw))  # perpendicular depth
        img = np.empty((h, w, 3), np.uint8)
        rows = np.arange(h)[:, None] + 0.5
        img[:] = np.where((rows > 0.5 * h)[..., None], np.uint8(128), np.uint8(255))
        rgb = np.array([[(c >> 16) & 0xFF, (c >> 8) & 0xFF, c & 0xFF] for c in self.wall_rgb], np.uint8)
        with np.errstate(divide="ignore", invalid="ignore"):
            top = 0.5 * h - f * (self.wall_height_m - cam.mount_height_m) / depth
            bottom = 0.5 * h + f * cam.mount_height_m / depth
        paint = (idx >= 0)[None, :] & (rows >= top[None, :]) & (rows <= bottom[None, :]) & (depth <= cam.max_range_m)
        colour = rgb[np.maximum(idx, 0)]  # (w, 3)
        img[paint] = np.broadcast_to(colour[None, :, :], (h, w, 3))[paint]
        return img
