"""The paper's second step: a target robot's transfer profile from the genes and measurements.

Section 6 foresees "a simple, two-step process that consists of rapid evolution with the virtual
robot ... followed by parameter adjustment". Step one is ``aisc evolve``; this is step two, as
``aisc calibrate-transfer``:

1. zeta of equation (8), by turning tests of the genes' own turns on the source (the e-puck,
   simulated, where the genes were evolved) and on the target (simulated, or a real robot
   through aisd), matched by the paper's criterion (``turning``);
2. tau1 and tau2 by idiotypic trials in calibration worlds, fewest physical contacts subject to
   completing (``thresholds``), with the zeta of step 1. A real robot cannot be reset into
   seeded worlds, so for one reached through ``--connect`` this step runs on the simulated
   model of it (``--robot``), or is skipped (``thresholds=False``).

Every value written carries its provenance in the profile's ``[provenance]`` table.
"""

from __future__ import annotations

import datetime as _dt
import re
from collections.abc import Callable
from dataclasses import dataclass, field

from ais.client.calibrate.thresholds import (
    DEFAULT_TAU1_M,
    DEFAULT_TAU2_M,
    DEFAULT_WORLDS,
    ThresholdCandidate,
    search_thresholds,
)
from ais.client.calibrate.grouping import GROUPINGS, group_by_position
from ais.client.calibrate.turning import (
    CalibrationError,
    ZetaResult,
    check_turned,
    match_zeta,
    run_turns,
    test_wheels,
    turn_ratio,
)
from ais.client.controller.genes import GeneticSequence
from ais.client.controller.params import ControllerParams
from ais.client.controller.profile import RobotProfile
from ais.client.trial.bind import pick_robot

ProgressFn = Callable[[str], None]


@dataclass(frozen=True)
class TransferPlan:
    """What to measure, on which robots and worlds."""

    source_robot: str = "epuck"
    source_profile: RobotProfile | None = None  # None: the shipped "epuck"
    floor: str = "T1"  # the turning floor of embedded (simulated) robots
    target_robot: str = "pioneer"
    connect: str | None = None  # an aisd serving the target: its turning tests run there
    drive_s: float = 2.0
    settle_s: float = 1.0
    thresholds: bool = True
    worlds: tuple[str, ...] = DEFAULT_WORLDS
    runs: int = 4
    seed: int = 0
    tau1_m: tuple[float, ...] = DEFAULT_TAU1_M
    tau2_m: tuple[float, ...] = DEFAULT_TAU2_M
    min_completion: float = 0.95
    workers: int = 1
    transport: str = "inproc"
    grouping: str = "paper"  # or "position" (grouping.py): the target's right/rear/left sensors


@dataclass
class TransferResult:
    """The written profile's values and the measurements behind them."""

    profile: RobotProfile
    zeta: ZetaResult
    wheel_pairs: int
    best: ThresholdCandidate | None = None
    candidates: list[ThresholdCandidate] = field(default_factory=list)


def _turns(client, robot: str, profile: RobotProfile, plan: TransferPlan):
    """A function zeta -> the robot's turning tests, holding its base meanwhile (``robot``:
    its name on the server)."""
    from ais.client import Position2dProxy

    Position2dProxy(client, robot=robot).take_control()

    def run(zeta: float, wheels):
        return run_turns(client, robot, profile, zeta, wheels, drive_s=plan.drive_s, settle_s=plan.settle_s)

    return run


def _ranger_poses(client, robot: str, profile: RobotProfile):
    """The poses of the profile's distance sensors, as the server describes them."""
    from ais.client import IrProxy, SonarProxy

    proxy = (SonarProxy if profile.distance.interface == "sonar" else IrProxy)(client, robot=robot,
                                                                               index=profile.distance.index)
    return proxy.request_geom().poses


