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

Motors: the e-puck's steppers have no power switch over BTcom, so "off" means both wheels
held at 0. They are off after connecting and only the position2d ``motor_power`` request
switches them on (Player's semantics); :meth:`EpuckRobot.release_control` stops them again.

Faults: no whole reply for ``stall_s`` (2 s) or a lost port fails position2d, ir and a
link camera (:meth:`faults`; commands raise DeviceFailed; their data is left out of the
samples). The poll thread resynchronises a link that fell out of step and reopens a lost one
every ``retry_s``; a stop waits as the next set-point, so the first chain that gets through
halts the wheels. The firmware has no watchdog of its own: while the link is down nothing
can stop the robot (gctronic/e-puck-library program/BTcom/BTcom.c only changes the wheel
speeds on a 'D' or 'S' command).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Mapping
from typing import Any

from pydantic import BaseModel

from ais.drivers.base import Data, DeviceFailed, RobotSpec
from ais.drivers.blobfinder import BlobFinder
from ais.drivers.camera_source import load_colors
from ais.drivers.description import ColorClass
from ais.drivers.epuck import protocol as pr
from ais.drivers.epuck.emulator import EpuckEmulator
from ais.drivers.epuck.link import EpuckError, EpuckLink, EpuckLinkLost, EpuckReading
from ais.drivers.hardware import HardwareRobot, SerialDriver, check_options
from ais.proto.blobfinder import BlobfinderData
from ais.proto.bodies import body_maker
from ais.proto.codec import Body
from ais.proto.common import DeviceAddr, Pose2d
from ais.proto.ir import IrData
from ais.proto.position2d import MotorState, Position2dCmd, Position2dData

log = logging.getLogger("ais.drivers.epuck")
DRIVER_NAME = "epuck"
POLL_PERIOD_S = 0.1
_POSITION2D, _IR, _BLOBFINDER = body_maker(Position2dData), body_maker(IrData), body_maker(BlobfinderData)
_OPTIONS = {"device": str, "baud": int, "binary": bool, "camera": str, "colors": str, "image_every": int}


class EpuckRobot(HardwareRobot):
    """One e-puck on one serial link."""

    driver_name = DRIVER_NAME
    ranger_interface = "ir"
    data_period_s = POLL_PERIOD_S

    def __init__(self, spec: RobotSpec, options: Mapping[str, Any] | None,
                 link_options: Mapping[str, Any] | None = None, *, stall_s: float = 2.0,
                 retry_s: float = 1.0) -> None:
        """Connect to the e-puck on ``options['device']``; ``link_options`` are EpuckLink's
        timing keywords (tests: a shorter reply timeout)."""
        opts = check_options(DRIVER_NAME, options, _OPTIONS, ("device",))
        self.stall_s, self.retry_s = float(stall_s), float(retry_s)
        self.ir = self._describe(spec, opts)
        d = self.description
        self.image_every = max(1, int(opts.get("image_every", 5)))
        self.link = EpuckLink(opts["device"], baud=opts.get("baud", pr.BAUD), wheel_radius_m=d.drive.wheel_radius_m,
                              axle_m=d.drive.axle_m, ir=self.ir, binary=opts.get("binary", True),
                              **dict(link_options or {}))
        self.link.connect()
        self._motors = False  # until a client's motor_power request
        self.errors = 0  # polls that failed (short or missing replies)
        self._last_good = time.monotonic()
        self._last_error = ""
        self._lost: str | None = None  # the port failed: reconnecting
        self._attempt = 0
        self._stalled = False  # the poll thread has seen the stall (and queued a stop)
        self._lock = threading.Condition()
        self._reading: EpuckReading | None = None
        self._odom_offset: Pose2d | None = None
        self._link_finder: BlobFinder | None = None
        self._report: list[int] = []
        self._blobs: list[Body] = []
        self._img_size = pr.DEFAULT_IMAGE_PX
        self._start_camera(opts)
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._pending: tuple[float, float] | None = None
        self.poll_once()  # data before the host's first sample (if it fails, the thread retries)
        self._thread = threading.Thread(target=self._poll_loop, name="epuck-poll", daemon=True)
        self._thread.start()

    @property
    def ir_addr(self) -> DeviceAddr:
        """The IR array's address."""
        return self.ranger_addr

    def _open_camera(self, opts: dict[str, Any]) -> None:
        """The e-puck's own camera over the link (``camera = "link"``), or an OpenCV source."""
        if opts.get("camera") == "link":
            self._setup_link_camera(opts)
        else:
            super()._open_camera(opts)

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
        camera image over the link when asked). Never raises for a link fault."""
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
            self._last_error = str(exc)
            with self._lock:
                if self._pending is None:
                    self._pending = speed  # not sent whole: send it with the next poll
            if isinstance(exc, EpuckLinkLost):
                self._lost = str(exc)
                self._attempt = 0
                log.error("%s: %s; reconnecting every %g s (the e-puck has no watchdog: it keeps its last"
                          " wheel speeds until the link is back)", self.name, exc, self.retry_s)
            else:
                log.warning("%s", exc)
            self._note_stall()
            return
        with self._lock:
            self._reading = reading
            if blobs is not None:
                self._blobs = blobs
            was = self._stalled
            self._stalled = False
            self._last_good = time.monotonic()
            self._lock.notify_all()
        if was:
            log.warning("%s: link on %s back (%d resynchronisations so far)", self.name, self.link.port,
                        self.link.resyncs)

    def _note_stall(self) -> None:
        # Entering the failed state: a stop waits as the next set-point, so the first chain
        # that gets through halts the wheels (the firmware would keep the last speeds).
        with self._lock:
            if self._stalled or time.monotonic() - self._last_good < self.stall_s:
                return
            self._stalled = True
            self._pending = (0.0, 0.0)
            self._lock.notify_all()
        log.error("%s", self._fault_now())

    def _fault_now(self) -> str | None:
        """The reason the devices are failed now, or None."""
        if self._lost is not None:
            tail = f"; reconnecting (attempt {self._attempt})" if self._attempt else "; reconnecting"
            return f"{self.name}: {self._lost}{tail}"
        since = time.monotonic() - self._last_good
        if since < self.stall_s:
            return None
        last = f" (last: {self._last_error})" if self._last_error else ""
        return f"{self.name}: serial link {self.link.port} stalled: no whole reply for {self.stall_s:.1f} s{last}; resynchronising"

    def _reconnect_once(self) -> None:
        self._attempt += 1
        try:
            self.link.reconnect()
        except EpuckError as exc:
            self._last_error = str(exc)
            if self._attempt == 1 or self._attempt % 10 == 0:
                log.warning("%s: reconnecting to %s, attempt %d: %s", self.name, self.link.port, self._attempt, exc)
            self._stop.wait(self.retry_s)
            return
        log.warning("%s: reconnected to %s after %d attempts", self.name, self.link.port, self._attempt)
        self._lost = None
        with self._lock:
            self._pending = (0.0, 0.0)  # stop first: whatever it did while the link was down
        self.poll_once()

    def _poll_loop(self) -> None:
        k = 0
        next_poll = time.monotonic()
        while not self._stop.is_set():
            if self._lost is not None:
                self._reconnect_once()
                continue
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

    def faults(self) -> dict[DeviceAddr, str]:
        """position2d, ir and a link camera while the link is down or out of step."""
        reason = self._fault_now()
        if reason is None:
            return {}
        devs = [self.pos_addr, self.ir_addr]
        if self.blob_addr is not None and self.camera is None:
            devs.append(self.blob_addr)
        return {a: reason for a in devs}

    def command(self, addr: DeviceAddr, msg: BaseModel) -> None:
        """Wheel speeds [steps/s] for the set-point while the motors are on (a command whose
        state is OFF, or motors off, holds both wheels at 0); DeviceFailed while the link is down."""
        if addr != self.pos_addr or not isinstance(msg, Position2dCmd):
            raise ValueError(f"{addr} takes no command")
        self.link.wheel_steps(msg.vx, msg.va)  # its clamp refuses a non-finite one now, not on the poll thread
        reason = self._fault_now()
        if reason is not None:
            raise DeviceFailed(reason)
        on = self._motors and msg.state is MotorState.ON
        self._set_pending((msg.vx, msg.va) if on else (0.0, 0.0))

    def _set_pending(self, speed: tuple[float, float]) -> None:
        # The poll thread sends it in its next chain: the host's thread never waits on the link.
        with self._lock:
            self._pending = speed
        self._wake.set()

    def set_motor_power(self, on: bool) -> None:
        """The e-puck's steppers have no power switch over the link: on lets set-points through,
        off stops and holds them (Player's MOTOR_POWER). DeviceFailed while the link is down."""
        reason = self._fault_now()
        if reason is not None:
            raise DeviceFailed(reason)
        self._motors = bool(on)
        if not on:
            self._set_pending((0.0, 0.0))
        log.info("%s: motors %s", self.name, "on" if on else "off")

    def release_control(self, addr: DeviceAddr) -> None:
        """Stop and hold the wheels when the controlling client lets go; never raises."""
        if addr == self.pos_addr:
            self._motors = False
            self._set_pending((0.0, 0.0))

    def set_odometry(self, pose: Pose2d) -> None:
        """Odometry reads ``pose`` from now on."""
        with self._lock:
            self.link.set_odometry(pose.x, pose.y, pose.yaw)
            if self._reading is not None:
                r = self._reading
                self._reading = EpuckReading(raw=r.raw, ranges_m=r.ranges_m, steps=r.steps, speeds=r.speeds,
                                             pose=(pose.x, pose.y, pose.yaw), vx=r.vx, va=r.va)

    def sample(self, stamp: Body) -> dict[DeviceAddr, Data]:
        """The newest poll's odometry and IR, and the newest image's blobs."""
        with self._lock:
            r, blobs = self._reading, list(self._blobs)
        if r is None or self._fault_now() is not None:
            out0: dict[DeviceAddr, Data] = {}
            if self.blob_addr is not None and self.camera is not None:  # its own source
                out0[self.blob_addr] = (BlobfinderData, self.camera.blobfinder_body(stamp))
            return out0
        x, y, a = r.pose
        out: dict[DeviceAddr, Data] = {
            self.pos_addr: (Position2dData, _POSITION2D(stamp=stamp, px=x, py=y, pa=a, vx=r.vx, va=r.va, stall=False)),
            self.ir_addr: (IrData, _IR(stamp=stamp, ranges=r.ranges_m.tolist(), raw=r.raw.tolist())),
        }
        if self.blob_addr is not None:
            if self.camera is not None:
                out[self.blob_addr] = (BlobfinderData, self.camera.blobfinder_body(stamp))
            else:
                w, h = self._img_size
                out[self.blob_addr] = (BlobfinderData, _BLOBFINDER(stamp=stamp, width=w, height=h, blobs=blobs))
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
