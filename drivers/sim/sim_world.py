"""The simulated world as one hosted driver: a world file, its robots and the engine that runs them.

aisd hosts this as it hosts any driver; that it owns a world is what lets the host step it
in lockstep, reset it with a seed and publish ground truth. A reset builds the new engine
before it drops the old one, so a seed the world cannot be built with leaves the world as
it was.
"""

from __future__ import annotations

from collections.abc import Sequence

from pydantic import BaseModel

from ais.drivers.base import Data, Request, RobotSpec, WorldDriver, standard_requests
from ais.drivers.sim.engine import Engine, RobotSlot
from ais.drivers.sim.layout import Layout
from ais.drivers.sim.layout_builder import build_layout
from ais.drivers.sim.map_reply import world_map
from ais.drivers.sim.start_check import check_starts
from ais.drivers.sim.world_schema import WorldFile
from ais.proto.codec import Body
from ais.proto.common import DeviceAddr, Interface
from ais.proto.position2d import Position2dCmd
from ais.proto.sim import RobotInfo, TaskInfo, WorldMap

DRIVER_NAME = "sim"


class SimWorld(WorldDriver):
    """A world file's world with its simulated robots, stepped and reset by the host."""

    def __init__(self, world: WorldFile, robots: Sequence[RobotSpec], *, seed: int = 0) -> None:
        if not robots:
            raise ValueError(f"world {world.name!r}: no robot to simulate")
        self.world = world
        self._slots = [RobotSlot(r.name, r.description, options=dict(r.options)) for r in robots]
        self._seed = int(seed)
        self._layout: tuple[int, Layout] | None = None  # the last seed's layout, checked, read-only
        self._engine = self._build(self._seed)

    def _layout_for(self, seed: int) -> Layout:
        """The layout of ``seed``: a pure function of the file and the seed, so the last one
        is kept (an experiment's pair runs two trials in one scenario; a seeded placement in
        a cluttered world costs tens of milliseconds, bench/perf/reset.py). Its arrays are read-only, so no engine can change the kept copy."""
        if self._layout is not None and self._layout[0] == seed:
            return self._layout[1]
        layout = build_layout(self.world, seed)
        check_starts(layout, [(s.name, s.description.body.bounding_radius_m) for s in self._slots])
        for a in (layout.segments, layout.kinds, layout.rgb, layout.z_m):
            a.flags.writeable = False
        self._layout = (seed, layout)
        return layout

    def _build(self, seed: int) -> Engine:
        return Engine(self._layout_for(seed), self._slots, seed=seed, period_s=self.world.period_s)

    @property
    def engine(self) -> Engine:
        """The engine now in use (a reset replaces it)."""
        return self._engine

    # ---- HostedDriver --------------------------------------------------------------------

    @property
    def robots(self) -> list[RobotInfo]:
        """Every simulated robot with its devices, in the order they were given."""
        eng = self._engine
        return [RobotInfo(name=s.name, platform=s.description.platform, driver=DRIVER_NAME,
                          devices=list(eng.robots[s.name].devices)) for s in self._slots]

    @property
    def devices(self) -> list[DeviceAddr]:
        """Every device of every robot, in robot order."""
        return self._engine.devices()

    @property
    def period_s(self) -> float:
        """[s] the world's control period."""
        return float(self._engine.period_s)

    def command_type(self, addr: DeviceAddr) -> type[BaseModel] | None:
        """position2d takes velocity commands; the sensors take none."""
        return Position2dCmd if addr.interface is Interface.POSITION2D else None

    def command(self, addr: DeviceAddr, msg: BaseModel) -> None:
        """Send a velocity set-point to the robot's base (clamped to its bounds)."""
        assert isinstance(msg, Position2dCmd)
        self._engine.command(addr.robot, msg)

    def requests(self, addr: DeviceAddr) -> dict[str, Request]:
        """Player's standard requests of the device, answered by the robot as it is now."""
        name = addr.robot

        def robot():
            return self._engine.robots[name]  # looked up per call: a reset replaces the robots

        return standard_requests(
            addr,
            geom=lambda a: robot().geom(a),
            set_motor_power=lambda on: robot().set_motor_power(on),
            set_odometry=lambda pose: robot().set_odometry(pose),
        )

    def sample(self, stamp: Body) -> dict[DeviceAddr, Data]:
        """Every device's data of this step, stamped with the host's ``stamp``."""
        return self._engine.sample(stamp)

    def close(self) -> None:
        """Stop every robot and release the physics."""
        self._engine.close()

    # ---- WorldDriver ---------------------------------------------------------------------

    @property
    def world_name(self) -> str:
        """The world's name."""
        return self.world.name

    @property
    def seed(self) -> int:
        """The seed the world was last built with."""
        return self._seed

    @property
    def time_s(self) -> float:
        """[s] simulated time since the last (re)build."""
        return float(self._engine.time_s)

    @property
    def seq(self) -> int:
        """Steps since the last (re)build."""
        return int(self._engine.seq)

    def task(self) -> TaskInfo:
        """The world's task as the layout of this seed states it."""
        lay = self._engine.layout
        return TaskInfo(kind=lay.task_kind, description=lay.task_description, time_limit_s=lay.time_limit_s,
                        target_color=lay.target_rgb, route_m=lay.route_m)

    def step(self) -> None:
        """Advance one control period."""
        self._engine.step()

    def reset(self, seed: int) -> None:
        """Rebuild the world with ``seed``; a failure leaves the current world running."""
        new = self._build(int(seed))
        old, self._engine, self._seed = self._engine, new, int(seed)
        old.close()

    def world_map(self) -> WorldMap:
        """The geometry of the layout of this seed (``sim/req/map``)."""
        return world_map(self._engine.layout)

    def task_bodies(self) -> dict[str, Body]:
        """Per robot: TaskState bodies of this step."""
        return self._engine.task_bodies()

    def reset_task(self) -> None:
        """Start the task over where the robots stand; the world stays as it is."""
        self._engine.reset_task()
