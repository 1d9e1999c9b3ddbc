"""Sonar cones and IR lookup tables against walls at known distances."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sim_worlds import SEG_MARKER, data_of, engine, make_layout

from ais.drivers.description import resolve_robot
from ais.proto.common import DeviceAddr, Interface
from ais.proto.ir import IrData
from ais.proto.ranger import RangerGeom
from ais.proto.sonar import SonarData

SONAR = Interface.SONAR
IR = Interface.IR
PIONEER = resolve_robot("pioneer")
EPUCK = resolve_robot("epuck")


def wall_facing(sensor: tuple[float, float, float], dist: float, half: float,
                robot=(5.0, 5.0, 0.0)) -> tuple[float, float, float, float]:
    """A wall perpendicular to a sensor's axis, dist in front of it (sensor pose in deg)."""
    rx, ry, ra = robot
    sx, sy, syaw = sensor
    ox = rx + sx * math.cos(ra) - sy * math.sin(ra)
    oy = ry + sx * math.sin(ra) + sy * math.cos(ra)
    a = ra + math.radians(syaw)
    cx, cy = ox + dist * math.cos(a), oy + dist * math.sin(a)
    nx, ny = -math.sin(a), math.cos(a)
    return (cx - half * nx, cy - half * ny, cx + half * nx, cy + half * ny)


def test_sonar_reads_a_wall_at_a_known_distance() -> None:
    # straight ahead, between sonars 3 (+10 deg) and 4 (-10 deg)
    lay = make_layout([(7.0, 3.0, 7.0, 7.0)], range_noise_scale=0.0)
    s = data_of(engine(lay), "r0", SONAR)
    assert isinstance(s, SonarData) and len(s.ranges) == 16
    # the cone's ray nearest the normal is 10 - 7.5 = 2.5 deg off
    expect = (7.0 - 5.17) / math.cos(math.radians(2.5))
    assert s.ranges[3] == pytest.approx(expect, abs=1e-6)
    assert s.ranges[4] == pytest.approx(expect, abs=1e-6)
    assert all(r == 5.0 for r in s.ranges[8:])  # the rear sees nothing within 5 m


def test_sonar_noise_follows_stage_model() -> None:
    lay = make_layout([(7.0, 3.0, 7.0, 7.0)], range_noise_scale=2.0)
    eng = engine(lay)
    r = eng.robots["r0"]
    reads = []
    for k in range(400):
        reads.append(r.sample({"time_s": 0.0, "seq": k})[DeviceAddr(robot="r0", interface=SONAR, index=0)][1]["ranges"][3])
    true = (7.0 - 5.17) / math.cos(math.radians(2.5))
    sd = (0.005 + 0.01 * true) * 2.0
    assert np.mean(reads) == pytest.approx(true, abs=4 * sd / math.sqrt(400))
    assert np.std(reads) == pytest.approx(sd, rel=0.15)


@pytest.mark.parametrize("i", range(16))
def test_each_pioneer_sonar_points_where_its_pose_says(i: int) -> None:
    pose = PIONEER.rangers[0].poses_m_deg[i]
    lay = make_layout([wall_facing(pose, 1.0, 0.05)], range_noise_scale=0.0)
    s = data_of(engine(lay), "r0", SONAR)
    assert s.ranges[i] == pytest.approx(1.0, abs=1e-6)
    others = [r for j, r in enumerate(s.ranges) if j != i]
    assert min(others) == 5.0


def test_wall_on_the_left_is_seen_by_0_and_15_not_by_the_right() -> None:
    lay = make_layout([(3.0, 5.6, 7.0, 5.6)], range_noise_scale=0.0)
    s = data_of(engine(lay), "r0", SONAR)
    assert s.ranges[0] == pytest.approx(0.6 - 0.13, abs=1e-6)
    assert s.ranges[15] == pytest.approx(0.6 - 0.13, abs=1e-6)
    assert all(s.ranges[j] == 5.0 for j in range(4, 10))
    assert min(s.ranges[0], s.ranges[15]) < min(s.ranges[1:4] + s.ranges[12:15])


def test_sonar_geometry_request() -> None:
    eng = engine(make_layout([(0, 0, 0.1, 0)]))
    g = eng.robots["r0"].geom(DeviceAddr(robot="r0", interface=SONAR, index=0))
    assert isinstance(g, RangerGeom) and len(g.poses) == 16
    assert g.poses[11].x == -0.25 and g.poses[11].yaw == pytest.approx(math.radians(-170))
    assert (g.min_range_m, g.max_range_m) == (0.0, 5.0) and g.fov_rad == pytest.approx(math.radians(15))


def test_rangers_ignore_markers_but_see_other_robots() -> None:
    marker = (7.0, 3.0, 7.0, 7.0)
    lay = make_layout([marker], kinds=[SEG_MARKER], range_noise_scale=0.0,
                      starts=[(5.0, 5.0, 0.0), (6.5, 5.0, math.pi)])
    eng = engine(lay, n=2)
    s = data_of(eng, "r0", SONAR)
    # r1 faces r0; its front edge (x = 0.18 forward) is at 6.5 - 0.18 = 6.32
    expect = (6.32 - 5.17) / math.cos(math.radians(2.5))
    assert s.ranges[3] == pytest.approx(expect, abs=1e-6)
    # without r1, the marker alone is invisible to sonar
    lone = engine(make_layout([marker], kinds=[SEG_MARKER], range_noise_scale=0.0))
    assert max(data_of(lone, "r0", SONAR).ranges) == 5.0 and min(data_of(lone, "r0", SONAR).ranges) == 5.0


