"""The simulated differential drive: motion, odometry, clamping, motors, stall, slip."""

from __future__ import annotations

import dataclasses

import math

import numpy as np
import pytest
from sim_worlds import data_of, engine, make_layout, run

from ais.drivers.base import RobotSpec, available_drivers, load_driver
from ais.drivers.sim.robot import SimContext, make_robot
from ais.drivers.description import resolve_robot
from ais.proto.common import DeviceAddr, Interface, Pose2d
from ais.proto.position2d import MotorState, Position2dCmd, Position2dGeom

POS = Interface.POSITION2D


def open_area(start=(5.0, 5.0, 0.3), **kw):
    """A layout with one far-away segment: nothing to bump into."""
    return make_layout([(0.0, 0.0, 0.1, 0.0)], starts=[start], **kw)


@pytest.mark.parametrize("platform", ["pioneer", "epuck"])
def test_forward_moves_v_times_t(platform: str) -> None:
    eng = engine(open_area(), platform)
    v = 0.1
    eng.command("r0", Position2dCmd(vx=v, va=0.0))
    run(eng, 5.0)
    pos = data_of(eng, "r0", POS)
    t = 5.0 - eng.physics_dt_s  # a command acts from the next physics substep on
    # odometry starts at the origin, heading along its own x axis
    assert pos.px == pytest.approx(v * t, abs=1e-9)
    assert pos.py == pytest.approx(0.0, abs=1e-6) and pos.pa == pytest.approx(0.0, abs=1e-6)
    assert pos.vx == pytest.approx(v) and pos.va == 0.0 and not pos.stall
    x, y, a = eng.robots["r0"].true_pose()
    assert math.hypot(x - 5.0, y - 5.0) == pytest.approx(v * t, abs=1e-6)
    assert math.atan2(y - 5.0, x - 5.0) == pytest.approx(0.3, abs=1e-3)
    assert a == pytest.approx(0.3, abs=1e-6)
    assert eng.task_states()["r0"].distance_m == pytest.approx(math.hypot(x - 5.0, y - 5.0), rel=1e-6)


@pytest.mark.parametrize("platform", ["pioneer", "epuck"])
def test_turn_turns_w_times_t(platform: str) -> None:
    eng = engine(open_area(), platform)
    eng.command("r0", Position2dCmd(vx=0.0, va=0.5))
    run(eng, 2.0)
    pos = data_of(eng, "r0", POS)
    t = 2.0 - eng.physics_dt_s
    assert pos.pa == pytest.approx(0.5 * t, abs=1e-9)
    x, y, a = eng.robots["r0"].true_pose()
    assert a - 0.3 == pytest.approx(0.5 * t, abs=1e-6)
    assert math.hypot(x - 5.0, y - 5.0) < 1e-3  # turns on the spot


def test_arc_matches_odometry_without_slip() -> None:
    eng = engine(open_area(start=(5.0, 5.0, 0.0)))
    eng.command("r0", Position2dCmd(vx=0.3, va=0.4))
    run(eng, 3.0)
    pos = data_of(eng, "r0", POS)
    x, y, a = eng.robots["r0"].true_pose()
    assert (pos.px, pos.py, pos.pa) == pytest.approx((x - 5.0, y - 5.0, a), abs=1e-6)
    # and both follow the arc of radius v / w
    rad, th = 0.3 / 0.4, pos.pa
    assert (pos.px, pos.py) == pytest.approx((rad * math.sin(th), rad * (1 - math.cos(th))), abs=1e-3)


def test_commands_are_clamped_to_the_platform_bounds() -> None:
    eng = engine(open_area())
    eng.command("r0", Position2dCmd(vx=5.0, va=-10.0))
    run(eng, 0.5)
    pos = data_of(eng, "r0", POS)
    assert pos.vx == pytest.approx(0.5) and pos.va == pytest.approx(-math.pi / 2)
    eng.command("r0", Position2dCmd(vx=-5.0, va=0.0))
    eng.step()
    assert data_of(eng, "r0", POS).vx == pytest.approx(-0.5)


