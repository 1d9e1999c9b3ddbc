"""The ros2 driver against a ROS 2 robot played by tests/ros2peer.py (zenoh + rosbags in
rmw_zenoh's documented format, none of the project's ROS 2 code): a kinematic unicycle that
integrates the Twists it receives and publishes Odometry and 16 sonar Ranges, behind a Zenoh
router on a free loopback port. aisd hosts it in-process and a PlayerClient drives it."""

from __future__ import annotations

import math
import threading
import time

import pytest
from netutil import free_endpoint, hosting
from ros2peer import TS, Peer, gid_of

from ais.client import PlayerClient, Position2dProxy, SonarProxy
from ais.server.hosting import open_host

ODOM, RANGE, TWIST = "nav_msgs/msg/Odometry", "sensor_msgs/msg/Range", "geometry_msgs/msg/Twist"
DOMAIN = 4


class Unicycle:
    """The ROS 2 robot: pose integrated from the newest Twist, published at 20 Hz."""

    def __init__(self, peer: Peer) -> None:
        self.peer, self.x, self.y, self.yaw, self.v, self.w = peer, 0.0, 0.0, 0.0, 0.0, 0.0
        self.publishing, self.stop = True, threading.Event()
        peer.subscribe("/pioneer/cmd_vel", TWIST)
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        t = TS.types
        V, Q, P = t["geometry_msgs/msg/Vector3"], t["geometry_msgs/msg/Quaternion"], t["geometry_msgs/msg/Point"]
        while not self.stop.wait(0.05):
            with self.peer.cond:
                if self.peer.got["/pioneer/cmd_vel"]:
                    tw = self.peer.got["/pioneer/cmd_vel"][-1][0]
                    self.v, self.w = tw.linear.x, tw.angular.z
            self.x += 0.05 * self.v * math.cos(self.yaw)
            self.y += 0.05 * self.v * math.sin(self.yaw)
            self.yaw += 0.05 * self.w
            if not self.publishing:
                continue
            now = time.time()
            stamp = t["builtin_interfaces/msg/Time"](sec=int(now), nanosec=int((now % 1) * 1e9))
            hdr = t["std_msgs/msg/Header"](stamp=stamp, frame_id="odom")
            pose = t["geometry_msgs/msg/Pose"](position=P(x=self.x, y=self.y, z=0.0),
                                               orientation=Q(x=0.0, y=0.0, z=math.sin(self.yaw / 2), w=math.cos(self.yaw / 2)))
            import numpy as np
            odom = t[ODOM](header=hdr, child_frame_id="base_link",
                           pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
                           twist=t["geometry_msgs/msg/TwistWithCovariance"](
                               twist=t[TWIST](linear=V(x=self.v, y=0.0, z=0.0), angular=V(x=0.0, y=0.0, z=self.w)),
                               covariance=np.zeros(36)))
            self.peer.publish("/pioneer/odom", ODOM, odom, gid=b"\x01" * 16)
            for i in range(16):
                rng = t[RANGE](header=t["std_msgs/msg/Header"](stamp=stamp, frame_id=f"sonar_{i}"), radiation_type=0,
                               field_of_view=0.26, min_range=0.0, max_range=5.0,
                               range=math.inf if i == 15 else 1.0 + 0.1 * i, variance=0.0)
                self.peer.publish(f"/pioneer/sonar/range_{i}", RANGE, rng, gid=bytes([2, i]) * 8)

    def close(self) -> None:
        self.stop.set()
        self.thread.join(5.0)


def _until(pred, timeout_s: float = 10.0, every=lambda: None) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        every()
        if pred():
            return True
        time.sleep(0.05)
    return False


