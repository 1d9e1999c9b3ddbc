"""The behaviour module: a gene's attributes as left and right wheel speeds, period by period.

Wheel speeds are in the paper's unit, psi per second (psi = 0.00683 rad), as the Webots e-puck
takes them; ``to_velocity`` turns them into ``set_speed(v, w)`` by equations (7) and (8).
"Left" and "right" name the way the heading turns: a left turn is counter-clockwise (w > 0,
R > L), whichever way the robot drives. What each type reads (section 4's example line fixes
type 2; the others follow Table 1):

type 1 wander, one direction   per segment: turn with probability F%, towards D, by cutting
                               the inner wheel by A%; else straight at S
type 2 wander, both directions per segment: turn with probability F%; then right with
                               probability Rf% (right wheel cut by Ra%), else left (left wheel
                               cut by A%); else straight at S
type 3 turning forwards        always: outer wheel S, inner wheel S (1 - A%), towards D
type 4 turning on the spot     always: outer wheel +S, inner wheel -S, towards D
type 5 turning backwards       always: both wheels backwards, the wheel whose backward speed
                               turns the heading towards D cut by A%: left L = -S,
                               R = -S (1 - A%); right mirrored
type 6 tracking                towards the largest target blob: centre straight at S, left or
                               right the inner wheel cut by A%; no blob, straight at S

"F% of the time" is realised by independent draws, one per turn segment (default 0.5 s, five
control periods) from the trial's seeded generator, so the share of turning time converges to
F% (and type 2's right and left shares to F Rf% and F (100 - Rf)%).
"""

from __future__ import annotations

from dataclasses import dataclass

BEHAVIOUR_NAMES = {1: "wander one way", 2: "wander both ways", 3: "turn forwards", 4: "turn on the spot",
                   5: "turn backwards", 6: "track the target"}
"""Table 1's behaviour types 1-6 by name, for people (viewers, logs)."""

import numpy as np

from ais.client.controller.blobinfo import BlobInfo, Direction
from ais.client.controller.genes import Gene
from ais.client.controller.profile import TransferSpec

LEFT, RIGHT = 1, 2  # the gene's D


@dataclass(frozen=True)
class Wheels:
    """Left and right wheel speeds [psi/s]."""

    left: float
    right: float


def _turn(s: float, cut_pct: float, direction: int) -> Wheels:
    """Forward turn: the inner wheel (left for a left turn) cut by cut_pct %."""
    inner = s * (1.0 - cut_pct / 100.0)
    return Wheels(inner, s) if direction == LEFT else Wheels(s, inner)


class BehaviourRunner:
    """Executes one gene: ``step(blob)`` gives the wheel speeds for the next control period."""

    def __init__(self, gene: Gene, rng: np.random.Generator, *, segment_periods: int = 5) -> None:
        if segment_periods < 1:
            raise ValueError(f"segment_periods must be >= 1, got {segment_periods}")
        self.gene = gene
        self._rng = rng
        self._segment_periods = segment_periods
        self._left_in_segment = 0
        self._mode = "straight"  # "straight", "left" or "right" for types 1 and 2
        self.periods = 0
        # A gene commands at most three wheel states; each is made on first use and then
        # returned again (Wheels is frozen), not rebuilt every period.
        self._wheels: dict[str, Wheels] = {}

    @property
    def mode(self) -> str:
        """Current wander segment: 'straight', 'left' or 'right' (types 1 and 2)."""
        return self._mode

    def _draw_segment(self) -> None:
        g = self.gene
        turning = self._rng.random() < g.F / 100.0
        if not turning:
            self._mode = "straight"
        elif g.T == 1:
            self._mode = "left" if g.D == LEFT else "right"
        else:
            self._mode = "right" if self._rng.random() < g.Rf / 100.0 else "left"
        self._left_in_segment = self._segment_periods

    def _make(self, state: str) -> Wheels:
        """The wheel speeds of one of the gene's states ('straight', 'left', 'right', 'fixed')."""
        g = self.gene
        s = float(g.S)
        if state == "straight":
            return Wheels(s, s)
        if state == "right":
            return _turn(s, g.Ra if g.T == 2 else g.A, RIGHT)
        if state == "left":
            return _turn(s, g.A, LEFT)
        if g.T == 3:
            return _turn(s, g.A, g.D)
        if g.T == 4:
            return Wheels(-s, s) if g.D == LEFT else Wheels(s, -s)
        cut = -s * (1.0 - g.A / 100.0)  # type 5
        return Wheels(-s, cut) if g.D == LEFT else Wheels(cut, -s)

    def wheels_of(self, state: str) -> Wheels:
        """The wheel speeds [psi/s] of one of the gene's states (what ``advance`` returns)."""
        w = self._wheels.get(state)
        if w is None:
            w = self._wheels[state] = self._make(state)
        return w

    def advance(self, blob: BlobInfo) -> str:
        """One control period: the gene's state for it, 'straight', 'left', 'right' (types 1,
        2 and 6) or 'fixed' (types 3-5); ``step`` is ``wheels_of(advance(blob))``."""
        t = self.gene.T
        self.periods += 1
        if t == 1 or t == 2:
            if self._left_in_segment <= 0:
                self._draw_segment()
            self._left_in_segment -= 1
            return self._mode
        if t == 3 or t == 4 or t == 5:
            return "fixed"
        # type 6: steer towards the largest target blob
        if not blob.seen or blob.direction == Direction.CENTRE:
            return "straight"
        return "left" if blob.direction == Direction.LEFT else "right"

    def step(self, blob: BlobInfo) -> Wheels:
        """Wheel speeds [psi/s] for one control period."""
        return self.wheels_of(self.advance(blob))


