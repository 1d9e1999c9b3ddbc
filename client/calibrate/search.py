"""Find controller params whose mean idiotypic difference rate e lands in a target band.

Section 5.1 of the paper: "a set of parameters that proves able to generate mean e values in
this region [75 +- 10 %] is thus selected for all the idiotypic experiments, and kept
constant throughout". Here the parameters searched are the knobs that set e in this
implementation (docs/fidelity.md): by default the network's b, k1, k2 and phi, the RL step
eta and the scale of P (p_scale), each within a range, in log space. The search measures the
base params, then each knob alone a factor of 4 away (a one-at-a-time screening that says which knobs move e at all), then
walks the line of steepest approach to the target that the screening gives (secant steps,
regula falsi once two points bracket the target), and spends what is left of the budget on a
(1+1) evolution strategy around the nearest candidate. It stops at the first candidate whose
mean e lies in the band; otherwise the nearest one is the result.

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
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from ais.client.controller.dotted import get_dotted
from ais.client.controller.params import ControllerParams
from ais.client.worker_pool import TaskFailed, WorkerPool

SEED_BITS = 31
SCREEN_STEP = math.log(4.0)  # log units: one knob a factor of 4 from the base, to see what moves e
# Where e comes from here: the RL step moves P away from what N remembers (eta), N's memory
# against its start (b), the idiotypic terms (k1, k2, phi) where the idiotope lets them act, and
# the scale of P against the 1 of eq. (2) and against N0 (p_scale; RL-only does not see it).
DEFAULT_KNOBS: dict[str, tuple[float, float]] = {
    "network.b": (20.0, 2000.0),
    "network.k1": (0.05, 20.0),
    "network.k2": (0.2, 100.0),
    "network.phi": (5.0, 500.0),
    "reward.eta": (0.005, 2.0),
    "network.p_scale": (0.01, 10.0),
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


def _run_one(worker: Any, job: tuple[str, str, int, ControllerParams, object, float | None]) -> tuple[float, bool]:
    """One idiotypic trial on this process's lockstep server (``worker``, a TrialWorker),
    rebuilt with the trial's seed (as a fresh server built with that seed would run it):
    (e, completed)."""
    from ais.client.experiment.runner import TrialTask
    from ais.client.trial import TrialSpec

    world, robot, seed, params, genes, max_time = job
    spec = TrialSpec(robot=robot, controller="idiotypic", genes=genes, params=params, seed=seed,
                     max_time_s=max_time, reset=False)
    rec, _ = worker.run(TrialTask(experiment="calibrate", world=world, pair=0, world_seed=seed, spec=spec,
                                  genes_digest=""))
    if rec.status != "ok":
        raise RuntimeError(f"calibration trial in {world} with seed {seed}: {rec.error}")
    return float(rec.idiotypic_difference_rate), bool(rec.completed)


class TrialPool:
    """Runs calibration trials on ``workers`` worker processes (a WorkerPool), each with one
    server it reuses (in its own process with ``transport`` "inproc", an aisd child process
    with "zenoh"); one worker runs them in this process."""

    def __init__(self, workers: int, transport: str = "inproc") -> None:
        from ais.client.experiment.runner import TrialWorker

        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.workers = workers
        self.transport = transport
        self._pool = WorkerPool(workers, TrialWorker, (transport,))

    def map(self, jobs: list) -> list[tuple[float, bool]]:
        """Results in the order of jobs; a trial's error is raised as the trial raised it."""
        try:
            return list(self._pool.imap(_run_one, jobs))
        except TaskFailed as exc:  # the trial's own exception, with the worker's traceback as its cause
            raise exc.error from exc.error.__cause__

    def close(self) -> None:
        """Stop the workers (and this process's server, if trials ran here)."""
        self._pool.close()

    def __enter__(self) -> "TrialPool":
        return self

    def __exit__(self, exc_type: object, *exc: object) -> None:
        if exc_type is None:
            self._pool.close()
        else:
            self._pool.abort()


