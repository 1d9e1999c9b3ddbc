"""Helpers for the network tests: an aisd node served in-process on a free loopback port.

The node runs its serve loop on a background thread (that thread owns the host, as in
aisd); clients connect over tcp on 127.0.0.1 with multicast off.
"""

from __future__ import annotations

import socket
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

from ais.server.hosting import open_host
from ais.server.host import DeviceHost
from ais.server.node import Node

WORLD = "B1"  # Pioneer rooms with fixed starts, each with metres of free floor ahead


def read_until(client, pred, periods: int = 100) -> bool:
    """Read up to ``periods`` times until ``pred()`` holds; whether it did."""
    for _ in range(periods):
        client.read()
        if pred():
            return True
    return False


def free_endpoint() -> str:
    """A tcp endpoint on loopback that nothing listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


@contextmanager
def serving(
    robots: Sequence[str] = ("pioneer",),
    *,
    world: str = WORLD,
    names: Sequence[str] = (),
    lockstep: bool = True,
    seed: int = 0,
    speed: float = 1.0,
    prefix: str = "ais",
    **node_options: object,
) -> Iterator[Node]:
    """A Node serving the sim driver's ``world`` on a free endpoint (``node.endpoints[0]``)."""
    with hosting(open_host(list(robots), names=list(names), world=world, seed=seed),
                 lockstep=lockstep, speed=speed, prefix=prefix, **node_options) as node:
        yield node


@contextmanager
def hosting(
    host: DeviceHost, *, lockstep: bool = False, speed: float = 1.0, prefix: str = "ais", **node_options: object
) -> Iterator[Node]:
    """A Node serving ``host`` (any drivers) on a free endpoint until the block ends."""
    node = Node(
        host,
        **node_options,  # type: ignore[arg-type]
        lockstep=lockstep,
        speed=speed,
        prefix=prefix,
        listen=[free_endpoint()],
    )
    node.open()
    thread = threading.Thread(target=node.serve, name="aisd-test", daemon=True)
    thread.start()
    try:
        yield node
    finally:
        node.stop()
        thread.join(timeout=20)
        assert not thread.is_alive(), "node did not stop"

