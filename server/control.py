"""One controller per device: who holds control of each commandable device, and who is alive.

A client (identified by the id it attaches to its commands and steps, its Zenoh session id)
takes control of a device with its first command to it, or with a ``req/control`` request,
and keeps it until it releases it or its liveliness token goes. Commands from anybody else
are refused and counted per device. In lockstep only a client that holds control (or anybody,
while nothing is held) may step the world. Everything here runs on the node's owner thread.
"""

from __future__ import annotations

from collections import Counter, OrderedDict
from dataclasses import dataclass, field

from ais.proto.common import DeviceAddr

ANONYMOUS = b""  # a command without a client id (a plain put): obeyed only while nothing is held
DEPARTED_KEPT = 4096  # ids of clients whose token went, remembered so a late command cannot take control


@dataclass
class ControlTable:
    """Holders of the commandable devices, the live clients and what was refused."""

    holders: dict[DeviceAddr, bytes] = field(default_factory=dict)
    labels: dict[bytes, str] = field(default_factory=dict)  # client id -> label of its token
    refused: Counter = field(default_factory=Counter)  # device path -> refused commands
    refused_steps: int = 0
    # Clients whose token went. A client's last commands can reach the host after its token's
    # end (PlayerClient.close() flushes a held lockstep stop on the cmd key; the token's end
    # comes on another path): taking control for it then would hold the robot for nobody.
    _departed: OrderedDict = field(default_factory=OrderedDict)
    _wire: dict[str, str] = field(default_factory=dict)  # device path -> holder id: what each Clock carries

    # ---- the clients ---------------------------------------------------------------------

    def client_up(self, client: bytes, label: str) -> None:
        """A client's liveliness token appeared."""
        self.labels[client] = label

    def client_down(self, client: bytes) -> list[DeviceAddr]:
        """A client's token went: it releases everything it held (returned, to stop them)."""
        self.labels.pop(client, None)
        self._departed[client] = None
        while len(self._departed) > DEPARTED_KEPT:
            self._departed.popitem(last=False)
        lost = [a for a, c in self.holders.items() if c == client]
        for a in lost:
            self._release(a)
        return lost

    def describe(self, client: bytes) -> str:
        """A holder for an error message: its label and id."""
        cid = client.decode(errors="replace") or "an anonymous sender"
        label = self.labels.get(client)
        return f"{label} (client {cid})" if label else f"client {cid}"

    # ---- control ---------------------------------------------------------------------

    def command_allowed(self, addr: DeviceAddr, client: bytes) -> bool:
        """Whether ``client`` may command ``addr`` now; a first command takes control."""
        holder = self.holders.get(addr)
        if holder is None:
            if client in self._departed:  # a late command of a client that has gone
                self.refused[str(addr)] += 1
                return False
            if client != ANONYMOUS:
                self._take(addr, client)
            return True
        if holder == client:
            return True
        self.refused[str(addr)] += 1
        return False

    def step_allowed(self, client: bytes) -> bool:
        """Whether ``client`` may step the world: it holds something, or nothing is held."""
        if not self.holders or client in self.holders.values():
            return True
        self.refused_steps += 1
        return False

    def take(self, addr: DeviceAddr, client: bytes) -> bool:
        """An explicit take: granted if nobody else holds ``addr``."""
        holder = self.holders.get(addr)
        if (holder is not None and holder != client) or client in self._departed:
            return False
        self._take(addr, client)
        return True

    def release(self, addr: DeviceAddr, client: bytes) -> bool:
        """An explicit release: granted if ``client`` held ``addr`` (or nobody did)."""
        holder = self.holders.get(addr)
        if holder is None:
            return True
        if holder != client:
            return False
        self._release(addr)
        return True

    def holder_of(self, addr: DeviceAddr) -> bytes | None:
        """The client id holding ``addr``, None if nobody does."""
        return self.holders.get(addr)

    def first_holder(self) -> tuple[DeviceAddr, bytes] | None:
        """Some held device and its holder (for a refused step's message)."""
        return next(iter(self.holders.items()), None)

    @property
    def wire(self) -> dict[str, str]:
        """Device path -> holder id, as every Clock carries it (kept up to date, not rebuilt)."""
        return self._wire

    def _take(self, addr: DeviceAddr, client: bytes) -> None:
        self.holders[addr] = client
        self._wire[str(addr)] = client.decode(errors="replace")

    def _release(self, addr: DeviceAddr) -> None:
        self.holders.pop(addr, None)
        self._wire.pop(str(addr), None)
