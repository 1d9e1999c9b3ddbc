"""Lockstep over the wire: proxies drive a simulated Pioneer served by an in-process node."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import zenoh

from ais.client import BlobfinderProxy, PlayerClient, Position2dProxy, SonarProxy
from ais.client.errors import RequestFailed
from ais.drivers.description import resolve_robot
from ais.proto import Ack, DeviceAddr, Interface, decode
from ais.proto.position2d import GeomReq
from ais.proto.ranger import RangerGeom
from ais.proto.sim import Clock, Frame, TaskState, TimeMode


BASE = DeviceAddr(robot="pioneer", interface=Interface.POSITION2D, index=0)


@pytest.fixture
def client(node):
    with PlayerClient(node.endpoints[0], timeout_s=10.0) as c:
        c.take_control(BASE)  # a lockstep world is stepped by the client holding control
        c.reset(seed=0)
        yield c


def test_connect_reports_the_world(node, client):
    info = client.world_info()
    assert client.lockstep and info.mode is TimeMode.LOCKSTEP
    assert info.world == "B1" and info.period_s == pytest.approx(0.1)
    assert [r.name for r in info.robots] == ["pioneer"]
    assert info.robots[0].platform == "pioneer" and info.robots[0].driver == "sim"


def test_devices_lists_the_robots_devices(node, client):
    devices = client.devices()
    want = {
        DeviceAddr(robot="pioneer", interface=Interface.POSITION2D, index=0),
        DeviceAddr(robot="pioneer", interface=Interface.SONAR, index=0),
        DeviceAddr(robot="pioneer", interface=Interface.BLOBFINDER, index=0),
    }
    assert set(devices) == want
    assert set(client.world_info().robots[0].devices) == want


def test_drive_forward_moves_about_v_times_t(client):
    pos = Position2dProxy(client, robot="pioneer")
    v, n = 0.3, 20
    assert client.seq == 0 and pos.x == 0.0 and pos.y == 0.0
    for _ in range(n):
        pos.set_speed(v, 0.0)
        client.read()
    t = n * client.period_s
    assert client.seq == n
    assert client.time_s == pytest.approx(t)
    dist = math.hypot(pos.x, pos.y)
    assert 0.7 * v * t < dist <= v * t + 1e-6, (pos.x, pos.y)
    assert abs(pos.yaw) < 0.05
    assert pos.xspeed == pytest.approx(v, rel=0.1)
    assert not pos.stall


def test_command_before_step_applies_in_that_step(client):
    pos = Position2dProxy(client, robot="pioneer")
    pos.set_speed(0.0, 0.5)
    client.read()
    assert pos.yawspeed > 0.0  # the set-point sent before read() drove this step


def _recv(sub, timeout_s: float = 5.0) -> bytes:
    deadline = time.monotonic() + timeout_s
    while (sample := sub.try_recv()) is None:
        assert time.monotonic() < deadline, "no sample"
        time.sleep(0.001)
    return sample.payload.to_bytes()


def test_a_frame_carries_the_bytes_of_every_data_key_and_the_tick(node, client):
    """What PlayerClient reads (sim/frame) is byte for byte what the device keys carry."""
    session, keys = client._session, client.keys  # a second subscriber in the same session
    subs = {str(a): session.declare_subscriber(keys.data(a), zenoh.handlers.FifoChannel(8)) for a in client.devices()}
    subs["clock"] = session.declare_subscriber(keys.sim_clock, zenoh.handlers.FifoChannel(8))
    frames = session.declare_subscriber(keys.sim_frame, zenoh.handlers.FifoChannel(8))
    try:
        time.sleep(0.3)  # let the subscriptions reach the server
        client.read()
        frame = decode(_recv(frames), Frame)
        got = {k: _recv(sub) for k, sub in subs.items()}
        assert set(frame.data) == set(got) - {"clock"}
        for path, payload in frame.data.items():
            assert payload == got[path], path
        assert frame.clock == got["clock"] and decode(frame.clock, Clock).seq == client.seq
    finally:
        for sub in (*subs.values(), frames):
            sub.undeclare()


def test_geometry_matches_the_robot_description(client):
    desc = resolve_robot("pioneer")
    geom = Position2dProxy(client, robot="pioneer").request_geom()
    assert geom.wheel_radius_m == pytest.approx(desc.drive.wheel_radius_m)
    assert geom.axle_m == pytest.approx(desc.drive.axle_m)
    assert geom.max_speed_mps == pytest.approx(desc.drive.max_speed_mps)
    assert geom.max_yaw_rate_radps == pytest.approx(math.radians(90.0))
    assert (geom.size_x, geom.size_y) == pytest.approx(desc.body.size_m)
    sonar = SonarProxy(client, robot="pioneer")
    spec = desc.rangers[0]
    assert sonar.count == len(sonar) == 16
    got = [(p.x, p.y, p.yaw) for p in sonar.poses]
    want = [(x, y, math.radians(a)) for x, y, a in spec.poses_m_deg]
    assert np.allclose(got, want)
    g = sonar.request_geom()
    assert g.max_range_m == pytest.approx(spec.max_range_m) and g.fov_rad == pytest.approx(spec.fov_rad)


def test_sensor_data_after_read(client):
    sonar = SonarProxy(client, robot="pioneer")
    blob = BlobfinderProxy(client, robot="pioneer")
    client.read()
    assert sonar.ranges.shape == (16,) and sonar.ranges.dtype == np.float64
    assert np.all((sonar.ranges >= 0) & (sonar.ranges <= 5.0))
    assert sonar[3] == sonar.ranges[3]
    assert sonar.stamp.seq == client.seq
    assert (blob.width, blob.height) == (80, 60)
    assert blob.count == len(blob.blobs) == len(blob)
    task = client.task_state("pioneer")
    assert isinstance(task, TaskState) and not task.complete
    assert client.task_state("nobody") is None


def test_odometry_requests(client):
    pos = Position2dProxy(client, robot="pioneer")
    pos.set_odometry(1.0, 2.0, 0.5)
    client.read()
    assert (pos.x, pos.y, pos.yaw) == pytest.approx((1.0, 2.0, 0.5), abs=1e-6)
    pos.reset_odometry()
    client.read()
    assert (pos.x, pos.y, pos.yaw) == pytest.approx((0.0, 0.0, 0.0), abs=1e-6)


def test_motor_power_off_holds_the_robot(client):
    pos = Position2dProxy(client, robot="pioneer")
    pos.set_motor_enable(False)
    for _ in range(5):
        pos.set_speed(0.4, 0.0)
        client.read()
    assert math.hypot(pos.x, pos.y) < 1e-3
    pos.set_motor_enable(True)
    for _ in range(5):
        pos.set_speed(0.4, 0.0)
        client.read()
    assert math.hypot(pos.x, pos.y) > 0.05


def _trace(client: PlayerClient, seed: int) -> list[tuple[float, ...]]:
    client.reset(seed=seed)
    pos = Position2dProxy(client, robot="pioneer")
    sonar = SonarProxy(client, robot="pioneer")
    out = []
    for k in range(40):
        pos.set_speed(0.4, 0.6 * math.sin(0.2 * k))
        client.read()
        task = client.task_state("pioneer")
        out.append((pos.x, pos.y, pos.yaw, task.pose.x, task.pose.y, *sonar.ranges))
    return out


def test_reset_with_seed_repeats_the_trace(client):
    a = _trace(client, 7)
    b = _trace(client, 7)
    assert a == b
    assert client.world_info().seed == 7
    assert a[-1][:3] != a[0][:3]  # it did move


def test_bad_request_payload_gets_a_failed_ack(node, client):
    pos_addr = DeviceAddr(robot="pioneer", interface=Interface.POSITION2D, index=0)
    key = client.keys.req(pos_addr, "geom")  # open to anybody: no grant needed
    errors = node.stats.decode_errors
    replies = client._session.get(key, payload=b"\x00not an envelope", timeout=5.0)
    payloads = [r.ok.payload.to_bytes() for r in replies if r.ok is not None]
    assert len(payloads) == 1
    ack = decode(payloads[0], Ack)
    assert not ack.ok and "req/geom" in ack.error and "msgpack" in ack.error
    # A well-formed message of the wrong type is refused the same way, raising RequestFailed.
    sonar_geom = client.keys.req(DeviceAddr(robot="pioneer", interface=Interface.SONAR, index=0), "geom")
    with pytest.raises(RequestFailed, match="expected message type"):
        client.request(sonar_geom, GeomReq(), RangerGeom)
    assert node.stats.decode_errors == errors + 2
