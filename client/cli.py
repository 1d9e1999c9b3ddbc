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
and the tools) register on the same ``app``. ``run`` collects its options (aliases in
``ais.client.cli_options``) into a ``RunOptions`` and runs ``ais.client.run_command.run``.
"""

from __future__ import annotations

import sys
from enum import Enum
from typing import Annotated

import typer

from ais.client.cli_options import (
    EmbeddedCpu, EmbeddedTransport, EmbeddedWorld, Genes, ProgressEvery, Record, RunConfig, RunConnect, RunJson,
    RunMaxTime, RunParams, RunPrefix, RunProfile, RunReset, RunRobot, RunSeed, TargetColor, Timeout, Zeta,
)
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


def _say(line: str) -> None:
    from ais.client.tools.progress import say

    say(line)  # above a progress bar drawing on the same terminal, not into it
    sys.stdout.flush()


@app.command()
def run(
    controller: Annotated[Controller, typer.Argument(help="idiotypic network or RL-only selection")],
    connect: RunConnect = None,
    robot: RunRobot = None,
    world: EmbeddedWorld = None,
    genes: Genes = None,
    params: RunParams = None,
    profile: RunProfile = None,
    zeta: Zeta = None,
    max_time: RunMaxTime = None,
    seed: RunSeed = None,
    reset: RunReset = False,
    prefix: RunPrefix = None,
    config: RunConfig = None,
    timeout: Timeout = 10.0,
    progress_every: ProgressEvery = 30.0,
    as_json: RunJson = False,
    cpu: EmbeddedCpu = None,
    target_color: TargetColor = None,
    record: Record = None,
    transport: EmbeddedTransport = None,
) -> None:
    """Run one trial: until the world's task is done or the time limit.

    Without --connect: on an embedded lockstep server of --world built with --seed. With
    --connect: on that server as it is; the task starts over first (a finished task of an
    earlier trial is not inherited), or with --reset the whole world.
    """
    from ais.client.run_command import RunOptions, result_lines
    from ais.client.run_command import run as run_trial_command

    options = RunOptions(
        controller=controller.value, connect=connect, reset=reset, prefix=prefix, config=config, timeout=timeout,
        world=world, cpu=cpu, transport=transport, robot=robot, genes=genes, params=params, profile=profile,
        zeta=zeta, max_time=max_time, seed=seed, target_color=target_color, progress_every=progress_every,
        as_json=as_json, record=record,
    )
    try:
        with stop_on_signals():
            result = run_trial_command(options, say=_say)
    except KeyboardInterrupt as exc:
        typer.echo(f"aisc: interrupted ({str(exc) or 'SIGINT'}); the robot was told to stop", err=True)
        raise typer.Exit(code=exit_code(exc)) from None
    except USER_ERRORS as exc:
        raise fail(exc) from None
    for line in result_lines(result, as_json):
        _say(line)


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
