"""``aisc evolve``: the LTL phase from the command line.

    aisc evolve [--robot epuck] [--world E] [--params FILE] [--populations 5] [--size 10]
                [--mutation 0.05] [--generations MAX] [--seed N] [--workers N] --out genes.txt
                [--resume] [--json]

The GA's settings default to the params file's [ga] section (paper.toml's values without
--params); the evaluations run the controller with the file's behaviour and reward sections.

A progress bar per population (generation, best fitness) goes to stderr; with ``--json`` the
last line on stdout is one JSON object (generations, evaluations, best_fitness per population,
wall_seconds, out, ...). Bad input prints one line naming it and exits with code 2.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated, Optional

import typer
from pydantic import ValidationError

from ais.client.cli_options import JsonSummary, Transport
from ais.client.embedded import check_transport, default_workers
from ais.client.errors import option_error
from ais.client.ga.evolve import EvolveConfig, Progress, canonical_command, checkpoint_path_for, evolve
from ais.client.ga.jobs import EvalSettings
from ais.client.stopsignals import exit_code, stop_on_signals

# What a user can get wrong (a RuntimeError is an evaluation that could not run, e.g. an
# unknown world the server refuses); anything else is a bug and keeps its traceback.
_USER_ERRORS = (ValueError, TypeError, LookupError, ConnectionError, OSError, TimeoutError, RuntimeError)


def _fail(exc: BaseException) -> typer.Exit:
    typer.echo(f"aisc evolve: error: {' '.join(str(exc).split())}", err=True)
    return typer.Exit(code=2)


# EvolveConfig field -> the option that sets it (for errors that name what the user typed)
_OPTIONS = {
    "populations": "--populations", "size": "--size", "mutation": "--mutation", "generations": "--generations",
    "seed": "--seed", "patience": "--patience", "complete_fraction": "--complete-fraction",
    "eval.robot": "--robot", "eval.world": "--world", "eval.time_limit_s": "--time-limit",
    "robot": "--robot", "world": "--world", "time_limit_s": "--time-limit",  # EvalSettings on its own
}


def _default_workers(transport: str = "inproc") -> int:
    return default_workers(transport)


def _stop_word(ev: Progress) -> str:
    """What a stopped population's line says: converged only when the criterion fired."""
    if not ev.converged:
        return ""
    return "converged" if ev.stopped_by == "complete" else "stopped at the generation cap"


class _Bars:
    """One rich progress bar per population on stderr, counting generations (a generation's
    evaluations move it by fractions); one line per generation if not a terminal."""

    def __init__(self, n: int, cap: int, size: int, enabled: bool) -> None:
        self._progress = None
        self._seen: set[tuple[int, int]] = set()
        if not enabled:
            return
        from rich.console import Console
        from rich.progress import BarColumn, TextColumn, TimeElapsedColumn, TimeRemainingColumn
        from rich.progress import Progress as RichProgress

        # The ETA is against the generation cap: a population that converges ends sooner.
        self._progress = RichProgress(
            TextColumn("{task.description}"), BarColumn(), TextColumn("{task.fields[gens]}"), TimeElapsedColumn(),
            TextColumn("ETA"), TimeRemainingColumn(), console=Console(stderr=True), transient=False,
        )
        self._cap, self._size = cap, size
        self._tasks = [self._progress.add_task(f"pop {p + 1}", total=cap, gens=f"0/{cap} generations")
                       for p in range(n)]
        self._progress.start()

    def __call__(self, ev: Progress) -> None:
        if self._progress is None:
            if ev.evaluated == 0 and ev.generation > 0 and (ev.pop, ev.generation) not in self._seen:
                self._seen.add((ev.pop, ev.generation))
                state = f", {_stop_word(ev)}" if ev.converged else ""
                typer.echo(f"population {ev.pop + 1}: generation {ev.generation} done,"
                           f" best t + c = {ev.best_cost:.1f}{state}", err=True)
            return
        best = "-" if ev.best_cost is None else f"{ev.best_cost:.1f}"
        state = f"  {_stop_word(ev)}" if ev.converged else ""
        desc = f"pop {ev.pop + 1}  best t+c {best:>7}{state}"
        # Generations done, and the running one's share of its evaluations; a stopped one is full.
        done = float(self._cap) if ev.converged else min(self._cap, ev.generation + ev.evaluated / max(1, ev.size))
        gens = f"{ev.generation}/{self._cap} generations" + ("" if ev.converged else f" ({ev.evaluated}/{ev.size})")
        self._progress.update(self._tasks[ev.pop], description=desc, completed=done, gens=gens)

    def close(self) -> None:
        if self._progress is not None:
            self._progress.stop()


