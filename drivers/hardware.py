"""What every hardware driver shares: its entry point (one robot per serial link, no world),
checking its command-line options, the robot's devices, geometry and requests from its
description, opening its camera, closing; the camera device (``image_hz``,
``image_width_px``, ``image_height_px`` options), which serves the frames of the driver's
``--camera`` source at that rate beside whatever devices the driver has; and the lifecycle
of an emulated firmware on a pseudo-terminal (``aisd emulate``, the tests)."""

from __future__ import annotations

import math
import threading
import time
from abc import abstractmethod
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, ClassVar

from pydantic import BaseModel

from ais.drivers.base import Data, Driver, HostedDriver, Request, RobotSpec, standard_requests
from ais.drivers.camera_source import CameraBlobs, load_colors
from ais.drivers.description import RangerSpec, RobotDescription
from ais.drivers.geometry import position2d_geom, ranger_geom, ranger_of
from ais.drivers.serial_pty import PtyPort, TickLoop
from ais.proto.camera import CameraData
from ais.proto.codec import Body
from ais.proto.common import DeviceAddr, Interface, Pose2d
from ais.proto.position2d import Position2dCmd
from ais.proto.sim import RobotInfo

if TYPE_CHECKING:
    from ais.drivers.robot_backend import RobotBackend

IMAGE_OPTIONS = ("image_hz", "image_width_px", "image_height_px")


class HardwareRobot(HostedDriver):
    """One real robot behind a serial ``link`` and an optional ``camera``: the parts every such
    driver does alike. Its devices are position2d 0, the description's first range array of
    :attr:`ranger_interface` and, with a ``camera`` option, the blobfinder; geometry comes from
    the description alone (``drivers/geometry.py``); it has fresh data every
    :attr:`data_period_s`; closing releases the link, then the camera.

    A subclass's ``__init__`` calls :meth:`_describe`, opens and connects its link, then
    :meth:`_start_camera`; it implements the commands, the motor power, the odometry, the
    faults and the sample.
    """

    driver_name: ClassVar[str]  # what RobotInfo names (clients pick the real-robot profile by it)
    ranger_interface: ClassVar[str]  # "sonar" or "ir"
    data_period_s: ClassVar[float]  # [s] the link's data cycle
    link: Any
    camera: CameraBlobs | None = None

    def _describe(self, spec: RobotSpec, opts: Mapping[str, Any]) -> RangerSpec:
        """Name, description, device addresses and geometries from ``spec``; the range array's spec."""
        self.name = spec.name
        self.description = d = spec.description
        ranger = ranger_of(d, self.ranger_interface)
        self.pos_addr = DeviceAddr(robot=self.name, interface=Interface.POSITION2D, index=0)
        self.ranger_addr = DeviceAddr(robot=self.name, interface=Interface(self.ranger_interface), index=ranger.index)
        self._geoms: dict[DeviceAddr, BaseModel] = {self.pos_addr: position2d_geom(d),
                                                     self.ranger_addr: ranger_geom(ranger)}
        self.camera = None
        self.blob_addr: DeviceAddr | None = None
        if opts.get("camera") is not None:
            idx = d.camera.blobfinder.index if d.camera is not None else 0
            self.blob_addr = DeviceAddr(robot=self.name, interface=Interface.BLOBFINDER, index=idx)
        return ranger

    def _start_camera(self, opts: dict[str, Any]) -> None:
        """Open the camera the options ask for (:meth:`_open_camera`); if that fails, close the
        link, which is connected by now, and raise."""
        try:
            self._open_camera(opts)
        except BaseException:
            self.link.close()
            raise

    def _open_camera(self, opts: dict[str, Any]) -> None:
        """An OpenCV camera source, if the options name one (a driver with a camera of its own
        overrides this)."""
        self.camera = open_camera(self.description, opts)

    @property
    def robots(self) -> list[RobotInfo]:
        """This robot, reported with its driver's name."""
        devs = [self.pos_addr, self.ranger_addr] + ([self.blob_addr] if self.blob_addr is not None else [])
        return [RobotInfo(name=self.name, platform=self.description.platform, driver=self.driver_name, devices=devs)]

    @property
    def period_s(self) -> float:
        """[s] how often the link has fresh data."""
        return self.data_period_s

    def command_type(self, addr: DeviceAddr) -> type[BaseModel] | None:
        """position2d takes velocity commands; the sensors take none."""
        return Position2dCmd if addr == self.pos_addr else None

    def requests(self, addr: DeviceAddr) -> dict[str, Request]:
        """geom, motor_power, set_odom, reset_odom (position2d); geom (the range array)."""
        return standard_requests(addr, geom=self.geom, set_motor_power=self.set_motor_power,
                                 set_odometry=self.set_odometry)

    def geom(self, addr: DeviceAddr) -> BaseModel:
        """Geometry of position2d or the range array, from the robot description."""
        if addr not in self._geoms:
            raise ValueError(f"device {addr} has no geometry request")
        return self._geoms[addr]

    @abstractmethod
    def set_motor_power(self, on: bool) -> None:
        """Player's MOTOR_POWER request: the motors on or off."""

    @abstractmethod
    def set_odometry(self, pose: Pose2d) -> None:
        """Odometry reads ``pose`` from now on."""

    def close(self) -> None:
        """Release the link (which stops the robot), then the camera."""
        try:
            self.link.close()
        finally:
            if self.camera is not None:
                self.camera.close()


