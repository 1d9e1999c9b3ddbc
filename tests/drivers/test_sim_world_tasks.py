"""The experiment worlds pose the paper's tasks: the start varies with the seed in every world,
no start solves the task by driving straight ahead, and targets must be searched for (no door
sign in sight from a maze's start, the block hidden from a block world's start)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ais.drivers.description import resolve_robot
from ais.drivers.sim.engine import Engine, RobotSlot
from ais.drivers.sim.layout import SEG_MARKER
from ais.drivers.sim.placement import segments_intersect
from ais.drivers.sim.layout_builder import build_layout
from ais.drivers.sim.world_schema import load_world
from ais.proto.position2d import Position2dCmd

WORLDS = ["W1", "W2", "W3", "W4", "E"]
SEEDS = range(8)


@pytest.mark.parametrize("name", WORLDS)
def test_the_seed_changes_the_start(name: str) -> None:
    world = load_world(name)
    starts = {tuple(round(v, 6) for v in build_layout(world, s).starts[0]) for s in SEEDS}
    assert len(starts) == len(SEEDS), f"{name}: {len(starts)} distinct starts over {len(SEEDS)} seeds"
    # ... and the same seed gives the same start.
    assert build_layout(world, 3).starts == build_layout(world, 3).starts


@pytest.mark.parametrize("name", WORLDS)
def test_driving_straight_ahead_never_finishes(name: str) -> None:
    # From each seed's start, full speed straight ahead for as long as it takes to cross the
    # world twice: the robot ends against a wall or an obstacle, the task undone.
    world = load_world(name)
    robot = resolve_robot(world.robot)
    speed = 0.8 * robot.drive.max_speed_mps
    seconds = 2 * math.hypot(*world.size_m) / speed
    for seed in SEEDS:
        eng = Engine(build_layout(world, seed), [RobotSlot("r", robot)], seed=seed)
        try:
            x0, y0, _ = eng.robots["r"].true_pose()
            eng.command("r", Position2dCmd(vx=speed, va=0.0))
            for _ in range(int(seconds / eng.period_s)):
                eng.step()
                assert not eng.task_states()["r"].complete, f"{name} seed {seed}: driving straight finished"
            x, y, _ = eng.robots["r"].true_pose()
            assert math.hypot(x - x0, y - y0) > 0.05, f"{name} seed {seed}: the robot did not move"
        finally:
            eng.close()


def _target_markers(lay) -> np.ndarray:
    rgb = np.array([(lay.target_rgb >> 16) & 255, (lay.target_rgb >> 8) & 255, lay.target_rgb & 255])
    return lay.segments[(lay.kinds == SEG_MARKER) & np.all(lay.rgb == rgb, axis=1)]


def _hiding(world, lay) -> np.ndarray:
    """The solid segments taller than the robot's camera: what can hide a target from it."""
    cam = resolve_robot(world.robot).camera
    assert cam is not None
    return lay.segments[lay.solid & (lay.z_m[:, 1] > cam.mount_height_m)]


@pytest.mark.parametrize("name", ["W1", "W2"])
def test_no_door_sign_is_in_sight_from_a_maze_start(name: str) -> None:
    # Turning on the spot at the start shows no target marker: the robot must search.
    world = load_world(name)
    for seed in SEEDS:
        lay = build_layout(world, seed)
        hiding = _hiding(world, lay)
        x, y, _ = lay.starts[0]
        for seg in _target_markers(lay):
            d = seg[2:] - seg[:2]
            n = np.array([-d[1], d[0]]) / np.linalg.norm(d)
            for f in np.linspace(0.05, 0.95, 7):
                q = seg[:2] + f * d
                in_front = (np.array([x, y]) - q) @ n > 0
                blocked = segments_intersect(np.array([[x, y, q[0], q[1]]]), hiding).any()
                assert not in_front or blocked, f"{name} seed {seed}: marker {seg.tolist()} in sight from the start"


@pytest.mark.parametrize("name", ["W3", "W4"])
def test_the_block_is_hidden_from_the_start(name: str) -> None:
    world = load_world(name)
    for seed in SEEDS:
        lay = build_layout(world, seed)
        hiding = _hiding(world, lay)
        x, y, _ = lay.starts[0]
        bx, by = lay.block_center  # type: ignore[misc]
        assert segments_intersect(np.array([[x, y, bx, by]]), hiding).any(), f"{name} seed {seed}"
