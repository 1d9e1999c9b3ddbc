"""``aisc``: the client side of ais: run the immune-network controller on a robot.

    aisc run idiotypic                      # embedded lockstep server, world W2, a Pioneer
    aisc run rl --world E --robot epuck --seed 3 --json
    aisc run idiotypic --connect tcp/HOST:7447 --robot pioneer [--genes FILE] [--profile FILE]

Without --connect, ``run`` starts its own lockstep aisd (``python -m ais.server serve``) for
the trial and stops it afterwards. With --connect, ``--config FILE`` (or ``$ZENOH_CONFIG``)
lays a Zenoh JSON5 file under the session, as ``aisd serve --config`` does: TLS, user and
password (deploy/security.md). Bad input prints one line naming what is wrong and exits
with code 2; Ctrl-C, SIGTERM or SIGHUP stops the robot, then exits with 128 + the signal
number (130, 143, 129). More commands (``evolve``, ``experiment``, ``report``, ``export``,
and the tools) register on the same ``app``.
"""

from __future__ import annotations

import json
import sys
from enum import Enum
from pathlib import Path
from typing import Annotated, Optional

import typer

from ais.client.errors import ClientError
from ais.client.stopsignals import exit_code, stop_on_signals

app = typer.Typer(
    name="aisc",
    help="The ais client: idiotypic AIS controller (and GA) on any aisd robot.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # plain help: flags shown as flags (rich showed "--json <bool>")
)

# What a user can get wrong (ClientError: e.g. a server of another schema version, control
# held by another client); anything else is a bug and keeps its traceback.
USER_ERRORS = (ValueError, TypeError, LookupError, ConnectionError, OSError, TimeoutError, RuntimeError, ClientError)


def _version(value: bool) -> None:
    if value:
        from ais.proto import version_line

        typer.echo(version_line("aisc"))
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[
        bool, typer.Option("--version", help="print the version and exit", callback=_version, is_eager=True)
    ] = False,
) -> None:
    """The ais client: idiotypic AIS controller (and GA) on any aisd robot."""


def fail(exc: BaseException) -> typer.Exit:
    """Print one error line for a user error and return the exit to raise (code 2)."""
    text = " ".join(str(exc).split())
    typer.echo(f"aisc: error: {text}", err=True)
    return typer.Exit(code=2)


class Controller(str, Enum):
    """Which selection mechanism runs."""

    idiotypic = "idiotypic"
    rl = "rl"


def _color(text: str) -> int:
    """A colour option (``0x0000FF``, ``#0000ff`` or decimal) as 0xRRGGBB."""
    t = text.strip().lower()
    try:
        value = int(t[1:], 16) if t.startswith("#") else int(t, 0)
    except ValueError:
        raise ValueError(f"--target-color {text!r}: give 0xRRGGBB, e.g. 0x0000FF") from None
    if not 0 <= value <= 0xFFFFFF:
        raise ValueError(f"--target-color {text!r}: must be 0x000000..0xFFFFFF")
    return value


def _say(line: str) -> None:
    from ais.client.tools.progress import say

    say(line)  # above a progress bar drawing on the same terminal, not into it
    sys.stdout.flush()


def _mode_errors(connect: str | None, given: dict[str, bool]) -> None:
    """Options that have no effect in the chosen mode are an error, not ignored."""
    embedded_only = [("--world", "the server's world is the one it serves"), ("--cpu", "start aisd with --cpu"),
                     ("--transport", "--connect always reaches its server over Zenoh")]
    connect_only = [("--reset", "the embedded server starts a fresh world with --seed"),
                    ("--config", "the embedded server and aisc share a private loopback link"),
                    ("--prefix", "the embedded server uses its own")]
    if connect is not None:
        for opt, why in embedded_only:
            if given[opt]:
                raise ValueError(f"{opt} is for the embedded server, not with --connect: {why}")
    else:
        for opt, why in connect_only:
            if given[opt]:
                raise ValueError(f"{opt} is for --connect: {why}")


