"""The driver plugin interface: what turns a device interface into a body and sensors.

A driver is found by name in the ``ais.drivers`` entry-point group. ``Driver.attach`` gives a
``RobotDriver`` for one robot; the server routes commands and requests to it and asks it for
data. A simulated driver steps with the world (``steps_with_world``) through the hooks of
``SimContext``; a hardware driver owns its I/O and clock and the server never steps it.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import TYPE_CHECKING, Any

import numpy as np

from ais.proto.codec import Body, dump
from ais.proto.common import DeviceAddr, Pose2d, Stamp
from ais.proto.position2d import Position2dCmd

if TYPE_CHECKING:
    import pymunk
    from pydantic import BaseModel

    from ais.drivers.description import RobotDescription
    from ais.drivers.sim.scene import Scene


@dataclass
class SimContext:
    """What a simulated driver gets from the server's world."""

    space: "pymunk.Space"  # the shared physics space (the server steps it)
    scene: "Scene"  # geometry the sensors see
    rng: np.random.Generator  # all the robot's randomness goes through this
    start: tuple[float, float, float]  # x [m], y [m], yaw [rad] in the world frame
    physics_dt_s: float  # [s] internal physics step
    range_noise_scale: float = 1.0
    wheel_slip: float = 0.0


class RobotDriver(ABC):
    """One robot behind a driver: its devices, commands in, data out."""

    steps_with_world: bool = True

    @property
    @abstractmethod
    def devices(self) -> list[DeviceAddr]:
        """Every device this robot offers."""

    @abstractmethod
    def geom(self, addr: DeviceAddr) -> "BaseModel":
        """The geometry reply of a device (Position2dGeom or RangerGeom)."""

    @abstractmethod
    def command(self, cmd: Position2dCmd) -> None:
        """Apply a velocity set-point (clamped to the platform's bounds)."""

    @abstractmethod
    def set_motor_power(self, on: bool) -> None:
        """Enable or disable the motors."""

    @abstractmethod
    def set_odometry(self, pose: Pose2d) -> None:
        """Set the odometric pose (reset_odom is set_odometry(0, 0, 0))."""

    @abstractmethod
    def sample(self, stamp: Stamp) -> dict[DeviceAddr, "BaseModel"]:
        """Data of every device now, stamped with ``stamp``."""

    def sample_bodies(self, stamp: Stamp) -> dict[DeviceAddr, tuple[type["BaseModel"], Body]]:
        """:meth:`sample` as dumped bodies with their message types: what the server packs.

        This default dumps :meth:`sample`'s models. A driver may build the bodies directly
        (the sim driver does: it saves a model round trip per device and step); then its
        ``sample()`` should validate these same bodies, so the two cannot differ.
        """
        return {addr: (type(msg), dump(msg)) for addr, msg in self.sample(stamp).items()}

    def before_physics(self, dt_s: float) -> None:
        """Simulated drivers: set body velocities for the next physics step."""

    def after_physics(self, dt_s: float) -> None:
        """Simulated drivers: odometry and stall after a physics step."""

    def true_pose(self) -> tuple[float, float, float]:
        """Ground-truth world pose x [m], y [m], yaw [rad] (simulated drivers)."""
        raise NotImplementedError

    def close(self) -> None:
        """Release hardware or physics resources."""


class Driver(ABC):
    """A named way to drive robots (``sim``; later ``p2os``, ``epuck-serial``)."""

    name: str = ""

    @abstractmethod
    def attach(
        self,
        *,
        robot: "RobotDescription",
        name: str,
        context: SimContext | None,
        options: dict[str, Any] | None = None,
    ) -> RobotDriver:
        """Build the driver for one robot called ``name``."""


class DriverNotFound(LookupError):
    """No driver of that name is installed."""


def available_drivers() -> dict[str, Any]:
    """Installed driver names -> entry points."""
    return {ep.name: ep for ep in entry_points(group="ais.drivers")}


def load_driver(name: str) -> Driver:
    """Instantiate a driver by its entry-point name."""
    eps = available_drivers()
    if name not in eps:
        raise DriverNotFound(f"unknown driver {name!r}: installed drivers are {', '.join(sorted(eps)) or 'none'}")
    cls = eps[name].load()
    return cls()
