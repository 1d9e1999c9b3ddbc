"""The unit of work of an evolution: one evaluation (one e-puck trial) and its result.

An :class:`EvalJob` is self-contained and picklable: the genome, its starting scores and two
seeds. Its result depends on nothing else (not on the worker that runs it, nor on what ran
before in that worker), which is what makes parallel runs, resumed runs and uninterrupted runs
give the same evolution.
"""

from __future__ import annotations

from dataclasses import dataclass

from pydantic import BaseModel, ConfigDict, Field

from ais.client.controller.params import ControllerParams


class EvalSettings(BaseModel):
    """How one evaluation is run: the same for every robot of an evolution (docs/evolution.md)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    robot: str = Field("epuck", description="robot description the server simulates")
    world: str = Field("E", description="world the robot is evaluated in")
    time_limit_s: float = Field(300.0, gt=0, description="[s] simulated time after which a run fails;"
                                " a failed run's task time t is this limit")
    replace_below: float = Field(25.0, ge=0, le=100, description="[%] RL replacement level: a behaviour"
                                 " whose score falls below this is replaced by a new random one")
    route_gate_m: float = Field(0.1, gt=0, description="[m] a run enters the next route segment within"
                                " this distance of its door waypoint (route.py)")
    fail_time_cap: float = Field(10.0, ge=1, description="a run that made no progress counts as this many"
                                 " time limits (route.py)")
    server_timeout_s: float = Field(30.0, gt=0, description="[s] bounded wait for any server reply; a"
                                    " server that stays silent longer is an error, never a fitness value")
    controller: ControllerParams = Field(default_factory=ControllerParams, description="the controller's"
                                         " params (behaviour timing, reward, eta) the evaluations run with")


@dataclass(frozen=True)
class EvalJob:
    """One robot of one generation of one population, to be run once."""

    pop: int
    generation: int
    robot: int
    genome: tuple[tuple[int, ...], ...]  # 8 rows of T, S, F, A, D, Rf, Ra
    scores: tuple[float, ...]  # starting score [%] of each behaviour
    world_seed: int  # the server's reset seed
    ctrl_seed: int  # the controller's own randomness


@dataclass(frozen=True)
class EvalResult:
    """What one evaluation measured, and the genome it ended with."""

    pop: int
    generation: int
    robot: int
    time_s: float  # [s] task time; extrapolated from route progress if not completed (route.py)
    collisions: int  # as the controller's trial counts them
    complete: bool
    progress: float  # furthest fraction of the world's route reached, 0..1 (1 if completed)
    genome: tuple[tuple[int, ...], ...]  # after RL replacements during the run
    scores: tuple[float, ...]  # final reinforcement scores [%]
    replacements: int  # behaviours replaced by the RL rule during the run
    steps: int  # control steps run
    wall_s: float  # [s] wall time the evaluation took (for benchmarks only; never used in the GA)