def calibrate_transfer(base: RobotProfile, genes: GeneticSequence, params: ControllerParams | None, plan: TransferPlan,
                       *, name: str, command: str = "", progress: ProgressFn | None = None) -> TransferResult:
    """Measure zeta (and tau1, tau2) for ``base``'s robot; a new profile called ``name``.

    Raises CalibrationError (a robot that does not turn, a world no candidate finishes) before
    anything is returned, so a caller writes a whole profile or none.
    """
    from ais.client import PlayerClient
    from ais.client.controller.profile import resolve_profile
    from ais.client.embedded import open_embedded

    if not re.fullmatch(r"[A-Za-z0-9_\-]+", name):
        raise CalibrationError(f"profile name {name!r}: letters, digits, '-' and '_' only")
    say = progress or (lambda _m: None)
    src_profile = plan.source_profile or resolve_profile("epuck")
    wheels = test_wheels(genes)
    say(f"turning tests: {len(wheels)} wheel pairs of the genes, {plan.drive_s:g} s each")
    if plan.grouping not in GROUPINGS:
        raise CalibrationError(f"grouping {plan.grouping!r}: choose from {', '.join(GROUPINGS)}")
    with open_embedded(plan.floor, [plan.source_robot], seed=plan.seed, transport=plan.transport) as src:
        src_name = pick_robot(src.client.world_info(), plan.source_robot).name
        source = _turns(src.client, src_name, src_profile, plan)(src_profile.transfer.zeta, wheels)
        source_poses = _ranger_poses(src.client, src_name, src_profile)
    check_turned(source, f"source {plan.source_robot} in {plan.floor}")
    say(f"source {plan.source_robot} in {plan.floor}: turned {sum(abs(t.turned_rad) for t in source):.1f} rad in all")
    if plan.connect is not None:
        target_cm = PlayerClient(plan.connect, timeout_s=10.0)
        where = f"the robot at {plan.connect}"
    else:
        target_cm = open_embedded(plan.floor, [plan.target_robot], seed=plan.seed, transport=plan.transport)
        where = f"{plan.target_robot} in {plan.floor} (simulated)"
    with target_cm as target:
        client = getattr(target, "client", target)
        target_name = pick_robot(client.world_info(), plan.target_robot).name
        turn = _turns(client, target_name, base, plan)
        zeta = match_zeta(lambda z: turn_ratio(source, turn(z, wheels), f"target {where}"), progress=say)
        target_poses = _ranger_poses(client, target_name, base)
    today = _dt.date.today().isoformat()
    provenance = dict(base.provenance)
    if plan.grouping == "position":
        d = src_profile.distance
        groups = group_by_position(source_poses, {"right": d.right, "rear": d.rear, "left": d.left}, target_poses)
        say("grouping by position: " + ", ".join(f"{k} {v}" for k, v in groups.items()))
        for k, v in groups.items():
            provenance[f"distance.{k}"] = (
                f"{v}: by position (each {base.distance.interface} joins the group of the {plan.source_robot}"
                f" {d.interface} sensor nearest in bearing from the centre, poses from the servers' ranger geom;"
                f" the paper's grouping was {getattr(base.distance, k)}); {command or 'calibrate_transfer()'}; {today}")
        base = base.with_overrides(**{f"distance.{k}": v for k, v in groups.items()})
    provenance["transfer.zeta"] = (
        f"{zeta.zeta:.4f}: median turn ratio {zeta.ratio:.3f} against {plan.source_robot} (zeta"
        f" {src_profile.transfer.zeta:g}) over {len(wheels)} turning wheel pairs of genes {genes.digest()[:12]},"
        f" {plan.drive_s:g} s drive + {plan.settle_s:g} s settle, odometry; target {where}; secant steps "
        + ", ".join(f"{z:.3f}->{r:.3f}" for z, r in zeta.steps) + f"; {command or 'calibrate_transfer()'}; {today}")
    profile = base.with_overrides(**{"transfer.zeta": round(zeta.zeta, 4)})
    result = TransferResult(profile=profile, zeta=zeta, wheel_pairs=len(wheels))
    if plan.thresholds:
        say(f"thresholds: {len(plan.worlds)} worlds x {plan.runs} idiotypic trials per candidate, seed {plan.seed}")
        best, cands = search_thresholds(
            profile, genes, params, robot=plan.target_robot, worlds=plan.worlds, runs=plan.runs, seed=plan.seed,
            tau1_m=plan.tau1_m, tau2_m=plan.tau2_m, min_completion=plan.min_completion, workers=plan.workers,
            transport=plan.transport, progress=say)
        result.best, result.candidates = best, cands
        why = (f"fewest physical contacts a trial ({best.contacts:.2f}) among {len(cands)} (tau1, tau2) candidates"
               f" completing >= {plan.min_completion:.0%} ({best.completion:.0%}) of {len(best.trials)} idiotypic"
               f" trials in {', '.join(plan.worlds)} (simulated {plan.target_robot}, calibration seeds of seed"
               f" {plan.seed}), with zeta {profile.transfer.zeta:g}; {command or 'calibrate_transfer()'}; {today}")
        provenance["distance.obstacle_threshold"] = f"{best.tau1:g} m: {why}"
        provenance["distance.collision_threshold"] = f"{best.tau2:g} m: {why}"
        profile = profile.with_overrides(**{"distance.obstacle_threshold": best.tau1,
                                            "distance.collision_threshold": best.tau2})
    result.profile = profile.model_copy(update={"name": name, "provenance": provenance,
                                                "description": f"{base.description}; transfer calibrated"})
    return result