def to_velocity(
    wheels: Wheels,
    transfer: TransferSpec,
    *,
    wheel_radius_m: float,
    max_speed_mps: float | None = None,
    max_yaw_rate_radps: float | None = None,
) -> tuple[float, float]:
    """Equations (7) and (8), then the robot's bounds: (v [m/s], w [rad/s]).

    v = psi r_p (R + L) / 2 and w = zeta psi r_e (R - L) / a_e, with r_p this robot's wheel
    radius and r_e, a_e the e-puck's. On the e-puck (r_p = r_e, zeta = 1) this is its own
    differential-drive kinematics. Each component is clamped to its bound independently, as a
    Player position2d driver does.
    """
    psi = transfer.psi_rad
    v = psi * wheel_radius_m * (wheels.right + wheels.left) / 2.0
    w = transfer.zeta * psi * transfer.epuck_wheel_radius_m * (wheels.right - wheels.left) / transfer.epuck_axle_m
    if max_speed_mps is not None:
        v = min(max(v, -max_speed_mps), max_speed_mps)
    if max_yaw_rate_radps is not None:
        w = min(max(w, -max_yaw_rate_radps), max_yaw_rate_radps)
    return v, w


class VelocityMap:
    """``to_velocity`` for one robot, its constant factors multiplied once: ``vmap(wheels)``
    equals ``to_velocity(wheels, transfer, ...)`` to the last bit (the same operations in the
    same order: psi r_p and zeta psi r_e are the first products there too)."""

    def __init__(self, transfer: TransferSpec, *, wheel_radius_m: float, max_speed_mps: float | None = None,
                 max_yaw_rate_radps: float | None = None) -> None:
        psi = transfer.psi_rad
        self._kv = psi * wheel_radius_m
        self._kw = transfer.zeta * psi * transfer.epuck_wheel_radius_m
        self._axle = transfer.epuck_axle_m
        self._v_cap = max_speed_mps
        self._w_cap = max_yaw_rate_radps

    def __call__(self, wheels: Wheels) -> tuple[float, float]:
        """(v [m/s], w [rad/s]) for these wheel speeds, clamped as ``to_velocity`` clamps."""
        v = self._kv * (wheels.right + wheels.left) / 2.0
        w = self._kw * (wheels.right - wheels.left) / self._axle
        cap = self._v_cap
        if cap is not None:
            v = min(max(v, -cap), cap)
        cap = self._w_cap
        if cap is not None:
            w = min(max(w, -cap), cap)
        return v, w


def turning_wheels(gene: Gene) -> list[Wheels]:
    """Every turning state a gene can command, as wheel speeds [psi/s] (R != L).

    What ``BehaviourRunner`` sends while this gene turns: the turn segments of types 1 and 2,
    the one turn of types 3, 4 and 5, and type 6's turns towards a blob on either side. A gene
    that never turns (a zero cut, or F = 0 for a wanderer) gives none. Turning tests of
    equation (8)'s zeta use these, so zeta is matched on the turns the genes will make.
    """
    s = float(gene.S)
    if gene.T == 1:
        out = [_turn(s, gene.A, gene.D)] if gene.F > 0 else []
    elif gene.T == 2:
        out = [_turn(s, gene.Ra, RIGHT), _turn(s, gene.A, LEFT)] if gene.F > 0 else []
    elif gene.T == 3:
        out = [_turn(s, gene.A, gene.D)]
    elif gene.T == 4:
        out = [Wheels(-s, s) if gene.D == LEFT else Wheels(s, -s)]
    elif gene.T == 5:
        cut = -s * (1.0 - gene.A / 100.0)
        out = [Wheels(-s, cut) if gene.D == LEFT else Wheels(cut, -s)]
    else:
        out = [_turn(s, gene.A, LEFT), _turn(s, gene.A, RIGHT)]
    return [w for w in out if w.right != w.left]