def evolve_cmd(
    out: Annotated[Path, typer.Option("--out", help="genetic sequence file to write")],
    robot: Annotated[str, typer.Option("--robot", help="robot the behaviours are evolved on")] = "epuck",
    world: Annotated[str, typer.Option("--world", help="evolution world")] = "E",
    params: Annotated[
        Optional[Path], typer.Option("--params", help="params file: its [ga] section gives the defaults of the options"
                                     " below, its controller sections the evaluations' (default: paper.toml's values)")
    ] = None,
    populations: Annotated[Optional[int], typer.Option("--populations", help="independent populations (n) [5]")] = None,
    size: Annotated[Optional[int], typer.Option("--size", help="robots per population [10]")] = None,
    mutation: Annotated[Optional[float], typer.Option("--mutation", help="mutation and replacement rate gamma [0.05]")]
    = None,
    generations: Annotated[Optional[int], typer.Option("--generations", help="cap on generations per population [10]")]
    = None,
    seed: Annotated[int, typer.Option("--seed", help="seed of the whole evolution")] = 0,
    workers: Annotated[
        Optional[int],
        typer.Option("--workers", help="evaluation processes [default: one per CPU, here"
                     f" {_default_workers()}; one more with --transport zenoh]"),
    ] = None,
    transport: Transport = "inproc",
    time_limit: Annotated[
        Optional[float], typer.Option("--time-limit", help="(s) simulated time limit of one evaluation [300]")
    ] = None,
    patience: Annotated[
        Optional[int], typer.Option("--patience", help="generations in a row that must mostly complete [2]")
    ] = None,
    complete_fraction: Annotated[
        Optional[float], typer.Option("--complete-fraction", help="share of a generation that must complete [0.8]")
    ] = None,
    checkpoint: Annotated[
        Optional[Path], typer.Option("--checkpoint", help="checkpoint file (default <out>.ckpt.json)")
    ] = None,
    resume: Annotated[bool, typer.Option("--resume", help="continue the run saved in the checkpoint")] = False,
    as_json: JsonSummary = False,
) -> None:
    """Evolve one behaviour per antigen with the RL-assisted GA (LTL phase) and write the genes."""
    from ais.client.controller.params import resolve_params

    def pick(value, default):
        return default if value is None else value

    try:
        ctrl = resolve_params(params)
        ga = ctrl.ga
        cfg = EvolveConfig(
            populations=pick(populations, ga.populations), size=pick(size, ga.size),
            mutation=pick(mutation, ga.mutation), generations=pick(generations, ga.generations), seed=seed,
            elite=ga.elite, patience=pick(patience, ga.patience),
            complete_fraction=pick(complete_fraction, ga.complete_fraction), rho=ga.rho,
            initial_score=ga.initial_score, limits=ga.limits,
            eval=EvalSettings(robot=robot, world=world, time_limit_s=pick(time_limit, ga.time_limit_s),
                              replace_below=ga.replace_below, controller=ctrl),
        )
        check_transport(transport)
    except ValidationError as exc:
        raise _fail(option_error(exc, _OPTIONS, dashed=False)) from None
    except ValueError as exc:
        raise _fail(exc) from None
    generations, populations, size = cfg.generations, cfg.populations, cfg.size
    if workers is not None and workers < 1:
        raise _fail(ValueError(f"--workers {workers}: must be >= 1 (leave it out for the default)"))
    n_workers = workers if workers is not None else _default_workers(transport)
    for opt, path in (("--out", out), ("--checkpoint", checkpoint)):
        if path is not None and (path.is_dir() or not path.parent.is_dir()):
            why = "is a directory" if path.is_dir() else f"no directory {path.parent} to write it in"
            raise _fail(ValueError(f"{opt} {path}: {why}"))
    header = f"Evolved by: {canonical_command(cfg, out.name, params.name if params is not None else None)}"
    if params is not None:
        header += f"\nparams sha256 {ctrl.digest()}"
    bars = _Bars(populations, generations, size, enabled=sys.stderr.isatty() and not as_json)
    ckpt = checkpoint or checkpoint_path_for(out)
    resume_hint = f"; the checkpoint {ckpt} keeps every finished generation: rerun with --resume"
    try:
        with stop_on_signals():  # SIGTERM, SIGHUP: as Ctrl-C (the checkpoint is kept)
            summary = evolve(cfg, out, workers=n_workers, checkpoint=checkpoint, resume=resume,
                             progress=bars, header=header, transport=transport)
    except KeyboardInterrupt as exc:
        bars.close()
        typer.echo("aisc evolve: interrupted" + (resume_hint if ckpt.exists() else ""), err=True)
        raise typer.Exit(code=exit_code(exc)) from None
    except _USER_ERRORS as exc:
        bars.close()
        if isinstance(exc, RuntimeError) and ckpt.exists():
            exc = RuntimeError(f"{exc}{resume_hint}")
        raise _fail(exc) from None
    bars.close()
    for p in range(populations):
        typer.echo(f"population {p + 1}: {summary.generations[p]} generations,"
                   f" best t + c = {summary.best_fitness[p]:.1f} ({summary.converged_by[p]})", err=True)
    typer.echo(f"wrote {summary.out} in {summary.wall_seconds:.1f} s", err=True)
    if as_json:
        typer.echo(json.dumps(summary.to_json()))
