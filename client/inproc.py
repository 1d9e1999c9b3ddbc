"""The in-process transport: a server core in this process, called directly.

Batch work (an experiment's trials, the GA's evaluations, a calibration) spends most of a
lockstep step's time on the link, not on the robot: two processes, a Zenoh round trip and
two serialisations per step. Here the client owns a :class:`~ais.server.core.DeviceServer`
(the same policy aisd runs behind Zenoh) and a step is a function call. Commands still go in
as wire payloads and are validated by the core exactly as aisd validates them (they come from
the user's code); the data comes back as the drivers' own bodies, which the proxies read
as they are (they never left the process: no msgpack round trip, no validation), and which
become validated messages when a user asks for one (``proxy.data``, ``client.latest``).
Results are those of the Zenoh path, field for field (tests/net/test_inproc_transport.py,
tests/net/test_inproc_samples.py).

This module is the one place in client/ that imports the server package (tests/test_layering.py).
Only lockstep is offered: in process nothing else could pace a real-time world.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, TypeVar

from pydantic import BaseModel

from ais.client.errors import ClientError, RequestFailed, ServerLost, ServerTimeout
from ais.client.transport import BodySample, FrameData, OnBad, StepClock
from ais.proto import DecodeError, DeviceAddr
from ais.proto.codec import message_name
from ais.server.core import DeviceServer, StepOut
from ais.server.hosting import open_host
from ais.server.watchdog import DEFAULT_TIMEOUT_S

if TYPE_CHECKING:
    from ais.client.player import PlayerClient

M = TypeVar("M", bound=BaseModel)


class InProcessFault(ClientError, RuntimeError):
    """The in-process server raised (a driver's exception): the run on it is over."""


class InProcessTransport:
    """A lockstep :class:`DeviceServer` owned by this client; see the module docstring.

    ``core`` is closed with the transport. ``label`` names the client to the core's control
    table, as a Zenoh client's token does.
    """

    endpoints: list[str] = []
    config_file = None
    session = None

    def __init__(self, core: DeviceServer, *, client_id: str, label: str, on_bad: OnBad,
                 where: str = "in-process") -> None:
        if not core.lockstep:
            raise ValueError("the in-process transport runs lockstep servers only (nothing else paces real time)")
        self.core = core
        self.keys = core.keys
        self.where = where
        self.client_id = client_id
        self._on_bad = on_bad
        self._published: deque[FrameData] = deque()  # frames a request made (a reset's step 0)
        # id(addr) -> (addr, its path): the drivers key every step's bodies with the same
        # address objects, and an identity lookup skips hashing and comparing the models.
        self._paths: dict[int, tuple[DeviceAddr, str]] = {}
        self._fault: str | None = None
        self._closed = False
        core.start()  # as aisd does at open: nobody sees it, but it draws the sensors' noise
        core.client_up(client_id, label)  # as a Zenoh client's liveliness token announces it



    # ---- frames -------------------------------------------------------------------------

    def _frame(self, out: StepOut) -> FrameData:
        paths = self._paths
        data = {}
        for addr, body in out.bodies.items():
            known = paths.get(id(addr))
            if known is None or known[0] is not addr:
                known = self._path_of(addr)
            data[known[1]] = body
        clock = StepClock(out.time_s, out.seq, out.step_id, out.tasks, out.control, out.refused, out.faults)
        return FrameData(clock, data)  # type: ignore[arg-type]  # what a client reads of a Clock

    def _path_of(self, addr: DeviceAddr) -> tuple[DeviceAddr, str]:
        """Remember ``addr`` (an object not seen before: a rebuilt world's) and its path."""
        if len(self._paths) >= 1024:  # every reset brings new objects: keep the table small
            self._paths.clear()
        known = self._paths[id(addr)] = (addr, str(addr))  # holding addr keeps its id unique
        return known

    def _call(self, what: str, fn: Any, *args: Any) -> Any:
        self.raise_if_broken()
        try:
            return fn(*args)
        except Exception as exc:
            self._fault = f"{type(exc).__name__}: {exc}"
            raise InProcessFault(f"{self.where} failed in {what}: {self._fault}") from exc

    def step(self, step_id: int, commands: dict[str, bytes | BaseModel], grant: bytes) -> FrameData:
        """Apply ``commands`` and advance one period; the frame of that step."""
        out = self._call("a step", self.core.step_commands, step_id, commands, grant)
        return self._frame(out)

    def frames(self) -> list[FrameData]:
        """The frames a request published (a reset's step 0), oldest first."""
        out = list(self._published)
        self._published.clear()
        return out

    def next_frame(self, what: str) -> FrameData:
        """The next frame a request published; nothing else makes one in process."""
        self.raise_if_broken()
        if not self._published:
            raise ServerTimeout(f"{self.where}: no {what} (only a step or a reset makes a frame in process)")
        return self._published.popleft()

    def drain(self) -> None:
        """Forget the frames not yet taken."""
        self._published.clear()

    def decode_data(self, data: tuple[type[BaseModel], dict], msg_type: type[M], where: str) -> BodySample:
        """A driver's body of ``msg_type``, kept as it is (it never left the process): the
        proxies read its fields, and its message is validated when somebody asks for it."""
        cls, body = data
        if cls is not msg_type:
            raise DecodeError(where, f"expected message type '{message_name(msg_type)}', got '{message_name(cls)}'",
                              kind="message type")
        return BodySample(cls, body, where)

    # ---- commands and requests ----------------------------------------------------------

    def put_command(self, key: str, payload: bytes | BaseModel, grant: bytes) -> None:
        """A command on a cmd key, applied now (a key no device owns is ignored, as aisd does)."""
        target = self.core.cmd_keys.get(key)
        if target is not None:
            self._call(f"a command on '{key}'", self.core.command, target, payload, grant)

    def request(self, key: str, payload: bytes, timeout_s: float, grant: bytes = b"") -> bytes:
        """The core's reply; a request no handler serves fails as a get nobody answers would."""
        if key not in self.core.requests:
            raise ServerTimeout(f"no reply to '{key}' from {self.where}: no such request")
        reply, publish = self._call(f"request '{key}'", self.core.request, key, payload, grant)
        if publish is not None:
            self._published.append(self._frame(publish))
        return reply

    def devices(self) -> list[DeviceAddr]:
        """The core's devices."""
        return list(self.core.devices)

    def raise_if_broken(self) -> None:
        """ServerLost once the core has failed or the transport is closed."""
        if self._fault is not None:
            raise ServerLost(f"{self.where} failed earlier ({self._fault}); open a new one")
        if self._closed:
            raise ServerLost(f"{self.where} is closed")

    def publisher(self, key: str, *, express: bool = True) -> Any:
        """Raw publishing needs a Zenoh session, which an in-process run has not."""
        raise RequestFailed(f"{self.where}: no Zenoh session to publish raw payloads on '{key}'"
                            " (use the zenoh transport)")

    # ---- closing ------------------------------------------------------------------------

    def close(self) -> None:
        """Close the core: it stops every base, then closes its drivers (nobody else is here
        to be told that this client left)."""
        if self._closed:
            return
        self._closed = True
        self.core.close()


def open_core(world: str, robots: Sequence[str] = ("pioneer",), *, seed: int = 0, prefix: str = "ais",
              cmd_timeout_s: float = DEFAULT_TIMEOUT_S) -> DeviceServer:
    """A lockstep server core on the drivers of ``robots`` in ``world``, built with ``seed``."""
    host = open_host(list(robots), world=world, seed=seed)
    try:
        # No hold timeout: it ends the control of a departed client whose token a stranger keeps
        # alive, which cannot happen in process; here it only ended the control of a pool
        # worker that waited more than its 30 s for its next task (and said so on the terminal).
        return DeviceServer(host, lockstep=True, prefix=prefix, cmd_timeout_s=cmd_timeout_s, hold_timeout_s=0.0)
    except BaseException:
        host.close()
        raise


def client_on(core: DeviceServer, *, timeout_s: float = 5.0, where: str = "in-process server") -> "PlayerClient":
    """A PlayerClient on ``core`` in this process; closing the client closes the core."""
    from ais.client.player import PlayerClient, client_label, new_identity

    holder: list[PlayerClient] = []
    secret, cid = new_identity()
    try:
        transport = InProcessTransport(core, client_id=cid, label=client_label(),
                                       on_bad=lambda exc: holder[0]._bad(exc), where=where)
    except BaseException:
        core.close()
        raise
    transport.secret = secret  # type: ignore[attr-defined]  # what proves cid (PlayerClient takes it)
    try:
        client = PlayerClient(timeout_s=timeout_s, transport=transport)
    except BaseException:
        transport.close()
        raise
    holder.append(client)
    return client
