"""Find controller params whose mean idiotypic difference rate e lands in a target band.

Section 5.1 of the paper: "a set of parameters that proves able to generate mean e values in
this region [75 +- 10 %] is thus selected for all the idiotypic experiments, and kept
constant throughout". Here the parameters searched are the knobs that set e in this
implementation (docs/fidelity.md): by default the network's b, k1, k2 and phi and the RL step
eta, each within a range, searched in log space by a (1+1) evolution strategy with pattern
moves: from the base params, draw a neighbour, keep it if its mean e is nearer the target,
widen the step after a success and narrow it after a failure; after a success, first try the
same move again from the new point (doubled), because e moves monotonically along most
directions of these knobs and a random walk alone needs many candidates to travel the factor
of 10-100 that separates the paper's values from ones that give its e here. The search stops
when a candidate's mean e lies in the band or the budget of candidates is spent.

The mean e of a candidate is measured over calibration trials: ``runs`` idiotypic trials in
each calibration world, each on an embedded lockstep server built with a calibration seed.
Calibration seeds are derived from ``seed`` under the name "calibrate" (not the experiment's
"world" and "controller" names), so they are not the seeds an experiment runs. Trials are
deterministic, so measuring the written params again on the same trials gives the same e.
"""

from __future__ import annotations

import hashlib
import json
import math
import multiprocessing as mp
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from ais.client.controller.params import ControllerParams

SEED_BITS = 31
# Where e comes from here: the RL step moves P away from what N remembers (eta), N's memory
# against its start (b), and the idiotypic terms (k1, k2, phi) where the idiotope lets them act.
DEFAULT_KNOBS: dict[str, tuple[float, float]] = {
    "network.b": (20.0, 2000.0),
    "network.k1": (0.05, 20.0),
    "network.k2": (0.2, 100.0),
    "network.phi": (5.0, 500.0),
    "reward.eta": (0.01, 0.5),
}


def calibration_seed(seed: int, world: str, k: int) -> int:
    """The seed of calibration trial k in a world (disjoint by name from an experiment's seeds)."""
    text = json.dumps([int(seed), "calibrate", str(world), int(k)])
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "big") % (1 << SEED_BITS)


class CalibrationSpec(BaseModel):
    """What a calibration aims at and which trials measure it."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    target_e: float = Field(0.75, ge=0, le=1, description="target mean idiotypic difference rate")
    band: float = Field(0.10, gt=0, le=1, description="accepted |mean e - target|")
    worlds: tuple[str, ...] = Field(("W1", "W2", "W3", "W4"), min_length=1, description="calibration worlds")
    runs: int = Field(4, ge=1, description="idiotypic trials per world per candidate")
    robot: str = Field("pioneer", description="platform of the embedded servers")
    seed: int = Field(0, ge=0, description="seed of the calibration seeds and of the search")
    budget: int = Field(12, ge=1, description="candidates measured at most (the base params included)")
    max_time_s: float | None = Field(None, gt=0, description="[s] trial limit; None = each world's")
    knobs: dict[str, tuple[float, float]] = Field(default_factory=lambda: dict(DEFAULT_KNOBS),
                                                  description="dotted params key -> (low, high), searched in log")

    @field_validator("knobs")
    @classmethod
    def _ranges(cls, v: dict[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
        if not v:
            raise ValueError("at least one knob to search")
        for key, (lo, hi) in v.items():
            if not 0 < lo < hi:
                raise ValueError(f"knob {key}: need 0 < low < high, got {lo}..{hi}")
        return v

    def trials(self) -> list[tuple[str, int]]:
        """(world, seed) of every calibration trial, world by world."""
        return [(w, calibration_seed(self.seed, w, k)) for w in self.worlds for k in range(self.runs)]


@dataclass
class Candidate:
    """One measured parameter set."""

    values: dict[str, float]
    mean_e: float
    e: list[float]  # per trial, in CalibrationSpec.trials() order
    completed: int


@dataclass
class CalibrationResult:
    """The search's outcome: the chosen candidate and every one measured."""

    params: ControllerParams
    best: Candidate
    in_band: bool
    history: list[Candidate] = field(default_factory=list)


def _run_one(job: tuple[str, str, int, ControllerParams, object, float | None]) -> tuple[float, bool]:
    """One idiotypic trial on an embedded lockstep server: (e, completed)."""
    from ais.client.trial import TrialSpec, run_embedded_trial

    world, robot, seed, params, genes, max_time = job
    for attempt in range(3):
        try:
            spec = TrialSpec(robot=robot, controller="idiotypic", genes=genes, params=params, seed=seed,
                             max_time_s=max_time)
            r = run_embedded_trial(world, robot, spec)
            return float(r.idiotypic_difference_rate), bool(r.completed)
        except RuntimeError as exc:  # an aisd that did not start on a busy machine: the trial never ran
            if "did not start" not in str(exc) or attempt == 2:
                raise
    raise AssertionError("unreachable")


