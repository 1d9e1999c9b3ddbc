"""Per-model conversion factors of the P2OS/ARCOS robots a P3-DX, P3-AT or P2-DX lab meets.

SYNC2's reply names the robot's class and subclass (``Pioneer``, ``p3dx-sh``); the SIP's raw
units depend on that model. The values below are copied from Player's table, which was
generated from ARIA's parameter files:

    playerproject/player  server/drivers/mixed/p2os/robot_params.cc  (``*_params`` structs;
    the file header names its sources, Aria-2.7.3/params/<subclass>.p)

and are used as ARIA uses them (reedhedges/AriaCoda src/ArRobot.cpp, processMotorPacket):
XPOS/YPOS counter ticks x DistConvFactor = mm, LVEL/RVEL x VelConvFactor = mm/s, THPOS x
AngleConvFactor = rad, a sonar range x RangeConvFactor = mm, and without the ROTVEL field the
yaw rate is (RVEL - LVEL) / 2 x DiffConvFactor [rad/s]. Player looks the model up by class
and subclass, case-insensitively (p2os.cc, MainSetup); so does :func:`robot_params`.

Unlike Player, which falls back to the first table entry (an AmigoBot) with a warning, an
unknown model is refused: a wrong DistConvFactor is a silently wrong odometry (a ``p3dx``
read with the ``p3dx-sh`` factor drives 2.06 times too far).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RobotParams:
    """The factors of one model, in robot_params.cc's units (mm, mm/s, rad, deg/s)."""

    subclass: str
    angle_conv_rad: float  # AngleConvFactor: rad per THPOS unit
    dist_conv_mm: float  # DistConvFactor: mm per XPOS/YPOS tick
    vel_conv: float  # VelConvFactor: (mm/s) per LVEL/RVEL unit
    range_conv_mm: float  # RangeConvFactor: mm per sonar unit
    diff_conv: float  # DiffConvFactor: rad/s per (mm/s) of half the wheel-speed difference
    max_vel_mmps: float  # MaxVelocity
    max_rvel_degps: float  # MaxRVelocity
    sonar_num: int  # SonarNum
    robot_class: str = "Pioneer"

    @property
    def key(self) -> tuple[str, str]:
        """How the model is looked up: (class, subclass), lower case."""
        return self.robot_class.lower(), self.subclass.lower()


# Columns: Subclass, AngleConvFactor, DistConvFactor, VelConvFactor, RangeConvFactor,
# DiffConvFactor, MaxVelocity, MaxRVelocity, SonarNum -- each row from the struct of the same
# name in playerproject/player server/drivers/mixed/p2os/robot_params.cc.
_ROWS: tuple[tuple[str, float, float, float, float, float, float, float, int], ...] = (
    ("p3dx-sh", 0.001534, 1.0, 1.0, 1.0, 0.0056, 2200, 500, 16),  # p3dx_sh_params
    ("p3dx", 0.001534, 0.485, 1.0, 1.0, 0.0056, 2200, 500, 16),  # p3dx_params
    ("p3at-sh", 0.001534, 1.0, 1.0, 1.0, 0.0034, 1200, 300, 16),  # p3at_sh_params
    ("p3at", 0.001534, 0.465, 1.0, 1.0, 0.0034, 1200, 300, 16),  # p3at_params
    ("p3atiw-sh", 0.001534, 1.0, 1.0, 1.0, 0.0034, 1200, 300, 16),  # p3atiw_sh_params
    ("p2dx", 0.001534, 0.84, 1.0, 0.268, 0.0056, 2200, 500, 16),  # p2dx_params
    ("p2de", 0.001534, 0.969, 1.0, 0.268, 0.0056, 2200, 500, 16),  # p2de_params
    ("p2df", 0.001534, 0.485, 1.0, 0.268, 0.006, 2200, 500, 16),  # p2df_params
    ("p2d8", 0.001534, 0.485, 1.0, 1.0, 0.0056, 2200, 500, 16),  # p2d8_params
    ("p2d8+", 0.001534, 0.485, 1.0, 1.0, 0.0056, 2200, 500, 16),  # p2d8plus_params
    ("p2ce", 0.001534, 0.826, 1.0, 0.268, 0.0057, 2200, 500, 16),  # p2ce_params
    ("p2at", 0.001534, 1.32, 1.0, 0.268, 0.0034, 1200, 300, 16),  # p2at_params
    ("p2at8", 0.001534, 1.32, 1.0, 1.0, 0.0034, 1200, 300, 16),  # p2at8_params
    ("p2at8+", 0.001534, 0.465, 1.0, 1.0, 0.0034, 1200, 300, 16),  # p2at8plus_params
)

MODELS: dict[tuple[str, str], RobotParams] = {
    p.key: p for p in (RobotParams(s, a, d, v, r, df, mv, mr, n) for s, a, d, v, r, df, mv, mr, n in _ROWS)
}


class UnknownModel(ValueError):
    """SYNC2 named a model this table has no factors for."""


def robot_params(robot_class: str, subclass: str, *, where: str = "") -> RobotParams:
    """The factors of the model SYNC2 names; :class:`UnknownModel` names it and how to add it."""
    p = MODELS.get((robot_class.strip().lower(), subclass.strip().lower()))
    if p is not None:
        return p
    known = ", ".join(sorted(s for _, s in MODELS))
    raise UnknownModel(
        f"p2os: the robot{' on ' + where if where else ''} names itself {robot_class!r} {subclass!r}, a model"
        f" this driver has no conversion factors for (it knows Pioneer {known}). Add a row for it to"
        " _ROWS in drivers/p2os/params.py, copied from its struct in Player's"
        " server/drivers/mixed/p2os/robot_params.cc (or ARIA's params/<subclass>.p)"
    )