def measure(params: ControllerParams, spec: CalibrationSpec, genes: object, pool: TrialPool) -> tuple[float, list[float], int]:
    """Mean e, per-trial e and completions of the calibration trials with these params."""
    jobs = [(w, spec.robot, s, params, genes, spec.max_time_s) for w, s in spec.trials()]
    out = pool.map(jobs)
    es = [e for e, _ in out]
    return float(np.mean(es)), es, sum(int(c) for _, c in out)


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
    """The search of the module doc: (best candidate, every candidate measured, in order).

    ``evaluate(values)`` measures one candidate (knob key -> value) and returns its mean e,
    per-trial e and completions; values are rounded to four significant digits before it sees
    them, so a written file holds exactly what was measured. The search stops at the first
    candidate in the band.
    """
    keys = list(knobs)
    lo = np.log(np.array([knobs[k][0] for k in keys]))
    hi = np.log(np.array([knobs[k][1] for k in keys]))
    # Knobs at 0 (or outside their range) start at the nearest end of it.
    x0 = np.clip(np.log(np.clip(np.array([float(start[k]) for k in keys]), np.exp(lo), np.exp(hi))), lo, hi)
    history: list[Candidate] = []
    xs: list[np.ndarray] = []

    class _Done(Exception):
        pass

    def measured(v: np.ndarray) -> Candidate:
        if len(history) >= budget:
            raise _Done
        v = np.clip(v, lo, hi)
        vals = {k: float(_round(math.exp(float(t)))) for k, t in zip(keys, v)}
        mean_e, es, done = evaluate(vals)
        c = Candidate(vals, mean_e, es, done)
        history.append(c)
        xs.append(v)
        if progress:
            progress(len(history), c)
        if abs(c.mean_e - target_e) <= band:
            raise _Done
        return c

    try:
        e0 = measured(x0).mean_e
        # 1. Screening: each knob alone a factor of 4 up (down at the top of its range).
        slopes = np.zeros(len(keys))
        for k in range(len(keys)):
            h = SCREEN_STEP if x0[k] + SCREEN_STEP <= hi[k] else -SCREEN_STEP
            xk = x0.copy()
            xk[k] = np.clip(x0[k] + h, lo[k], hi[k])
            if xk[k] == x0[k]:
                continue
            slopes[k] = (measured(xk).mean_e - e0) / (xk[k] - x0[k])
        # 2. Along the line of steepest approach to the target: secant steps, bracketed once
        #    the target lies between two measured points.
        toward = math.copysign(1.0, target_e - e0)
        rate = float(np.linalg.norm(slopes))
        if rate > 0:
            d = toward * slopes / rate
            with np.errstate(divide="ignore", invalid="ignore"):
                room = np.where(d > 0, (hi - x0) / d, np.where(d < 0, (lo - x0) / d, np.inf))
            s_max = float(np.min(room))
            pts = [(0.0, e0)]
            s = min(abs(target_e - e0) / rate, s_max)
            while s > 1e-9:
                pts.append((s, measured(x0 + s * d).mean_e))
                pts.sort()
                under = [p for p in pts if (p[1] - target_e) * toward < 0]
                over = [p for p in pts if (p[1] - target_e) * toward > 0]
                if under and over:  # bracketed: regula falsi between the nearest pair
                    (s1, e1), (s2, e2) = max(under), min(over)
                    s_next = s1 + (target_e - e1) * (s2 - s1) / (e2 - e1)
                else:  # not yet: extrapolate from the two farthest points, at most 4 times as far
                    (s1, e1), (s2, e2) = pts[-2], pts[-1]
                    slope = (e2 - e1) / (s2 - s1)
                    s_next = s2 + (target_e - e2) / slope if slope * toward > 0 else 2.0 * s2
                    s_next = min(s_next, 4.0 * s2, s_max)
                if any(abs(s_next - p[0]) < 1e-3 for p in pts):
                    break  # no new point on the line (its end, or e flat along it)
                s = s_next
        # 3. What budget is left: a (1+1) evolution strategy around the best candidate.
        rng = np.random.default_rng(seed)
        sigma = 0.7
        while True:
            b = min(range(len(history)), key=lambda i: abs(history[i].mean_e - target_e))
            cand = measured(xs[b] + sigma * rng.standard_normal(len(keys)))
            sigma = min(sigma * 1.5, 2.0) if abs(cand.mean_e - target_e) < abs(history[b].mean_e - target_e) \
                else max(sigma * 0.8, 0.05)
    except _Done:
        pass
    best = min(history, key=lambda c: abs(c.mean_e - target_e))
    return best, history


def calibrate(
    spec: CalibrationSpec,
    base: ControllerParams,
    genes: object,
    *,
    workers: int = 2,
    progress: Callable[[int, Candidate], None] | None = None,
    transport: str = "inproc",
) -> CalibrationResult:
    """Search the knobs for a mean e in the band (see the module doc); ``transport``: where the
    trials' servers run (the results are the same)."""
    start = {k: _get(base, k) for k in spec.knobs}
    with TrialPool(workers, transport) as pool:
        best, history = search_knobs(
            lambda vals: measure(base.with_values(vals), spec, genes, pool), dict(spec.knobs), start,
            target_e=spec.target_e, band=spec.band, budget=spec.budget, seed=spec.seed, progress=progress)
    params = base.with_values(best.values)
    in_band = abs(best.mean_e - spec.target_e) <= spec.band
    return CalibrationResult(params=params, best=best, in_band=in_band, history=history)


def _round(v: float) -> float:
    """Four significant digits: the file stays readable and the value is exactly what it says."""
    return float(f"{v:.4g}")


def _get(params: ControllerParams, key: str) -> float:
    """The numeric params field a knob names (ValueError naming the knob otherwise)."""
    node = get_dotted(params, key, "knob")
    if not isinstance(node, (int, float)) or isinstance(node, bool):
        raise ValueError(f"knob {key!r}: not a number ({node!r})")
    return float(node)


def check_knobs(base: ControllerParams, knobs: Sequence[str]) -> None:
    """ValueError naming a knob that is not a numeric params field."""
    for k in knobs:
        _get(base, k)
