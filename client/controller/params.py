"""Every parameter of the controller (and of the GA that feeds it) as one validated TOML file.

The paper fixes b, k1, k2, k3, phi, N0, rho and n (sections 3.3 and 5.1) and leaves the rest
open: how P is scaled, whether P and N are bounded, when a behaviour is scored, the reward
rules and their magnitudes, the RL step eta, the speed caps after equations (7) and (8) and
the GA's limits. Each of those is a named field here with one sentence of why (its
description) and where its value comes from (``source``). A params file has the sections
``[network]``, ``[behaviour]``, ``[reward]``, ``[drive]`` and ``[ga]`` (with ``[ga.limits]``);
a missing key takes the default below, an unknown key or an out-of-range value is refused
with the file and the key named. ``client/data/params/paper.toml`` is the defaults written
out by :func:`~ais.client.controller.params_toml.params_text`; ``aisc calibrate`` writes other
files in the same form.
"""

from __future__ import annotations

import difflib
import hashlib
import json
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ais.client.controller.antigen import Antigen
from ais.client.controller.dotted import set_dotted
from ais.proto.tomlfile import read_toml

PAPER = "paper"
IMPL = "this implementation"


def _f(default: Any, why: str, source: str, **kw: Any) -> Any:
    """A field with its reason (description) and the origin of its default (source)."""
    return Field(default, description=why, json_schema_extra={"source": source}, **kw)


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class NetworkParams(_Section):
    """Equations (1)-(6): the immune network."""

    b: float = _f(200.0, "scale of the clone-count update of eq. (5): how far one presentation moves N"
                  " (against N0) towards the new affinity", f"{PAPER}, section 5.1", ge=0)
    k1: float = _f(0.30, "weight of stimulation, eq. (2)", f"{PAPER}, section 5.1", ge=0)
    k2: float = _f(1.85, "weight of suppression, eq. (3)", f"{PAPER}, section 5.1", ge=0)
    k3: float = _f(0.0, "antibody death rate of eq. (5): the share of N lost per presentation; 0 keeps"
                   " every presentation's clones for the whole trial", f"{PAPER}, section 5.1 (as in its"
                   " refs 8 and 9)", ge=0, le=1)
    phi: float = _f(25.0, "scale of the concentrations of eq. (6), which enter eqs. (2)-(3) squared",
                    f"{PAPER}, section 5.1", ge=0)
    n0: float = _f(1000.0, "clones of every antibody at the start (N_t0)", f"{PAPER}, section 3.3", gt=0)
    rho: float = _f(8.0, "weight of collisions in eq. (1) when the sets' task results weight P",
                    f"{PAPER}, section 3.3", ge=0)
    fitness: Literal["normalised", "printed"] = _f(
        "normalised", "reading of eq. (1): 'normalised' mu_i = (t_i + rho c_i)^-1 / sum_k (t_k + rho c_k)^-1"
        " (a relative fitness that sums to 1); 'printed' (t_i + rho c_i)^-1 (sum_k (t_k + rho c_k))^-1"
        " as typeset, which falls with the square of the task time", f"{IMPL} (docs/controller.md)")
    p_scale: float = _f(1.0, "P_ij = p_scale (score_ij / 100) mu_i: the file's scores are percentages, so"
                        " /100 puts P in [0, 1] as the (1 - P) of eq. (2) expects", f"{IMPL}", gt=0)
    clip_p: bool = _f(False, "keep P within [p_min, p_max] after every reinforcement; off: the paper gives"
                      " no bound, and at a floor of 0 an antibody RL has zeroed keeps P2 = alpha > 0 and gains"
                      " clones for ever (docs/fidelity.md, W3 seed 5)", f"{PAPER} (no bound printed)")
    p_min: float = _f(0.0, "lower bound of P when clip_p", f"{IMPL}")
    p_max: float = _f(1.0, "upper bound of P when clip_p: (1 - P) of eq. (2) stays >= 0", f"{IMPL}")
    floor_n: bool = _f(True, "floor the result of eq. (5) at 0: N is 'the number of clones', a count, and"
                       " eq. (6) divides by the total; unfloored, a strong suppression drives the total below 0,"
                       " every concentration goes to 0 and the choice becomes a coin toss (docs/fidelity.md)",
                       f"{PAPER}, section 3.3 (number of clones)")
    select_after_update: bool = _f(True, "choose the highest concentration after eq. (5) has updated this"
                                   " presentation's column (false: the concentrations before it, pseudo"
                                   " code block 9 before block 10)", f"{IMPL}")

    @model_validator(mode="after")
    def _bounds(self) -> "NetworkParams":
        if not self.p_min < self.p_max:
            raise ValueError(f"p_min {self.p_min} must be below p_max {self.p_max}")
        return self