class SerialDriver(Driver):
    """An entry point for one real robot per serial link: it takes no world."""

    owns_world = False
    robot_class: ClassVar[type[HostedDriver]]
    emulator_class: ClassVar[type]

    def open(self, robots: Sequence[RobotSpec], *, world: str | None = None, seed: int = 0,
             options: Mapping[str, Any] | None = None) -> HostedDriver:
        """Connect to the one robot on ``options['device']``."""
        if world is not None:
            raise ValueError(f"the {self.name} driver drives a real robot: it takes no world")
        if len(robots) != 1:
            raise ValueError(f"the {self.name} driver serves one robot per serial link, {len(robots)} were given")
        opts = dict(options or {})
        image = {k: opts.pop(k) for k in IMAGE_OPTIONS if opts.get(k) is not None}
        robot = self.robot_class(robots[0], opts)  # type: ignore[call-arg]
        if not image:
            return robot
        try:
            return WithCamera(robot, robots[0], **image)  # type: ignore[arg-type]
        except BaseException:
            robot.close()
            raise

    def emulator(self, backend: Any) -> Any:
        """The robot's firmware, emulated over ``backend`` on a new pty."""
        return self.emulator_class(backend)


class EmulatedFirmware:
    """What an emulated robot firmware does alike whatever its protocol: it serves one pty
    (``path`` is the port a driver opens) on a :class:`~ais.drivers.serial_pty.TickLoop`,
    answering bytes as they come (:meth:`_on_bytes`) and running the robot's clock every
    ``period_s`` (:meth:`_on_tick`); a subclass does both holding the condition ``_cond`` and
    notifies it, which :meth:`wait_until` waits on. Stopping halts the backend. Used as a
    context manager, it serves inside the ``with``."""

    def __init__(self, backend: "RobotBackend", port: PtyPort | None, period_s: float, thread_name: str) -> None:
        self.backend = backend
        self.port = port or PtyPort()
        self._cond = threading.Condition()
        self._loop = TickLoop(self.port, period_s, self._on_bytes, self._on_tick, thread_name)

    @property
    def path(self) -> str:
        """The pty slave a driver opens."""
        return self.port.path

    def start(self) -> Any:
        """Serve the pty on a thread, after one read of the backend: a simulator's first
        sample compiles or loads its kernels, which must not make the first answers late."""
        self.backend.read()
        self._greet()
        self._loop.start()
        return self

    def _greet(self) -> None:
        """What the firmware does once before it serves (nothing, unless it says hello)."""

    def stop(self) -> None:
        """Stop serving, halt the backend and close the pty."""
        self._loop.stop()
        self.backend.set_velocity(0.0, 0.0)
        self.port.close()

    def __enter__(self) -> Any:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def wait_until(self, pred: Callable[[], bool], timeout_s: float) -> bool:
        """Block until ``pred()`` holds (checked after every byte batch and tick) or the timeout."""
        with self._cond:
            return self._cond.wait_for(pred, timeout=timeout_s)

    def stall_link(self, seconds: float) -> None:
        """Hold the line for ``seconds``: nothing is read; the robot's clock runs on."""
        self._loop.hold_reads(seconds)

    def _on_bytes(self, data: bytes) -> None:
        """Answer what the driver sent (the protocol's part)."""
        raise NotImplementedError

    def _on_tick(self) -> None:
        """One period of the robot's clock (the protocol's part)."""
        raise NotImplementedError