def test_motors_off_means_no_motion() -> None:
    eng = engine(open_area())
    eng.command("r0", Position2dCmd(vx=0.3, va=0.5, state=MotorState.OFF))
    run(eng, 1.0)
    assert eng.robots["r0"].true_pose() == pytest.approx((5.0, 5.0, 0.3), abs=1e-9)
    pos = data_of(eng, "r0", POS)
    assert (pos.px, pos.py, pos.pa, pos.vx) == (0.0, 0.0, 0.0, 0.0)
    # moving, then the motor-power request stops it and clears the set-point
    eng.command("r0", Position2dCmd(vx=0.3, va=0.0))
    run(eng, 1.0)
    moved = eng.robots["r0"].true_pose()
    assert moved[0] > 5.2
    eng.robots["r0"].set_motor_power(False)
    run(eng, 0.2)  # one substep of servo lag, then still
    still = eng.robots["r0"].true_pose()
    run(eng, 1.0)
    assert eng.robots["r0"].true_pose() == pytest.approx(still, abs=1e-9)
    eng.robots["r0"].set_motor_power(True)
    run(eng, 1.0)
    assert eng.robots["r0"].true_pose() == pytest.approx(still, abs=1e-9)


def test_set_odometry_offsets_the_odometric_pose() -> None:
    eng = engine(open_area())
    eng.robots["r0"].set_odometry(Pose2d(x=1.0, y=2.0, yaw=math.pi / 2))
    eng.command("r0", Position2dCmd(vx=0.2, va=0.0))
    run(eng, 2.0)
    pos = data_of(eng, "r0", POS)
    t = 2.0 - eng.physics_dt_s
    assert (pos.px, pos.py, pos.pa) == pytest.approx((1.0, 2.0 + 0.2 * t, math.pi / 2), abs=1e-9)


def test_stall_when_driving_into_a_wall() -> None:
    lay = make_layout([(6.0, 3.0, 6.0, 7.0)], starts=[(5.0, 5.0, 0.0)])
    eng = engine(lay)
    eng.command("r0", Position2dCmd(vx=0.4, va=0.0))
    stalls = []
    for _ in range(60):
        eng.step()
        stalls.append(data_of(eng, "r0", POS).stall)
    # 0.82 m to go at 0.4 m/s: free for ~2 s, then blocked
    assert not any(stalls[:15]) and all(stalls[-30:])
    x, _, _ = eng.robots["r0"].true_pose()
    assert x == pytest.approx(6.0 - 0.18, abs=0.003)  # front of the body at the wall
    assert data_of(eng, "r0", POS).px > 1.5  # odometry keeps counting the spinning wheels
    eng.command("r0", Position2dCmd(vx=-0.2, va=0.0))
    run(eng, 0.5)
    assert not data_of(eng, "r0", POS).stall


def test_wheel_slip_makes_odometry_drift() -> None:
    lay = open_area(start=(5.0, 5.0, 0.0), wheel_slip=0.1)
    eng = engine(lay)
    eng.command("r0", Position2dCmd(vx=0.3, va=0.2))
    run(eng, 10.0)
    pos = data_of(eng, "r0", POS)
    x, y, a = eng.robots["r0"].true_pose()
    err = math.hypot(pos.px - (x - 5.0), pos.py - (y - 5.0))
    assert 0.002 < err < 0.5


def test_geometry_and_devices() -> None:
    eng = engine(open_area())
    r = eng.robots["r0"]
    names = [str(d) for d in r.devices]
    assert names == ["r0/position2d/0", "r0/sonar/0", "r0/blobfinder/0"]
    g = r.geom(DeviceAddr(robot="r0", interface=POS, index=0))
    assert isinstance(g, Position2dGeom)
    assert (g.size_x, g.size_y, g.size_z) == pytest.approx((0.44, 0.38, 0.22))
    assert (g.pose.x, g.pose.y, g.pose.yaw) == pytest.approx((-0.04, 0.0, 0.0))  # Stage's 4 cm offset
    assert (g.wheel_radius_m, g.axle_m, g.max_speed_mps) == (0.095, 0.33, 0.5)
    assert g.max_yaw_rate_radps == pytest.approx(math.pi / 2)
    with pytest.raises(ValueError, match="no device"):
        r.geom(DeviceAddr(robot="r0", interface=Interface.IR, index=0))
    with pytest.raises(ValueError, match="no geometry"):
        r.geom(DeviceAddr(robot="r0", interface=Interface.BLOBFINDER, index=0))


