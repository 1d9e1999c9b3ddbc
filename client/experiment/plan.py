"""The trial plan of an experiment: which trials, in which scenarios, with which seeds.

For each world, ``runs`` pairs; a pair is one trial per controller in the same scenario (the
world reset with the pair's world seed, which in W3 and W4 also draws the obstacles, the block
and the start, as the paper changes them after each pair). Seeds are derived from the
experiment's ``seed`` by hashing names, not by counting, so the seed of a trial depends only on
its (world, pair, controller) and never on which other worlds or controllers are planned.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass

from pydantic import BaseModel, ConfigDict, Field, field_validator

CONTROLLERS = ("idiotypic", "rl")
SEED_BITS = 31  # seeds stay non-negative 32-bit integers on every side of the wire


def derive_seed(seed: int, *parts: object) -> int:
    """A seed in [0, 2**31) from the experiment seed and a path of names (stable across runs)."""
    text = json.dumps([int(seed), *[str(p) for p in parts]])
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "big") % (1 << SEED_BITS)


class ExperimentSettings(BaseModel):
    """Everything that decides an experiment's trials and their results (stored with it).

    Two runs with equal settings are the same experiment: the second resumes the first. How it
    runs (workers, scheduler, output) is not a setting, since it does not change a result.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    worlds: tuple[str, ...] = Field(min_length=1, description="worlds, in the order given")
    runs: int = Field(ge=1, description="pairs of trials per world")
    controllers: tuple[str, ...] = Field(min_length=1, description="controllers of each pair")
    robot: str = Field(min_length=1, description="platform the embedded servers simulate")
    seed: int = Field(ge=0, description="the experiment seed every trial seed derives from")
    genes_digest: str = Field(description="sha256 of the genetic sequence (canonical text)")
    params_digest: str = Field("", description="sha256 of the controller params file; '' = defaults")
    max_time_s: float | None = Field(None, gt=0, description="[s] trial limit; None = each world's own")
    profile_digest: str = Field("", description="sha256 of the robot profile given (--profile); '' = the one"
                                " chosen for the robot's platform and driver")

    @field_validator("worlds", "controllers")
    @classmethod
    def _no_duplicates(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        dup = sorted({x for x in v if v.count(x) > 1})
        if dup:
            raise ValueError(f"given more than once: {', '.join(dup)}")
        return v

    @field_validator("controllers")
    @classmethod
    def _known_controllers(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        bad = [c for c in v if c not in CONTROLLERS]
        if bad:
            raise ValueError(f"unknown controller {bad[0]!r}: choose from {', '.join(CONTROLLERS)}")
        return v

    def to_json(self) -> str:
        """Canonical JSON (sorted keys): equal settings give equal text."""
        return json.dumps(self.model_dump(mode="json"), sort_keys=True)

    def differences(self, other: "ExperimentSettings") -> list[str]:
        """``field: stored X, given Y`` for every field where ``other`` (stored) differs from these."""
        a, b = self.model_dump(mode="json"), other.model_dump(mode="json")
        return [f"{k}: stored {b[k]!r}, given {a[k]!r}" for k in a if a[k] != b[k]]


@dataclass(frozen=True)
class PlannedTrial:
    """One trial of the plan: its key (world, controller, pair) and its two seeds."""

    world: str
    controller: str
    pair: int  # 0-based pair index within the world
    world_seed: int  # the server's reset seed, shared by every controller of the pair
    controller_seed: int  # the controller's own randomness, one per trial

    @property
    def key(self) -> tuple[str, str, int]:
        """The trial's identity within its experiment (the database's unique key)."""
        return (self.world, self.controller, self.pair)


def world_seed(settings: ExperimentSettings, world: str, pair: int) -> int:
    """The scenario of a pair: the same for every controller of it."""
    return derive_seed(settings.seed, "world", world, pair)


def controller_seed(settings: ExperimentSettings, world: str, pair: int, controller: str) -> int:
    """The controller's seed of one trial."""
    return derive_seed(settings.seed, "controller", world, pair, controller)


def plan_trials(settings: ExperimentSettings) -> list[PlannedTrial]:
    """Every trial of the experiment, world by world, pair by pair, controller by controller.

    World-major order lets a worker keep one server for many trials in a row (a server serves
    one world; a new world costs a server start).
    """
    out = []
    for world in settings.worlds:
        for pair in range(settings.runs):
            ws = world_seed(settings, world, pair)
            for c in settings.controllers:
                out.append(PlannedTrial(world=world, controller=c, pair=pair, world_seed=ws,
                                        controller_seed=controller_seed(settings, world, pair, c)))
    return out
