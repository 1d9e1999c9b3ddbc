"""The world engine: stepping, sampling, contacts, tasks, determinism, argument checks."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "drivers"))
from sim_worlds import box, data_of, engine, make_layout, room, run  # noqa: E402

from ais.drivers.base import messages  # noqa: E402
from ais.drivers.description import resolve_robot  # noqa: E402
from ais.proto.common import DeviceAddr, Interface  # noqa: E402
from ais.proto.position2d import Position2dCmd  # noqa: E402
from ais.proto.sim import TaskState  # noqa: E402
from ais.drivers.sim.engine import DEFAULT_PHYSICS_DT_S, Engine, RobotSlot  # noqa: E402

PIONEER = resolve_robot("pioneer")
EPUCK = resolve_robot("epuck")


def test_arguments_are_checked() -> None:
    lay = make_layout(room())
    with pytest.raises(ValueError, match="1 start pose"):
        Engine(lay, [RobotSlot("a", PIONEER), RobotSlot("b", PIONEER)], seed=1)
    with pytest.raises(ValueError, match="period_s"):
        Engine(lay, [RobotSlot("a", PIONEER)], seed=1, period_s=0.0)
    with pytest.raises(ValueError, match="must not exceed period_s"):
        Engine(lay, [RobotSlot("a", PIONEER)], seed=1, period_s=0.1, physics_dt_s=0.2)
    with pytest.raises(ValueError, match="seed"):
        Engine(lay, [RobotSlot("a", PIONEER)], seed=-3)
    with pytest.raises(ValueError, match="unique"):
        Engine(make_layout(room(), starts=[(1, 1, 0), (3, 3, 0)]),
               [RobotSlot("a", PIONEER), RobotSlot("a", PIONEER)], seed=1)
    with pytest.raises(ValueError, match="reserved"):
        Engine(lay, [RobotSlot("sim", PIONEER)], seed=1)
    eng = Engine(lay, [RobotSlot("a", PIONEER)], seed=1)
    with pytest.raises(ValueError, match="'ghost'"):
        eng.command("ghost", Position2dCmd(vx=0.1, va=0.0))


def test_attributes_devices_and_substeps() -> None:
    lay = make_layout(room(), starts=[(2, 2, 0), (5, 5, 0)])
    eng = Engine(lay, [RobotSlot("p", PIONEER), RobotSlot("e", EPUCK)], seed=9, period_s=0.1, physics_dt_s=0.03)
    assert eng.physics_dt_s == pytest.approx(0.025)  # 4 whole substeps per period
    assert (eng.seed, eng.period_s, eng.time_s, eng.seq) == (9, 0.1, 0.0, 0)
    assert list(eng.robots) == ["p", "e"]
    assert [str(d) for d in eng.devices()] == [
        "p/position2d/0", "p/sonar/0", "p/blobfinder/0", "e/position2d/0", "e/ir/0", "e/blobfinder/0"]
    assert eng.robots["e"].true_pose() == pytest.approx((5, 5, 0))
    assert Engine(lay, [], seed=1).physics_dt_s == DEFAULT_PHYSICS_DT_S


def test_sample_is_stamped_and_computed_once_per_step() -> None:
    eng = engine(make_layout(room()))
    first = eng.sample()
    assert set(first) == set(eng.devices())
    assert all(m.stamp.seq == 0 and m.stamp.time_s == 0.0 for m in messages(first).values())
    again = eng.sample({"time_s": 5.0, "seq": 50})  # the step's data is the first call's, stamp and all
    assert all(again[k] is first[k] for k in first)
    run(eng, 1.0)
    later = messages(eng.sample())
    assert all(m.stamp.seq == 10 and m.stamp.time_s == pytest.approx(1.0) for m in later.values())
    assert eng.time_s == pytest.approx(1.0) and eng.seq == 10
    eng.step()
    host = {"time_s": eng.time_s, "seq": eng.seq}
    assert all(body["stamp"] is host for _, body in eng.sample(host).values())  # the host's, as it is


def test_sliding_along_a_wall_counts_one_contact_and_a_new_hit_counts_again() -> None:
    eng = engine(make_layout(room(), starts=[(5.0, 8.0, math.radians(60))]))
    eng.command("r0", Position2dCmd(vx=0.4, va=0.0))
    run(eng, 12.0)  # hits the top wall at an angle and scrapes along it
    st = eng.task_states()["r0"]
    x, y, _ = eng.robots["r0"].true_pose()
    assert y > 9.6 and x > 7.0  # it slid along the wall
    assert st.contacts == 1
    eng.command("r0", Position2dCmd(vx=-0.3, va=0.0))
    run(eng, 2.0)
    eng.command("r0", Position2dCmd(vx=0.3, va=0.0))
    run(eng, 3.0)
    assert eng.task_states()["r0"].contacts == 2


def test_robots_collide_with_each_other() -> None:
    lay = make_layout(room(), starts=[(4.0, 5.0, 0.0), (6.0, 5.0, math.pi)])
    eng = engine(lay, n=2)
    eng.command("r0", Position2dCmd(vx=0.3, va=0.0))
    eng.command("r1", Position2dCmd(vx=0.3, va=0.0))
    run(eng, 5.0)
    x0 = eng.robots["r0"].true_pose()[0]
    x1 = eng.robots["r1"].true_pose()[0]
    assert x1 - x0 == pytest.approx(0.36, abs=0.01)  # front to front, neither passes through
    st = eng.task_states()
    assert st["r0"].contacts == 1 and st["r1"].contacts == 1
    assert data_of(eng, "r0", Interface.POSITION2D).stall


def trace(seed: int, steps: int = 60):
    lay = make_layout(room() + box(7.0, 5.0, 0.5), wheel_slip=0.05, starts=[(3.0, 5.0, 0.2)])
    eng = engine(lay, seed=seed)
    eng.command("r0", Position2dCmd(vx=0.4, va=0.1))
    out = []
    for _ in range(steps):
        eng.step()
        d = messages(eng.sample())
        out.append((eng.robots["r0"].true_pose(), tuple(d[DeviceAddr(robot="r0", interface=Interface.SONAR,
                                                                       index=0)].ranges)))
    return out


def test_same_seed_same_trace_other_seed_other_noise() -> None:
    a, b, c = trace(11), trace(11), trace(12)
    assert a == b
    assert [p for p, _ in a] != [p for p, _ in c]
    assert a[0][1] != c[0][1]


def test_reach_zone_completes_once_with_its_time() -> None:
    lay = make_layout(room(), zone=(6.0, 4.0, 7.0, 6.0), starts=[(5.0, 5.0, 0.0)])
    eng = engine(lay)
    assert eng.task_states()["r0"].complete is False
    eng.command("r0", Position2dCmd(vx=0.5, va=0.0))
    run(eng, 3.0)
    st = eng.task_states()["r0"]
    assert isinstance(st, TaskState) and st.complete
    assert st.complete_time_s == pytest.approx(2.1, abs=0.051)  # 1 m at 0.5 m/s, plus servo lag
    run(eng, 5.0)  # out of the zone again: stays complete, time kept
    st2 = eng.task_states()["r0"]
    assert st2.complete and st2.complete_time_s == st.complete_time_s
    assert st2.pose.x > 7.0 and st2.distance_m == pytest.approx(st2.pose.x - 5.0, abs=1e-6)


def test_reach_block_uses_the_body_distance() -> None:
    blk = box(7.0, 5.0, 0.2)
    lay = make_layout(room() + blk, task_kind="reach_block", zone=None, block_center=(7.0, 5.0),
                      block_reach_m=0.25, starts=[(5.0, 5.0, 0.0)])
    eng = engine(lay)
    eng.command("r0", Position2dCmd(vx=0.3, va=0.0))
    for _ in range(100):
        eng.step()
        if eng.task_states()["r0"].complete:
            break
    st = eng.task_states()["r0"]
    assert st.complete
    # the front of the body (x + 0.18) comes within 0.25 m of the block centre
    assert 7.0 - 0.25 - 0.18 <= st.pose.x <= 7.0 - 0.25 - 0.18 + 0.031  # first step in reach
    assert st.complete_time_s == pytest.approx(eng.time_s)


def test_close_removes_the_bodies() -> None:
    eng = engine(make_layout(room()))
    n = len(eng.space.bodies)
    eng.close()
    assert len(eng.space.bodies) < n and eng.robots == {}


# B1's signs are in sight from its starts; E's seed 4 start sees one after the drive below.
@pytest.mark.parametrize("world, platform, seed, sees_blobs", [("B1", "pioneer", 3, True), ("E", "epuck", 4, True),
                                                               ("W4", "pioneer", 3, False)])
def test_packed_bodies_are_byte_for_byte_the_encoded_models(world: str, platform: str, seed: int,
                                                            sees_blobs: bool) -> None:
    # The server packs the engine's bodies without building models; a body whose field
    # order, names or types (an int where the model has a float, a numpy scalar) differ
    # from the model's dump gives other bytes than encode() and fails here.
    from ais.proto import encode
    from ais.proto.codec import pack
    from ais.proto.position2d import MotorState
    from ais.proto.sim import Clock, clock_payload
    from ais.drivers.sim.layout_builder import build_layout
    from ais.drivers.sim.world_schema import load_world

    eng = Engine(build_layout(load_world(world), seed), [RobotSlot("r", resolve_robot(platform))], seed=seed)
    seen = {"blobs": 0, "complete_none": 0}
    cmds = [Position2dCmd(vx=0.3, va=0.0)] * 60 + [Position2dCmd(vx=0.0, va=1.0)] * 20 + [
        Position2dCmd(vx=0.2, va=0.0, state=MotorState.OFF)] * 5 + [Position2dCmd(vx=-0.1, va=-0.4)] * 30
    for k, cmd in enumerate(cmds):
        eng.command("r", cmd)
        eng.step()
        bodies = eng.sample()
        models = messages(bodies)
        assert set(bodies) == set(models) == set(eng.devices())
        for addr, (cls, body) in bodies.items():
            assert type(models[addr]) is cls
            assert pack(cls, body) == encode(models[addr]), f"step {k}, {addr}"
            seen["blobs"] += len(body.get("blobs", ()))
        tasks = eng.task_bodies()
        control = {"r/position2d/0": "c0ffee"} if k % 2 else {}
        assert clock_payload(eng.time_s, eng.seq, k + 1, tasks, control) == encode(
            Clock(time_s=eng.time_s, seq=eng.seq, step_id=k + 1, tasks=eng.task_states(), control=control))
        assert clock_payload(eng.time_s, eng.seq, k + 1, tasks, {}, "refused") == encode(
            Clock(time_s=eng.time_s, seq=eng.seq, step_id=k + 1, tasks=eng.task_states(), refused="refused"))
        seen["complete_none"] += tasks["r"]["complete_time_s"] is None
    assert (seen["blobs"] > 0) is sees_blobs and seen["complete_none"] == len(cmds)


def test_a_driver_that_builds_models_samples_them_as_bodies() -> None:
    # A driver may build models and give them as samples (as_data); the host packs the dumps.
    from ais.drivers.base import HostedDriver, as_data
    from ais.proto import encode
    from ais.proto.codec import pack
    from ais.proto.common import Stamp
    from ais.proto.position2d import Position2dData

    addr = DeviceAddr(robot="hw", interface=Interface.POSITION2D, index=0)

    class ModelsOnly(HostedDriver):
        robots = period_s = command_type = command = requests = None  # type: ignore[assignment]

        def sample(self, stamp: dict) -> dict:
            return {addr: as_data(Position2dData(stamp=Stamp(**stamp), px=1, py=2.5, pa=0.1, vx=0, va=0.2,
                                                 stall=False))}

    stamp = {"time_s": 1.5, "seq": 15}
    ((got, (cls, body)),) = ModelsOnly().sample(stamp).items()
    assert got == addr and cls is Position2dData and body["stamp"] == stamp
    assert pack(cls, body) == encode(messages(ModelsOnly().sample(stamp))[addr])
