"""What every hardware driver shares: its entry point (one robot per serial link, no world),
checking its command-line options, opening its camera, validating its data, closing."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

from pydantic import BaseModel

from ais.drivers.base import Driver, HostedDriver, RobotSpec
from ais.drivers.camera_source import CameraBlobs, load_colors
from ais.drivers.description import RobotDescription
from ais.proto.codec import from_body
from ais.proto.common import DeviceAddr, Stamp


class HardwareRobot(HostedDriver):
    """One real robot behind a serial ``link`` and an optional ``camera``: the parts every such
    driver does alike (it builds bodies first; closing releases the link, then the camera)."""

    link: Any
    camera: CameraBlobs | None = None

    def sample(self, stamp: Stamp) -> dict[DeviceAddr, BaseModel]:
        """:meth:`sample_bodies`, validated."""
        return {addr: from_body(cls, body) for addr, (cls, body) in self.sample_bodies(stamp).items()}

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
        return self.robot_class(robots[0], options)  # type: ignore[call-arg]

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
