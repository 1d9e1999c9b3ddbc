"""One controller per device, bound to a grant only its holder has (``ais.proto.control``).

A client takes control of a device with a ``req/control`` request that proves who it is: its
secret, whose hash must be the public id of a live client token. The table answers with a
grant (128 random bits, one per client while it holds anything), and from then on accepts the
device's commands, the lockstep steps and the state-changing requests only with that grant as
their attachment. Everything else is refused and counted: a forged command carrying the
holder's public id, a command of a client that never took control, a release without the
grant. Control ends when the holder's token goes, when it releases with its grant, when
the watchdog stops the base, or when the holder has sent nothing with its grant for
``hold_timeout_s`` (a token is only a key: anyone who sees it can declare the same one and
keep a departed holder looking alive). Everything here runs on the server's owner thread.
"""

from __future__ import annotations

import secrets
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

from ais.proto.common import DeviceAddr
from ais.proto.control import SECRET_BYTES, client_id_of


@dataclass(frozen=True)
class TakeResult:
    """What a take came to: granted with the grant (hex), or refused with why."""

    granted: bool
    grant: str = ""
    why: str = ""


@dataclass
class ControlTable:
    """Holders of the commandable devices, the live clients, their grants and what was refused."""

    holders: dict[DeviceAddr, str] = field(default_factory=dict)  # device -> holder's public id
    labels: dict[str, str] = field(default_factory=dict)  # live clients: public id -> label of its token
    refused: Counter = field(default_factory=Counter)  # device path -> refused commands
    refused_steps: int = 0
    refused_requests: int = 0  # releases and state-changing requests without the holder's grant
    refused_takes: int = 0  # takes without a live token or a valid proof, or of a held device
    hold_timeout_s: float = 0.0  # [s] a holder silent this long (wall time) loses control; 0: never
    clock: Callable[[], float] = time.monotonic
    _seen: dict[str, float] = field(default_factory=dict)  # holder id -> when its grant was last used
    _grant_of: dict[str, bytes] = field(default_factory=dict)  # holder id -> its grant (ascii hex)
    _holder_of: dict[bytes, str] = field(default_factory=dict)  # grant -> holder id
    _wire: dict[str, str] = field(default_factory=dict)  # device path -> holder id: what each Clock carries

    # ---- the clients ---------------------------------------------------------------------

    def client_up(self, client: str, label: str) -> None:
        """A client's liveliness token appeared."""
        self.labels[client] = label

    def client_down(self, client: str) -> list[DeviceAddr]:
        """A client's token went: it releases everything it held (returned, to stop them)."""
        self.labels.pop(client, None)
        lost = [a for a, c in self.holders.items() if c == client]
        for a in lost:
            self._release(a)
        return lost

    def describe(self, client: str | None) -> str:
        """A holder for an error message: its label and public id."""
        if not client:
            return "a client that holds no grant"
        label = self.labels.get(client)
        return f"{label} (client {client})" if label else f"client {client}"

    def client_of(self, grant: bytes) -> str | None:
        """The holder a grant was issued to (None: no such grant, or not any more)."""
        return self._holder_of.get(grant) if grant else None

    # ---- control ---------------------------------------------------------------------

    def take(self, addr: DeviceAddr, client: str, proof: str) -> TakeResult:
        """A take by ``client`` proving itself with ``proof``: granted if the proof hashes to
        the id of a live client and nobody else holds ``addr``."""
        if not proof or client_id_of(proof) != client:
            self.refused_takes += 1
            return TakeResult(False, why="the proof is not the secret of client " + client)
        if client not in self.labels:
            self.refused_takes += 1
            return TakeResult(False, why=f"client {client} has no live liveliness token (a client must announce"
                                         " itself before it takes control)")
        holder = self.holders.get(addr)
        if holder is not None and holder != client:
            self.refused_takes += 1
            return TakeResult(False, why=f"control of {addr} is held by {self.describe(holder)}")
        grant = self._grant_of.get(client)
        if grant is None:
            grant = secrets.token_hex(SECRET_BYTES).encode()
            self._grant_of[client] = grant
            self._holder_of[grant] = client
        self.holders[addr] = client
        self._wire[str(addr)] = client
        self._seen[client] = self.clock()
        return TakeResult(True, grant=grant.decode())

    def release(self, addr: DeviceAddr, grant: bytes) -> bool:
        """A release: granted if ``grant`` is the holder's (or nobody holds ``addr``)."""
        holder = self.holders.get(addr)
        if holder is None:
            return True
        if self.client_of(grant) != holder:
            self.refused_requests += 1
            return False
        self._release(addr)
        return True

    def release_device(self, addr: DeviceAddr) -> str | None:
        """End control of ``addr`` whoever holds it (the watchdog stopped it); the holder's id."""
        holder = self.holders.get(addr)
        if holder is not None:
            self._release(addr)
        return holder

    def command_allowed(self, addr: DeviceAddr, grant: bytes) -> bool:
        """Whether a command to ``addr`` carrying ``grant`` comes from its holder (else counted)."""
        holder = self.holders.get(addr)
        if holder is not None and self._holder_of.get(grant) == holder:
            self._seen[holder] = self.clock()
            return True
        self.refused[str(addr)] += 1
        return False

    def step_allowed(self, grant: bytes) -> bool:
        """Whether a lockstep step carrying ``grant`` comes from a client holding something."""
        who = self.client_of(grant)
        if who is not None:
            self._seen[who] = self.clock()
            return True
        self.refused_steps += 1
        return False

    def may_change(self, addr: DeviceAddr | None, grant: bytes) -> str:
        """'' if a state-changing request with ``grant`` may go ahead, else why not (counted).

        A device's request (``addr``): while it is held, only its holder. A world's request
        (``addr`` None: reset, reset_task): while anything is held, only a holder.
        """
        who = self.client_of(grant)
        if who is not None:
            self._seen[who] = self.clock()
        if addr is not None:
            holder = self.holders.get(addr)
            if holder is None or holder == who:
                return ""
            why = f"control of {addr} is held by {self.describe(holder)}"
        else:
            if not self.holders or who is not None:
                return ""
            addr0, holder = next(iter(self.holders.items()))
            why = f"control of {addr0} is held by {self.describe(holder)}"
        self.refused_requests += 1
        return why + "; only the client holding control may change it (with the grant its take returned)"

    def stale(self) -> list[tuple[DeviceAddr, str]]:
        """Held devices whose holder has used its grant for nothing in ``hold_timeout_s``."""
        if not self.hold_timeout_s or not self.holders:
            return []
        now = self.clock()
        return [(a, c) for a, c in self.holders.items() if now - self._seen.get(c, now) > self.hold_timeout_s]

    def holder_of(self, addr: DeviceAddr) -> str | None:
        """The public id holding ``addr``, None if nobody does."""
        return self.holders.get(addr)

    def first_holder(self) -> tuple[DeviceAddr, str] | None:
        """Some held device and its holder (for a refused step's message)."""
        return next(iter(self.holders.items()), None)

    @property
    def wire(self) -> dict[str, str]:
        """Device path -> holder id, as every Clock carries it (kept up to date, not rebuilt)."""
        return self._wire

    def _release(self, addr: DeviceAddr) -> None:
        client = self.holders.pop(addr, None)
        self._wire.pop(str(addr), None)
        if client is not None and client not in self.holders.values():  # it holds nothing now
            grant = self._grant_of.pop(client, None)
            if grant is not None:
                self._holder_of.pop(grant, None)
            self._seen.pop(client, None)
