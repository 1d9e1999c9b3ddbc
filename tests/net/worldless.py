"""A driver that owns no world, for testing the host without the simulator.

Its position2d integrates the commanded velocity over each period it is sampled at (no
physics, no walls); its sonar reads fixed ranges. It answers Player's standard requests
itself, as every driver does.
"""

from __future__ import annotations

import math

from pydantic import BaseModel

from ais.drivers.base import Data, HostedDriver, Request, as_data, standard_requests
from ais.proto.common import DeviceAddr, Interface, Pose2d, Stamp
from ais.proto.position2d import MotorState, Position2dCmd, Position2dData, Position2dGeom
from ais.proto.ranger import RangerGeom
from ais.proto.sim import RobotInfo
from ais.proto.sonar import SonarData

RANGES_M = [0.5, 1.0, 1.5, 2.0]


class Worldless(HostedDriver):
    """One robot ``name``: an integrating base and a four-beam sonar with fixed ranges."""

    def __init__(self, name: str = "bot", period_s: float = 0.1) -> None:
        self.name = name
        self._period_s = period_s
        self.pos = DeviceAddr(robot=name, interface=Interface.POSITION2D, index=0)
        self.sonar = DeviceAddr(robot=name, interface=Interface.SONAR, index=0)
        self.x = self.y = self.a = 0.0
        self.v = self.w = 0.0
        self.motors = True
        self.commands = 0
        self._last_t: float | None = None
        self.closed = False

    @property
    def robots(self) -> list[RobotInfo]:
        return [RobotInfo(name=self.name, platform="testbot", driver="worldless", devices=[self.pos, self.sonar])]

    @property
    def period_s(self) -> float:
        return self._period_s

    def command_type(self, addr: DeviceAddr) -> type[BaseModel] | None:
        return Position2dCmd if addr == self.pos else None

    def command(self, addr: DeviceAddr, msg: BaseModel) -> None:
        assert isinstance(msg, Position2dCmd)
        if abs(msg.vx) > 1.0:
            raise ValueError(f"vx {msg.vx} beyond 1 m/s")
        self.commands += 1
        self.motors = msg.state is MotorState.ON
        self.v, self.w = (msg.vx, msg.va) if self.motors else (0.0, 0.0)

    def requests(self, addr: DeviceAddr) -> dict[str, Request]:
        def geom(a: DeviceAddr) -> BaseModel:
            if a == self.pos:
                return Position2dGeom(pose=Pose2d(x=0.0, y=0.0, yaw=0.0), size_x=0.3, size_y=0.2, size_z=0.1,
                                      wheel_radius_m=0.05, axle_m=0.2, max_speed_mps=1.0, max_yaw_rate_radps=2.0)
            return RangerGeom(poses=[Pose2d(x=0.1, y=0.0, yaw=k * 0.5) for k in range(4)], min_range_m=0.0,
                              max_range_m=5.0, fov_rad=0.26)

        def set_odometry(p: Pose2d) -> None:
            self.x, self.y, self.a = p.x, p.y, p.yaw

        def set_motor_power(on: bool) -> None:
            self.motors = on

        return standard_requests(addr, geom=geom, set_motor_power=set_motor_power, set_odometry=set_odometry)

    def sample(self, stamp: dict) -> dict[DeviceAddr, Data]:
        st = Stamp(**stamp)  # this driver builds models: the host's stamp as one
        if self._last_t is not None:
            dt = st.time_s - self._last_t
            self.x += self.v * math.cos(self.a) * dt
            self.y += self.v * math.sin(self.a) * dt
            self.a = math.atan2(math.sin(self.a + self.w * dt), math.cos(self.a + self.w * dt))
        self._last_t = st.time_s
        return {
            self.pos: as_data(Position2dData(stamp=st, px=self.x, py=self.y, pa=self.a, vx=self.v, va=self.w,
                                             stall=False)),
            self.sonar: as_data(SonarData(stamp=st, ranges=RANGES_M)),
        }

    def close(self) -> None:
        self.closed = True
