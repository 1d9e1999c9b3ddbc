"""The evolution: populations in lockstep generations, convergence, checkpoint and resume.

Each generation, every population that has not converged proposes its candidates (from its own
generator), all their evaluations go to the worker pool together (so two cores stay busy
whatever the populations' sizes), and each population takes its results back. After every
generation the whole state is written to the checkpoint (write to a temporary file, then
rename: a crash leaves either the old or the new checkpoint, never half of one). ``resume``
reloads it and continues; because every random draw comes from the saved generator states and
every evaluation is a pure function of its job, the result equals an uninterrupted run's.

Convergence (docs/evolution.md): a population has converged when, in each of its last
``patience`` generations, at least ``complete_fraction`` of its robots completed the task (the
population as a whole, not one lucky robot, has found behaviours that solve it); or when it has
run ``generations`` generations (the cap). The fittest robot (lowest ``t + rho c``) of its final
generation is the population's solution set.
"""

from __future__ import annotations

import json
import os
import shlex
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ais.client.controller.genes import Gene, GeneticSequence, TaskResult
from ais.client.controller.params import ControllerParams
from ais.client.ga.attributes import DEFAULT_LIMITS, N_ANTIGENS, AttributeLimits
from ais.client.ga.jobs import EvalJob, EvalResult, EvalSettings
from ais.client.ga.population import GenerationStats, Population, eval_seeds, population_rngs

CHECKPOINT_VERSION = 2  # 2: the evaluations' controller params are part of the config


class EvolveConfig(BaseModel):
    """Everything that determines an evolution's result (the checkpoint stores it)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    populations: int = Field(5, ge=1, description="independent populations = solution sets n")
    size: int = Field(10, ge=2, description="robots per population")
    mutation: float = Field(0.05, ge=0, le=1, description="gamma: replacement and mutation rate")
    generations: int = Field(10, ge=1, description="cap on evaluated generations (the random one included)")
    seed: int = Field(0, ge=0, description="seed of every random draw of the run")
    elite: int = Field(1, ge=0, description="fittest robots carried unchanged into the next generation")
    patience: int = Field(2, ge=1, description="consecutive generations that must meet complete_fraction")
    complete_fraction: float = Field(0.8, gt=0, le=1, description="share of a generation that must"
                                     " complete the task for it to count towards convergence")
    rho: float = Field(1.0, ge=0, description="weight of collisions in eq. (1)")
    initial_score: float = Field(50.0, ge=0, le=100, description="[%] score of a new random behaviour")
    limits: AttributeLimits = DEFAULT_LIMITS
    eval: EvalSettings = EvalSettings()


@dataclass
class Progress:
    """One progress event: a population's state after an evaluation finished."""

    pop: int
    generation: int  # the generation being evaluated
    evaluated: int  # robots of it evaluated so far
    size: int
    best_cost: float | None  # best cost of the last complete generation
    converged: bool  # the population has stopped (by the criterion or at the cap)
    stopped_by: str | None = None  # "complete" (the convergence criterion), "cap" (the generation limit), None


@dataclass
class EvolveSummary:
    """What an evolution produced (the CLI's --json line)."""

    out: str
    generations: list[int]
    evaluations: list[int]
    best_fitness: list[float]  # t + rho c of each population's solution set (eq. 1's cost: lower is fitter)
    best_time_s: list[float]
    best_collisions: list[float]
    converged_by: list[str]  # "complete" (the criterion) or "cap" (generation limit)
    replacements: int
    wall_seconds: float  # this invocation
    total_wall_seconds: float  # over every invocation of this run (resumes included)
    eval_seconds: float  # summed wall time of this invocation's evaluations
    run_evaluations: int  # evaluations run by this invocation
    run_steps: int  # control steps (world periods) they took

    def to_json(self) -> dict:
        """Plain dict for JSON output."""
        return dict(self.__dict__)


def canonical_command(config: EvolveConfig, out_name: str, params_name: str | None = None) -> str:
    """The ``aisc evolve`` command that makes this run's file (every option that shapes it).

    ``--workers`` is left out: it does not change the result, so files made with the same
    settings are byte-identical however many workers made them. ``--params`` appears when the
    evaluations' controller params are not the defaults (``params_name`` names the file).
    """
    c, e = config, config.eval
    params = ""
    if e.controller.digest() != ControllerParams().digest():
        params = f" --params {shlex.quote(params_name or 'PARAMS')}"
    return (
        f"aisc evolve --robot {shlex.quote(e.robot)} --world {shlex.quote(e.world)} --populations {c.populations}"
        f" --size {c.size} --mutation {c.mutation:g} --generations {c.generations} --seed {c.seed}"
        f" --time-limit {e.time_limit_s:g} --patience {c.patience} --complete-fraction {c.complete_fraction:g}"
        f"{params} --out {shlex.quote(out_name)}"
    )