class TrialPool:
    """Runs calibration trials in spawned worker processes (each starts its own aisd)."""

    def __init__(self, workers: int) -> None:
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.workers = workers
        self._pool = mp.get_context("spawn").Pool(workers) if workers > 1 else None

    def map(self, jobs: list) -> list[tuple[float, bool]]:
        """Results in the order of jobs."""
        if self._pool is None:
            return [_run_one(j) for j in jobs]
        return self._pool.map(_run_one, jobs, chunksize=1)

    def close(self) -> None:
        """Stop the workers."""
        if self._pool is not None:
            self._pool.close()
            self._pool.join()
            self._pool = None

    def __enter__(self) -> "TrialPool":
        return self

    def __exit__(self, *exc: object) -> None:
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()
            self._pool = None


def measure(params: ControllerParams, spec: CalibrationSpec, genes: object, pool: TrialPool) -> tuple[float, list[float], int]:
    """Mean e, per-trial e and completions of the calibration trials with these params."""
    jobs = [(w, spec.robot, s, params, genes, spec.max_time_s) for w, s in spec.trials()]
    out = pool.map(jobs)
    es = [e for e, _ in out]
    return float(np.mean(es)), es, sum(int(c) for _, c in out)


def _clip_log(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.clip(x, np.log(lo), np.log(hi))


def search_knobs(
    evaluate: Callable[[dict[str, float]], tuple[float, list[float], int]],
    knobs: dict[str, tuple[float, float]],
    start: dict[str, float],
    *,
    target_e: float,
    band: float,
    budget: int,
    seed: int,
    progress: Callable[[int, Candidate], None] | None = None,
) -> tuple[Candidate, list[Candidate]]:
    """The search loop of the module doc: (best candidate, every candidate measured).

    ``evaluate(values)`` measures one candidate (knob key -> value) and returns its mean e,
    per-trial e and completions; values are rounded to four significant digits before it sees
    them, so a written file holds exactly what was measured.
    """
    keys = list(knobs)
    lo = np.array([knobs[k][0] for k in keys])
    hi = np.array([knobs[k][1] for k in keys])
    # Knobs at 0 (or outside their range) start at the nearest end of it.
    x = _clip_log(np.log(np.clip(np.array([float(start[k]) for k in keys]), lo, hi)), lo, hi)
    rng = np.random.default_rng(seed)
    sigma = 0.7  # log units: a factor of about 2 per step at first
    history: list[Candidate] = []

    def measured(v: np.ndarray) -> Candidate:
        vals = {k: float(_round(math.exp(float(t)))) for k, t in zip(keys, v)}
        mean_e, es, done = evaluate(vals)
        c = Candidate(vals, mean_e, es, done)
        history.append(c)
        if progress:
            progress(len(history), c)
        return c

    def dist(c: Candidate) -> float:
        return abs(c.mean_e - target_e)

    best, best_x = measured(x), x
    move: np.ndarray | None = None  # the last successful step, tried again (doubled) next
    while dist(best) > band and len(history) < budget:
        if move is not None:
            cand_x = _clip_log(best_x + 2.0 * move, lo, hi)
        else:
            cand_x = _clip_log(best_x + sigma * rng.standard_normal(len(keys)), lo, hi)
        cand = measured(cand_x)
        if dist(cand) < dist(best):
            step = cand_x - best_x
            best, best_x = cand, cand_x
            sigma = min(sigma * 1.5, 2.0)
            # A clipped step that went nowhere is no direction to repeat.
            move = step if np.any(np.abs(step) > 1e-9) else None
        else:
            if move is None:
                sigma = max(sigma * 0.8, 0.05)
            move = None
    return best, history


def calibrate(
    spec: CalibrationSpec,
    base: ControllerParams,
    genes: object,
    *,
    workers: int = 2,
    progress: Callable[[int, Candidate], None] | None = None,
) -> CalibrationResult:
    """Search the knobs for a mean e in the band (see the module doc)."""
    start = {k: float(_get(base, k)) for k in spec.knobs}
    with TrialPool(workers) as pool:
        best, history = search_knobs(
            lambda vals: measure(base.with_values(vals), spec, genes, pool), dict(spec.knobs), start,
            target_e=spec.target_e, band=spec.band, budget=spec.budget, seed=spec.seed, progress=progress)
    params = base.with_values(best.values)
    in_band = abs(best.mean_e - spec.target_e) <= spec.band
    return CalibrationResult(params=params, best=best, in_band=in_band, history=history)


def _round(v: float) -> float:
    """Four significant digits: the file stays readable and the value is exactly what it says."""
    return float(f"{v:.4g}")


def _get(params: ControllerParams, key: str) -> object:
    node: object = params
    for part in key.split("."):
        if not hasattr(node, part):
            raise ValueError(f"knob {key!r}: no params field {part!r}")
        node = getattr(node, part)
    if not isinstance(node, (int, float)) or isinstance(node, bool):
        raise ValueError(f"knob {key!r}: not a number ({node!r})")
    return node


def check_knobs(base: ControllerParams, knobs: Sequence[str]) -> None:
    """ValueError naming a knob that is not a numeric params field."""
    for k in knobs:
        _get(base, k)