def lookup(d: float) -> tuple[float, float]:
    """Raw value and noise sd the e-puck table gives at distance d."""
    tab = EPUCK.rangers[0].lookup
    ds = [p.distance_m for p in tab]
    raw = float(np.interp(d, ds, [p.raw for p in tab]))
    frac = float(np.interp(d, ds, [p.noise_frac for p in tab]))
    return raw, frac * raw


@pytest.mark.parametrize("d", [0.006, 0.01, 0.0125, 0.02, 0.03, 0.045, 0.06, 0.069, 0.1])
def test_epuck_ir_follows_the_lookup_table(d: float) -> None:
    ps2 = EPUCK.rangers[0].poses_m_deg[2]  # right side, facing -90 deg
    lay = make_layout([wall_facing(ps2, d, 0.004)])
    ir = data_of(engine(lay, "epuck"), "r0", IR)
    assert isinstance(ir, IrData) and len(ir.raw) == 8
    raw, sd = lookup(d)
    assert abs(ir.raw[2] - raw) <= 5 * sd + 1e-9
    assert ir.ranges[2] == pytest.approx(min(d, 0.07), abs=1e-9)
    others = [ir.raw[j] for j in range(8) if j != 2]
    last, last_sd = lookup(1.0)
    assert all(abs(v - last) <= 5 * last_sd for v in others)  # nothing else in reach


def test_epuck_ir_is_higher_when_closer_and_noise_matches_the_table() -> None:
    ps7 = EPUCK.rangers[0].poses_m_deg[7]
    means = []
    for d in (0.008, 0.015, 0.03, 0.05):
        eng = engine(make_layout([wall_facing(ps7, d, 0.004)]), "epuck")
        r = eng.robots["r0"]
        reads = [r.sample({"time_s": 0.0, "seq": k})[DeviceAddr(robot="r0", interface=IR, index=0)][1]["raw"][7]
                 for k in range(300)]
        raw, sd = lookup(d)
        assert np.mean(reads) == pytest.approx(raw, abs=5 * sd / math.sqrt(300) + 1e-6)
        assert np.std(reads) == pytest.approx(sd, rel=0.2)
        means.append(np.mean(reads))
    assert means == sorted(means, reverse=True)


def test_a_sensor_pushed_just_past_a_wall_reads_it_at_zero() -> None:
    # The body overlaps the wall by 1.5 cm, as it can for a physics step at full speed:
    # sonars 3 and 4 (0.17 m forward) sit 5 mm beyond the wall line, yet still see it.
    lay = make_layout([(6.0, 3.0, 6.0, 7.0), (5.57, 3.0, 5.57, 7.0)],
                      starts=[(5.835, 5.0, 0.0)], range_noise_scale=0.0)
    s = data_of(engine(lay), "r0", SONAR)
    assert s.ranges[3] == 0.0 and s.ranges[4] == 0.0
    # the rear is 5 mm clear of the other wall: its sonars read it normally
    assert s.ranges[11] == pytest.approx(0.015 / math.cos(math.radians(2.5)), abs=1e-9)
    # e-puck: ps0 and ps7 (30 mm forward) 2 mm past the wall read the table's 0 m row
    lay = make_layout([(6.0, 4.0, 6.0, 6.0)], starts=[(5.972, 5.0, 0.0)])
    ir = data_of(engine(lay, "epuck"), "r0", IR)
    assert ir.ranges[0] == 0.0 and ir.ranges[7] == 0.0
    assert ir.raw[0] > 4000 and ir.raw[7] > 4000


def test_pioneer_real_sonar_noise_is_mobilesims_uniform_half_millimetre() -> None:
    # pioneer-real: MobileSim's uniform +-0.5 mm, and a world's noise multiplier is not applied
    real = resolve_robot("pioneer-real")
    lay = make_layout([(7.0, 3.0, 7.0, 7.0)], range_noise_scale=2.5)
    r = engine(lay, real).robots["r0"]
    addr = DeviceAddr(robot="r0", interface=SONAR, index=0)
    reads = np.array([r.sample({"time_s": 0.0, "seq": k})[addr][1]["ranges"][3] for k in range(2000)])
    true = (7.0 - 5.17) / math.cos(math.radians(2.5))
    err = reads - true
    assert np.abs(err).max() <= 0.0005 + 1e-12
    assert np.abs(err).max() > 0.00045  # it reaches the edges: uniform, not Gaussian of the same sd
    assert np.std(err) == pytest.approx(0.0005 / math.sqrt(3.0), rel=0.08)
    # a uniform's quartiles are at -+ half of its half-width
    assert np.percentile(err, [25, 75]) == pytest.approx([-0.00025, 0.00025], abs=0.00004)
    # nothing reads nearer than the real sonar's 15 cm: a wall at 5 cm of sonar 3
    near = make_layout([wall_facing(tuple(real.rangers[0].poses_m_deg[3]), 0.05, 0.3)], range_noise_scale=0.0)
    assert data_of(engine(near, real), "r0", SONAR).ranges[3] == pytest.approx(0.15)


def test_uniform_and_gaussian_range_noise_cannot_be_combined() -> None:
    from ais.drivers.description import NoiseSpec

    with pytest.raises(ValueError, match="range_uniform_m .* cannot be combined"):
        NoiseSpec(range_uniform_m=0.001, range_const_m=0.005)
