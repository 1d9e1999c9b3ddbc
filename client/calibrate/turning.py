"""Turning tests for equation (8)'s zeta: the angle of turn per unit wheel-speed difference.

Section 4 of the paper: zeta "is introduced so that the Pioneer can replicate the angular
movement of the epuck more accurately"; the paper's values "produce approximately the same angle
of turn per unit wheel speed difference as the epuck", found "by repeated trial and error".
Here that criterion is measured. A turning test drives one wheel pair (L, R) [psi/s] through
equations (7) and (8) for ``drive_s``, stops, waits ``settle_s``, and reads the heading turned
from odometry alone (position2d yaw), so it runs on a real robot on a clear floor as well as in
the simulator.

The source (the e-puck, zeta 1) and the target run the same wheel pairs, those the genes turn
with. zeta is where the median over the pairs of the target's angle over the source's is 1:
a first step zeta = 1 / ratio(1), then secant steps until the ratio is 1 within ``tol``.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from ais.client.controller.behaviours import Wheels, to_velocity, turning_wheels
from ais.client.controller.genes import GeneticSequence
from ais.client.controller.profile import RobotProfile
from ais.client.controller.robot import DriveLimits

ProgressFn = Callable[[str], None]


class CalibrationError(ValueError):
    """A calibration that cannot give a value: the message says what was measured and why."""


@dataclass(frozen=True)
class TurnTest:
    """One turning test's outcome."""

    wheels: Wheels  # [psi/s]
    zeta: float
    drive_s: float  # [s] of commanded turning
    turned_rad: float  # heading change by odometry, drive and settle [rad]


def test_wheels(genes: GeneticSequence) -> list[Wheels]:
    """The distinct turning wheel pairs of every gene of every set, in file order."""
    seen: dict[tuple[float, float], Wheels] = {}
    for genes_of_set in genes.sets:
        for g in genes_of_set:
            for w in turning_wheels(g):
                seen.setdefault((w.left, w.right), w)
    if not seen:
        raise CalibrationError("the genes have no turning behaviour: zeta cannot be measured from them")
    return list(seen.values())


def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


def _hold(client, pos, v: float, w: float, seconds: float) -> float:
    """Command (v, w) every period for ``seconds``; the heading change read on the way [rad]."""
    turned = 0.0
    last = pos.yaw
    steps = max(1, round(seconds / client.period_s))
    for _ in range(steps):
        pos.set_speed(v, w)
        client.read()
        yaw = pos.yaw
        turned += _wrap(yaw - last)
        last = yaw
    return turned


def run_turns(client, robot: str, profile: RobotProfile, zeta: float, wheels: Sequence[Wheels], *,
              drive_s: float = 2.0, settle_s: float = 1.0, reset_seed: int | None = 0) -> list[TurnTest]:
    """Drive each wheel pair through equations (7)-(8) with ``zeta``; one TurnTest each.

    ``client`` serves ``robot``; on a lockstep (simulated) server every test starts from the
    world's start pose (``reset_seed``), elsewhere from wherever the last one ended. The
    caller must hold the robot's base (``Position2dProxy.take_control``).
    """
    from ais.client import Position2dProxy

    pos = Position2dProxy(client, robot=robot)
    limits = DriveLimits.from_geom(profile, pos.request_geom())
    transfer = profile.transfer.model_copy(update={"zeta": float(zeta)})
    out = []
    for wh in wheels:
        if client.lockstep and reset_seed is not None:
            client.reset(reset_seed)
        client.read()
        _hold(client, pos, 0.0, 0.0, settle_s)  # at rest before the test
        v, w = to_velocity(wh, transfer, wheel_radius_m=limits.wheel_radius_m, max_speed_mps=limits.max_speed_mps,
                           max_yaw_rate_radps=limits.max_yaw_rate_radps)
        turned = _hold(client, pos, v, w, drive_s) + _hold(client, pos, 0.0, 0.0, settle_s)
        out.append(TurnTest(wheels=wh, zeta=float(zeta), drive_s=drive_s, turned_rad=turned))
    return out


MIN_TURN_RAD = 0.05  # source turns smaller than this (3 deg) are below what odometry resolves well


def check_turned(tests: Sequence[TurnTest], what: str) -> None:
    """CalibrationError if the robot did not turn at all (no motors, no odometry)."""
    if not tests:
        raise CalibrationError(f"{what}: no turning tests")
    most = max(abs(t.turned_rad) for t in tests)
    if most < 0.02:
        raise CalibrationError(
            f"{what}: the robot did not turn (at most {most:.3f} rad by odometry in {len(tests)} tests):"
            " are its motors enabled, and does it report odometry?")


def turn_ratio(source: Sequence[TurnTest], target: Sequence[TurnTest], what: str = "target") -> float:
    """The median, over the wheel pairs, of the target's angle turned over the source's.

    The median rather than a least-squares gain: turns the target's yaw-rate bound caps cannot
    be matched by any zeta, and a mean over them would drive zeta up for all the others.
    """
    check_turned(target, what)
    ratios = [t.turned_rad / s.turned_rad for s, t in zip(source, target, strict=True)
              if abs(s.turned_rad) >= MIN_TURN_RAD]
    if not ratios:
        raise CalibrationError(f"{what}: no source turn of at least {MIN_TURN_RAD} rad to compare with")
    r = statistics.median(ratios)
    if r <= 0:
        raise CalibrationError(f"{what}: the robot turned against the commanded direction (median ratio {r:.3f})")
    return r


@dataclass
class ZetaResult:
    """zeta and how it was found."""

    zeta: float
    ratio: float  # median turn ratio target / source at zeta
    steps: list[tuple[float, float]] = field(default_factory=list)  # (zeta, ratio) measured, in order


def match_zeta(ratio_at: Callable[[float], float], *, tol: float = 0.02,
               max_steps: int = 8, zeta_range: tuple[float, float] = (0.05, 20.0),
               progress: ProgressFn | None = None) -> ZetaResult:
    """The zeta at which ``ratio_at(zeta)`` (target turn over source turn) is 1 within ``tol``.

    Raises CalibrationError when the target cannot reach the source's gain inside
    ``zeta_range`` (for example, a yaw-rate bound that caps every turn).
    """
    lo, hi = zeta_range
    z0, k0 = 1.0, ratio_at(1.0)
    steps = [(z0, k0)]
    if progress:
        progress(f"zeta {z0:.4f}: median turn ratio {k0:.4f}")
    if abs(k0 - 1.0) <= tol:
        return ZetaResult(zeta=z0, ratio=k0, steps=steps)
    z1 = min(max(z0 / k0, lo), hi)
    for _ in range(max_steps):
        k1 = ratio_at(z1)
        steps.append((z1, k1))
        if progress:
            progress(f"zeta {z1:.4f}: median turn ratio {k1:.4f}")
        if abs(k1 - 1.0) <= tol:
            return ZetaResult(zeta=z1, ratio=k1, steps=steps)
        if k1 == k0:
            break
        z2 = z1 + (1.0 - k1) * (z1 - z0) / (k1 - k0)  # secant
        if not math.isfinite(z2) or z2 <= 0:
            break
        z0, k0, z1 = z1, k1, min(max(z2, lo), hi)
        if z1 == z0:
            break
    best = min(steps, key=lambda s: abs(s[1] - 1.0))
    raise CalibrationError(
        f"the target's turns do not match the source's for zeta in {lo:g}..{hi:g}: median ratios "
        + ", ".join(f"{z:.3f} -> {k:.4f}" for z, k in steps)
        + f" (nearest: zeta {best[0]:.3f}); a yaw-rate bound or slipping wheels may cap its turns")
