"""``aisc experiment``, ``aisc report`` and ``aisc export``: the paper's evaluation from the command line.

    aisc experiment --world W1 --world W2 --world W3 --world W4 --runs 30 --controllers idiotypic,rl
                    --db results.sqlite [--genes FILE] [--params FILE] [--robot pioneer] [--seed N]
                    [--max-time S] [--workers N | --scheduler tcp://HOST:8786] [--json] [--new NAME]
    aisc report --db results.sqlite --out DIR [--experiment NAME]
    aisc export --db results.sqlite --csv FILE [--experiment NAME]

A progress bar (trials per world and controller, ETA) goes to stderr, or one line per trial
when stderr is not a terminal; ``--json`` is quiet and prints one summary object at the end.
Bad input prints one line naming it and exits with code 2; trials that raised are stored as
errors (exit code 1; the next run retries them); Ctrl-C exits with 130 and the next run of the
same command resumes.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Annotated, Optional

import typer
from pydantic import ValidationError

from ais.client.cli_options import Genes, TrialRobot, Transport
from ais.client.experiment.plan import CONTROLLERS, ExperimentSettings, PlannedTrial
from ais.client.stopsignals import exit_code, stop_on_signals
from ais.client.experiment.store import TrialRecord

_USER_ERRORS = (ValueError, TypeError, LookupError, ConnectionError, OSError, TimeoutError, RuntimeError)


def _fail(cmd: str, exc: BaseException | str) -> typer.Exit:
    typer.echo(f"aisc {cmd}: error: {' '.join(str(exc).split())}", err=True)
    return typer.Exit(code=2)


_OPTION = {"worlds": "--world", "runs": "--runs", "controllers": "--controllers", "robot": "--robot",
           "seed": "--seed", "max_time_s": "--max-time"}


def _settings_error(exc: ValidationError) -> ValueError:
    """One line naming the option: pydantic's message without its URL and input dump."""
    e = exc.errors()[0]
    loc = e["loc"][0] if e["loc"] else ""
    return ValueError(f"{_OPTION.get(str(loc), str(loc))}: {e['msg']}")


def _server_names(what: str) -> set[str]:
    """Names ``aisd worlds`` / ``aisd robots`` lists (the client runs the server's CLI, never imports it)."""
    p = subprocess.run([sys.executable, "-m", "ais.server", what], capture_output=True, text=True, timeout=60)
    if p.returncode != 0:
        raise RuntimeError(f"aisd {what} failed: {p.stderr.strip() or p.stdout.strip()}")
    return {line.split()[0] for line in p.stdout.splitlines() if line.strip() and not line.startswith("installed")}


def check_names(worlds: list[str], robot: str) -> None:
    """Refuse a world or robot the local aisd does not know, before any trial runs."""
    known = _server_names("worlds")
    for w in worlds:
        if w.endswith(".toml"):
            if not Path(w).is_file():
                raise ValueError(f"--world {w}: no such world file")
        elif w not in known:
            raise ValueError(f"--world {w}: unknown world (aisd has {', '.join(sorted(known))}, or give a .toml file)")
    robots = _server_names("robots")
    if not robot.endswith(".toml") and robot not in robots:
        raise ValueError(f"--robot {robot}: unknown robot (aisd has {', '.join(sorted(robots))})")


