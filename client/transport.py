"""The seam between PlayerClient and how it reaches a server.

:class:`PlayerClient` keeps the client's state (the proxies' view, held lockstep commands,
control checks) and talks to a :class:`Transport` for the I/O: a lockstep step, the frames of
real time, requests, commands, the device list. Two transports exist:

- :class:`~ais.client.transport_zenoh.ZenohTransport`: a Zenoh session to an aisd anywhere on
  the network (every ``--connect``, and a child-process server);
- :class:`~ais.client.inproc.InProcessTransport`: a server core in this same process, called
  directly, with no serialisation of the data the server hands back (batch work: trials,
  evolution, calibration).

A frame is a :class:`FrameData`: the step's Clock and each device's data in the transport's
own form (payload bytes over Zenoh, dumped bodies in process), which only the transport's
:meth:`Transport.decode_data` turns into what the client keeps: the validated message over
Zenoh, a :class:`BodySample` in process (the driver's body, made a message only when asked:
a batch step would otherwise spend a tenth of its time building models nobody reads whole).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol, TypeVar

from pydantic import BaseModel, ValidationError

from ais.proto import DecodeError, DeviceAddr, KeyLayout
from ais.proto.codec import Body, field_error, from_body
from ais.proto.sim import Clock, TaskState

M = TypeVar("M", bound=BaseModel)

OnBad = Callable[[DecodeError], None]
"""Called with every frame (or data in one) that does not decode: counted, never raised."""


@dataclass(frozen=True, slots=True)
class FrameData:
    """One world step as a transport delivers it: its clock and the devices' data."""

    clock: Clock
    data: Mapping[str, Any]  # device path -> the transport's form of its data


class BodySample:
    """A device's data as its driver's dumped body (in process): the fields as they are, and
    the message, validated, made on first use and kept.

    ``fields`` is what a message's ``__dict__`` holds, in dumped form: a nested message is
    its dict, an enum its value, a number as the driver made it; the proxies read their
    scalars and arrays from it and ask for the message for anything else.
    """

    __slots__ = ("cls", "fields", "where", "_msg")

    def __init__(self, cls: type[BaseModel], body: Body, where: str) -> None:
        self.cls = cls
        self.fields = body
        self.where = where  # names the data in a DecodeError
        self._msg: BaseModel | None = None

    def message(self) -> BaseModel:
        """The message of this body, validated once (DecodeError naming the field if the
        driver's body is not one)."""
        msg = self._msg
        if msg is None:
            try:
                msg = self._msg = from_body(self.cls, self.fields)
            except ValidationError as exc:
                raise field_error(self.where, exc) from None
        return msg


Kept = BaseModel | BodySample
"""What a client keeps of a device's data: the message, or a body that becomes one on use."""


class StepClock:
    """A step's Clock as an in-process client reads it: the step's fields as the core made
    them, the per-robot task states validated into messages on first use.

    It has the attributes of :class:`~ais.proto.sim.Clock`, equal to those of the Clock
    validation gives for the same step (tests/net/test_inproc_samples.py).
    """

    __slots__ = ("time_s", "seq", "step_id", "control", "refused", "faults", "_tasks", "_task_bodies")

    def __init__(self, time_s: float, seq: int, step_id: int, tasks: dict[str, Body], control: dict[str, str],
                 refused: str = "", faults: dict[str, str] | None = None) -> None:
        self.time_s = float(time_s)
        self.seq = seq
        self.step_id = step_id
        self.control = dict(control)  # a copy: the control table changes later
        self.refused = refused
        self.faults = dict(faults) if faults else {}
        self._task_bodies = tasks
        self._tasks: dict[str, TaskState] | None = None

    @property
    def tasks(self) -> dict[str, TaskState]:
        """Per robot name, its task state (validated on first use)."""
        tasks = self._tasks
        if tasks is None:
            tasks = self._tasks = {name: from_body(TaskState, body) for name, body in self._task_bodies.items()}
        return tasks

    def task_done(self, robot: str) -> tuple[bool, float | None] | None:
        """(complete, complete_time_s) of ``robot``'s task, read from its body (None: no task)."""
        body = self._task_bodies.get(robot)
        return None if body is None else (body["complete"], body["complete_time_s"])

    def task_xy(self, robot: str) -> tuple[float, float] | None:
        """(x, y) [m] of ``robot``'s true pose, read from its task body (None: no task)."""
        body = self._task_bodies.get(robot)
        if body is None:
            return None
        pose = body["pose"]
        return pose["x"], pose["y"]


class Transport(Protocol):
    """What PlayerClient needs from a link to one server."""

    keys: KeyLayout  # the server's key layout (prefix)
    client_id: str  # this client's public id (its token names it; ais.proto.control)
    where: str  # the server, for messages ("tcp/127.0.0.1:7447", "in-process W2")
    endpoints: list[str]  # what a second session would connect to (none in process)
    config_file: Any  # the Zenoh config file in use, for a recorder's session (None in process)
    session: Any  # the Zenoh session (for ais.client.bus.Bus.attach), None in process

    def step(self, step_id: int, commands: dict[str, bytes | BaseModel], grant: bytes) -> FrameData:
        """Lockstep: send one step request with ``commands`` (device path -> cmd payload, or
        the command message) carrying ``grant``, and return the frame that answers it
        (``clock.step_id == step_id``)."""

    def frames(self) -> list[FrameData]:
        """Real time: the frames that arrived since the last call, oldest first (no wait)."""

    def next_frame(self, what: str) -> FrameData:
        """Block (bounded by the client's timeout) for the next valid frame; ``what`` names it
        in the ServerTimeout."""

    def drain(self) -> None:
        """Drop every frame received so far (a reset makes them the old world's)."""

    def put_command(self, key: str, payload: bytes | BaseModel, grant: bytes) -> None:
        """Send a command (payload or message) on a device's cmd key now, carrying ``grant``."""

    def request(self, key: str, payload: bytes, timeout_s: float, grant: bytes = b"") -> bytes:
        """A request's reply payload (``grant`` attached); ServerTimeout if none, RequestFailed
        on an error reply."""

    def decode_data(self, data: Any, msg_type: type[M], where: str) -> M | BodySample:
        """A device's data as ``msg_type``, or a BodySample of it (DecodeError naming ``where``
        if it is not one)."""

    def devices(self) -> list[DeviceAddr]:
        """Every device the server announces."""

    def publisher(self, key: str, *, express: bool = True) -> Any:
        """A raw publisher on ``key`` (Zenoh only; others raise RequestFailed)."""

    def raise_if_broken(self) -> None:
        """Raise ServerLost if the server is known to be gone."""

    def close(self) -> None:
        """Release the link (the client's held commands are already sent)."""
