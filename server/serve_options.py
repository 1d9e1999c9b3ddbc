"""``aisd serve``'s options (:class:`ServeOptions`) and how they become the drivers' options.

The hardware options (--device, --baud, --camera, --colors) go to every hardware driver in
use, the camera options (--image-hz, --image-size) to every driver, the ROS 2 options
(--ros-domain, --ros-connect) to the ros2 driver; an option no driver in use takes is refused
with a ValueError naming it, as ``aisd serve`` prints it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from ais.drivers.base import load_driver

DriverOptions = dict[str, dict[str, object]]


def hardware_options(drivers: list[str], **values: object) -> DriverOptions | None:
    """--device/--baud/--camera/--colors as options of every driver in use that owns no world
    and talks to hardware (not ros2, whose robot is on the ROS 2 graph)."""
    opts = {k: v for k, v in values.items() if v is not None}
    if not opts:
        return None
    targets = [d for d in dict.fromkeys(drivers) if not load_driver(d).owns_world and d != "ros2"]
    if not targets:
        given = ", ".join(f"--{k}" for k in opts)
        raise ValueError(f"{given}: options of a hardware driver (--driver p2os, --driver epuck); the simulator takes none")
    return {d: opts for d in targets}


def parse_size(text: str | None) -> tuple[int, int] | None:
    """``WxH`` (``160x120``) as (width, height) pixels; ValueError naming the option if bad."""
    if text is None:
        return None
    parts = text.lower().split("x")
    if len(parts) != 2 or not all(p.strip().isdigit() for p in parts) or min(int(p) for p in parts) < 1:
        raise ValueError(f"--image-size {text!r}: give width x height in pixels, e.g. 160x120")
    return int(parts[0]), int(parts[1])


def with_image_options(drivers: list[str], hw: DriverOptions | None, image_hz: float | None,
                       image_size: str | None) -> DriverOptions | None:
    """--image-hz/--image-size as options of every driver in use (the sim's robots, a hardware
    driver's --camera); without them no server offers a camera device."""
    size = parse_size(image_size)
    if image_hz is None:
        if size is not None:
            raise ValueError("--image-size: give --image-hz too (images are off unless a rate is given)")
        return hw
    opts: dict[str, object] = {"image_hz": float(image_hz)}
    if size is not None:
        opts["image_width_px"], opts["image_height_px"] = size
    out = {k: dict(v) for k, v in (hw or {}).items()}
    for d in dict.fromkeys(drivers or ["sim"]):
        out.setdefault(d, {}).update(opts)
    return out


def ros_domain_of(option: int | None) -> int:
    """--ros-domain, else $ROS_DOMAIN_ID (as ROS 2 reads it), else 0; ValueError naming the bad value."""
    text = os.environ.get("ROS_DOMAIN_ID", "").strip() if option is None else str(option)
    if not text:
        return 0
    where = "--ros-domain" if option is not None else "$ROS_DOMAIN_ID"
    if not text.isdigit() or not 0 <= int(text) <= 232:
        raise ValueError(f"{where} {text!r}: a ROS domain id from 0 to 232")
    return int(text)


def with_ros2_options(drivers: list[str], hw: DriverOptions | None, domain: int | None,
                      connect: str | None) -> DriverOptions | None:
    """--ros-domain/--ros-connect as the ros2 driver's options (when a robot uses that driver)."""
    if "ros2" not in drivers:
        if connect is not None:
            raise ValueError("--ros-connect: an option of the ros2 driver (--driver ros2)")
        return hw
    out = {k: dict(v) for k, v in (hw or {}).items()}
    opts = out.setdefault("ros2", {})
    if domain is not None:
        opts["domain"] = domain
    if connect is not None:
        opts["connect"] = connect
    return out


@dataclass(frozen=True)
class ServeOptions:
    """The options of ``aisd serve`` as given on the command line (None: not given), by group."""

    # the robots and their world
    robot: list[str] | None = None
    driver: list[str] | None = None
    name: list[str] | None = None
    world: str | None = None
    seed: int = 0
    # the clock
    speed: float = 1.0
    lockstep: bool = False
    cpu: int | None = None
    # the network
    prefix: str = "ais"
    listen: list[str] | None = None
    connect: list[str] | None = None
    multicast: bool = False
    config: Path | None = None
    # a hardware driver's robot and camera
    device: str | None = None
    baud: int | None = None
    camera: str | None = None
    colors: str | None = None
    image_hz: float | None = None
    image_size: str | None = None
    # safety
    cmd_timeout: float = 2.0
    hold_timeout: float = 30.0
    # ROS 2
    ros2: bool = False
    ros_domain: int | None = None
    ros_connect: str | None = None
    # the process
    verbose: bool = False
    parent_pid: int | None = None

    def driver_options(self) -> tuple[DriverOptions | None, int]:
        """The options per driver in use, and the ROS domain of --ros2; ValueError names a bad option."""
        drivers = self.driver or []
        hw = hardware_options(drivers, device=self.device, baud=self.baud, camera=self.camera, colors=self.colors)
        hw = with_image_options(drivers, hw, self.image_hz, self.image_size)
        domain = ros_domain_of(self.ros_domain)
        # The ros2 driver keeps its robot file's domain_id unless the option or $ROS_DOMAIN_ID says otherwise.
        explicit = self.ros_domain is not None or bool(os.environ.get("ROS_DOMAIN_ID", "").strip())
        hw = with_ros2_options(drivers, hw, domain if explicit else None, self.ros_connect)
        return hw, domain