class _Bars:
    """rich bars per world and controller and one for all with the ETA; lines if not a terminal."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self._progress = None
        self._tasks: dict[tuple[str, str], int] = {}
        self._all = None

    def start(self, plan: list[PlannedTrial], done: set[tuple[str, str, int]]) -> None:
        if not self.enabled:
            return
        self._total = len(plan)
        self._done = len(done)
        if not sys.stderr.isatty():
            typer.echo(f"{len(plan)} trials planned, {len(done)} already stored, {len(plan) - len(done)} to run",
                       err=True)
            return
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
        from rich.progress import TimeRemainingColumn

        self._progress = Progress(TextColumn("{task.description:<16}"), BarColumn(), MofNCompleteColumn(),
                                  TimeElapsedColumn(), TimeRemainingColumn(), console=Console(stderr=True))
        for p in plan:
            k = (p.world, p.controller)
            if k not in self._tasks:
                n = sum(1 for q in plan if (q.world, q.controller) == k)
                got = sum(1 for q in plan if (q.world, q.controller) == k and q.key in done)
                self._tasks[k] = self._progress.add_task(f"{p.world} {p.controller}", total=n, completed=got)
        # The ETA comes from this run's pace: start the "all" bar at 0 of what is left.
        self._all = self._progress.add_task("all", total=len(plan) - len(done))
        self._progress.start()

    def advance(self, rec: TrialRecord) -> None:
        if not self.enabled:
            return
        self._done += 1
        if self._progress is None:
            what = (f"completed at {rec.time_s:.1f} s" if rec.completed else "did not complete") \
                if rec.status == "ok" else f"ERROR {rec.error}"
            typer.echo(f"[{self._done}/{self._total}] {rec.world} {rec.controller} pair {rec.pair + 1}: {what}"
                       f" ({rec.wall_s:.1f} s wall)", err=True)
            return
        self._progress.advance(self._tasks[(rec.world, rec.controller)])
        self._progress.advance(self._all)

    def close(self) -> None:
        if self._progress is not None:
            self._progress.stop()
            self._progress = None


def experiment_cmd(
    db: Annotated[Path, typer.Option("--db", help="SQLite database the trials are stored in")],
    world: Annotated[Optional[list[str]], typer.Option("--world", help="world (repeatable; default W1-W4)")] = None,
    runs: Annotated[int, typer.Option("--runs", help="pairs of trials per world")] = 30,
    controllers: Annotated[str, typer.Option("--controllers", help="comma-separated controllers of each pair")]
    = ",".join(CONTROLLERS),
    genes: Genes = None,
    params: Annotated[Optional[Path], typer.Option("--params", help="controller params file (default: the paper's, client/data/params/paper.toml)")] = None,
    robot: TrialRobot = "pioneer",
    seed: Annotated[int, typer.Option("--seed", help="experiment seed (every trial's seeds derive from it)")] = 0,
    max_time: Annotated[
        Optional[float], typer.Option("--max-time", help="(s) trial time limit (default: each world's, 900 s)")
    ] = None,
    workers: Annotated[
        int, typer.Option("--workers", help="local worker processes (default: one per CPU in process, one more"
                          " with --transport zenoh)")] = 0,
    transport: Transport = "inproc",
    scheduler: Annotated[
        Optional[str], typer.Option("--scheduler", help="Dask scheduler address, e.g. tcp://HOST:8786")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="no progress; print a JSON summary at the end")] = False,
    new: Annotated[Optional[str], typer.Option("--new", help="start a new experiment of this name in the db")] = None,
    profile: Annotated[Optional[str], typer.Option("--profile", help="robot profile, a shipped name or a .toml"
                                                   " (default: the one for the robot's platform and driver)")]
    = None,
) -> None:
    """Run the paper's trials (pairs of idiotypic and RL-only trials per world) into a database; resumable."""
    from ais.client.controller.params import load_params
    from ais.client.embedded import check_transport, default_workers
    from ais.client.controller.profile import resolve_profile
    from ais.client.experiment.run import profile_digest, run_experiment
    from ais.client.trial import load_genes

    cmd = "experiment"
    try:
        ctrl = load_params(params) if params is not None else None
        prof = resolve_profile(profile) if profile is not None else None
        if workers < 0:
            raise ValueError(f"--workers {workers}: must be >= 1 (or 0 for the default)")
        if workers and scheduler:
            raise ValueError("--workers and --scheduler exclude each other: the cluster's workers run the trials")
        if scheduler is not None and not scheduler.strip():
            raise ValueError("--scheduler: empty address")
        check_transport(transport)
        seq = load_genes(genes)
        settings = ExperimentSettings(
            worlds=tuple(world or ("W1", "W2", "W3", "W4")), runs=runs,
            controllers=tuple(c.strip() for c in controllers.split(",") if c.strip()), robot=robot, seed=seed,
            genes_digest=seq.digest(), max_time_s=max_time,
            params_digest=ctrl.digest() if ctrl is not None else "",
            profile_digest=profile_digest(prof),
        )
        check_names(list(settings.worlds), settings.robot)
    except ValidationError as exc:
        raise _fail(cmd, _settings_error(exc)) from None
    except _USER_ERRORS as exc:
        raise _fail(cmd, exc) from None
    n_workers = workers or default_workers(transport)
    bars = _Bars(enabled=not as_json)
    try:
        with stop_on_signals():  # SIGTERM, SIGHUP: as Ctrl-C (finished trials are stored)
            summary = run_experiment(db, settings, seq, new=new, workers=n_workers, scheduler=scheduler,
                                     progress=bars, params=ctrl, transport=transport, profile=prof)
    except KeyboardInterrupt as exc:
        bars.close()
        typer.echo("aisc experiment: interrupted; finished trials are stored: rerun the same command to resume",
                   err=True)
        raise typer.Exit(code=exit_code(exc)) from None
    except _USER_ERRORS as exc:
        bars.close()
        raise _fail(cmd, exc) from None
    bars.close()
    if as_json:
        typer.echo(json.dumps(summary.to_json(), sort_keys=True))
    else:
        typer.echo(f"experiment {summary.experiment!r} in {db}: {summary.ran} trials run in {summary.wall_s:.1f} s"
                   f" ({summary.ok} ok, {summary.errors} errors), {summary.stored_ok} of {summary.planned}"
                   " stored ok", err=True)
        for m in summary.error_messages:
            typer.echo(f"  error: {m}", err=True)
    if summary.errors:
        if not as_json:
            typer.echo("aisc experiment: some trials raised; they are stored as errors and the next run of the"
                       " same command retries them", err=True)
        raise typer.Exit(code=1)