class BehaviourParams(_Section):
    """When a running behaviour ends and is scored (the paper gives no rule)."""

    min_s: float = _f(0.5, "[s] a behaviour runs at least this long, so an antigen that flickers across a"
                      " threshold does not re-select and re-score every period", f"{IMPL}", gt=0)
    max_s: float = _f(3.0, "[s] a behaviour that keeps its antigen is scored and re-selected after this"
                      " long, so the network can change its mind", f"{IMPL}", gt=0)
    danger_ends: bool = _f(True, "a more dangerous antigen (free < obstacle < collision) ends the running"
                           " behaviour at once, whatever its age: escaping must not wait", f"{IMPL}")
    turn_segment_s: float = _f(0.5, "[s] types 1 and 2 draw 'turn or straight' once per segment, so F % of"
                               " the time is F % of the segments and each turn lasts long enough to change"
                               " the heading", f"{IMPL}", gt=0)

    @model_validator(mode="after")
    def _order(self) -> "BehaviourParams":
        if not self.min_s <= self.max_s:
            raise ValueError(f"min_s ({self.min_s}) must not exceed max_s ({self.max_s})")
        return self


class RewardParams(_Section):
    """Weights of the reward rules (reward.py): one set for every world and both robots."""

    v_collision: float = _f(-1.0, "situation value of a collision (antigens 6-8): running into things is"
                            " bad, escaping good", f"{IMPL}")
    v_obstacle: float = _f(-0.25, "situation value of an obstacle (3-5): meeting one while wandering is"
                           " normal in a maze, so it costs little", f"{IMPL}")
    v_unseen: float = _f(0.0, "situation value of 'target unseen' (1)", f"{IMPL}")
    v_seen: float = _f(0.5, "situation value of 'target seen' (2): finding the target is good, losing it"
                       " bad", f"{IMPL}")
    w_progress: float = _f(0.5, "a behaviour selected in the open earns -w (no net displacement) to +w (at"
                           " the reference speed), so one that goes nowhere loses P", f"{IMPL}", ge=0)
    s_ref_psi: float = _f(500.0, "[psi/s] reference wheel speed of the progress term, times this robot's"
                          " wheel radius, so it means the same on both robots", f"{IMPL}", gt=0)
    w_approach: float = _f(0.25, "tracking the target (2 -> 2): +w if its blob grew, -w if it shrank",
                           f"{IMPL}", ge=0)
    approach_eps: float = _f(0.002, "a blob area change below this share of the image is no change",
                             f"{IMPL}", ge=0)
    w_no_escape: float = _f(0.25, "penalty for an avoidance behaviour (selected for 3-8) that ends no"
                            " safer", f"{IMPL}", ge=0)
    w_collision: float = _f(0.5, "penalty per collision onset (antigens 6-8) while it ran", f"{IMPL}", ge=0)
    w_stall: float = _f(0.5, "penalty for the stalled share of its periods (pushing against a wall)",
                        f"{IMPL}", ge=0)
    w_goal: float = _f(1.0, "reward for reaching the goal while it ran", f"{IMPL}", ge=0)
    r_max: float = _f(1.0, "the reward is clipped to [-r_max, r_max]", f"{IMPL}", gt=0)
    eta: float = _f(0.05, "RL step: P_im += eta x network.p_scale x reward, in units of the unscaled P (0.05"
                    " is about half the spread of P between sets for n = 5 and scores of 40-90 %), so p_scale"
                    " changes the network's regime and not how fast RL reorders the sets", f"{IMPL}", ge=0)

    def value(self, antigen: Antigen) -> float:
        """Situation value V of an antigen."""
        if antigen.is_collision:
            return self.v_collision
        if antigen.is_obstacle:
            return self.v_obstacle
        return self.v_seen if antigen == Antigen.TARGET_SEEN else self.v_unseen


class DriveParams(_Section):
    """What happens to (v, w) after equations (7) and (8)."""

    clamp: bool = _f(True, "clamp v and w, each on its own, to the base's bounds from its position2d"
                     " geometry (Stage's pioneer2dx: 0.5 m/s, 90 deg/s), as a Player driver does",
                     f"{IMPL} (Stage's bounds)")
    max_speed_mps: float = _f(0.0, "[m/s] a tighter cap on |v| than the base's; 0 = the base's", f"{IMPL}",
                              ge=0)
    max_yaw_rate_radps: float = _f(0.0, "[rad/s] a tighter cap on |w| than the base's; 0 = the base's",
                                   f"{IMPL}", ge=0)