@app.command()
def run(
    controller: Annotated[Controller, typer.Argument(help="idiotypic network or RL-only selection")],
    connect: Annotated[
        Optional[str], typer.Option("--connect", help="aisd endpoint, e.g. tcp/HOST:7447 (default: start one)")
    ] = None,
    robot: Annotated[
        Optional[str],
        typer.Option("--robot", help="robot name on the server, or platform or robot .toml (default pioneer /"
                     " the only robot)"),
    ] = None,
    world: Annotated[
        Optional[str], typer.Option("--world", help="world of the embedded server  [default: W2; not with --connect]")
    ] = None,
    genes: Annotated[Optional[Path], typer.Option("--genes", help="genetic sequence file (default: shipped)")] = None,
    params: Annotated[
        Optional[Path], typer.Option("--params", help="controller params file (default: the paper's, paper.toml)")
    ] = None,
    profile: Annotated[
        Optional[str], typer.Option("--profile", help="robot profile .toml or shipped name (default: from the server)")
    ] = None,
    zeta: Annotated[
        Optional[float],
        typer.Option("--zeta", help="override the profile's zeta: the turn-rate factor of the paper's equation (8),"
                     " w = zeta psi r_e (R - L) / a_e, mapping the e-puck behaviours' wheel speeds to this robot's"
                     " yaw rate (profiles: epuck 1.0, pioneer-sim 1.575, pioneer-real 0.75)"),
    ] = None,
    max_time: Annotated[
        Optional[float], typer.Option("--max-time", help="(s) trial time limit (default: the world's, else 900)")
    ] = None,
    seed: Annotated[
        Optional[int],
        typer.Option("--seed", help="seed of the controller's random choices and of the world it builds: the"
                     " embedded server's, or with --connect --reset the rebuilt one  [default: 0]"),
    ] = None,
    reset: Annotated[
        bool,
        typer.Option("--reset", help="with --connect: rebuild the server's world first (with --seed if given,"
                     " else the server's own seed); without it only the task starts over, where the robot stands"),
    ] = False,
    prefix: Annotated[
        Optional[str], typer.Option("--prefix", help="with --connect: key prefix  [default: ais]")
    ] = None,
    config: Annotated[
        Optional[Path],
        typer.Option("--config", help="with --connect: Zenoh JSON5 file for the session (TLS, user/password;"
                     " default $ZENOH_CONFIG)"),
    ] = None,
    timeout: Annotated[float, typer.Option("--timeout", help="(s) bounded wait for the server")] = 10.0,
    progress_every: Annotated[float, typer.Option("--progress-every", help="(s) simulated time between lines")] = 30.0,
    as_json: Annotated[bool, typer.Option("--json", help="print the result as one JSON object on the last line")] = False,
    cpu: Annotated[
        Optional[int],
        typer.Option("--cpu", help="embedded server: its engine thread alone on this CPU, aisc off it (Linux)"),
    ] = None,
    target_color: Annotated[
        Optional[str],
        typer.Option("--target-color", help="0xRRGGBB colour to track (default: the world's task; needed without one)"),
    ] = None,
    record: Annotated[Optional[Path], typer.Option("--record", help="record the trial into this MCAP file")] = None,
    transport: Annotated[
        Optional[str],
        typer.Option("--transport", help="embedded server: inproc (a server core in this process) or zenoh (an aisd"
                     " child process, which a recorder or a live view can attach to)  [default: inproc; zenoh with"
                     " --record or --cpu]"),
    ] = None,
) -> None:
    """Run one trial: until the world's task is done or the time limit.

    Without --connect: on an embedded lockstep server of --world built with --seed. With
    --connect: on that server as it is; the task starts over first (a finished task of an
    earlier trial is not inherited), or with --reset the whole world.
    """
    from ais.client.controller.params import resolve_params
    from ais.client.controller.profile import resolve_profile
    from ais.client.embedded import check_transport
    from ais.client.tools.trialhooks import trial_hooks
    from ais.client.trial import TrialSpec, load_genes, run_embedded_trial, run_trial

    overrides = {"transfer.zeta": zeta} if zeta is not None else None
    try:
        with stop_on_signals():
            _mode_errors(connect, {"--world": world is not None, "--cpu": cpu is not None, "--reset": reset,
                                   "--config": config is not None, "--prefix": prefix is not None,
                                   "--transport": transport is not None})
            target = _color(target_color) if target_color is not None else None
            seq = load_genes(genes)
            ctrl = resolve_params(params)
            prof = resolve_profile(profile) if profile else None
            if max_time is not None and not max_time > 0:
                raise ValueError(f"--max-time {max_time}: must be > 0")
            if seed is not None and seed < 0:
                raise ValueError(f"--seed {seed}: must be >= 0")
            spec_args = dict(
                controller=controller.value, genes=seq, params=ctrl, profile=prof, profile_overrides=overrides,
                max_time_s=max_time, seed=seed or 0, progress_every_s=progress_every, target_color=target,
            )
            hooks = dict(record=record, bar=not as_json, limit_s=max_time)
            if connect is None:
                platform, wname = robot or "pioneer", world or "W2"
                how = check_transport(transport) if transport is not None else (
                    "zenoh" if record is not None or cpu is not None else "inproc")
                where = "in this process" if how == "inproc" else "as a child process (zenoh)"
                _say(f"starting an embedded lockstep aisd {where}: world {wname}, robot {platform}, seed {seed or 0}")
                spec = TrialSpec(robot=platform, **spec_args)
                result = run_embedded_trial(wname, platform, spec, progress=_say, timeout_s=timeout, cpu=cpu,
                                            attach=lambda c: trial_hooks(c, c.world_info().robots[0].name, **hooks),
                                            transport=how)
            else:
                from ais.client.player import PlayerClient

                with PlayerClient(connect, prefix=prefix or "ais", timeout_s=timeout, config_file=config) as client:
                    name = robot
                    if name is None:
                        robots = client.world_info().robots
                        if len(robots) != 1:
                            raise ValueError(
                                f"--robot is needed: the server has robots {', '.join(r.name for r in robots) or 'none'}"
                            )
                        name = robots[0].name
                    spec = TrialSpec(robot=name, reset="world" if reset else "task",
                                     world_seed="keep" if seed is None else seed, **spec_args)
                    with trial_hooks(client, name, **hooks) as on_step:
                        result = run_trial(client, spec, progress=_say, on_step=on_step)
    except KeyboardInterrupt as exc:
        typer.echo(f"aisc: interrupted ({str(exc) or 'SIGINT'}); the robot was told to stop", err=True)
        raise typer.Exit(code=exit_code(exc)) from None
    except USER_ERRORS as exc:
        raise fail(exc) from None
    verdict = "completed" if result.completed else "FAILED (time limit)"
    _say(
        f"{result.controller} on {result.robot} in {result.world or 'no world'}: {verdict} at t = {result.time_s:.1f} s,"
        f" {result.collisions} collisions (antigens 6-8),"
        f" {f'{result.contacts} contacts' if result.contacts >= 0 else 'contacts not counted (no world)'},"
        f" e = {result.idiotypic_difference_rate:.1%} over {result.selections} selections,"
        f" path {result.trajectory_length_m:.2f} m"
    )
    if as_json:
        _say(json.dumps(result.summary(), sort_keys=True))


from ais.client.ga.cli import evolve_cmd  # noqa: E402  (the GA's command, issue 4)

app.command("evolve")(evolve_cmd)

from ais.client.experiment.cli import experiment_cmd, export_cmd, report_cmd  # noqa: E402  (issue 11)

app.command("experiment")(experiment_cmd)
app.command("report")(report_cmd)
app.command("export")(export_cmd)

from ais.client.calibrate.cli import calibrate_cmd  # noqa: E402  (issue 12)

app.command("calibrate")(calibrate_cmd)

from ais.client.calibrate.transfer_cli import calibrate_transfer_cmd  # noqa: E402  (issue 21)

app.command("calibrate-transfer")(calibrate_transfer_cmd)

from ais.client.tools.cli import register as _register_tools  # noqa: E402  (devices, echo, record, replay, view)

_register_tools(app)


if __name__ == "__main__":
    app()
