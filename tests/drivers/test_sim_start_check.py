"""A start pose inside an obstacle, or nearer to anything solid than the robot's radius, is an
error naming the world file and its ``starts`` entry (real world files, real robot files)."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from ais.drivers.base import RobotSpec
from ais.drivers.description import resolve_robot
from ais.drivers.sim.sim_world import SimWorld
from ais.drivers.sim.world_schema import WorldFileError, load_world
from ais.server.cli import app

WORLD = """
name = "T"
size_m = [6.0, 4.0]
[task]
kind = "reach_zone"
target_color = 0x0000FF
zone_m = [5.0, 3.0, 5.8, 3.8]
[[walls]]
points_m = [[0, 0], [6, 0], [6, 4], [0, 4]]
closed = true
[[walls]]
points_m = [[3, 0], [3, 2]]
[[obstacles]]
center_m = [1.5, 3.0]
size_m = [0.6, 0.6]
"""


def _world(tmp_path, starts: list[tuple[float, float]], extra: str = ""):
    text = WORLD + extra + "".join(f"[[starts]]\npose_m_deg = [{x}, {y}, 0]\n" for x, y in starts)
    path = tmp_path / "t.toml"
    path.write_text(text)
    return path


def _open(path, robots=("pioneer",)) -> SimWorld:
    specs = [RobotSpec(name=f"r{i}", description=resolve_robot(r)) for i, r in enumerate(robots)]
    return SimWorld(load_world(str(path)), specs)


def test_a_start_inside_an_obstacle_names_the_entry_and_the_obstacle(tmp_path):
    path = _world(tmp_path, [(1.0, 1.0), (1.5, 3.1)])
    with pytest.raises(WorldFileError) as err:
        _open(path, ["epuck", "epuck"])
    assert str(err.value) == f"{path.resolve()}: starts.1: pose (1.5, 3.1) is inside obstacles.0"


def test_a_start_closer_to_a_wall_than_the_robots_radius(tmp_path):
    path = _world(tmp_path, [(3.2, 1.0)])
    with pytest.raises(WorldFileError, match=r"t\.toml: starts\.0: pose \(3\.2, 1\) is 0\.200 m from walls\.1,"
                                             r" closer than the radius of robot 'r0' \(0\.282 m\)"):
        _open(path)
    _open(path, ["epuck"])  # a 3.5 cm e-puck fits there
    _open(_world(tmp_path, [(3.4, 1.0)]))  # and a Pioneer 0.4 m from the wall


def test_drawn_obstacles_and_their_seed_are_named(tmp_path):
    extra = """
[random]
region_m = [3.5, 0.2, 5.8, 1.8]
clearance_m = 0.0
start_clearance_m = 0.05
obstacles = { count = [3, 3], size_m = [0.3, 0.3] }
"""
    path = _world(tmp_path, [(4.5, 1.0)], extra)
    # placement keeps drawn boxes clear of a fixed start by start_clearance_m only (here 5 cm)
    with pytest.raises(WorldFileError, match=r"starts\.0: pose \(4\.5, 1\) is .* from (random\.obstacles"
                                             r" \(box \d+ drawn with seed \d+\))"):
        for seed in range(50):
            SimWorld(load_world(str(path)), [RobotSpec(name="big", description=resolve_robot("pioneer"))],
                     seed=seed)


def test_aisd_refuses_the_world_with_one_line(tmp_path):
    path = _world(tmp_path, [(1.5, 3.0)])
    result = CliRunner().invoke(app, ["serve", "--listen", "tcp/127.0.0.1:1", "--world", str(path)])
    assert result.exit_code == 2
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert lines == [f"aisd: error: {path.resolve()}: starts.0: pose (1.5, 3) is inside obstacles.0"], result.stderr


def test_a_pioneer_does_not_fit_the_e_puck_maze():
    # E's starts are drawn from the seed with the e-puck's clearance: the first that a Pioneer
    # does not fit is refused, naming the draw.
    with pytest.raises(WorldFileError, match=r"E\.toml: random\.starts \(start 0 drawn with seed \d+\): .* closer"
                                             r" than the radius of robot 'p'"):
        for seed in range(20):
            SimWorld(load_world("E"), [RobotSpec(name="p", description=resolve_robot("pioneer"))], seed=seed)
