"""What a trial is asked to do (TrialSpec) and what it did (TrialResult): plain records.

Both pickle (worker processes, Dask tasks) and the result serialises to JSON; neither holds a
connection, a proxy or a random generator, so a spec can be stored, sent and run again.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from ais.client.controller.genes import GeneticSequence, default_genes_path, read_genes
from ais.client.controller.main import ControllerKind, ControllerParams
from ais.client.controller.profile import RobotProfile

DEFAULT_TIME_LIMIT_S = 900.0  # the paper's limit, where the server names none (no world)
TRAJECTORY_EVERY_S = 0.5  # one trajectory point per this much simulated time


@dataclass(frozen=True)
class TrialSpec:
    """One trial: which robot, which controller, with what, for how long, from which seed.

    ``robot``: a robot name on the server, or a platform with one robot there.
    ``genes``: a sequence, a gene file, or None for the shipped one. ``profile``: a profile,
    a shipped name or a TOML path, or None to choose from the robot's platform and driver;
    ``profile_overrides`` replace single values (``{"transfer.zeta": 1.2}``).
    ``max_time_s`` None takes the world's limit (else 900 s). ``seed`` seeds the controller.
    ``reset``: what is started over before the trial: ``"world"`` (rebuilt with
    ``world_seed``), ``"task"`` (the task only, where the robots stand: a finished task of an
    earlier trial is not inherited), ``"none"``; True and False mean "world" and "none"; None
    resets the world iff the server is in lockstep. ``world_seed``: the seed of a world reset,
    None for ``seed``, ``"keep"`` for the server's own. ``target_color`` None takes the world's
    task colour (a server without a world needs one).
    """

    robot: str
    controller: ControllerKind = "idiotypic"
    genes: GeneticSequence | str | Path | None = None
    profile: RobotProfile | str | Path | None = None
    profile_overrides: dict[str, Any] | None = None
    params: ControllerParams | None = None
    max_time_s: float | None = None
    seed: int = 0
    reset: bool | str | None = None
    world_seed: int | str | None = None
    target_color: int | None = None
    progress_every_s: float = 30.0

    def __post_init__(self) -> None:
        if self.controller not in ("idiotypic", "rl"):
            raise ValueError(f"controller {self.controller!r}: choose 'idiotypic' or 'rl'")
        if self.max_time_s is not None and not self.max_time_s > 0:
            raise ValueError(f"max_time_s {self.max_time_s!r}: must be > 0")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed {self.seed!r}: must be an integer >= 0")
        if self.target_color is not None and not 0 <= self.target_color <= 0xFFFFFF:
            raise ValueError(f"target_color {self.target_color!r}: must be 0x000000..0xFFFFFF")
        if not self.progress_every_s > 0:
            raise ValueError(f"progress_every_s {self.progress_every_s!r}: must be > 0")
        if self.reset not in (None, True, False, "world", "task", "none"):
            raise ValueError(f"reset {self.reset!r}: choose 'world', 'task' or 'none'")
        ws = self.world_seed
        if not (ws is None or ws == "keep" or (isinstance(ws, int) and not isinstance(ws, bool) and ws >= 0)):
            raise ValueError(f"world_seed {ws!r}: an integer >= 0, 'keep' or None")

    def reset_kind(self, lockstep: bool) -> str:
        """What this trial starts over on a server in this mode: "world", "task" or "none"."""
        if self.reset is None:
            return "world" if lockstep else "none"
        if isinstance(self.reset, bool):
            return "world" if self.reset else "none"
        return self.reset


@dataclass
class TrialResult:
    """What one trial did (plain values only, so it pickles and serialises to JSON)."""

    controller: str
    robot: str
    platform: str
    world: str | None  # None: a server without a world (a real robot)
    profile: str
    seed: int
    completed: bool
    time_s: float  # [s] simulated: completion time, or the time when the trial stopped
    time_limit_s: float
    collisions: int  # presentations of antigens 6-8: selections made for one (the paper's simulated count)
    contacts: int  # physical contacts the server counted (-1 if it does not report them)
    idiotypic_difference_rate: float
    selections: int
    trajectory_length_m: float
    stop_reason: str  # "completed", "time_limit", "interrupted"
    lockstep: bool
    steps: int
    antigen_periods: list[int] = field(default_factory=list)  # periods spent per antigen 1-8
    trajectory: list[tuple[float, float, float]] = field(default_factory=list)  # (t [s], x [m], y [m])
    world_seed: int | None = None  # the seed the server's world was built with, as it reported it
    reset: str = "none"  # what the trial started over: "world", "task" or "none"
    collision_onsets: int = -1  # onsets of antigens 6-8: one after a period without one (-1: not counted)

    def summary(self) -> dict[str, Any]:
        """The result without the trajectory (what ``aisc run --json`` prints)."""
        d = asdict(self)
        d.pop("trajectory")
        d["trajectory_points"] = len(self.trajectory)
        return d


def load_genes(genes: GeneticSequence | str | Path | None) -> GeneticSequence:
    """A sequence as given, read from a path, or the shipped default."""
    if isinstance(genes, GeneticSequence):
        return genes
    return read_genes(default_genes_path() if genes is None else genes)