def test_a_ros2_robot_is_read_and_driven_through_aisd() -> None:
    router = free_endpoint()
    peer = Peer(listen=router, domain=DOMAIN)
    robot = Unicycle(peer)
    try:
        host = open_host(["pioneer"], ["ros2"], driver_options={"ros2": {"connect": router, "domain": DOMAIN}})
        drv = host.drivers[0]
        with hosting(host, lockstep=False) as node, PlayerClient(node.endpoints[0], timeout_s=10.0) as client:
            pos, sonar = Position2dProxy(client, robot="pioneer"), SonarProxy(client, robot="pioneer")
            assert _until(lambda: sonar.data is not None and pos.data is not None, every=client.read)
            expected = [1.0 + 0.1 * i for i in range(15)] + [5.0]  # +Inf: nothing seen -> max range
            assert sonar.ranges.tolist() == pytest.approx(expected)
            assert sonar.geom.poses[0].y == pytest.approx(0.130)  # the robot file's poses
            # aisd is on the ROS graph: its node and its cmd_vel publisher, with the right type hash.
            tokens = peer.tokens()
            assert any(t.endswith("/NN/%/%/aisd_ros2") for t in tokens), tokens
            cmd_token = next(t for t in tokens if "/MP/" in t and "/%pioneer%cmd_vel/" in t)
            assert f"/geometry_msgs::msg::dds_::Twist_/{TS.hash_rihs01(TWIST)}/" in cmd_token
            # Drive: the Twists reach the robot, its odometry comes back as position2d.
            x0 = pos.x
            assert _until(lambda: pos.x - x0 > 0.1, every=lambda: (pos.set_speed(0.3, 0.0), client.read()))
            assert pos.x == pytest.approx(robot.x, abs=0.1) and pos.xspeed == pytest.approx(0.3)
            cmds = peer.got["/pioneer/cmd_vel"]
            assert cmds[-1][0].linear.x == pytest.approx(0.3)
            seqs = [a[0] for _, a, _ in cmds]
            assert seqs == list(range(1, len(seqs) + 1))
            assert cmds[-1][1][2] == gid_of(cmd_token)
            pos.set_speed(5.0, 9.0)  # clamped to the robot file's drive bounds
            assert _until(lambda: peer.got["/pioneer/cmd_vel"][-1][0].linear.x == pytest.approx(0.5))
            assert peer.got["/pioneer/cmd_vel"][-1][0].angular.z == pytest.approx(math.radians(90.0))
            # Bad input from the ROS side is counted and dropped; the data stays good.
            good_odom = drv.counters["odometry"]
            peer.put("/pioneer/odom", ODOM, b"\x00\x01\x00\x00garbage")
            peer.put("/pioneer/odom", ODOM, b"\x00\x01\x00\x00", type_hash="RIHS01_" + "1" * 64)
            assert _until(lambda: drv.counters["malformed"] >= 1 and drv.counters["wrong_type"] >= 1)
            assert _until(lambda: drv.counters["odometry"] > good_odom)  # good odometry still flows
            # The robot goes silent: position2d and sonar fail, and come back when it speaks again.
            pos.set_speed(0.0, 0.0)
            robot.publishing = False
            assert _until(lambda: len(client.world_info().faults) == 2, timeout_s=5.0)
            assert "no nav_msgs/Odometry on /pioneer/odom" in client.world_info().faults["pioneer/position2d/0"]
            robot.publishing = True
            assert _until(lambda: not client.world_info().faults, timeout_s=5.0)
            # Letting go stops the robot with a zero Twist.
            assert _until(lambda: peer.got["/pioneer/cmd_vel"][-1][0].linear.x == pytest.approx(0.2),
                          every=lambda: pos.set_speed(0.2, 0.0))
        assert _until(lambda: peer.got["/pioneer/cmd_vel"][-1][0].linear.x == 0.0, timeout_s=5.0)
    finally:
        robot.close()
        peer.close()


def test_a_robot_file_without_ros2_topics_is_refused_by_name() -> None:
    with pytest.raises(ValueError, match="cannot run driver 'ros2'"):
        open_host(["epuck"], ["ros2"], driver_options={"ros2": {"connect": free_endpoint()}})