class AttributeLimits(_Section):
    """Inclusive integer bounds of every behaviour attribute in the GA, ``[low, high]``."""

    T: tuple[int, int] = _f((1, 6), "behaviour type (Table 1)", PAPER)
    S: tuple[int, int] = _f((200, 900), "[psi/s] wheel speed: the e-puck's motors top out at 919 psi/s; below"
                            " 200 psi/s a behaviour crawls", f"{IMPL} (the paper limits attributes, ref 18)")
    F: tuple[int, int] = _f((0, 100), "[%] frequency of turn", PAPER)
    A: tuple[int, int] = _f((0, 100), "[%] angle of turn", PAPER)
    D: tuple[int, int] = _f((1, 2), "direction of turn, 1 = left, 2 = right", PAPER)
    Rf: tuple[int, int] = _f((0, 100), "[%] frequency of right turn", PAPER)
    Ra: tuple[int, int] = _f((0, 100), "[%] angle of right turn", PAPER)

    @model_validator(mode="after")
    def _ordered(self) -> "AttributeLimits":
        for name in ("T", "S", "F", "A", "D", "Rf", "Ra"):
            lo, hi = getattr(self, name)
            if lo > hi:
                raise ValueError(f"attribute limits: {name} low {lo} > high {hi}")
        if self.T[0] < 1 or self.T[1] > 6:
            raise ValueError(f"attribute limits: T {self.T} outside the six types 1..6")
        if self.D != (1, 2):
            raise ValueError(f"attribute limits: D must be (1, 2), got {self.D}")
        if self.S[0] < 0 or self.S[1] > 1000:
            raise ValueError(f"attribute limits: S {self.S} outside the genetic file's 0..1000")
        for name in ("F", "A", "Rf", "Ra"):
            lo, hi = getattr(self, name)
            if lo < 0 or hi > 100:
                raise ValueError(f"attribute limits: {name} ({lo}, {hi}) outside 0..100 %")
        return self

    def arrays(self) -> tuple[Any, Any]:
        """Low and high bounds as two ``(7,)`` int64 arrays in the GA's column order T S F A D Rf Ra."""
        import numpy as np

        names = ("T", "S", "F", "A", "D", "Rf", "Ra")
        lo = np.array([getattr(self, n)[0] for n in names], dtype=np.int64)
        hi = np.array([getattr(self, n)[1] for n in names], dtype=np.int64)
        return lo, hi


class GaParams(_Section):
    """The LTL phase (section 3.2, docs/evolution.md); ``aisc evolve`` options override them."""

    populations: int = _f(5, "n: populations evolved apart, one solution set each", f"{PAPER}, sections 3.3"
                          " and 5", ge=1)
    size: int = _f(10, "robots per population", f"{PAPER}, section 5", ge=2)
    mutation: float = _f(0.05, "gamma: rate of complete replacement and of single-attribute mutation",
                         f"{PAPER}, section 5", ge=0, le=1)
    rho: float = _f(1.0, "weight of collisions in eq. (1) in the GA", f"{PAPER}, section 3.2", ge=0)
    generations: int = _f(10, "cap on generations per population (the random one included)", f"{IMPL}", ge=1)
    patience: int = _f(2, "a population has converged when this many generations in a row mostly complete",
                       f"{IMPL}", ge=1)
    complete_fraction: float = _f(0.8, "share of a generation that must complete the task to count towards"
                                  " convergence", f"{IMPL}", gt=0, le=1)
    elite: int = _f(1, "fittest robots copied unchanged into the next generation", f"{IMPL}", ge=0)
    initial_score: float = _f(50.0, "[%] score of a new random behaviour", f"{IMPL} (the paper's example"
                              " line ends in 50)", ge=0, le=100)
    replace_below: float = _f(25.0, "[%] the GA's RL replaces a behaviour whose score falls below this by a"
                              " new random one", f"{IMPL}", ge=0, le=100)
    time_limit_s: float = _f(300.0, "[s] simulated time of one evaluation; a failed run's time is"
                             " extrapolated from its route progress", f"{IMPL}", gt=0)
    limits: AttributeLimits = Field(default_factory=AttributeLimits, description="attribute bounds")

    @model_validator(mode="after")
    def _elite(self) -> "GaParams":
        if self.elite >= self.size:
            raise ValueError(f"elite {self.elite} must be below size {self.size}")
        return self


SECTIONS = ("network", "behaviour", "reward", "drive", "ga")


