"""aisc calibrate-transfer: zeta by turning tests, tau1/tau2 by calibration trials, provenance,
and bad input stopped with a message and nothing written. Real simulated robots throughout."""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

from ais.client.calibrate.thresholds import transfer_seed
from ais.client.calibrate.transfer import TransferPlan, calibrate_transfer
from ais.client.controller.behaviours import Wheels, turning_wheels
from ais.client.controller.genes import Gene
from ais.client.controller.profile import choose_profile, load_profile, resolve_profile
from ais.client.experiment.plan import ExperimentSettings, world_seed
from ais.client.trial import load_genes

ROBOTS = Path(__file__).resolve().parents[2] / "drivers" / "robots"


def _aisc(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ais.client.cli", *args], capture_output=True, text=True,
                          timeout=600)


def _gene(T: int, **kw: int) -> Gene:
    f = {"antigen": 0, "T": T, "S": 500, "F": 50, "A": 40, "D": 1, "Rf": 30, "Ra": 60, "score": 0} | kw
    return Gene(**f)


def test_the_turns_of_each_behaviour_type_are_what_the_runner_commands() -> None:
    assert turning_wheels(_gene(1)) == [Wheels(300.0, 500.0)]  # D = left: the left wheel cut by A
    assert turning_wheels(_gene(1, F=0)) == []  # never turns
    assert turning_wheels(_gene(2)) == [Wheels(500.0, 200.0), Wheels(300.0, 500.0)]  # right by Ra, left by A
    assert turning_wheels(_gene(3, D=2)) == [Wheels(500.0, 300.0)]
    assert turning_wheels(_gene(4)) == [Wheels(-500.0, 500.0)]
    assert turning_wheels(_gene(5)) == [Wheels(-500.0, -300.0)]  # backwards, heading turns left
    assert turning_wheels(_gene(6)) == [Wheels(300.0, 500.0), Wheels(500.0, 300.0)]
    assert turning_wheels(_gene(3, A=0)) == []  # no cut: straight


def test_zeta_is_found_where_the_target_turns_as_the_source_does() -> None:
    # The source e-puck is driven with zeta 2, so it turns twice as far as the plain one: the
    # same e-puck as the target must then need zeta 2 (the secant lands on it within 2 %).
    epuck = resolve_profile("epuck")
    plan = TransferPlan(source_profile=epuck.with_overrides(**{"transfer.zeta": 2.0}), target_robot="epuck",
                        thresholds=False, drive_s=1.0, settle_s=0.5)
    res = calibrate_transfer(epuck, load_genes(None), None, plan, name="epuck-twice")
    assert res.zeta.zeta == pytest.approx(2.0, rel=0.03)
    assert abs(res.zeta.ratio - 1.0) <= 0.02
    assert res.zeta.steps[0][0] == 1.0 and res.zeta.steps[0][1] < 0.8  # at zeta 1 it turned less
    assert res.profile.name == "epuck-twice" and res.profile.transfer.zeta == pytest.approx(res.zeta.zeta, abs=1e-4)
    assert "median turn ratio" in res.profile.provenance["transfer.zeta"]
    # The simulated Pioneer follows its commanded yaw rate, so by the paper's criterion it needs
    # zeta 1 (the paper's 1.575 was Stage's).
    pio = calibrate_transfer(resolve_profile("pioneer-sim"), load_genes(None), None,
                             TransferPlan(thresholds=False, drive_s=1.0, settle_s=0.5), name="p")
    assert pio.zeta.zeta == pytest.approx(1.0, abs=0.02)


def test_a_robot_that_does_not_turn_stops_with_the_reason_and_writes_nothing(tmp_path: Path) -> None:
    stuck = tmp_path / "stuck.toml"  # a Pioneer whose yaw rate is bounded to almost nothing
    text = (ROBOTS / "pioneer.toml").read_text()
    assert "max_yaw_rate_degps = 90.0" in text
    stuck.write_text(text.replace("max_yaw_rate_degps = 90.0", "max_yaw_rate_degps = 0.001"))
    out = tmp_path / "p.toml"
    r = _aisc("calibrate-transfer", "--robot", str(stuck), "--no-thresholds", "--out", str(out))
    assert r.returncode == 2, r.stderr
    assert "did not turn" in r.stderr and "motors enabled" in r.stderr
    assert not out.exists() and not list(tmp_path.glob("*.part"))


def test_a_world_no_candidate_finishes_stops_with_what_each_achieved(tmp_path: Path) -> None:
    from ais.worlds import __file__ as worlds_init

    short = tmp_path / "short.toml"  # C1 with a 3 s limit: nobody finishes
    short.write_text((Path(worlds_init).parent / "C1.toml").read_text().replace("time_limit_s = 900.0",
                                                                               "time_limit_s = 3.0"))
    out = tmp_path / "p.toml"
    r = _aisc("calibrate-transfer", "--world", str(short), "--runs", "1", "--tau1", "0.15,0.3", "--tau2", "0.04",
              "--workers", "1", "--out", str(out))
    assert r.returncode == 2, r.stderr
    assert "no (tau1, tau2) completes 95%" in r.stderr and "tau1 0.30 m, tau2 0.04 m: 0% completed" in r.stderr
    assert not out.exists()


