"""Reinforcement of the behaviour that just ran (pseudo code blocks 7-8).

The paper does not give its reward rules; these are designed once for every world and both
robots (docs/controller.md gives the reasons). A behaviour is scored when it ends, from what
it was selected for (the antigen at its start) and what it led to (the antigen now), plus
what happened while it ran:

- situation value V: collision -1, obstacle -0.25, target unseen 0, target seen +0.5;
  the reward starts as V(end) - V(start) (escaping is good, running into things is bad,
  finding the target is good, losing it is bad);
- a behaviour selected in the open (antigens 1, 2) earns from -0.5 (no net displacement) to
  +0.5 (net displacement at a reference speed in wheel units, S_ref = 500 psi/s times this
  robot's wheel radius; 0 at half of it), so going nowhere in open space (standing, spinning
  on the spot) is punished on either robot;
- tracking the target (2 -> 2): +0.25 if the target blob grew, -0.25 if it shrank;
- a behaviour selected for an obstacle or collision that ends no safer: -0.25;
- every new collision (onset of antigens 6-8) while it ran: -0.5; the stalled share of its
  periods: up to -0.5; reaching the goal while it ran: +1.
The sum is clipped to [-1, 1] (r_max) and P_im moves by eta times it (eta = 0.05, about half
the spread of P between sets for n = 5), kept in [0, 1]. Every weight is a field of
params.RewardParams.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ais.client.controller.antigen import Antigen
from ais.client.controller.params import RewardParams

__all__ = ["Outcome", "RewardParams", "reward"]


@dataclass(frozen=True)
class Outcome:
    """What happened while one behaviour ran."""

    start: Antigen  # the antigen it was selected for
    end: Antigen  # the antigen when it ended
    duration_s: float
    displacement_m: float  # straight-line odometric distance start -> end
    periods: int
    stalled_periods: int
    new_collisions: int
    area_start: float  # target blob area / image area at the start (0 unseen)
    area_end: float
    goal_reached: bool = False


def reward(outcome: Outcome, params: RewardParams, *, psi_rad: float, wheel_radius_m: float) -> float:
    """The reward in [-r_max, r_max] for one behaviour's outcome."""
    p = params
    o = outcome
    r = p.value(o.end) - p.value(o.start)
    if o.start.danger == 0 and o.duration_s > 0:
        v_ref = p.s_ref_psi * psi_rad * wheel_radius_m
        # Centred on half the reference speed: covering ground in the open earns up to
        # +w, standing or spinning on the spot costs -w, so an antibody that goes nowhere
        # loses P and the network tries another (otherwise it is selected for ever).
        ratio = min(1.0, o.displacement_m / (v_ref * o.duration_s))
        r += p.w_progress * (2.0 * ratio - 1.0)
    if o.start == Antigen.TARGET_SEEN and o.end == Antigen.TARGET_SEEN:
        grew = o.area_end - o.area_start
        if abs(grew) > p.approach_eps:
            r += math.copysign(p.w_approach, grew)
    if o.start.danger > 0 and o.end.danger >= o.start.danger:
        r -= p.w_no_escape
    r -= p.w_collision * o.new_collisions
    if o.periods > 0:
        r -= p.w_stall * o.stalled_periods / o.periods
    if o.goal_reached:
        r += p.w_goal
    return max(-p.r_max, min(p.r_max, r))
