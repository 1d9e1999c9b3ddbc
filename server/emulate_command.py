"""``aisd emulate``'s body: a real robot's firmware on a pseudo-terminal, moving a simulated robot.

:func:`open_emulator` finds the robot's world-owning driver and the hardware protocol to
emulate and builds both (the errors a user can cause raise with the messages ``aisd emulate``
prints, having closed what was opened); :func:`emulate` runs the emulator until SIGINT or
SIGTERM. The command (``ais.server.cli``) only collects its options.
"""

from __future__ import annotations

import logging
import signal
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ais.drivers.base import available_drivers, load_driver
from ais.drivers.description import resolve_robot

log = logging.getLogger("ais.server")


@dataclass(frozen=True)
class EmulateOptions:
    """The options of ``aisd emulate`` as given on the command line."""

    robot: str  # platform name or robot .toml
    world: str  # name or .toml
    seed: int = 0
    driver: str | None = None  # the hardware protocol (default: the robot's)
    verbose: bool = False


@dataclass
class Emulation:
    """An emulator (not started yet) on a simulated robot's backend, and what it emulates."""

    platform: str
    protocol: str  # the hardware driver's name
    backend: Any
    emulator: Any


def open_emulator(options: EmulateOptions) -> Emulation:
    """The simulated robot of ``options`` in its world and the emulator of its hardware protocol."""
    desc = resolve_robot(options.robot)
    installed = available_drivers()
    names = [d for d in desc.drivers if d in installed]
    world_drv = next((load_driver(d) for d in names if load_driver(d).owns_world), None)
    if world_drv is None:
        raise ValueError(f"robot {desc.platform!r}: none of its drivers ({', '.join(desc.drivers)}) owns a world")
    hw_name = options.driver or next((d for d in names if not load_driver(d).owns_world), None)
    if hw_name is None:
        raise ValueError(f"robot {desc.platform!r} lists no hardware driver to emulate (drivers: {', '.join(desc.drivers)})")
    hw_drv = load_driver(hw_name)
    backend = world_drv.robot_backend(desc, world=options.world, seed=options.seed)
    try:
        emu = hw_drv.emulator(backend)
    except Exception:
        backend.close()
        raise
    return Emulation(platform=desc.platform, protocol=hw_name, backend=backend, emulator=emu)


def emulate(em: Emulation, options: EmulateOptions, say: Callable[[str], None] = print) -> None:
    """Start the emulator, ``say`` its pty's path, and run until SIGINT or SIGTERM; then stop
    the emulator and close the backend. Main thread only."""
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    emu = em.emulator
    emu.start()
    say(emu.path)
    sys.stdout.flush()
    log.info("emulating %s firmware (%s) in world %s, seed %d, on %s: aisd serve --robot %s --driver %s --device %s",
             em.platform, em.protocol, options.world, options.seed, emu.path, options.robot, em.protocol, emu.path)
    try:
        while not stop.wait(0.5):
            pass
    finally:
        emu.stop()
        em.backend.close()
    log.info("emulator stopped")
