"""The driver interface aisd hosts: what a driver offers and how the host talks to it.

As Player's server hosts drivers (and Stage is one of them), aisd hosts whatever drivers
serve. A :class:`Driver` is found by name in the ``ais.drivers`` entry-point group and opened
for the robots that use it, giving one :class:`HostedDriver`: a set of devices with their
commands, requests and data. The host routes each device's command and request to the driver
that owns the device, samples every driver after each step, and publishes.

Data goes out one way: :meth:`HostedDriver.sample` gives each device's message type and
dumped body (:data:`Data`), built by the message's body maker (``ais.proto.bodies``) or
dumped from a model (:func:`as_data`), and stamped with the one stamp the host makes per step;
the host packs the bodies as they are. Whoever wants models validates them (:func:`messages`).

A driver that owns a world (the simulator) is a :class:`WorldDriver`: the host steps it (one
control period per lockstep request, or on its real-time schedule), resets it with a seed,
and publishes its task state. A hardware driver owns its port and its clock and is never
stepped; the host samples its newest data once per period.

Adding an interface touches proto/ (its messages and request names), the drivers that offer
it and the client's proxy, never the host: each driver names the command type and the
requests of each device, and answers them itself.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from typing import TYPE_CHECKING, Any, Protocol

from ais.proto.codec import Body, dump, from_body
from ais.proto.common import Ack, DeviceAddr, Interface, Pose2d
from ais.proto.position2d import GeomReq, MotorPowerReq, MotorState, ResetOdomReq, SetOdomReq
from ais.proto.ranger import RangerGeomReq
from ais.proto.sim import RobotInfo, TaskInfo, WorldMap

if TYPE_CHECKING:
    from pydantic import BaseModel

    from ais.drivers.description import RobotDescription
    from ais.drivers.robot_backend import RobotBackend


Data = tuple[type["BaseModel"], Body]
"""One device's sample: its message type and its dumped body (what ``codec.pack`` packs)."""


def as_data(msg: "BaseModel") -> Data:
    """A model as a sample (for a driver that builds models rather than bodies)."""
    return type(msg), dump(msg)


def messages(samples: Mapping[DeviceAddr, Data]) -> dict[DeviceAddr, "BaseModel"]:
    """Samples validated into their models (what a client sees; tests, tools)."""
    return {addr: from_body(cls, body) for addr, (cls, body) in samples.items()}


@dataclass(frozen=True)
class RobotSpec:
    """One robot a driver is opened for: its name on the keys, its description, its options."""

    name: str
    description: "RobotDescription"
    options: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Request:
    """One request a device answers: the message it takes and the function that answers it."""

    type: type["BaseModel"]
    handle: Callable[[Any], "BaseModel"]


class DeviceFailed(ValueError):
    """A command or request to a device whose link has failed; the message is the reason
    :meth:`HostedDriver.faults` gives for it (robot, port, what happened, the retry)."""


class HostedDriver(ABC):
    """A driver opened for its robots: devices, commands in, requests answered, data out.

    Methods are called from the host's one serving thread only, so a driver needs no locks
    against the host (a hardware driver's own I/O thread is its own business).

    Link faults never leave a driver: ``sample`` and ``step`` do not raise
    because a robot's link stalled or dropped. The devices behind it are *failed* instead:
    :meth:`faults` names them with a reason, ``command`` and the requests that need the link
    raise :class:`DeviceFailed` with that reason, their data is left out of ``sample`` (no
    stale data stamped as new), and the driver reconnects on its own I/O thread; once it is
    back, the devices leave :meth:`faults` and their data returns.
    """

    owns_world: bool = False

    @property
    @abstractmethod
    def robots(self) -> list[RobotInfo]:
        """Every robot this driver serves, with its platform, driver name and devices."""

    @property
    def devices(self) -> list[DeviceAddr]:
        """Every device of every robot, in robot order."""
        return [d for r in self.robots for d in r.devices]

    @property
    @abstractmethod
    def period_s(self) -> float:
        """[s] how often this driver has fresh data (the world's control period, a SIP cycle)."""

    @abstractmethod
    def command_type(self, addr: DeviceAddr) -> type["BaseModel"] | None:
        """The command message ``addr`` takes on its cmd key, or None if it takes none."""

    @abstractmethod
    def command(self, addr: DeviceAddr, msg: "BaseModel") -> None:
        """Apply a decoded command; raise ValueError to refuse it (the host counts and logs)."""

    @abstractmethod
    def requests(self, addr: DeviceAddr) -> dict[str, Request]:
        """Request name (the last key segment under ``req/``) -> what ``addr`` answers."""

    @abstractmethod
    def sample(self, stamp: Body) -> dict[DeviceAddr, Data]:
        """The newest data of every device, each body stamped with ``stamp`` (the host's one
        dumped Stamp of this step, put in as it is)."""

    def faults(self) -> dict[DeviceAddr, str]:
        """The devices failed now, each with a one-line reason naming the robot, the port and
        what happened (``"pioneer: serial link /dev/pts/3 stalled: no SIP for 2.0 s;
        reconnecting (attempt 3)"``); empty while everything works. Cheap: the host may call
        it every period."""
        return {}

    def release_control(self, addr: DeviceAddr) -> None:
        """The client that held control of ``addr`` released it (or vanished): a real base
        stops and switches its motors off, as Player's MOTOR_POWER 0 does, so the next client
        must enable them again. Never raises (a failed device is already stopped as far as its
        link allows). This default does nothing: a simulated base has no motor power."""

    def close(self) -> None:
        """Stop the robots and release ports, threads or physics."""


