"""The ``epuck`` driver: a real e-puck (SerCom/BTcom firmware) hosted by aisd with no world.

Devices: position2d 0 (odometry from the step counters, wheel speeds in steps/s from
``set_speed``), ir 0 (raw readings and ranges through the description's lookup table) and
a blobfinder, from the e-puck's own camera over the link (``camera = "link"``) or from an
OpenCV source. The e-puck sends nothing unasked: a polling thread asks for proximity, step
counters and speeds every ``period_s`` (one binary round trip, which also carries the newest
set-point, sent at once when it arrives: the host's thread never waits on the link), and for
an image every ``image_every`` polls (40 x 40 RGB565 is 3.2 kB, about 0.3 s of a 115200 baud link).

Options: ``device`` (required: /dev/rfcomm0 or a USB serial port), ``baud`` (115200),
``binary`` (true: the binary fast path; false: ASCII lines), ``camera`` (``link``, or an
index, file or URL), ``colors`` (colours file; without one the link camera uses the
description's colour classes, which are the simulator's), ``image_every`` (5).
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Mapping
from typing import Any

from pydantic import BaseModel

from ais.drivers.base import Request, RobotSpec, standard_requests
from ais.drivers.blobfinder import BlobFinder
from ais.drivers.camera_source import CameraBlobs, load_colors
from ais.drivers.description import ColorClass
from ais.drivers.epuck import protocol as pr
from ais.drivers.epuck.emulator import EpuckEmulator
from ais.drivers.epuck.link import EpuckError, EpuckLink, EpuckReading
from ais.drivers.geometry import position2d_geom, ranger_geom, ranger_of
from ais.drivers.hardware import HardwareRobot, SerialDriver, check_options, open_camera
from ais.proto.blobfinder import BlobfinderData
from ais.proto.codec import Body
from ais.proto.common import DeviceAddr, Interface, Pose2d, Stamp
from ais.proto.ir import IrData
from ais.proto.position2d import MotorState, Position2dCmd, Position2dData
from ais.proto.sim import RobotInfo

log = logging.getLogger("ais.drivers.epuck")
DRIVER_NAME = "epuck"
POLL_PERIOD_S = 0.1
_OPTIONS = {"device": str, "baud": int, "binary": bool, "camera": str, "colors": str, "image_every": int}


class EpuckRobot(HardwareRobot):
    """One e-puck on one serial link."""

    def __init__(self, spec: RobotSpec, options: Mapping[str, Any] | None) -> None:
        opts = check_options(DRIVER_NAME, options, _OPTIONS, ("device",))
        self.name = spec.name
        self.description = d = spec.description
        self.ir = ranger_of(d, "ir")
        self.pos_addr = DeviceAddr(robot=self.name, interface=Interface.POSITION2D, index=0)
        self.ir_addr = DeviceAddr(robot=self.name, interface=Interface.IR, index=self.ir.index)
        self._geoms: dict[DeviceAddr, BaseModel] = {self.pos_addr: position2d_geom(d), self.ir_addr: ranger_geom(self.ir)}
        self.image_every = max(1, int(opts.get("image_every", 5)))
        self.link = EpuckLink(opts["device"], baud=opts.get("baud", pr.BAUD), wheel_radius_m=d.drive.wheel_radius_m,
                              axle_m=d.drive.axle_m, ir=self.ir, binary=opts.get("binary", True))
        self.link.connect()
        self._motors = True
        self.errors = 0  # polls that failed (short or missing replies)
        self._lock = threading.Condition()
        self._reading: EpuckReading | None = None
        self._odom_offset: Pose2d | None = None
        self._link_finder: BlobFinder | None = None
        self._report: list[int] = []
        self._blobs: list[Body] = []
        self._img_size = pr.DEFAULT_IMAGE_PX
        self.camera: CameraBlobs | None = None
        self.blob_addr: DeviceAddr | None = None
        try:
            if opts.get("camera") == "link":
                self._setup_link_camera(opts)
            else:
                self.camera = open_camera(d, opts)
        except BaseException:
            self.link.close()
            raise
        if opts.get("camera") is not None:
            idx = d.camera.blobfinder.index if d.camera is not None else 0
            self.blob_addr = DeviceAddr(robot=self.name, interface=Interface.BLOBFINDER, index=idx)
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._pending: tuple[float, float] | None = None
        self.poll_once()  # data before the host's first sample
        self._thread = threading.Thread(target=self._poll_loop, name="epuck-poll", daemon=True)
        self._thread.start()

    def _setup_link_camera(self, opts: dict[str, Any]) -> None:
        if "colors" in opts:
            cf = load_colors(opts["colors"])
            classes = [ColorClass(name=c.name, rgb=c.rgb, tolerance=c.tolerance) for c in cf.colors]
            self._report, area = [c.color for c in cf.colors], cf.min_area_px
        elif self.description.camera is not None:
            bf = self.description.camera.blobfinder
            classes, area = list(bf.colors), bf.min_area_px
            self._report = [c.rgb for c in classes]
        else:
            raise ValueError(f"epuck driver: robot {self.name!r} has no camera in its description; give 'colors'")
        self._link_finder = BlobFinder(classes, min_area_px=area)

    # ---- polling ------------------------------------------------------------------------

    def poll_once(self, *, with_image: bool = False) -> None:
        """One poll of the robot, carrying the newest set-point if one is waiting (and the
        camera image over the link when asked)."""
        with self._lock:
            speed, self._pending = self._pending, None
        try:
            reading = self.link.poll(speed)
            blobs = None
            if with_image and self._link_finder is not None:
                img = self.link.image()
                blobs = self._link_finder.find_bodies(img)
                for b in blobs:
                    b["color"] = self._report[b["id"]]
                self._img_size = (img.shape[1], img.shape[0])
        except EpuckError as exc:
            self.errors += 1
            log.warning("%s", exc)
            with self._lock:
                if self._pending is None:
                    self._pending = speed  # not sent whole: send it with the next poll
            return
        with self._lock:
            self._reading = reading
            if blobs is not None:
                self._blobs = blobs
            self._lock.notify_all()

    def _poll_loop(self) -> None:
        k = 0
        next_poll = time.monotonic()
        while not self._stop.is_set():
            # A new set-point goes out at once; otherwise poll once a period.
            self._wake.wait(max(0.0, next_poll - time.monotonic()))
            self._wake.clear()
            if self._stop.is_set():
                return
            now = time.monotonic()
            due = now >= next_poll
            if due:
                k += 1
                next_poll = max(next_poll + POLL_PERIOD_S, now)
            self.poll_once(with_image=due and k % self.image_every == 0)

    def wait_polls(self, pred, timeout_s: float) -> bool:
        """Block until ``pred(reading)`` holds for a new poll (tests, tools)."""
        with self._lock:
            return self._lock.wait_for(lambda: self._reading is not None and pred(self._reading), timeout=timeout_s)

    # ---- HostedDriver ---------------------------------------------------------------------

    @property
    def robots(self) -> list[RobotInfo]:
        """This e-puck, reported with the epuck driver."""
        devs = [self.pos_addr, self.ir_addr] + ([self.blob_addr] if self.blob_addr is not None else [])
        return [RobotInfo(name=self.name, platform=self.description.platform, driver=DRIVER_NAME, devices=devs)]

    @property
    def period_s(self) -> float:
        """[s] how often the robot is polled."""
        return POLL_PERIOD_S

    def command_type(self, addr: DeviceAddr) -> type[BaseModel] | None:
        """position2d takes velocity commands."""
        return Position2dCmd if addr == self.pos_addr else None

    def command(self, addr: DeviceAddr, msg: BaseModel) -> None:
        """Wheel speeds [steps/s] for the set-point; motors off holds both wheels at 0."""
        if addr != self.pos_addr or not isinstance(msg, Position2dCmd):
            raise ValueError(f"{addr} takes no command")
        if not (math.isfinite(msg.vx) and math.isfinite(msg.va)):
            raise ValueError(f"{addr}: set-point ({msg.vx}, {msg.va}) must be finite")
        self._motors = msg.state is MotorState.ON
        self._set_pending((msg.vx, msg.va) if self._motors else (0.0, 0.0))

    def _set_pending(self, speed: tuple[float, float]) -> None:
        # The poll thread sends it in its next chain: the host's thread never waits on the link.
        with self._lock:
            self._pending = speed
        self._wake.set()

    def set_motor_power(self, on: bool) -> None:
        """The e-puck's steppers have no power switch over the link: off stops and holds them."""
        self._motors = bool(on)
        if not on:
            self._set_pending((0.0, 0.0))

    def set_odometry(self, pose: Pose2d) -> None:
        """Odometry reads ``pose`` from now on."""
        with self._lock:
            self.link.set_odometry(pose.x, pose.y, pose.yaw)
            if self._reading is not None:
                r = self._reading
                self._reading = EpuckReading(raw=r.raw, ranges_m=r.ranges_m, steps=r.steps, speeds=r.speeds,
                                             pose=(pose.x, pose.y, pose.yaw), vx=r.vx, va=r.va)

    def requests(self, addr: DeviceAddr) -> dict[str, Request]:
        """geom, motor_power, set_odom, reset_odom (position2d); geom (ir)."""
        return standard_requests(addr, geom=self.geom, set_motor_power=self.set_motor_power,
                                 set_odometry=self.set_odometry)

    def geom(self, addr: DeviceAddr) -> BaseModel:
        """Geometry of position2d or ir, from the robot description."""
        if addr not in self._geoms:
            raise ValueError(f"device {addr} has no geometry request")
        return self._geoms[addr]

    def sample_bodies(self, stamp: Stamp) -> dict[DeviceAddr, tuple[type[BaseModel], Body]]:
        """The newest poll's odometry and IR, and the newest image's blobs."""
        s = {"time_s": stamp.time_s, "seq": stamp.seq}
        with self._lock:
            r, blobs = self._reading, list(self._blobs)
        assert r is not None  # the constructor polled once
        x, y, a = r.pose
        out: dict[DeviceAddr, tuple[type[BaseModel], Body]] = {
            self.pos_addr: (Position2dData, {"stamp": s, "px": x, "py": y, "pa": a, "vx": r.vx, "vy": 0.0,
                                             "va": r.va, "stall": False}),
            self.ir_addr: (IrData, {"stamp": s, "ranges": r.ranges_m.tolist(), "raw": r.raw.tolist()}),
        }
        if self.blob_addr is not None:
            if self.camera is not None:
                out[self.blob_addr] = (BlobfinderData, self.camera.blobfinder_body(s))
            else:
                w, h = self._img_size
                out[self.blob_addr] = (BlobfinderData, {"stamp": s, "width": w, "height": h, "blobs": blobs})
        return out

    def close(self) -> None:
        """Stop polling, stop the wheels, release the link and the camera."""
        self._stop.set()
        self._wake.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)
        super().close()


class EpuckDriver(SerialDriver):
    """Entry point ``epuck``: an e-puck over its serial link, no world."""

    name = DRIVER_NAME
    robot_class = EpuckRobot
    emulator_class = EpuckEmulator
