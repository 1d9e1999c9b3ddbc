"""A simulated robot in a world as the body behind an emulated firmware (``aisd emulate``).

The emulator moves it and reads it as firmware reads hardware: velocity set-points in; the
simulator's odometry (encoders, with the world's wheel slip), stall, sonar or IR readings
(with the world's noise) and camera out. Time advances in whole control periods of the world.
The firmware protocols carry no ground truth, so when the world's task is done the backend
says so in the log (``aisd emulate`` prints it).
"""

from __future__ import annotations

import logging
import math

import numpy as np

from ais.drivers.base import RobotSpec
from ais.drivers.description import RobotDescription
from ais.drivers.robot_backend import BackendReading, RobotBackend
from ais.drivers.sim.sim_world import SimWorld
from ais.drivers.sim.world_schema import load_world
from ais.proto.common import DeviceAddr, Interface
from ais.proto.position2d import Position2dCmd

log = logging.getLogger("ais.drivers.sim")


class SimBackend(RobotBackend):
    """One robot alone in a world file's world."""

    def __init__(self, robot: RobotDescription, *, world: str, seed: int = 0, name: str | None = None) -> None:
        self.description = robot
        self.name = name or robot.platform
        self.world = SimWorld(load_world(world), [RobotSpec(self.name, robot)], seed=seed)
        self.period_s = self.world.period_s
        self._pos = DeviceAddr(robot=self.name, interface=Interface.POSITION2D, index=0)
        self._acc = 0.0
        self._task_done_at: float | None = None

    def set_velocity(self, v_mps: float, w_radps: float) -> None:
        """The simulated base's set-point (it clamps to the description's bounds)."""
        self.world.command(self._pos, Position2dCmd(vx=float(v_mps), va=float(w_radps)))

    def advance(self, dt_s: float) -> None:
        """Step the world for every whole control period in dt_s (remainders carry over)."""
        self._acc += float(dt_s)
        while self._acc >= self.period_s - 1e-9:
            self.world.step()
            self._acc -= self.period_s
        if self._task_done_at is None:
            task = self.task()
            if task["complete"]:
                self._task_done_at = float(task["complete_time_s"] or self.world.time_s)
                log.info("emulated %s: the world's task is done at t = %.1f s (%d contacts, path %.2f m)",
                         self.name, self._task_done_at, task["contacts"], task["distance_m"])

    def read(self) -> BackendReading:
        """This step's odometry, stall and range arrays."""
        bodies = self.world.engine.sample()  # stamped with the world's clock, once per step
        pos = bodies[self._pos][1]
        ranges: dict[str, np.ndarray] = {}
        raw = None
        for addr, (_, body) in bodies.items():
            if addr.robot != self.name or addr.interface not in (Interface.SONAR, Interface.IR):
                continue
            ranges.setdefault(addr.interface.value, np.asarray(body["ranges"], dtype=np.float64))
            if addr.interface is Interface.IR and raw is None:
                raw = np.asarray(body["raw"], dtype=np.float64)
        return BackendReading(odom=(pos["px"], pos["py"], pos["pa"]), v_mps=pos["vx"], w_radps=pos["va"],
                              stall=bool(pos["stall"]), ranges=ranges, ir_raw=raw)

    def true_pose(self) -> tuple[float, float, float]:
        """Ground truth in the world."""
        x, y, a = self.world.engine.robots[self.name].true_pose()
        return float(x), float(y), math.remainder(float(a), 2 * math.pi)

    def camera_image(self) -> np.ndarray | None:
        """This step's rendered camera image (RGB), None without a camera."""
        self.read()  # the camera renders when the step is sampled
        return self.world.engine.robots[self.name].camera_image

    def task(self) -> dict:
        """The world's TaskState body for this robot (complete, contacts, distance, pose)."""
        return self.world.task_bodies()[self.name]

    def close(self) -> None:
        """Release the world."""
        self.world.close()
