"""position2d: a planar mobile base (Player interface 004).

data     Position2dData     odometric pose, velocity, stall             (PUSH, every world step)
cmd      Position2dCmd      velocity set-point and motor state          (no reply)
req/geom      GeomReq -> Position2dGeom   pose of the base in the robot frame and its size
req/motor_power MotorPowerReq -> Ack     enable or disable the motors
req/set_odom  SetOdomReq -> Ack           set the odometric pose
req/reset_odom ResetOdomReq -> Ack        set the odometric pose to (0, 0, 0)
"""

from __future__ import annotations

from enum import Enum
from typing import Annotated

from pydantic import Field

from ais.proto.codec import register
from ais.proto.common import Finite, Lax, Message, Pose2d, Stamp


class MotorState(str, Enum):
    """Motor power state (Player's 0/1 as a named value)."""

    ON = "on"
    OFF = "off"


@register("position2d.data")
class Position2dData(Message):
    """Odometric state of the base."""

    stamp: Stamp
    px: float = Field(description="[m] odometric x")
    py: float = Field(description="[m] odometric y")
    pa: float = Field(description="[rad] odometric yaw, counter-clockwise, in (-pi, pi]")
    vx: float = Field(description="[m/s] forward velocity in the robot frame")
    vy: float = Field(0.0, description="[m/s] sideways velocity in the robot frame")
    va: float = Field(description="[rad/s] yaw rate")
    stall: bool = Field(description="motors pushing but the base is blocked")


@register("position2d.cmd")
class Position2dCmd(Message):
    """Velocity set-point.

    Refused (the server counts it as a bad payload and logs it): a value that is not a number
    (``"0.3"``, ``true``), NaN or an infinity. Clamped, by the driver (ais.drivers.base
    contract; every driver through drivers/kinematics.py ``clamp_setpoint``): ``vx`` to
    +-``max_speed_mps`` and ``va`` to +-``max_yaw_rate`` of the robot file's ``[drive]``, the
    bounds ``req/geom`` reports. A clamped command is applied, not refused.
    """

    vx: Finite = Field(description="[m/s] forward velocity")
    vy: Finite = Field(0.0, description="[m/s] sideways velocity (ignored by differential drives)")
    va: Finite = Field(description="[rad/s] yaw rate, counter-clockwise positive")
    state: Annotated[MotorState, Lax] = Field(MotorState.ON, description="motor state to apply with the set-point")


@register("position2d.geom_req")
class GeomReq(Message):
    """Ask for the device geometry."""


@register("position2d.geom")
class Position2dGeom(Message):
    """Geometry of the base: its pose in the robot frame and its bounding size."""

    pose: Pose2d = Field(description="[m, m, rad] base centre in the robot frame")
    size_x: float = Field(gt=0, description="[m] length")
    size_y: float = Field(gt=0, description="[m] width")
    size_z: float = Field(ge=0, description="[m] height")
    wheel_radius_m: float = Field(gt=0, description="[m] drive wheel radius")
    axle_m: float = Field(gt=0, description="[m] distance between the drive wheels")
    max_speed_mps: float = Field(gt=0, description="[m/s] forward speed bound")
    max_yaw_rate_radps: float = Field(gt=0, description="[rad/s] yaw rate bound")


@register("position2d.motor_power_req")
class MotorPowerReq(Message):
    """Turn the motors on or off."""

    state: Annotated[MotorState, Lax]


@register("position2d.set_odom_req")
class SetOdomReq(Message):
    """Set the odometric pose."""

    pose: Pose2d


@register("position2d.reset_odom_req")
class ResetOdomReq(Message):
    """Reset the odometric pose to the origin."""
