"""Robot profiles (choice, files, overrides) and the reward rules."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import pytest

from ais.client.controller.antigen import Antigen
from ais.client.controller.profile import ProfileError, choose_profile, load_profile, resolve_profile
from ais.client.controller.reward import Outcome, RewardParams, reward


def test_profiles_hold_the_papers_values() -> None:
    e, ps, pr = resolve_profile("epuck"), resolve_profile("pioneer-sim"), resolve_profile("pioneer-real")
    assert (e.distance.interface, e.distance.reading, e.distance.closest) == ("ir", "raw", "max")
    assert (e.distance.right, e.distance.rear, e.distance.left) == ([0, 1, 2], [3, 4], [5, 6, 7])
    assert (e.distance.obstacle_threshold, e.distance.collision_threshold, e.transfer.zeta) == (250, 2400, 1.0)
    assert e.transfer.wheel_radius_m == e.transfer.epuck_wheel_radius_m == 0.0205 and e.transfer.epuck_axle_m == 0.052
    assert (ps.distance.interface, ps.distance.reading, ps.distance.closest) == ("sonar", "range_m", "min")
    assert (ps.distance.right, ps.distance.rear, ps.distance.left) == (
        [4, 5, 6, 7, 8, 9], [10, 11, 12, 13], [0, 1, 2, 3, 14, 15]
    )
    assert (ps.distance.obstacle_threshold, ps.distance.collision_threshold, ps.transfer.zeta) == (0.15, 0.04, 1.575)
    assert (pr.distance.obstacle_threshold, pr.distance.collision_threshold, pr.transfer.zeta) == (0.30, 0.04, 0.75)
    assert ps.transfer.wheel_radius_m == pr.transfer.wheel_radius_m == 0.095


def test_choice_from_platform_and_driver() -> None:
    assert choose_profile("epuck", "sim").name == "epuck"
    assert choose_profile("pioneer", "sim").name == "pioneer-sim"
    assert choose_profile("pioneer", "p2os").name == "pioneer-real"
    with pytest.raises(ProfileError, match="no shipped profile fits platform 'khepera'.*--profile"):
        choose_profile("khepera", "sim")


def test_profile_files_and_overrides(tmp_path: Path) -> None:
    text = (resources.files("ais.client") / "profiles" / "pioneer-sim.toml").read_text()
    good = tmp_path / "mine.toml"
    good.write_text(text.replace('name = "pioneer-sim"', 'name = "mine"').replace("zeta = 1.575", "zeta = 1.2"))
    assert load_profile(good).transfer.zeta == 1.2 and resolve_profile(str(good)).name == "mine"
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("collision_threshold = 0.04", "collision_threshold = 0.5"))
    with pytest.raises(ProfileError, match=r"bad.toml: field 'distance': .*collision_threshold 0.5 must be below"):
        load_profile(bad)
    bad.write_text(text.replace("zeta = 1.575", "zeta = 1.575\nzetta = 2"))
    with pytest.raises(ProfileError, match=r"unknown key 'transfer.zetta' \(did you mean 'zeta'\?\)"):
        load_profile(bad)
    p = resolve_profile("pioneer-sim").with_overrides(**{"transfer.zeta": 1.0, "distance.obstacle_threshold": 0.2})
    assert p.transfer.zeta == 1.0 and p.distance.obstacle_threshold == 0.2
    with pytest.raises(ValueError, match="no field 'zetta'"):
        p.with_overrides(**{"transfer.zetta": 1.0})
    with pytest.raises(ValueError, match="greater than 0"):
        p.with_overrides(**{"transfer.zeta": -1.0})
    with pytest.raises(ProfileError, match="unknown profile"):
        resolve_profile("nope")


R = RewardParams()
PSI, RP = 0.00683, 0.095
V_REF = 500 * PSI * RP  # 0.324 m/s


def _out(start: Antigen, end: Antigen, **kw: float) -> Outcome:
    base = dict(duration_s=1.0, displacement_m=0.0, periods=10, stalled_periods=0, new_collisions=0,
                area_start=0.0, area_end=0.0)
    base.update(kw)
    return Outcome(start=start, end=end, **base)  # type: ignore[arg-type]


def _r(o: Outcome) -> float:
    return reward(o, R, psi_rad=PSI, wheel_radius_m=RP)


def test_reward_rules() -> None:
    A = Antigen
    # free: progress at the reference speed earns 0.5; half of it 0; going nowhere -0.5
    assert _r(_out(A.TARGET_UNSEEN, A.TARGET_UNSEEN, displacement_m=V_REF)) == pytest.approx(0.5)
    assert _r(_out(A.TARGET_UNSEEN, A.TARGET_UNSEEN, displacement_m=V_REF / 2)) == pytest.approx(0.0)
    assert _r(_out(A.TARGET_UNSEEN, A.TARGET_UNSEEN)) == pytest.approx(-0.5)
    # finding the target, running into an obstacle, colliding (here at half the reference speed)
    assert _r(_out(A.TARGET_UNSEEN, A.TARGET_SEEN, displacement_m=V_REF / 2)) == pytest.approx(0.5)
    assert _r(_out(A.TARGET_UNSEEN, A.OBSTACLE_LEFT, displacement_m=V_REF / 2)) == pytest.approx(-0.25)
    assert _r(_out(A.TARGET_UNSEEN, A.COLLISION_LEFT, new_collisions=1)) == -1.0
    # tracking: the blob grew or shrank
    half = V_REF / 2
    assert _r(_out(A.TARGET_SEEN, A.TARGET_SEEN, area_start=0.01, area_end=0.02, displacement_m=half)) == pytest.approx(0.25)
    assert _r(_out(A.TARGET_SEEN, A.TARGET_SEEN, area_start=0.02, area_end=0.01, displacement_m=half)) == pytest.approx(-0.25)
    assert _r(_out(A.TARGET_SEEN, A.TARGET_UNSEEN, displacement_m=half)) == pytest.approx(-0.5)
    # escaping
    assert _r(_out(A.OBSTACLE_RIGHT, A.TARGET_UNSEEN)) == pytest.approx(0.25)
    assert _r(_out(A.COLLISION_RIGHT, A.OBSTACLE_RIGHT)) == pytest.approx(0.75)
    assert _r(_out(A.COLLISION_RIGHT, A.TARGET_SEEN)) == 1.0  # clipped
    assert _r(_out(A.OBSTACLE_RIGHT, A.OBSTACLE_LEFT)) == pytest.approx(-0.25)  # no safer
    assert _r(_out(A.OBSTACLE_RIGHT, A.COLLISION_RIGHT, new_collisions=1)) == -1.0
    # stalls and the goal
    assert _r(_out(A.OBSTACLE_REAR, A.TARGET_UNSEEN, stalled_periods=5)) == pytest.approx(0.0)
    assert _r(_out(A.TARGET_SEEN, A.TARGET_SEEN, goal_reached=True, displacement_m=half)) == 1.0


def test_reward_progress_is_scaled_by_wheel_radius() -> None:
    # the same wheel-speed displacement earns the same on an e-puck and a Pioneer
    o_p = _out(Antigen.TARGET_UNSEEN, Antigen.TARGET_UNSEEN, displacement_m=0.1)
    o_e = _out(Antigen.TARGET_UNSEEN, Antigen.TARGET_UNSEEN, displacement_m=0.1 * 0.0205 / 0.095)
    assert reward(o_p, R, psi_rad=PSI, wheel_radius_m=0.095) == pytest.approx(
        reward(o_e, R, psi_rad=PSI, wheel_radius_m=0.0205)
    )