def check_options(driver: str, options: Mapping[str, Any] | None, known: dict[str, type],
                  required: tuple[str, ...]) -> dict[str, Any]:
    """A hardware driver's options, checked: unknown keys, missing ones and bad types name the key."""
    opts = {k: v for k, v in dict(options or {}).items() if v is not None}
    for key, val in opts.items():
        if key not in known:
            raise ValueError(f"{driver} driver: unknown option {key!r} (it takes {', '.join(known)})")
        typ = known[key]
        if typ is int and isinstance(val, str) and val.strip().lstrip("-").isdigit():
            opts[key] = val = int(val)
        if typ is bool and isinstance(val, str) and val.lower() in ("true", "false", "1", "0", "yes", "no"):
            opts[key] = val = val.lower() in ("true", "1", "yes")
        if not isinstance(val, typ) or (typ is int and isinstance(val, bool)):
            raise ValueError(f"{driver} driver: option {key}={val!r} must be {typ.__name__}")
    for key in required:
        if key not in opts:
            raise ValueError(f"{driver} driver: needs option {key!r} (aisd serve --{key} ...)")
    if "colors" in opts and "camera" not in opts:
        raise ValueError(f"{driver} driver: option 'colors' is for the camera blobfinder: give 'camera' too")
    return opts


def open_camera(robot: RobotDescription, opts: dict[str, Any]) -> CameraBlobs | None:
    """The camera blobfinder the options ask for, sized as the description's camera (or None)."""
    if "camera" not in opts:
        return None
    cam = robot.camera
    size = (cam.width_px, cam.height_px) if cam is not None else None
    return CameraBlobs(opts["camera"], load_colors(opts.get("colors", "paper")), size_px=size).start()


class WithCamera(HostedDriver):
    """A hardware robot with its camera source's frames served as a ``camera`` device too.

    Images go out at most ``image_hz`` times per wall-clock second, each a frame the source
    has not sent before; everything else is the wrapped robot's (attributes included).
    """

    def __init__(self, robot: HostedDriver, spec: RobotSpec, *, image_hz: float,
                 image_width_px: int | None = None, image_height_px: int | None = None) -> None:
        cam = getattr(robot, "camera", None)
        if not isinstance(cam, CameraBlobs):
            raise ValueError(f"robot {spec.name!r}: --image-hz needs a camera source (--camera DEVICE, FILE or URL)")
        if isinstance(image_hz, bool) or not isinstance(image_hz, (int, float)) or not (
                math.isfinite(image_hz) and image_hz > 0):
            raise ValueError(f"robot {spec.name!r}: image_hz={image_hz!r} must be a number > 0")
        if (image_width_px is None) != (image_height_px is None):
            raise ValueError(f"robot {spec.name!r}: give both image_width_px and image_height_px, or neither")
        self._robot = robot
        self._cam = cam
        self._size = (int(image_width_px), int(image_height_px)) if image_width_px else None  # type: ignore[arg-type]
        self._every_s = 1.0 / float(image_hz)
        self._due = 0.0
        self._sent_frame = -1
        index = spec.description.camera.index if spec.description.camera is not None else 0
        self.camera_addr = DeviceAddr(robot=spec.name, interface=Interface.CAMERA, index=index)

    def __getattr__(self, name: str):
        return getattr(self._robot, name)  # the wrapped robot's link, camera, addresses

    @property
    def robots(self) -> list[RobotInfo]:
        """The wrapped robot, with the camera device added."""
        return [r.model_copy(update={"devices": [*r.devices, self.camera_addr]}) for r in self._robot.robots]

    @property
    def period_s(self) -> float:
        """[s] the wrapped robot's period."""
        return self._robot.period_s

    def command_type(self, addr: DeviceAddr):
        """The camera takes no command; the rest is the robot's."""
        return None if addr == self.camera_addr else self._robot.command_type(addr)

    def command(self, addr: DeviceAddr, msg) -> None:
        """Commands go to the robot (the camera takes none)."""
        if addr == self.camera_addr:
            raise ValueError(f"{addr} takes no command")
        self._robot.command(addr, msg)

    def requests(self, addr: DeviceAddr) -> dict[str, Request]:
        """The camera answers none; the rest is the robot's."""
        return {} if addr == self.camera_addr else self._robot.requests(addr)

    def sample(self, stamp: Body) -> dict[DeviceAddr, Data]:
        """The robot's data, and a new frame on the camera device when one is due."""
        out = self._robot.sample(stamp)
        now = time.monotonic()
        frames = self._cam.frames
        if now >= self._due and frames != self._sent_frame:
            body = self._cam.camera_body(stamp, self._size)
            if body is not None:
                out[self.camera_addr] = (CameraData, body)
                self._sent_frame = frames
                self._due = max(self._due + self._every_s, now)  # keeps the rate, never bursts
        return out

    def close(self) -> None:
        """Close the robot (its link and camera)."""
        self._robot.close()
