"""The generic main module (section 4.1): one control period of the short-term learning loop.

Blocks 2-3 (read the genetic sequence, build P and I) happen at construction. Each call of
``step`` is one pass of the REPEAT loop: determine the antigen (6), and, if the running
behaviour has ended, score it (7), update P (8), select a behaviour (9) and update the
concentrations (10); then execute the behaviour for one period (11) and convert its wheel
speeds to (v, w) by equations (7) and (8). Blocks 1, 4 and 5 are the robot module's.

How long a behaviour runs before it is scored (docs/controller.md; params.BehaviourParams):
- at least ``behaviour.min_s`` (0.5 s), so a flickering antigen cannot re-select every period;
- at most ``behaviour.max_s`` (3 s), so a behaviour that keeps its antigen is still scored
  and the network can change its mind;
- in between it ends as soon as the antigen changes;
- an antigen of higher danger (obstacle over free, collision over obstacle) ends it at once,
  whatever its age (``behaviour.danger_ends``).
Seconds are the same on both robots because the genes are wheel speeds, which scale with
wheel size and hence with the robot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ais.client.controller.antigen import DANGER, Antigen, antigen_coder, encode_antigen
from ais.client.controller.behaviours import BehaviourRunner, VelocityMap, Wheels
from ais.client.controller.frozen import filled
from ais.client.controller.genes import GeneticSequence
from ais.client.controller.network import ImmuneNetwork, Selection
from ais.client.controller.params import ControllerParams
from ais.client.controller.profile import RobotProfile
from ais.client.controller.reward import Outcome, reward
from ais.client.controller.robot import DriveLimits, Perception

ControllerKind = Literal["idiotypic", "rl"]
__all__ = ["ControllerKind", "ControllerParams", "MainModule"]


def _cap(base: float | None, tighter: float) -> float | None:
    if tighter <= 0:
        return base
    return tighter if base is None else min(base, tighter)


def _caps(params: ControllerParams, limits: DriveLimits) -> tuple[float | None, float | None]:
    """The (|v|, |w|) caps after equations (7) and (8): the base's bounds and the params' tighter ones."""
    d = params.drive
    v = limits.max_speed_mps if d.clamp else None
    w = limits.max_yaw_rate_radps if d.clamp else None
    return _cap(v, d.max_speed_mps), _cap(w, d.max_yaw_rate_radps)


@dataclass(slots=True)
class _Running:
    """The behaviour now in control and what has happened since it started."""

    selection: Selection
    antigen: Antigen
    runner: BehaviourRunner
    t0: float
    x0: float
    y0: float
    area0: float
    danger: int  # the antigen's
    periods: int = 0
    stalled: int = 0
    collisions: int = 0
    outputs: dict[str, tuple[Wheels, tuple[float, float]]] = field(default_factory=dict)  # by runner state


class MainModule:
    """The STL controller: antigens in, behaviour selection, (v, w) out; one robot-agnostic class."""

    def __init__(
        self,
        genes: GeneticSequence,
        profile: RobotProfile,
        limits: DriveLimits,
        *,
        kind: ControllerKind = "idiotypic",
        params: ControllerParams = ControllerParams(),
        rng: np.random.Generator,
    ) -> None:
        if kind not in ("idiotypic", "rl"):
            raise ValueError(f"controller {kind!r}: choose 'idiotypic' or 'rl'")
        self.genes = genes
        self.profile = profile
        self.limits = limits
        self.kind = kind
        self.params = params
        self._rng = rng
        self.network = ImmuneNetwork(genes, params.network, idiotypic=kind == "idiotypic", rng=rng)
        self._segment_periods = max(1, round(params.behaviour.turn_segment_s / params.period_s))
        self._running: _Running | None = None
        self._last_collision = False  # the last period's antigen was a collision
        self.antigen: Antigen | None = None
        # Collisions as the paper counts them in simulation: "each time any of the antigens 6, 7
        # or 8 are presented", i.e. every selection made for one (docs/fidelity.md, section 5).
        self.collisions = 0
        self.collision_onsets = 0  # a collision antigen after a period without one
        self._antigen_counts = [0] * 9  # periods per antigen value 1-8 (a list: counted every period)
        self.last_reward: float | None = None
        self.last_wheels = Wheels(0.0, 0.0)
        self._caps = _caps(params, limits)
        # The profile and limits are fixed from here on: Table 1's coding and equations (7) and
        # (8) for this robot, with what they fix worked out once.
        self._coder = antigen_coder(profile.distance)
        bp = params.behaviour
        self._min_s, self._max_s, self._danger_ends = bp.min_s, bp.max_s, bp.danger_ends
        # eta is in units of the unscaled P, so p_scale sets the network's regime (P against
        # the 1 of eq. 2 and against N0) without changing how fast RL reorders the sets.
        self._p_step = params.reward.eta * params.network.p_scale  # x reward: the RL step
        self._velocity = VelocityMap(profile.transfer, wheel_radius_m=limits.wheel_radius_m,
                                     max_speed_mps=self._caps[0], max_yaw_rate_radps=self._caps[1])

    # -- statistics ------------------------------------------------------------------------
    @property
    def selections(self) -> int:
        """Behaviour selections so far."""
        return self.network.selections

    @property
    def difference_rate(self) -> float:
        """Idiotypic difference rate e (0 for RL-only)."""
        return self.network.difference_rate

    @property
    def antigen_counts(self) -> np.ndarray:
        """Control periods per antigen so far, ``(8,)`` ints by column (antigen - 1); a copy."""
        return np.array(self._antigen_counts[1:], dtype=int)

    @property
    def running(self) -> Selection | None:
        """The selection now in control."""
        return self._running.selection if self._running else None

    # -- the loop --------------------------------------------------------------------------
    def _ends(self, run: _Running, antigen: Antigen, danger: int, t: float) -> bool:
        age = t - run.t0 + 1e-9
        if age >= self._max_s:
            return True
        if self._danger_ends and danger > run.danger:
            return True
        return antigen != run.antigen and age >= self._min_s

    def _score(self, run: _Running, perc: Perception, antigen: Antigen, goal: bool) -> None:
        out = filled(Outcome, {  # Outcome(...), without the frozen dataclass's __setattr__
            "start": run.antigen,
            "end": antigen,
            "duration_s": perc.time_s - run.t0,
            "displacement_m": math.hypot(perc.x - run.x0, perc.y - run.y0),
            "periods": run.periods,
            "stalled_periods": run.stalled,
            "new_collisions": run.collisions,
            "area_start": run.area0,
            "area_end": perc.blob.area_frac,
            "goal_reached": goal,
        })
        r = reward(out, self.params.reward, psi_rad=self.profile.transfer.psi_rad,
                   wheel_radius_m=self.limits.wheel_radius_m)
        self.last_reward = r
        self.network.reinforce(run.selection.chosen, run.antigen.index, self._p_step * r)

    def _select(self, perc: Perception, antigen: Antigen) -> None:
        sel = self.network.select(antigen.index)
        self.collisions += int(antigen.is_collision)
        gene = self.genes.sets[sel.chosen][antigen.index]
        self._running = _Running(
            selection=sel,
            antigen=antigen,
            runner=BehaviourRunner(gene, self._rng, segment_periods=self._segment_periods),
            t0=perc.time_s,
            x0=perc.x,
            y0=perc.y,
            area0=perc.blob.area_frac,
            danger=antigen.danger,
        )

    def step(self, perc: Perception) -> tuple[float, float]:
        """One control period: returns the set-point (v [m/s], w [rad/s])."""
        blob = perc.blob
        antigen = self._coder.encode(perc.readings, target_seen=blob.seen)
        self.antigen = antigen
        self._antigen_counts[antigen] += 1  # an IntEnum indexes by its value
        danger = DANGER[antigen]  # antigen.danger and .is_collision without their calls, every period
        collision = danger == 2
        onset = collision and not self._last_collision
        if onset:
            self.collision_onsets += 1
        self._last_collision = collision
        run = self._running
        if run is not None:
            if onset:
                run.collisions += 1
            if self._ends(run, antigen, danger, perc.time_s):
                self._score(run, perc, antigen, goal=False)
                run = None
        if run is None:
            self._select(perc, antigen)
            run = self._running
        assert run is not None
        run.periods += 1
        run.stalled += int(perc.stall)
        # runner.step(blob), and (v, w) by equations (7) and (8): each made once per state
        state = run.runner.advance(blob)
        out = run.outputs.get(state)
        if out is None:
            wheels = run.runner.wheels_of(state)
            out = run.outputs[state] = (wheels, self._velocity(wheels))
        self.last_wheels = out[0]
        return out[1]

    def finish(self, perc: Perception, *, goal: bool) -> None:
        """Score the behaviour in control when the trial ends (goal reached or time out)."""
        if self._running is not None and perc.time_s > self._running.t0:
            antigen = encode_antigen(perc.readings, self.profile.distance, target_seen=perc.blob.seen)
            self._score(self._running, perc, antigen, goal=goal)
        self._running = None
