"""Layouts and engines built in code for the driver and engine tests (no world files)."""

from __future__ import annotations

import numpy as np

from ais.drivers.base import messages
from ais.drivers.description import RobotDescription, resolve_robot
from ais.proto.common import DeviceAddr, Interface
from ais.drivers.sim.engine import Engine, RobotSlot
from ais.drivers.sim.layout import SEG_BLOCK, SEG_MARKER, SEG_OBSTACLE, SEG_WALL, Layout

GREY = (150, 150, 150)
Seg = tuple[float, float, float, float]


def make_layout(
    walls: list[Seg],
    *,
    kinds: list[int] | None = None,
    rgb: list[tuple[int, int, int]] | None = None,
    z: list[tuple[float, float]] | None = None,
    starts: list[tuple[float, float, float]] | None = None,
    size: tuple[float, float] = (10.0, 10.0),
    task_kind: str = "reach_zone",
    zone: tuple[float, float, float, float] | None = (9.0, 9.0, 9.5, 9.5),
    block_center: tuple[float, float] | None = None,
    block_reach_m: float = 0.0,
    wheel_slip: float = 0.0,
    range_noise_scale: float = 1.0,
    name: str = "test",
) -> Layout:
    """A Layout from plain segment tuples (by default grey walls 0-0.5 m high)."""
    n = len(walls)
    return Layout(
        name=name,
        size_m=size,
        segments=np.array(walls, dtype=np.float64).reshape(n, 4),
        kinds=np.array(kinds if kinds is not None else [SEG_WALL] * n, dtype=np.int8),
        rgb=np.array(rgb if rgb is not None else [GREY] * n, dtype=np.uint8).reshape(n, 3),
        z_m=np.array(z if z is not None else [(0.0, 0.5)] * n, dtype=np.float64).reshape(n, 2),
        starts=starts or [(5.0, 5.0, 0.0)],
        task_kind=task_kind,
        task_description="test",
        time_limit_s=900.0,
        target_rgb=0xFF0000,
        zone=zone,
        block_center=block_center,
        block_reach_m=block_reach_m,
        wheel_slip=wheel_slip,
        range_noise_scale=range_noise_scale,
    )


def room(size: float = 10.0) -> list[Seg]:
    """Four walls around [0, size]^2."""
    s = size
    return [(0, 0, s, 0), (s, 0, s, s), (s, s, 0, s), (0, s, 0, 0)]


def box(cx: float, cy: float, half: float) -> list[Seg]:
    """A square's four edges."""
    x0, x1, y0, y1 = cx - half, cx + half, cy - half, cy + half
    return [(x0, y0, x1, y0), (x1, y0, x1, y1), (x1, y1, x0, y1), (x0, y1, x0, y0)]


def engine(layout: Layout, platform: str | RobotDescription = "pioneer", *, seed: int = 1, n: int = 1,
           **kw) -> Engine:
    """An engine with n robots r0, r1, ... of one platform."""
    desc = resolve_robot(platform) if isinstance(platform, str) else platform
    return Engine(layout, [RobotSlot(f"r{i}", desc) for i in range(n)], seed=seed, **kw)


def data_of(eng: Engine, robot: str, interface: Interface, index: int = 0):
    """The sample of one device."""
    return messages(eng.sample())[DeviceAddr(robot=robot, interface=interface, index=index)]


def run(eng: Engine, seconds: float) -> None:
    """Step the engine for a number of simulated seconds."""
    for _ in range(int(round(seconds / eng.period_s))):
        eng.step()


__all__ = ["GREY", "SEG_BLOCK", "SEG_MARKER", "SEG_OBSTACLE", "SEG_WALL", "box", "data_of", "engine",
           "make_layout", "room", "run"]