def report_cmd(
    db: Annotated[Path, typer.Option("--db", help="experiment database")],
    out: Annotated[Path, typer.Option("--out", help="folder for the tables and figures")],
    experiment: Annotated[Optional[str], typer.Option("--experiment", help="experiment name (default: newest)")]
    = None,
    params: Annotated[
        Optional[Path], typer.Option("--params", help="the params file the experiment ran with: checked against the"
                                     " stored digest and named in the report")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print a JSON summary (files written)")] = False,
) -> None:
    """Tables 3 and 4, Shapiro-Wilk, difference rate (Markdown, CSV) and Figures 7, 9, 10 (PNG, SVG)."""
    from ais.client.experiment.report import write_report

    try:
        summary = write_report(db, out, experiment, params=params)
    except _USER_ERRORS as exc:
        raise _fail("report", exc) from None
    if as_json:
        typer.echo(json.dumps(summary, sort_keys=True))
        return
    typer.echo((out / "report.md").read_text())
    typer.echo(f"wrote {len(summary['files'])} files to {out}", err=True)


def export_cmd(
    db: Annotated[Path, typer.Option("--db", help="experiment database")],
    csv: Annotated[Path, typer.Option("--csv", help="CSV file to write, one row per trial; - for standard output")],
    experiment: Annotated[Optional[str], typer.Option("--experiment", help="one experiment (default: all)")] = None,
) -> None:
    """Every stored trial as one CSV row."""
    from ais.client.experiment.report import export_csv

    try:
        n = export_csv(db, csv, experiment)
    except _USER_ERRORS as exc:
        raise _fail("export", exc) from None
    typer.echo(f"wrote {n} trials to {csv}", err=True)
