"""aisd serve's options as the drivers' options (ais.server.serve_options): an option no driver
in use takes is refused with the message the command prints."""

from __future__ import annotations

import pytest

from ais.server.serve_options import ServeOptions, parse_size


def test_no_options_give_no_driver_options(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("ROS_DOMAIN_ID", raising=False)
    assert ServeOptions().driver_options() == (None, 0)


def test_camera_options_go_to_every_driver_in_use() -> None:
    assert ServeOptions(image_hz=5).driver_options()[0] == {"sim": {"image_hz": 5.0}}
    assert ServeOptions(image_hz=5, image_size="160x120").driver_options()[0] == {
        "sim": {"image_hz": 5.0, "image_width_px": 160, "image_height_px": 120}}
    assert ServeOptions(robot=["pioneer"], driver=["p2os"], device="/dev/ttyUSB0", image_hz=2).driver_options()[0] \
        == {"p2os": {"device": "/dev/ttyUSB0", "image_hz": 2.0}}
    assert parse_size(None) is None and parse_size("32X24") == (32, 24)


@pytest.mark.parametrize(("options", "message"), [
    (ServeOptions(device="/dev/x"),
     "--device: options of a hardware driver (--driver p2os, --driver epuck); the simulator takes none"),
    (ServeOptions(image_size="1x"), "--image-size '1x': give width x height in pixels, e.g. 160x120"),
    (ServeOptions(image_size="10x10"), "--image-size: give --image-hz too (images are off unless a rate is given)"),
    (ServeOptions(ros_connect="x"), "--ros-connect: an option of the ros2 driver (--driver ros2)"),
    (ServeOptions(ros_domain=300), "--ros-domain '300': a ROS domain id from 0 to 232"),
])
def test_options_no_driver_takes_are_refused(options: ServeOptions, message: str) -> None:
    with pytest.raises(ValueError) as info:
        options.driver_options()
    assert str(info.value) == message
