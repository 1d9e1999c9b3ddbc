"""What every hardware driver shares: its entry point (one robot per serial link, no world),
checking its command-line options, opening its camera, closing; and the
camera device (``image_hz``, ``image_width_px``, ``image_height_px`` options), which serves the
frames of the driver's ``--camera`` source at that rate beside whatever devices the driver has."""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

from ais.drivers.base import Data, Driver, HostedDriver, Request, RobotSpec
from ais.drivers.camera_source import CameraBlobs, load_colors
from ais.drivers.description import RobotDescription
from ais.proto.camera import CameraData
from ais.proto.codec import Body
from ais.proto.common import DeviceAddr, Interface
from ais.proto.sim import RobotInfo

IMAGE_OPTIONS = ("image_hz", "image_width_px", "image_height_px")


class HardwareRobot(HostedDriver):
    """One real robot behind a serial ``link`` and an optional ``camera``: the parts every such
    driver does alike (closing releases the link, then the camera)."""

    link: Any
    camera: CameraBlobs | None = None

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