def has_converged(history: list[GenerationStats], *, size: int, patience: int, complete_fraction: float,
                  cap: int) -> str | None:
    """``"complete"``, ``"cap"`` or None for a population with this history (see module doc)."""
    recent = history[-patience:]
    if len(recent) == patience and all(h.n_complete >= complete_fraction * size - 1e-9 for h in recent):
        return "complete"
    if len(history) >= cap:
        return "cap"
    return None


def _write_json_atomic(path: Path, data: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as f:
        json.dump(data, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def checkpoint_path_for(out: Path) -> Path:
    """Default checkpoint next to the output file: ``<out>.ckpt.json``."""
    return out.with_name(out.name + ".ckpt.json")


class Evolution:
    """The state of a run: config, populations, counters; saved and restored as one JSON file."""

    def __init__(self, config: EvolveConfig) -> None:
        self.config = config
        rngs = population_rngs(config.seed, config.populations)
        self.pops = [Population(index=i, size=config.size, rng=r) for i, r in enumerate(rngs)]
        self.converged_by: list[str | None] = [None] * config.populations
        self.replacements = 0
        self.total_wall_s = 0.0

    @property
    def done(self) -> bool:
        """Every population has converged."""
        return all(c is not None for c in self.converged_by)

    def jobs(self) -> list[EvalJob]:
        """Candidates of every active population for the next generation (draws their RNGs)."""
        cfg = self.config
        out: list[EvalJob] = []
        for p, pop in enumerate(self.pops):
            if self.converged_by[p] is not None:
                continue
            cand = pop.propose(gamma=cfg.mutation, elite=cfg.elite, initial_score=cfg.initial_score,
                               rho=cfg.rho, limits=cfg.limits)
            for i in range(pop.size):
                ws, cs = eval_seeds(cfg.seed, p, pop.generation, i)
                out.append(EvalJob(
                    pop=p, generation=pop.generation, robot=i,
                    genome=tuple(tuple(int(v) for v in row) for row in cand.genomes[i]),
                    scores=tuple(float(s) for s in cand.scores[i]), world_seed=ws, ctrl_seed=cs,
                ))
        return out

    def accept(self, results: list[EvalResult]) -> None:
        """Hand each population its generation's results, then test convergence."""
        cfg = self.config
        by_pop: dict[int, list[EvalResult]] = {}
        for r in results:
            by_pop.setdefault(r.pop, []).append(r)
        for p, rs in sorted(by_pop.items()):
            rs.sort(key=lambda r: r.robot)
            pop = self.pops[p]
            reps = sum(r.replacements for r in rs)
            pop.accept(
                np.array([r.genome for r in rs], dtype=np.int64), np.array([r.scores for r in rs], dtype=float),
                np.array([r.time_s for r in rs]), np.array([r.collisions for r in rs]),
                np.array([r.complete for r in rs]), reps, rho=cfg.rho, limits=cfg.limits,
            )
            self.replacements += reps
            self.converged_by[p] = has_converged(pop.history, size=pop.size, patience=cfg.patience,
                                                 complete_fraction=cfg.complete_fraction, cap=cfg.generations)
            pop.converged = self.converged_by[p] is not None

    # --- checkpoint -------------------------------------------------------------------------
    def save(self, path: Path) -> None:
        """Write the checkpoint atomically."""
        _write_json_atomic(path, {
            "version": CHECKPOINT_VERSION, "config": self.config.model_dump(mode="json"),
            "populations": [p.to_json() for p in self.pops], "converged_by": self.converged_by,
            "replacements": self.replacements, "total_wall_s": self.total_wall_s,
        })

    @classmethod
    def load(cls, path: Path, config: EvolveConfig) -> "Evolution":
        """Restore a run; ValueError if the checkpoint is unreadable or from another config."""
        try:
            d = json.loads(path.read_text())
        except FileNotFoundError:
            raise ValueError(f"--resume: no checkpoint at {path}") from None
        except json.JSONDecodeError as exc:
            raise ValueError(f"checkpoint {path}: not JSON ({exc})") from None
        if d.get("version") != CHECKPOINT_VERSION:
            raise ValueError(f"checkpoint {path}: version {d.get('version')!r}, expected {CHECKPOINT_VERSION}")
        saved = EvolveConfig.model_validate(d["config"])
        if saved != config:
            a, b = saved.model_dump(), config.model_dump()
            diff = [k for k in a if a[k] != b[k]]
            raise ValueError(f"checkpoint {path}: made with different settings ({', '.join(diff)});"
                             f" saved {', '.join(f'{k}={a[k]!r}' for k in diff)}")
        ev = cls(config)
        ev.pops = [Population.from_json(p) for p in d["populations"]]
        ev.converged_by = list(d["converged_by"])
        ev.replacements = int(d["replacements"])
        ev.total_wall_s = float(d["total_wall_s"])
        return ev

    # --- output -----------------------------------------------------------------------------
    def solution_sets(self) -> tuple[list[list[Gene]], list[TaskResult]]:
        """The fittest robot of each population's final generation as genes and task results."""
        sets, results = [], []
        for pop in self.pops:
            b = pop.best(self.config.rho)
            genome, scores = pop.genomes[b], pop.scores[b]
            sets.append([
                Gene(antigen=j, T=int(genome[j, 0]), S=int(genome[j, 1]), F=int(genome[j, 2]),
                     A=int(genome[j, 3]), D=int(genome[j, 4]), Rf=int(genome[j, 5]), Ra=int(genome[j, 6]),
                     score=int(np.clip(np.rint(scores[j]), 0, 100)))
                for j in range(N_ANTIGENS)
            ])
            results.append(TaskResult(time_s=float(pop.t_s[b]), collisions=float(pop.collisions[b])))
        return sets, results


def evolve(
    config: EvolveConfig,
    out: Path,
    *,
    workers: int = 2,
    checkpoint: Path | None = None,
    resume: bool = False,
    progress: Callable[[Progress], None] | None = None,
    header: str = "",
    stop_after: int | None = None,
    transport: str = "inproc",
) -> EvolveSummary:
    """Run (or continue) an evolution and write the genetic sequence file to ``out``.

    ``stop_after`` ends this invocation after that many generations (the checkpoint is kept), to
    split a run over several invocations; the output is written only once every population has
    converged. ``transport``: where the evaluations' servers run ("inproc": in each worker's
    own process; "zenoh": an aisd child process per worker); the genes are the same. Raises
    ValueError for a bad config or checkpoint, RuntimeError if an evaluation fails.
    """
    from ais.client.ga.workers import EvalPool

    out = Path(out)
    ckpt = Path(checkpoint) if checkpoint is not None else checkpoint_path_for(out)
    # Before any evaluation: an hour of evolution must not end in "no such directory".
    for what, path in (("output", out), ("checkpoint", ckpt)):
        if path.is_dir():
            raise ValueError(f"{what} file {path}: is a directory")
        if not path.parent.is_dir():
            raise ValueError(f"{what} file {path}: no directory {path.parent} to write it in")
    t0 = time.perf_counter()
    if resume:
        ev = Evolution.load(ckpt, config)
    else:
        ev = Evolution(config)
    eval_s = 0.0
    ran = 0
    run_evals = 0
    run_steps = 0

    def emit(p: int, evaluated: int) -> None:
        if progress is None:
            return
        pop = ev.pops[p]
        progress(Progress(pop=p, generation=pop.generation, evaluated=evaluated, size=pop.size,
                          best_cost=pop.history[-1].best_cost if pop.history else None,
                          converged=ev.converged_by[p] is not None, stopped_by=ev.converged_by[p]))

    for p in range(config.populations):
        emit(p, 0)
    if not ev.done:
        with EvalPool(config.eval, workers, initial_score=config.initial_score, attr_limits=config.limits,
                      transport=transport) as pool:
            while not ev.done and (stop_after is None or ran < stop_after):
                g0 = time.perf_counter()
                jobs = ev.jobs()
                counts: dict[int, int] = {}

                def on_result(r: EvalResult) -> None:
                    nonlocal eval_s, run_evals, run_steps
                    eval_s += r.wall_s
                    run_evals += 1
                    run_steps += r.steps
                    counts[r.pop] = counts.get(r.pop, 0) + 1
                    emit(r.pop, counts[r.pop])

                results = pool.run(jobs, on_result)
                ev.accept(results)
                ev.total_wall_s += time.perf_counter() - g0
                ev.save(ckpt)
                ran += 1
                for p in counts:
                    emit(p, 0)
    wall = time.perf_counter() - t0
    if ev.done:
        sets, task = ev.solution_sets()
        seq = GeneticSequence(sets=tuple(tuple(s) for s in sets), results=tuple(task))
        tmp = out.with_name(out.name + ".tmp")
        tmp.write_text(seq.text(header))
        os.replace(tmp, out)
    best = [ev.pops[p].costs(config.rho).min() if ev.pops[p].t_s is not None else float("nan")
            for p in range(config.populations)]
    bi = [ev.pops[p].best(config.rho) if ev.pops[p].t_s is not None else 0 for p in range(config.populations)]
    return EvolveSummary(
        out=str(out) if ev.done else "",
        generations=[p.generation for p in ev.pops],
        evaluations=[p.evaluations for p in ev.pops],
        best_fitness=[float(b) for b in best],
        best_time_s=[float(p.t_s[i]) if p.t_s is not None else float("nan") for p, i in zip(ev.pops, bi)],
        best_collisions=[float(p.collisions[i]) if p.t_s is not None else float("nan")
                         for p, i in zip(ev.pops, bi)],
        converged_by=[c or "" for c in ev.converged_by],
        replacements=ev.replacements,
        wall_seconds=wall,
        total_wall_seconds=ev.total_wall_s,
        eval_seconds=eval_s,
        run_evaluations=run_evals,
        run_steps=run_steps,
    )
