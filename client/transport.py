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
:meth:`Transport.decode_data` turns into messages.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol, TypeVar

from pydantic import BaseModel

from ais.proto import DecodeError, DeviceAddr, KeyLayout
from ais.proto.sim import Clock

M = TypeVar("M", bound=BaseModel)

OnBad = Callable[[DecodeError], None]
"""Called with every frame (or data in one) that does not decode: counted, never raised."""


@dataclass(frozen=True, slots=True)
class FrameData:
    """One world step as a transport delivers it: its clock and the devices' data."""

    clock: Clock
    data: Mapping[str, Any]  # device path -> the transport's form of its data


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

    def decode_data(self, data: Any, msg_type: type[M], where: str) -> M:
        """A device's data as ``msg_type`` (DecodeError naming ``where`` if it is not one)."""

    def devices(self) -> list[DeviceAddr]:
        """Every device the server announces."""

    def publisher(self, key: str, *, express: bool = True) -> Any:
        """A raw publisher on ``key`` (Zenoh only; others raise RequestFailed)."""

    def raise_if_broken(self) -> None:
        """Raise ServerLost if the server is known to be gone."""

    def close(self) -> None:
        """Release the link (the client's held commands are already sent)."""
