"""The key layout: where every message lives on Zenoh.

``<prefix>/<robot>/<interface>/<index>/data``    published sensor or state data
``<prefix>/<robot>/<interface>/<index>/cmd``     commands to the device
``<prefix>/<robot>/<interface>/<index>/req/<n>`` queryables for requests
``<prefix>/sim/clock``                           one tick per world step (after that step's data)
``<prefix>/sim/frame``                           one per world step: its tick and all its data
``<prefix>/sim/step``                            lockstep: a client asks for one period
``<prefix>/sim/req/<n>``                         world requests (info, reset, reset_task, stats, map)
``<prefix>/<robot>/ais/state``                   what the robot's controller is doing (its own key)
Liveliness tokens: ``<prefix>/@dev/<robot>/<interface>/<index>`` per device,
``<prefix>/@server`` per server, so a client can list what is offered, and
``<prefix>/@client/<id>/<label>`` per client, so the server knows who is still there.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from ais.proto.common import DeviceAddr, Interface

_SEGMENT = re.compile(r"^[A-Za-z0-9_\-]+$")
RESERVED_ROBOT_NAMES = frozenset({"sim", "@dev", "@server", "@client"})


def check_robot_name(name: str) -> str:
    """Validate a robot name for use as a key segment; raise ValueError quoting it if bad."""
    if not _SEGMENT.match(name or ""):
        raise ValueError(f"robot name {name!r}: use letters, digits, '_' or '-' only")
    if name in RESERVED_ROBOT_NAMES:
        raise ValueError(f"robot name {name!r} is reserved for the key layout")
    return name


@dataclass(frozen=True)
class KeyLayout:
    """Builds and parses keys under one configurable prefix (default ``ais``)."""

    prefix: str = "ais"

    def __post_init__(self) -> None:
        parts = self.prefix.split("/")
        if not all(_SEGMENT.match(p) for p in parts):
            raise ValueError(f"key prefix {self.prefix!r}: segments must be letters, digits, '_' or '-'")

    def _dev(self, addr: DeviceAddr) -> str:
        return f"{self.prefix}/{addr.robot}/{addr.interface.value}/{addr.index}"

    def data(self, addr: DeviceAddr) -> str:
        """Key a device publishes its data on."""
        return self._dev(addr) + "/data"

    def cmd(self, addr: DeviceAddr) -> str:
        """Key a device takes commands on."""
        return self._dev(addr) + "/cmd"

    def req(self, addr: DeviceAddr, name: str) -> str:
        """Key of a device's request queryable."""
        return f"{self._dev(addr)}/req/{name}"

    def device_token(self, addr: DeviceAddr) -> str:
        """Liveliness token key announcing a device."""
        return f"{self.prefix}/@dev/{addr.robot}/{addr.interface.value}/{addr.index}"

    @property
    def device_tokens(self) -> str:
        """Key expression matching every device token."""
        return f"{self.prefix}/@dev/**"

    def client_token(self, client: str, label: str) -> str:
        """Liveliness token of a connected client (its id and a label naming the program)."""
        return f"{self.prefix}/@client/{client}/{label}"

    @property
    def client_tokens(self) -> str:
        """Key expression matching every client token."""
        return f"{self.prefix}/@client/**"

    @property
    def server_token(self) -> str:
        """Liveliness token of a running server."""
        return f"{self.prefix}/@server"

    @property
    def sim_clock(self) -> str:
        """World clock ticks."""
        return f"{self.prefix}/sim/clock"

    @property
    def sim_frame(self) -> str:
        """World frames: one step's clock tick and every device's data in one sample."""
        return f"{self.prefix}/sim/frame"

    @property
    def sim_step(self) -> str:
        """Lockstep step requests."""
        return f"{self.prefix}/sim/step"

    def sim_req(self, name: str) -> str:
        """World request queryable (``info``, ``reset``)."""
        return f"{self.prefix}/sim/req/{name}"

    def controller_state(self, robot: str) -> str:
        """Key a robot's controller publishes its state on (not a device: no interface)."""
        return f"{self.prefix}/{robot}/ais/state"

    @property
    def all_cmds(self) -> str:
        """Key expression matching every device command key."""
        return f"{self.prefix}/*/*/*/cmd"

    def parse_device_key(self, key: str) -> tuple[DeviceAddr, str]:
        """Split a device key into its address and the rest (``data``, ``cmd``, ``req/x``).

        Raises ValueError naming the key if it is not a device key of this layout.
        """
        head = self.prefix + "/"
        if not key.startswith(head):
            raise ValueError(f"key {key!r} is not under prefix {self.prefix!r}")
        parts = key[len(head):].split("/")
        if key.startswith(f"{self.prefix}/@dev/"):
            parts = parts[1:] + ["token"]
        if len(parts) < 4:
            raise ValueError(f"key {key!r} is not <prefix>/<robot>/<interface>/<index>/...")
        robot, iface, index, *rest = parts
        try:
            addr = DeviceAddr(robot=robot, interface=Interface(iface), index=int(index))
        except ValueError as exc:
            raise ValueError(f"key {key!r}: {exc}") from None
        return addr, "/".join(rest)
