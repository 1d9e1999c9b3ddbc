"""aisd serve's ROS 2 options: the domain (option, $ROS_DOMAIN_ID, default) and where the
ros2 driver's options go."""

from __future__ import annotations

import pytest

from ais.server.serve_options import ros_domain_of, with_ros2_options


def test_the_domain_is_the_option_else_the_environment_else_zero(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("ROS_DOMAIN_ID", raising=False)
    assert ros_domain_of(None) == 0 and ros_domain_of(42) == 42
    monkeypatch.setenv("ROS_DOMAIN_ID", "17")
    assert ros_domain_of(None) == 17 and ros_domain_of(3) == 3
    monkeypatch.setenv("ROS_DOMAIN_ID", "x1")
    with pytest.raises(ValueError, match=r"\$ROS_DOMAIN_ID 'x1': a ROS domain id from 0 to 232"):
        ros_domain_of(None)
    for bad in (-1, 233):
        with pytest.raises(ValueError, match="--ros-domain"):
            ros_domain_of(bad)


def test_ros2_driver_options_go_to_that_driver_only() -> None:
    assert with_ros2_options(["ros2"], None, 4, "tcp/127.0.0.1:7447") == {
        "ros2": {"domain": 4, "connect": "tcp/127.0.0.1:7447"}}
    assert with_ros2_options(["ros2"], None, None, None) == {"ros2": {}}  # the robot file's domain_id
    assert with_ros2_options(["sim"], {"sim": {"image_hz": 5.0}}, 4, None) == {"sim": {"image_hz": 5.0}}
    with pytest.raises(ValueError, match="--ros-connect: an option of the ros2 driver"):
        with_ros2_options(["p2os"], None, None, "tcp/127.0.0.1:7447")
