"""Camera poses in the built-in worlds for the camera tests: open floor, close to walls and
markers, and facing other robots (no world files written; the worlds' own layouts)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator

import numpy as np

from ais.drivers.description import resolve_robot
from ais.drivers.sim.engine import Engine, RobotSlot
from ais.drivers.sim.layout import Layout
from ais.drivers.sim.layout_builder import build_layout
from ais.drivers.sim.world_schema import builtin_worlds, load_world

GREEN_BODY = 0x00FF00  # a blob colour class: other robots then make blobs too
OTHERS = 2  # robots besides the camera's


def world_engine(world: str, platform: str, seed: int = 1) -> Engine:
    """The world's layout (seed ``seed``) with the camera's robot r0 and OTHERS more (r1 green)."""
    return layout_engine(build_layout(load_world(world), seed), platform, seed)


def layout_engine(lay: Layout, platform: str, seed: int = 1) -> Engine:
    """The layout with the camera's robot r0 and OTHERS more (r1 green), side by side at its first
    start (poses() moves them)."""
    x, y, a = lay.starts[0]
    lay = dataclasses.replace(lay, starts=[(x, y, a)] + [(x + 0.3 * (k + 1), y, a) for k in range(OTHERS)])
    desc = resolve_robot(platform)
    slots = [RobotSlot("r0", desc)] + [RobotSlot(f"r{k + 1}", desc, options={"body_rgb": GREEN_BODY} if k == 0 else {})
                                       for k in range(OTHERS)]
    return Engine(lay, slots, seed=seed)


def _place(eng: Engine, name: str, x: float, y: float, a: float) -> None:
    body = eng.robots[name].body.body
    body.position = (x, y)
    body.angle = a


def poses(eng: Engine, n: int, seed: int) -> Iterator[np.ndarray]:
    """n camera poses of r0, the other robots moved for each (the scene refreshed).

    A third anywhere on the floor, a third within half a metre (scaled to the world) of a
    random wall, box or marker and looking roughly at it, a third with another robot close
    in front; the robots not placed near the camera go anywhere.
    """
    rng = np.random.default_rng(seed)
    lay = eng.layout
    sx, sy = lay.size_m
    scale = min(sx, sy) / 4.5  # W2 is 4.5 m deep, E 1.2 m
    seg = lay.segments
    names = [f"r{k + 1}" for k in range(OTHERS)]
    for i in range(n):
        kind = i % 3
        others = [(rng.uniform(0, sx), rng.uniform(0, sy), rng.uniform(-math.pi, math.pi)) for _ in names]
        if kind == 0:
            pose = (rng.uniform(0, sx), rng.uniform(0, sy), rng.uniform(-math.pi, math.pi))
        elif kind == 1:
            x1, y1, x2, y2 = seg[rng.integers(len(seg))]
            u = rng.uniform(0.0, 1.0)
            px, py = x1 + u * (x2 - x1), y1 + u * (y2 - y1)
            nx, ny = -(y2 - y1), x2 - x1
            norm = math.hypot(nx, ny) or 1.0
            side = 1.0 if rng.random() < 0.5 else -1.0
            d = side * rng.uniform(0.0, 0.5) * scale
            cx, cy = px + d * nx / norm, py + d * ny / norm
            pose = (cx, cy, math.atan2(py - cy, px - cx) + rng.uniform(-1.2, 1.2) if d else rng.uniform(-3, 3))
        else:
            x, y, a = rng.uniform(0, sx), rng.uniform(0, sy), rng.uniform(-math.pi, math.pi)
            pose = (x, y, a)
            r = rng.uniform(0.15, 2.0) * scale
            b = a + rng.uniform(-0.6, 0.6)
            others[0] = (x + r * math.cos(b), y + r * math.sin(b), rng.uniform(-math.pi, math.pi))
        _place(eng, "r0", *pose)
        for name, p in zip(names, others):
            _place(eng, name, *p)
        eng.scene.refresh(force=True)
        yield np.array(pose, dtype=np.float64)


WORLDS = sorted(builtin_worlds())
PLATFORMS = ("pioneer", "epuck")
