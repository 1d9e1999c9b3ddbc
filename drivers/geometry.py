"""Device geometry from a robot description alone: what a hardware driver answers to geom.

The simulated robot answers the same requests from the same description (drivers/sim/robot.py
and rangers.py); tests hold the two equal, so a controller sees one geometry whether the
robot is simulated or real.
"""

from __future__ import annotations

import math

from ais.drivers.description import RangerSpec, RobotDescription
from ais.proto.common import Pose2d
from ais.proto.position2d import Position2dGeom
from ais.proto.ranger import RangerGeom


def position2d_geom(robot: RobotDescription) -> Position2dGeom:
    """The base's geometry: Player's pose is the centre of the body's bounding box."""
    body, drive = robot.body, robot.drive
    if body.shape == "circle":
        cx = cy = 0.0
    else:
        xs = [p[0] for p in body.polygon_m or []]
        ys = [p[1] for p in body.polygon_m or []]
        cx, cy = 0.5 * (min(xs) + max(xs)), 0.5 * (min(ys) + max(ys))
    size_x, size_y = body.size_m
    return Position2dGeom(
        pose=Pose2d(x=cx, y=cy, yaw=0.0), size_x=size_x, size_y=size_y, size_z=body.height_m,
        wheel_radius_m=drive.wheel_radius_m, axle_m=drive.axle_m, max_speed_mps=drive.max_speed_mps,
        max_yaw_rate_radps=drive.max_yaw_rate_radps,
    )


def ranger_geom(spec: RangerSpec) -> RangerGeom:
    """A range array's transducer poses and limits."""
    return RangerGeom(
        poses=[Pose2d(x=p[0], y=p[1], yaw=math.radians(p[2])) for p in spec.poses_m_deg],
        min_range_m=spec.min_range_m, max_range_m=spec.max_range_m, fov_rad=spec.fov_rad,
    )


def ranger_of(robot: RobotDescription, interface: str) -> RangerSpec:
    """The robot's first range array of ``interface`` ('sonar' or 'ir'), or ValueError naming the robot."""
    for spec in robot.rangers:
        if spec.interface == interface:
            return spec
    raise ValueError(f"robot {robot.platform!r} has no {interface} array in its description")