class ControllerParams(_Section):
    """Everything the STL loop (and the GA feeding it) is tuned by: one set for all worlds and robots.

    ``period_s`` is the world's control period: the server's value replaces it when a trial
    binds to a robot, and it is not part of a params file.
    """

    network: NetworkParams = Field(default_factory=NetworkParams)
    behaviour: BehaviourParams = Field(default_factory=BehaviourParams)
    reward: RewardParams = Field(default_factory=RewardParams)
    drive: DriveParams = Field(default_factory=DriveParams)
    ga: GaParams = Field(default_factory=GaParams)
    period_s: float = Field(0.1, gt=0, description="[s] control period, from the world")

    @classmethod
    def load(cls, path: str | Path) -> "ControllerParams":
        """A params file (see :func:`load_params`)."""
        return load_params(path)

    @classmethod
    def paper(cls) -> "ControllerParams":
        """The shipped ``paper.toml``: the paper's values and this implementation's defaults."""
        return load_params(paper_params_path())

    def file_dict(self) -> dict[str, Any]:
        """The sections a params file holds (no period_s), as plain values."""
        return self.model_dump(mode="json", include=set(SECTIONS))

    def digest(self) -> str:
        """sha256 of the parameter values (not of a file's comments or layout)."""
        return hashlib.sha256(json.dumps(self.file_dict(), sort_keys=True).encode()).hexdigest()

    def with_values(self, values: dict[str, Any]) -> "ControllerParams":
        """A validated copy with dotted keys replaced, e.g. ``{"network.k1": 0.6}``."""
        data = self.file_dict()
        for key, value in values.items():
            set_dotted(data, key, value, "params key")
        try:
            return ControllerParams.model_validate({**data, "period_s": self.period_s})
        except ValidationError as exc:
            raise ValueError(f"params {values}: {_describe(exc)}") from None


class ParamsError(ValueError):
    """A params file that cannot be used: names the file and the key."""


def _model_at(loc: tuple) -> type[BaseModel] | None:
    model: type[BaseModel] = ControllerParams
    for part in loc:
        field = model.model_fields.get(str(part))
        if field is None or not (isinstance(field.annotation, type) and issubclass(field.annotation, BaseModel)):
            return None
        model = field.annotation
    return model


def _describe(exc: ValidationError) -> str:
    errors = exc.errors()
    err = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
    loc = tuple(err["loc"])
    dotted = ".".join(str(p) for p in loc) or "(top level)"
    if err["type"] == "extra_forbidden":
        parent = _model_at(loc[:-1])
        names = [n for n in (parent.model_fields if parent else {}) if not (parent is ControllerParams
                                                                          and n == "period_s")]
        close = difflib.get_close_matches(str(loc[-1]), names, n=1, cutoff=0.5)
        hint = f" (did you mean '{close[0]}'?)" if close else f" (known keys: {', '.join(names)})"
        return f"unknown key '{dotted}'{hint}"
    msg = err["msg"].removeprefix("Value error, ")
    got = err.get("input")
    return f"key '{dotted}': {msg}" + ("" if isinstance(got, dict) or got is None else f" (got {got!r})")


def parse_value(raw: str) -> bool | int | float | str:
    """A value typed on a command line (``true``, ``3``, ``0.5``, ``printed``), for a params key."""
    text = raw.strip()
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def parse_override(text: str) -> tuple[str, bool | int | float | str]:
    """``KEY=VALUE`` (e.g. ``network.clip_p=true``) as (dotted key, value)."""
    key, sep, raw = text.partition("=")
    if not sep or not key.strip():
        raise ParamsError(f"override {text!r}: give KEY=VALUE, e.g. network.clip_p=true")
    return key.strip(), parse_value(raw)


def shipped_params() -> list[str]:
    """Names of the params files shipped with the package (``paper``: the defaults; ``calibrated``)."""
    return sorted(p.stem for p in paper_params_path().parent.glob("*.toml"))


def params_path(path: str | Path) -> Path:
    """A params file's path: a file, or the name of a shipped one (``paper``, ``calibrated``),
    as ``--world W2`` names a shipped world."""
    p = Path(path)
    if p.exists() or p.suffix or len(p.parts) != 1:
        return p
    shipped = paper_params_path().parent / f"{p.name}.toml"
    if shipped.exists():
        return shipped
    raise ParamsError(f"params {str(path)!r}: no such file and no shipped params of that name"
                      f" (shipped: {', '.join(shipped_params())})")


def load_params(path: str | Path) -> ControllerParams:
    """Read and validate a params file (or a shipped one by name); ParamsError names the file
    and the key at fault."""
    p = params_path(path)
    data = read_toml(p, ParamsError, "params")
    if "period_s" in data:
        raise ParamsError(f"{p}: key 'period_s' is the world's control period, not a parameter: remove it")
    try:
        return ControllerParams.model_validate(data)
    except ValidationError as exc:
        raise ParamsError(f"{p}: {_describe(exc)}") from None


def paper_params_path() -> Path:
    """The shipped params file with the paper's values and this implementation's defaults."""
    return Path(str(resources.files("ais.client") / "data" / "params" / "paper.toml"))


def resolve_params(path: str | Path | None) -> ControllerParams:
    """A params file, or the defaults (what paper.toml holds) for None."""
    return ControllerParams() if path is None else load_params(path)


if __name__ == "__main__":  # the documented way paper.toml is made (ais.client.controller.params_cli)
    from ais.client.controller.params_cli import main

    raise SystemExit(main())