def test_a_small_calibration_writes_a_profile_with_its_provenance_that_runs(tmp_path: Path) -> None:
    out = tmp_path / "pioneer-cal.toml"
    r = _aisc("calibrate-transfer", "--world", "C2", "--runs", "2", "--tau1", "0.15,0.3", "--tau2", "0.04,0.08",
              "--workers", "2", "--out", str(out))
    assert r.returncode == 0, r.stderr
    prof = load_profile(out)
    assert prof.name == "pioneer-cal" and prof.platform == "pioneer"
    assert prof.transfer.zeta == pytest.approx(1.0, abs=0.02)
    # Four candidates (every tau2 below every tau1), each printed with its completion and contacts.
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("tau1 ")]
    assert len(lines) == 4 and all("contacts a trial" in ln for ln in lines)
    assert sum(ln.startswith("[") and "C2 seed" in ln for ln in r.stderr.splitlines()) == 2  # one line a seed
    chosen = f"tau1 {prof.distance.obstacle_threshold:.2f} m, tau2 {prof.distance.collision_threshold:.2f} m"
    done = [ln for ln in lines if " 100% completed" in ln]
    best = min(done, key=lambda ln: float(ln.split(" completed, ")[1].split()[0]))
    assert chosen in best
    for key in ("transfer.zeta", "distance.obstacle_threshold", "distance.collision_threshold"):
        assert "aisc calibrate-transfer --world C2 --runs 2" in prof.provenance[key]
        assert re.search(r"; \d{4}-\d\d-\d\d$", prof.provenance[key])
    assert "C2" in prof.provenance["distance.obstacle_threshold"]
    # The profile drives a trial (aisc run takes it by path); measured profiles are never a default.
    run = _aisc("run", "idiotypic", "--world", "W4", "--seed", "1", "--profile", str(out))
    assert run.returncode == 0, run.stderr
    assert choose_profile("pioneer", "sim").name == "pioneer-sim"


def test_calibration_seeds_are_not_an_experiments() -> None:
    settings = ExperimentSettings(worlds=("W1",), runs=1, controllers=("idiotypic",), robot="pioneer", seed=0,
                                  genes_digest="x")
    ours = {transfer_seed(s, w, k) for s in range(3) for w in ("C1", "C2", "W1") for k in range(30)}
    theirs = {world_seed(settings.model_copy(update={"seed": s}), w, k) for s in range(3) for w in ("W1",)
              for k in range(30)}
    assert not ours & theirs


def test_grouping_by_position_puts_the_pioneers_rear_flank_sonars_in_rear() -> None:
    from ais.client.calibrate.grouping import group_by_position
    from ais.drivers.description import resolve_robot
    from ais.proto.common import Pose2d

    def poses(robot: str) -> list[Pose2d]:
        return [Pose2d(x=x, y=y, yaw=math.radians(d)) for x, y, d in resolve_robot(robot).rangers[0].poses_m_deg]

    ep = resolve_profile("epuck").distance
    groups = group_by_position(poses("epuck"), {"right": ep.right, "rear": ep.rear, "left": ep.left}, poses("pioneer"))
    assert groups == {"right": [4, 5, 6, 7], "rear": [8, 9, 10, 11, 12, 13, 14, 15], "left": [0, 1, 2, 3]}
    # The e-puck grouped by its own positions is its own grouping.
    assert group_by_position(poses("epuck"), {"right": ep.right, "rear": ep.rear, "left": ep.left},
                             poses("epuck")) == {"right": [0, 1, 2], "rear": [3, 4], "left": [5, 6, 7]}
    with pytest.raises(ValueError, match="leaves rear without a sensor"):
        group_by_position(poses("epuck"), {"right": ep.right, "rear": ep.rear, "left": ep.left}, poses("pioneer")[:8])


def test_the_position_grouping_is_written_with_its_provenance(tmp_path: Path) -> None:
    out = tmp_path / "pos.toml"
    r = _aisc("calibrate-transfer", "--grouping", "position", "--no-thresholds", "--out", str(out))
    assert r.returncode == 0, r.stderr
    prof = load_profile(out)
    assert (prof.distance.right, prof.distance.left) == ([4, 5, 6, 7], [0, 1, 2, 3])
    assert "by position" in prof.provenance["distance.rear"] and "[10, 11, 12, 13]" in prof.provenance["distance.rear"]
    assert (prof.distance.obstacle_threshold, prof.distance.collision_threshold) == (0.15, 0.04)  # kept
    bad = _aisc("calibrate-transfer", "--grouping", "bearing", "--no-thresholds", "--out", str(out))
    assert bad.returncode == 2 and "grouping 'bearing': choose from paper, position" in bad.stderr
