"""The device host: the drivers aisd serves, which device belongs to which, and the host's clock.

The host knows interfaces only through proto/ and drivers only through the interface of
``ais.drivers.base``: it routes each device's commands and requests to the driver that owns
the device, steps the one driver that owns a world (if any), and stamps and gathers every
driver's data once per step. With a world, the host's clock is the world's (a reset starts
it at 0 again); without one, it counts periods since the server started.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any

from pydantic import BaseModel

from ais.drivers.base import Data, HostedDriver, Request, WorldDriver
from ais.proto.bodies import body_maker
from ais.proto.codec import Body
from ais.proto.common import DeviceAddr, Interface, Stamp
from ais.proto.position2d import Position2dCmd
from ais.proto.sim import RobotInfo, TaskState, TimeMode, WorldInfo, WorldMap

log = logging.getLogger("ais.server")

STOP = Position2dCmd(vx=0.0, va=0.0)  # what the host sends a base to stop it
_STAMP = body_maker(Stamp)


class DeviceHost:
    """Drivers hosted together: device routing, stepping, sampling, the clock."""

    def __init__(self, drivers: Sequence[HostedDriver]) -> None:
        if not drivers:
            raise ValueError("nothing to serve: no driver was opened")
        worlds = [d for d in drivers if d.owns_world]
        if len(worlds) > 1:
            raise ValueError(f"{len(worlds)} drivers own a world; one server hosts at most one world")
        self.drivers = list(drivers)
        self.world: WorldDriver | None = worlds[0] if worlds else None  # type: ignore[assignment]
        self._owner: dict[DeviceAddr, HostedDriver] = {}
        for drv in self.drivers:
            for addr in drv.devices:
                if addr in self._owner:
                    raise ValueError(f"device {addr} is offered by two drivers: give the robots distinct --name")
                self._owner[addr] = drv
        # The period of the data: the world's, else the fastest driver's.
        self.period_s = float(self.world.period_s if self.world is not None else min(d.period_s for d in drivers))
        self._seq = 0  # without a world: periods since start
        self._one = self.drivers[0] if len(self.drivers) == 1 else None  # the common case, one call a step

    # ---- devices ---------------------------------------------------------------------

    @property
    def devices(self) -> list[DeviceAddr]:
        """Every hosted device, driver by driver."""
        return list(self._owner)

    @property
    def robots(self) -> list[RobotInfo]:
        """Every hosted robot with its platform, driver and devices."""
        return [r for d in self.drivers for r in d.robots]

    def command_type(self, addr: DeviceAddr) -> type[BaseModel] | None:
        """The command message of ``addr``, or None if it takes none."""
        return self._owner[addr].command_type(addr)

    def command(self, addr: DeviceAddr, msg: BaseModel) -> None:
        """Hand a decoded command to the driver that owns ``addr`` (ValueError: refused)."""
        drv = self._owner.get(addr)
        if drv is None:
            raise ValueError(f"no device {addr} here")
        drv.command(addr, msg)

    def requests(self, addr: DeviceAddr) -> dict[str, Request]:
        """What ``addr`` answers under its ``req/`` keys."""
        return self._owner[addr].requests(addr)

    def faults(self) -> dict[str, str]:
        """Device path -> why it is failed now (a link that stalled or dropped), every driver's."""
        if self._one is not None:
            got = self._one.faults()
            return {str(a): why for a, why in got.items()} if got else {}
        out: dict[str, str] = {}
        for drv in self.drivers:
            for a, why in drv.faults().items():
                out[str(a)] = why
        return out

    def release_control(self, addr: DeviceAddr) -> None:
        """The controlling client let ``addr`` go: its driver stops it and switches its motors
        off (a real base; a simulated one has none). A failing driver is logged, not raised."""
        drv = self._owner.get(addr)
        if drv is not None:
            try:
                drv.release_control(addr)
            except Exception as exc:
                log.warning("releasing %s: %s", addr, exc)

    def stop_all(self) -> None:
        """Stop every base (shutdown); a failing driver does not keep the others moving."""
        for addr, drv in self._owner.items():
            if addr.interface is Interface.POSITION2D:
                try:
                    drv.command(addr, STOP)
                except Exception as exc:
                    log.warning("stopping %s: %s", addr, exc)

    # ---- clock and stepping --------------------------------------------------------------

    @property
    def seq(self) -> int:
        """Steps since start (or since the world's last reset)."""
        return self.world.seq if self.world is not None else self._seq

    @property
    def time_s(self) -> float:
        """[s] the host's clock: the world's time, else periods since start."""
        return self.world.time_s if self.world is not None else self._seq * self.period_s

    def step(self) -> None:
        """One period: the world advances; drivers without one keep their own clocks."""
        if self.world is not None:
            self.world.step()
        else:
            self._seq += 1

    def reset(self, seed: int) -> None:
        """Rebuild the world with ``seed``; a server without a world has nothing to reset."""
        if self.world is None:
            raise ValueError("this server hosts no world (its drivers drive real robots): nothing to reset")
        self.world.reset(seed)

    def reset_task(self) -> None:
        """Start the world's task over where the robots stand; without a world there is none."""
        if self.world is None:
            raise ValueError("this server hosts no world (its drivers drive real robots): no task to reset")
        self.world.reset_task()

    def sample(self, time_s: float | None = None, seq: int | None = None) -> dict[DeviceAddr, Data]:
        """Every device's data now, stamped once with the host's clock (``time_s`` and ``seq``:
        that clock, read already by the caller)."""
        if time_s is None or seq is None:
            time_s, seq = self.time_s, self.seq
        stamp = _STAMP(time_s=time_s, seq=seq)  # one dict, shared by every body of the step
        if self._one is not None:
            return self._one.sample(stamp)
        out: dict[DeviceAddr, Data] = {}
        for drv in self.drivers:
            out.update(drv.sample(stamp))
        return out

    def task_bodies(self) -> dict[str, Body]:
        """Per robot: TaskState bodies of the world, or none without a world (no ground truth)."""
        return self.world.task_bodies() if self.world is not None else {}

    def world_info(self, *, mode: TimeMode, speed: float) -> WorldInfo:
        """What ``sim/req/info`` answers: the world (if any), the mode, robots and task."""
        w = self.world
        return WorldInfo(
            world=w.world_name if w is not None else None,
            mode=mode,
            period_s=self.period_s,
            speed=speed,
            seed=w.seed if w is not None else None,
            time_s=self.time_s,
            robots=self.robots,
            task=w.task() if w is not None else None,
            tasks={name: TaskState.model_validate(body) for name, body in self.task_bodies().items()},
            seq=self.seq,
        )

    def world_map(self) -> WorldMap:
        """What ``sim/req/map`` answers: the world's geometry (ValueError without a world or
        when its driver cannot draw it)."""
        m = self.world.world_map() if self.world is not None else None
        if m is None:
            raise ValueError("this server hosts no world with a map (its drivers drive real robots)")
        return m

    def close(self) -> None:
        """Stop the robots, then close every driver (each even if another fails)."""
        self.stop_all()
        for drv in self.drivers:
            try:
                drv.close()
            except Exception as exc:
                log.warning("closing driver %s: %s", type(drv).__name__, exc)

    def __repr__(self) -> str:
        kinds: list[Any] = [type(d).__name__ for d in self.drivers]
        return f"DeviceHost({', '.join(kinds)}, world={self.world.world_name if self.world else None})"
