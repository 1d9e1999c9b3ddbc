"""One evaluation = one e-puck trial through the middleware, with the GA's RL replacement rule.

The robot's genome is one solution set (one behaviour per antigen), so the controller's main
module, run RL-only on a one-set sequence, does exactly what the LTL phase needs: when an
antigen is presented its one behaviour runs (the controller's behaviour module), and when the
behaviour ends it is scored by the controller's reward design, moving its score P by eta times
the reward. :class:`EvolvingMain` adds section 3.2's RL component: as soon as a behaviour's
score falls below ``replace_below`` it is replaced by a new random behaviour that starts at
the initial score. The trial runs on a lockstep aisd (``ais.client.trial``), reset with the job's world
seed first, so a job gives the same result on any worker, after any earlier job.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ais.client.controller.genes import Gene, GeneticSequence
from ais.client.controller.main import MainModule
from ais.client.ga.attributes import DEFAULT_LIMITS, AttributeLimits, random_behaviour
from ais.client.ga.jobs import EvalJob, EvalResult, EvalSettings
from ais.client.ga.route import RouteProgress, extrapolated_time


def genome_to_sequence(genome: np.ndarray, scores: np.ndarray) -> GeneticSequence:
    """A one-set genetic sequence (scores rounded into the file's 0..100 integers)."""
    s = np.clip(np.rint(scores), 0, 100).astype(int)
    genes = tuple(
        Gene(antigen=j, T=int(g[0]), S=int(g[1]), F=int(g[2]), A=int(g[3]), D=int(g[4]), Rf=int(g[5]),
             Ra=int(g[6]), score=int(s[j]))
        for j, g in enumerate(genome)
    )
    return GeneticSequence(sets=(genes,))


def sequence_genome(seq: GeneticSequence, set_index: int = 0) -> np.ndarray:
    """The ``(8, 7)`` attribute array of one set of a sequence."""
    return np.array([[g.T, g.S, g.F, g.A, g.D, g.Rf, g.Ra] for g in seq.sets[set_index]], dtype=np.int64)


class EvolvingMain(MainModule):
    """The RL-only main module on one robot's genome, replacing behaviours that score poorly."""

    def __init__(self, genes: GeneticSequence, *args, scores: np.ndarray, replace_below: float,
                 initial_score: float, replace_rng: np.random.Generator,
                 attr_limits: AttributeLimits = DEFAULT_LIMITS, **kwargs) -> None:
        if genes.n != 1:
            raise ValueError(f"EvolvingMain runs one robot's genome (1 set), got {genes.n} sets")
        super().__init__(genes, *args, kind="rl", **kwargs)
        # Exact scores (the file's are integers): P = score / 100, the one set's fitness being 1.
        self.network.P[0, :] = np.asarray(scores, dtype=float) / 100.0
        self.replace_below = float(replace_below)
        self.initial_score = float(initial_score)
        self._replace_rng = replace_rng
        self._attr_limits = attr_limits
        self.replacements = 0

    def _score(self, run, perc, antigen, goal) -> None:
        super()._score(run, perc, antigen, goal)
        m = run.antigen.index
        # A score is the genetic file's percentage: kept in 0-100 % whatever the STL's P bounds.
        self.network.P[0, m] = min(max(self.network.P[0, m], 0.0), 1.0)
        if self.network.P[0, m] * 100.0 < self.replace_below:
            b = random_behaviour(self._replace_rng, self._attr_limits)
            old = self.genes.sets[0][m]
            new = dataclasses.replace(old, T=int(b[0]), S=int(b[1]), F=int(b[2]), A=int(b[3]), D=int(b[4]),
                                      Rf=int(b[5]), Ra=int(b[6]), score=int(round(self.initial_score)))
            row = list(self.genes.sets[0])
            row[m] = new
            self.genes = GeneticSequence(sets=(tuple(row),))
            self.network.P[0, m] = self.initial_score / 100.0
            self.replacements += 1

    def final_scores(self) -> np.ndarray:
        """Reinforcement scores [%] now, ``(8,)``."""
        return self.network.P[0] * 100.0


class Evaluator:
    """One lockstep server and one client, reused for every evaluation: a server core in this
    process (``transport`` "inproc") or an aisd child process ("zenoh")."""

    def __init__(self, settings: EvalSettings, *, initial_score: float = 50.0,
                 attr_limits: AttributeLimits = DEFAULT_LIMITS, transport: str = "inproc") -> None:
        from ais.client.embedded import open_embedded

        self.settings = settings
        self.initial_score = initial_score
        self.attr_limits = attr_limits
        self._embedded = open_embedded(settings.world, [settings.robot], seed=0, transport=transport,
                                       timeout_s=settings.server_timeout_s)
        self._client = self._embedded.client

    def evaluate(self, job: EvalJob) -> EvalResult:
        """Run the job's robot once in the world reset with the job's world seed."""
        from ais.client.trial import TrialSpec, run_trial

        w0 = time.perf_counter()
        genome = np.array(job.genome, dtype=np.int64)
        scores = np.array(job.scores, dtype=float)
        made: list[EvolvingMain] = []

        def factory(seq, profile, limits, *, kind, params, rng):
            main = EvolvingMain(seq, profile, limits, params=params, rng=rng, scores=scores,
                                replace_below=self.settings.replace_below, initial_score=self.initial_score,
                                replace_rng=np.random.default_rng(job.ctrl_seed), attr_limits=self.attr_limits)
            made.append(main)
            return main

        s = self.settings
        task = self._client.world_info().task
        waypoints = task.route_m if task is not None else []
        route = RouteProgress(waypoints, gate_m=s.route_gate_m) if waypoints else None

        def on_step(t_s, perc, main, ts) -> None:
            if route is not None and ts is not None:
                route.update(ts.pose.x, ts.pose.y)

        spec = TrialSpec(robot=s.robot, controller="rl", genes=genome_to_sequence(genome, scores),
                         params=s.controller, max_time_s=s.time_limit_s, seed=job.world_seed, reset=True)
        res = run_trial(self._client, spec, main_factory=factory, on_step=on_step)
        main = made[0]
        progress = 1.0 if res.completed else (route.fraction if route is not None else 0.0)
        if res.completed:
            t = res.time_s
        elif route is not None:
            t = extrapolated_time(s.time_limit_s, progress, s.fail_time_cap)
        else:  # no route known for this world: every unfinished run counts the limit
            t = s.time_limit_s
        return EvalResult(
            pop=job.pop, generation=job.generation, robot=job.robot,
            time_s=float(t), collisions=int(res.collisions), complete=bool(res.completed),
            progress=float(progress),
            genome=tuple(tuple(int(v) for v in row) for row in sequence_genome(main.genes)),
            scores=tuple(float(x) for x in main.final_scores()),
            replacements=main.replacements, steps=res.steps, wall_s=time.perf_counter() - w0,
        )

    def close(self) -> None:
        """Close the client, then the server."""
        self._embedded.close()
