"""aisd serve --ros2: a simulated Pioneer seen and driven by a ROS 2 participant speaking
rmw_zenoh's format (tests/ros2peer.py: zenoh + rosbags, none of the project's ROS 2 code).

Each test runs a real world (B1) in a real aisd node on a free loopback port; the peer is a
plain zenoh client session. Breaking the key layout, the CDR, the attachment, the stamps,
the control rules or the bad-input checks makes one of these fail."""

from __future__ import annotations

import math
import time

import pytest
from netutil import hosting, serving
from ros2peer import TS, Peer, gid_of, twist

from ais.client import PlayerClient, Position2dProxy, SonarProxy
from ais.proto import DeviceAddr, Interface
from ais.server.hosting import open_host

BASE = DeviceAddr(robot="pioneer", interface=Interface.POSITION2D, index=0)
ODOM, RANGE, CLOCK, TFM, TWIST = ("nav_msgs/msg/Odometry", "sensor_msgs/msg/Range", "rosgraph_msgs/msg/Clock",
                                  "tf2_msgs/msg/TFMessage", "geometry_msgs/msg/Twist")


def _t(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _yaw(q) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def test_lockstep_topics_deserialise_with_the_worlds_values_and_simulated_stamps() -> None:
    with serving(lockstep=True, ros2_domain=7) as node:
        peer = Peer(connect=node.endpoints[0], domain=7)
        try:
            for topic, typ in (("/pioneer/odom", ODOM), ("/clock", CLOCK), ("/tf", TFM),
                               ("/pioneer/sonar/range_0", RANGE), ("/pioneer/sonar/range_15", RANGE)):
                peer.subscribe(topic, typ)
            with PlayerClient(node.endpoints[0], timeout_s=10.0) as client:
                pos, sonar = Position2dProxy(client, robot="pioneer"), SonarProxy(client, robot="pioneer")
                pos.set_speed(0.3, 0.2)
                # Steps until the routes to the peer are up and its topics have a few messages.
                for _ in range(200):
                    client.read()
                    if all(len(v) >= 3 for v in peer.got.values()):
                        break
                t_last = client.time_s
                assert peer.wait(lambda: any(abs(_t(m.header.stamp) - t_last) < 1e-9 for m, _, _ in peer.got["/pioneer/odom"]))
                x, y, yaw = pos.x, pos.y, pos.yaw
                ranges = sonar.ranges.copy()
                # A Twist in lockstep is refused (the client that steps drives), held or not.
                peer.publish("/pioneer/cmd_vel", TWIST, twist(-0.5, 1.0))
                for _ in range(100):
                    if client.server_stats().ros2["refused_twists"] >= 1:
                        break
                    time.sleep(0.05)
                assert client.server_stats().ros2["refused_twists"] == 1
                assert client.world_info().control[str(BASE)] == client.client_id
            odom = next(m for m, _, _ in peer.got["/pioneer/odom"] if abs(_t(m.header.stamp) - t_last) < 1e-9)
            assert (odom.header.frame_id, odom.child_frame_id) == ("odom", "base_link")
            assert odom.pose.pose.position.x == pytest.approx(x) and odom.pose.pose.position.y == pytest.approx(y)
            assert _yaw(odom.pose.pose.orientation) == pytest.approx(yaw, abs=1e-9)
            assert odom.twist.twist.linear.x == pytest.approx(0.3, abs=0.05)
            # /clock ticks in simulated time, one period a step, and reaches the client's time.
            clocks = [_t(m.clock) for m, _, _ in peer.got["/clock"]]
            assert clocks == sorted(clocks) and t_last in [pytest.approx(c) for c in clocks]
            assert all(math.isclose(b - a, node.period_s, rel_tol=1e-6) for a, b in zip(clocks, clocks[1:]))
            for i, topic in ((0, "/pioneer/sonar/range_0"), (15, "/pioneer/sonar/range_15")):
                rng = next(m for m, _, _ in peer.got[topic] if abs(_t(m.header.stamp) - t_last) < 1e-9)
                assert rng.header.frame_id == f"sonar_{i}" and rng.radiation_type == rng.ULTRASOUND
                assert rng.range == pytest.approx(ranges[i], rel=1e-6) and rng.max_range == pytest.approx(5.0)
                assert rng.field_of_view == pytest.approx(math.radians(15.0))
            tf = next(m for m, _, _ in peer.got["/tf"] if abs(_t(m.transforms[0].header.stamp) - t_last) < 1e-9)
            frames = {(t.header.frame_id, t.child_frame_id): t.transform for t in tf.transforms}
            assert frames[("odom", "base_link")].translation.x == pytest.approx(x)
            assert frames[("base_link", "sonar_0")].translation.y == pytest.approx(0.130)
            # The attachment: a sequence from 1 without gaps, and the GID of the publisher's token.
            atts = [a for _, a, _ in peer.got["/pioneer/odom"]]
            seqs = [s for s, _, _ in atts]
            assert seqs == list(range(seqs[0], seqs[0] + len(seqs))) and seqs[0] >= 1
            assert abs(atts[-1][1] - time.time_ns()) < 60e9  # source timestamp: wall clock, ns
            tokens = peer.tokens()
            assert any(t.endswith("/NN/%/%/aisd") for t in tokens), tokens
            odom_token = next(t for t in tokens if "/MP/" in t and "/%pioneer%odom/" in t)
            assert odom_token.endswith("/nav_msgs::msg::dds_::Odometry_/" + TS.hash_rihs01(ODOM) + "/::,10:,:,:,,")
            assert atts[-1][2] == gid_of(odom_token)
            assert any("/MS/" in t and "/%pioneer%cmd_vel/geometry_msgs::msg::dds_::Twist_/" in t for t in tokens)
        finally:
            peer.close()


def test_a_twist_moves_the_robot_a_second_publisher_is_refused_and_the_watchdog_frees_it() -> None:
    with serving(lockstep=False, speed=2.0, ros2_domain=3, cmd_timeout_s=1.0) as node:
        peer = Peer(connect=node.endpoints[0], domain=3)
        try:
            peer.subscribe("/pioneer/odom", ODOM)
            assert peer.wait(lambda: len(peer.got["/pioneer/odom"]) > 0)
            x0 = peer.got["/pioneer/odom"][-1][0].pose.pose.position.x
            yaw0 = _yaw(peer.got["/pioneer/odom"][-1][0].pose.pose.orientation)
            a, b = b"\xaa" * 16, b"\xbb" * 16
            with PlayerClient(node.endpoints[0], timeout_s=10.0) as watcher:
                deadline = time.monotonic() + 10.0
                while time.monotonic() < deadline:
                    peer.publish("/pioneer/cmd_vel", TWIST, twist(0.3, 0.0), gid=a)
                    peer.publish("/pioneer/cmd_vel", TWIST, twist(-0.5, 1.5), gid=b)  # another ROS publisher
                    time.sleep(0.05)
                    st = watcher.server_stats().ros2
                    if st["twists"] >= 20 and st["refused_twists"] >= 20:
                        break
                info = watcher.world_info()
                assert info.control_labels[info.control[str(BASE)]].startswith("ros2 /pioneer/cmd_vel publisher aaaaaaaa")
                odom = peer.got["/pioneer/odom"][-1][0]
                assert odom.pose.pose.position.x - x0 > 0.1  # A drives it forward ...
                assert abs(_yaw(odom.pose.pose.orientation) - yaw0) < 0.05  # ... and B's spin never applied
                stats = watcher.server_stats()
                assert stats.refused_commands[str(BASE)] >= 20 and stats.ros2["ros_clients"] == 2
                # A goes silent: the watchdog stops the base and ends its control; an aisc client takes it.
                assert peer.wait(lambda: False, 1.0) is False
                deadline = time.monotonic() + 10.0
                while watcher.world_info().control and time.monotonic() < deadline:
                    time.sleep(0.1)
                assert not watcher.world_info().control and watcher.server_stats().watchdog_stops >= 1
                pos = Position2dProxy(watcher, robot="pioneer")
                pos.set_speed(0.0, 0.0)
                assert watcher.world_info().control[str(BASE)] == watcher.client_id
                # Now a Twist is the one refused.
                before = watcher.server_stats().ros2["refused_twists"]
                peer.publish("/pioneer/cmd_vel", TWIST, twist(0.3, 0.0), gid=a)
                deadline = time.monotonic() + 5.0
                while watcher.server_stats().ros2["refused_twists"] == before and time.monotonic() < deadline:
                    pos.set_speed(0.0, 0.0)
                    time.sleep(0.05)
                assert watcher.server_stats().ros2["refused_twists"] == before + 1
        finally:
            peer.close()


def test_bad_ros2_input_is_counted_and_dropped_and_never_moves_the_robot() -> None:
    with serving(lockstep=False, speed=2.0, ros2_domain=0) as node:
        peer = Peer(connect=node.endpoints[0], domain=0)
        try:
            peer.subscribe("/pioneer/odom", ODOM)
            assert peer.wait(lambda: len(peer.got["/pioneer/odom"]) > 0)
            p0 = peer.got["/pioneer/odom"][-1][0].pose.pose.position
            good = bytes(TS.serialize_cdr(twist(0.4, 0.5), TWIST))
            with PlayerClient(node.endpoints[0], timeout_s=10.0) as watcher:
                want = {"wrong_type": 2, "bad_attachment": 2, "malformed": 2, "non_finite": 2}
                deadline = time.monotonic() + 10.0
                while time.monotonic() < deadline:
                    peer.put("/pioneer/cmd_vel", TWIST, good, type_hash="RIHS01_" + "0" * 64)  # wrong type hash
                    peer.put("/pioneer/cmd_vel", "geometry_msgs/msg/Vector3",  # wrong type on the topic
                             bytes(TS.serialize_cdr(TS.types["geometry_msgs/msg/Vector3"](x=1.0, y=0.0, z=0.0),
                                                    "geometry_msgs/msg/Vector3")))
                    peer.put("/pioneer/cmd_vel", TWIST, good, att=None)  # no attachment
                    peer.put("/pioneer/cmd_vel", TWIST, good, att=b"\x01" * 12)  # not rmw_zenoh's
                    peer.put("/pioneer/cmd_vel", TWIST, good[:20])  # truncated CDR
                    peer.put("/pioneer/cmd_vel", TWIST, b"\xde\xad\xbe\xef" + good[4:])  # no CDR header
                    peer.publish("/pioneer/cmd_vel", TWIST, twist(float("nan"), 0.0))
                    peer.publish("/pioneer/cmd_vel", TWIST, twist(0.2, float("inf")))
                    time.sleep(0.1)
                    st = watcher.server_stats().ros2
                    if all(st[k] >= n for k, n in want.items()):
                        break
                st = watcher.server_stats()
                assert all(st.ros2[k] >= n for k, n in want.items()), st.ros2
                assert st.ros2["twists"] == 0 and st.ros2["ros_clients"] == 0
                assert not watcher.world_info().control  # nobody took the base
            p1 = peer.got["/pioneer/odom"][-1][0].pose.pose.position
            assert (p1.x, p1.y) == pytest.approx((p0.x, p0.y), abs=1e-6)
        finally:
            peer.close()


def test_the_camera_goes_out_as_a_sensor_msgs_image() -> None:
    host = open_host(["pioneer"], world="B1", driver_options={"sim": {"image_hz": 10.0}})
    with hosting(host, lockstep=False, speed=2.0, ros2_domain=5) as node:
        peer = Peer(connect=node.endpoints[0], domain=5)
        try:
            peer.subscribe("/pioneer/camera/image_raw", "sensor_msgs/msg/Image")
            assert peer.wait(lambda: len(peer.got["/pioneer/camera/image_raw"]) >= 2)
            img = peer.got["/pioneer/camera/image_raw"][-1][0]
            assert (img.width, img.height, img.encoding, img.step) == (80, 60, "rgb8", 240)
            assert len(img.data) == 80 * 60 * 3 and len(set(img.data.tolist())) > 1
            assert img.header.frame_id == "camera"
        finally:
            peer.close()
