"""Robot descriptions: the shipped platforms hold the facts, bad files name the field."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from ais.drivers.description import RobotFileError, load_robot, resolve_robot


def test_pioneer_matches_stage_and_the_paper() -> None:
    r = resolve_robot("pioneer")
    assert r.body.size_m == pytest.approx((0.44, 0.38))
    assert r.drive.wheel_radius_m == 0.095 and r.drive.axle_m == 0.33
    assert r.drive.max_yaw_rate_radps == pytest.approx(math.pi / 2)
    sonar = r.rangers[0]
    assert sonar.interface == "sonar" and sonar.count == 16 and sonar.max_range_m == 5.0
    assert sonar.poses_m_deg[0] == (0.075, 0.130, 90) and sonar.poses_m_deg[11] == (-0.250, -0.025, -170)
    assert (r.camera.width_px, r.camera.height_px) == (80, 60)


def test_epuck_matches_webots() -> None:
    r = resolve_robot("epuck")
    assert r.body.radius_m * 2 == pytest.approx(0.071)
    ir = r.rangers[0]
    assert ir.count == 8 and ir.lookup[0].raw == 4095.0 and ir.lookup[-1].distance_m == 0.07
    assert r.camera.fov_rad == pytest.approx(0.84, abs=1e-3)


def test_unknown_platform_lists_the_built_ins() -> None:
    with pytest.raises(RobotFileError, match="epuck, pioneer"):
        resolve_robot("roomba")


def test_bad_field_is_named_with_the_file(tmp_path: Path) -> None:
    text = Path(resolve_robot.__globals__["builtin_robots"]()["epuck"]).read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("axle_m = 0.052", "axle_m = -1"))
    with pytest.raises(RobotFileError, match=r"bad.toml: field 'drive.axle_m'"):
        load_robot(bad)
    bad.write_text("platform = [")
    with pytest.raises(RobotFileError, match="not valid TOML"):
        load_robot(bad)


@pytest.mark.parametrize(
    "old, new, message",
    [
        ("radius_m = 0.0355", "radus_m = 0.0355", r"unknown key 'body\.radus_m' \(did you mean 'radius_m'\?\)"),
        ("max_speed_mps", "max_sped_mps", r"unknown key 'drive\.max_sped_mps' \(did you mean 'max_speed_mps'\?\)"),
        ('platform = "epuck"', 'platfrom = "epuck"', r"unknown key 'platfrom' \(did you mean 'platform'\?\)"),
        ("[[rangers]]\ninterface", "[[rangers]]\ninterfase", r"unknown key 'rangers\.0\.interfase' \(did you mean"
                                                            r" 'interface'\?\)"),
        ("radius_m = 0.0355", "radius_m = 0.0355\nwobble = 2", r"unknown key 'body\.wobble' \(known keys: shape,"),
    ],
)
def test_a_misspelt_key_in_a_robot_file_says_did_you_mean(tmp_path, old, new, message):
    from ais.drivers.description import RobotFileError, builtin_robots, load_robot

    text = builtin_robots()["epuck"].read_text()
    assert old in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(RobotFileError, match=rf"bad\.toml: {message}"):
        load_robot(path)