class WorldDriver(HostedDriver):
    """A driver that owns a world: the host steps it, resets it and publishes its task state."""

    owns_world = True

    @property
    @abstractmethod
    def world_name(self) -> str:
        """The world's name (a built-in name or the file's stem)."""

    @property
    @abstractmethod
    def seed(self) -> int:
        """The seed the world was last built with."""

    @property
    @abstractmethod
    def time_s(self) -> float:
        """[s] simulated time since the world was (re)built."""

    @property
    @abstractmethod
    def seq(self) -> int:
        """Steps since the world was (re)built."""

    @abstractmethod
    def task(self) -> TaskInfo:
        """What the world asks of its robots."""

    @abstractmethod
    def step(self) -> None:
        """Advance one control period."""

    @abstractmethod
    def reset(self, seed: int) -> None:
        """Rebuild the world with ``seed`` (on failure, raise and keep the world as it was)."""

    @abstractmethod
    def task_bodies(self) -> dict[str, Body]:
        """Per robot: a TaskState body (progress, contacts, path length, ground-truth pose)."""

    def world_map(self) -> WorldMap | None:
        """The world's geometry for viewers (``sim/req/map``); None if this world has none."""
        return None

    def reset_task(self) -> None:
        """Start the task over where the robots stand (not complete, no contacts, no path),
        leaving the world as it is. A world that cannot says so (ValueError)."""
        raise ValueError(f"world {self.world_name!r} cannot start its task over without a reset")

class Driver(ABC):
    """An installed driver (entry point): opens a :class:`HostedDriver` for its robots."""

    name: str = ""
    owns_world: bool = False

    @abstractmethod
    def open(
        self,
        robots: Sequence[RobotSpec],
        *,
        world: str | None = None,
        seed: int = 0,
        options: Mapping[str, Any] | None = None,
    ) -> HostedDriver:
        """Open the driver for ``robots``; ``world`` only for drivers that own one.

        ``options`` are the driver's own settings from the command line (a serial device,
        a baud rate, a camera); a driver refuses keys it does not know, naming them.
        """

    def worlds(self) -> list[tuple[str, str]]:
        """The built-in worlds (name, description) of a driver that owns worlds."""
        return []

    # ---- emulated firmware (``aisd emulate``): hardware protocols served from a world ---------

    def robot_backend(self, robot: "RobotDescription", *, world: str, seed: int = 0) -> "RobotBackend":
        """One robot in this driver's world, for an emulated firmware to move and read.

        Only a driver that owns worlds has one; the others raise ValueError.
        """
        raise ValueError(f"driver {self.name!r} owns no world to put an emulated robot in")

    def emulator(self, backend: "RobotBackend") -> "Emulator":
        """The robot side of this driver's hardware protocol on a new pseudo-terminal, over
        ``backend``; not started. Only a hardware driver has one; the others raise ValueError."""
        raise ValueError(f"driver {self.name!r} has no hardware protocol to emulate")


class Emulator(Protocol):
    """An emulated robot firmware serving a pseudo-terminal (what :meth:`Driver.emulator` gives)."""

    @property
    def path(self) -> str:
        """The port a driver opens (``/dev/pts/N``)."""

    def start(self) -> Any:
        """Serve on a thread."""

    def stop(self) -> None:
        """Stop serving and close the pty."""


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


# ---- the standard requests of Player's interfaces, for drivers to answer -----------------


def position2d_requests(
    *,
    geom: Callable[[], "BaseModel"],
    set_motor_power: Callable[[bool], None],
    set_odometry: Callable[[Pose2d], None],
) -> dict[str, Request]:
    """position2d's requests (GET_GEOM, MOTOR_POWER, SET_ODOM, RESET_ODOM) on three callables."""

    def motor(req: MotorPowerReq) -> Ack:
        set_motor_power(req.state is MotorState.ON)
        return Ack()

    def set_odom(req: SetOdomReq) -> Ack:
        set_odometry(req.pose)
        return Ack()

    def reset_odom(_: ResetOdomReq) -> Ack:
        set_odometry(Pose2d(x=0.0, y=0.0, yaw=0.0))
        return Ack()

    return {
        "geom": Request(GeomReq, lambda _: geom()),
        "motor_power": Request(MotorPowerReq, motor),
        "set_odom": Request(SetOdomReq, set_odom),
        "reset_odom": Request(ResetOdomReq, reset_odom),
    }


def ranger_requests(*, geom: Callable[[], "BaseModel"]) -> dict[str, Request]:
    """A range array's (sonar, ir) request: its geometry."""
    return {"geom": Request(RangerGeomReq, lambda _: geom())}


def standard_requests(
    addr: DeviceAddr,
    *,
    geom: Callable[[DeviceAddr], "BaseModel"],
    set_motor_power: Callable[[bool], None],
    set_odometry: Callable[[Pose2d], None],
) -> dict[str, Request]:
    """The requests Player's interfaces define for ``addr``, answered through these callables."""
    if addr.interface is Interface.POSITION2D:
        return position2d_requests(geom=lambda: geom(addr), set_motor_power=set_motor_power,
                                   set_odometry=set_odometry)
    if addr.interface in (Interface.SONAR, Interface.IR):
        return ranger_requests(geom=lambda: geom(addr))
    return {}