def test_driver_entry_point_and_bad_options() -> None:
    assert "sim" in available_drivers()
    drv = load_driver("sim")
    assert drv.name == "sim" and drv.owns_world
    spec = RobotSpec("e", resolve_robot("epuck"))
    with pytest.raises(ValueError, match="needs a world"):
        drv.open([spec], world=None)
    with pytest.raises(ValueError, match="unknown option"):
        drv.open([spec], world="E", options={"device": "/dev/null"})
    world = drv.open([spec], world="E", seed=2)
    try:
        assert world.world_name == "E" and world.seed == 2 and [r.name for r in world.robots] == ["e"]
    finally:
        world.close()
    eng = engine(open_area())
    ctx = SimContext(space=eng.space, scene=eng.scene, rng=np.random.default_rng(0),
                     start=(1.0, 1.0, 0.0), physics_dt_s=eng.physics_dt_s)
    with pytest.raises(ValueError, match="unknown key 'colour'"):
        make_robot(resolve_robot("epuck"), "e", ctx, {"colour": 1})
    with pytest.raises(TypeError, match="body_rgb"):
        make_robot(resolve_robot("epuck"), "e", ctx, {"body_rgb": "red"})
    with pytest.raises(ValueError, match="start pose"):
        make_robot(resolve_robot("epuck"), "e", dataclasses.replace(ctx, start=(1.0, float("nan"), 0.0)))


def test_odometry_error_is_a_constant_factor_drawn_per_robot() -> None:
    # MobileSim's odom_error (random_init): distance and turn factors 1 + e, e uniform in +-E
    base = resolve_robot("pioneer")
    E = 0.05
    drive = base.drive.model_copy(update={"odometry_error": base.drive.odometry_error.model_copy(
        update={"linear": E, "angular": E})})
    desc = base.model_copy(update={"drive": drive})
    factors = set()
    for seed in range(6):
        eng = engine(open_area(start=(5.0, 5.0, 0.0)), desc, seed=seed)
        eng.command("r0", Position2dCmd(vx=0.3, va=0.0))
        run(eng, 4.0)
        pos = data_of(eng, "r0", POS)
        x, _, _ = eng.robots["r0"].true_pose()
        ratio = pos.px / (x - 5.0)
        e_lin, e_ang = eng.robots["r0"].odometry_error
        assert ratio == pytest.approx(1.0 + e_lin, abs=1e-6) and abs(e_lin) <= E and abs(e_ang) <= E
        eng.command("r0", Position2dCmd(vx=0.0, va=0.5))
        a0 = eng.robots["r0"].true_pose()[2]
        p0 = data_of(eng, "r0", POS).pa
        run(eng, 1.0)
        turned_odo = data_of(eng, "r0", POS).pa - p0
        turned = eng.robots["r0"].true_pose()[2] - a0
        assert turned_odo == pytest.approx(turned * (1.0 + e_ang), rel=1e-3)
        factors.add(round(e_lin, 9))
    assert len(factors) == 6  # one draw per robot, from its seed


def test_a_robot_with_its_own_noise_model_takes_no_world_slip() -> None:
    # pioneer-real carries MobileSim's odometry error and sonar noise (world_noise = false):
    # a world's 10 % wheel slip does not move it off its commanded path
    real = resolve_robot("pioneer-real")
    assert not real.world_noise and real.drive.odometry_error.linear == 0.0075
    eng = engine(open_area(start=(5.0, 5.0, 0.0), wheel_slip=0.1), real)
    eng.command("r0", Position2dCmd(vx=0.3, va=0.0))
    run(eng, 5.0)
    x, y, a = eng.robots["r0"].true_pose()
    assert y == pytest.approx(5.0, abs=1e-6) and a == pytest.approx(0.0, abs=1e-6)
    assert x - 5.0 == pytest.approx(0.3 * (5.0 - eng.physics_dt_s), abs=1e-6)
