"""``aisc``: the client side of ais: run the immune-network controller on a robot.

    aisc run idiotypic                      # embedded lockstep server, world W2, a Pioneer
    aisc run rl --world E --robot epuck --seed 3 --json
    aisc run idiotypic --connect tcp/HOST:7447 --robot pioneer [--genes FILE] [--profile FILE]

Without --connect, ``run`` starts its own lockstep aisd (``python -m ais.server serve``) for
the trial and stops it afterwards. Bad input prints one line naming what is wrong and exits
with code 2; Ctrl-C stops the robot, then exits with code 130. More commands (``evolve``)
register on the same ``app``.
"""

from __future__ import annotations

import json
import sys
from enum import Enum
from pathlib import Path
from typing import Annotated, Optional

import typer

app = typer.Typer(
    name="aisc",
    help="The ais client: idiotypic AIS controller (and GA) on any aisd robot.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

# What a user can get wrong; anything else is a bug and keeps its traceback.
from ais.client.errors import ClientError  # noqa: E402

USER_ERRORS = (ValueError, TypeError, LookupError, ConnectionError, OSError, TimeoutError, RuntimeError, ClientError)


@app.callback()
def _main() -> None:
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
    typer.echo(line)
    sys.stdout.flush()


@app.command()
def run(
    controller: Annotated[Controller, typer.Argument(help="idiotypic network or RL-only selection")],
    connect: Annotated[
        Optional[str], typer.Option("--connect", help="aisd endpoint, e.g. tcp/HOST:7447 (default: start one)")
    ] = None,
    robot: Annotated[
        Optional[str],
        typer.Option("--robot", help="robot name on the server, or platform (default pioneer / the only robot)"),
    ] = None,
    world: Annotated[str, typer.Option("--world", help="world of the embedded server (without --connect)")] = "W2",
    genes: Annotated[Optional[Path], typer.Option("--genes", help="genetic sequence file (default: shipped)")] = None,
    params: Annotated[
        Optional[Path], typer.Option("--params", help="controller params file (default: the paper's, paper.toml)")
    ] = None,
    profile: Annotated[
        Optional[str], typer.Option("--profile", help="robot profile .toml or shipped name (default: from the server)")
    ] = None,
    zeta: Annotated[Optional[float], typer.Option("--zeta", help="override the profile's zeta")] = None,
    max_time: Annotated[
        Optional[float], typer.Option("--max-time", help="(s) trial time limit (default: the world's, else 900)")
    ] = None,
    seed: Annotated[int, typer.Option("--seed", help="seed of the controller's random choices (and the world)")] = 0,
    prefix: Annotated[str, typer.Option("--prefix", help="key prefix")] = "ais",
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
) -> None:
    """Run one trial: until the world's task is done or the time limit."""
    from ais.client.controller.params import resolve_params
    from ais.client.controller.profile import resolve_profile
    from ais.client.trial import TrialSpec, load_genes, run_embedded_trial, run_trial

    overrides = {"transfer.zeta": zeta} if zeta is not None else None
    try:
        target = _color(target_color) if target_color is not None else None
        seq = load_genes(genes)
        ctrl = resolve_params(params)
        prof = resolve_profile(profile) if profile else None
        if max_time is not None and not max_time > 0:
            raise ValueError(f"--max-time {max_time}: must be > 0")
        if cpu is not None and connect is not None:
            raise ValueError("--cpu places the embedded server's threads; with --connect, start aisd with --cpu")
        spec_args = dict(
            controller=controller.value, genes=seq, params=ctrl, profile=prof, profile_overrides=overrides,
            max_time_s=max_time,
            seed=seed, progress_every_s=progress_every, target_color=target,
        )
        if connect is None:
            platform = robot or "pioneer"
            _say(f"starting an embedded lockstep aisd: world {world}, robot {platform}, seed {seed}")
            spec = TrialSpec(robot=platform, **spec_args)
            result = run_embedded_trial(world, platform, spec, progress=_say, timeout_s=timeout, cpu=cpu)
        else:
            from ais.client.player import PlayerClient

            with PlayerClient(connect, prefix=prefix, timeout_s=timeout) as client:
                name = robot
                if name is None:
                    robots = client.world_info().robots
                    if len(robots) != 1:
                        raise ValueError(
                            f"--robot is needed: the server has robots {', '.join(r.name for r in robots) or 'none'}"
                        )
                    name = robots[0].name
                result = run_trial(client, TrialSpec(robot=name, **spec_args), progress=_say)
    except KeyboardInterrupt:
        typer.echo("aisc: interrupted; the robot was told to stop", err=True)
        raise typer.Exit(code=130) from None
    except USER_ERRORS as exc:
        raise fail(exc) from None
    verdict = "completed" if result.completed else "FAILED (time limit)"
    _say(
        f"{result.controller} on {result.robot} in {result.world or 'no world'}: {verdict} at t = {result.time_s:.1f} s,"
        f" {result.collisions} collisions (antigens 6-8), {result.contacts} contacts,"
        f" e = {result.idiotypic_difference_rate:.1%} over {result.selections} selections,"
        f" path {result.trajectory_length_m:.2f} m"
    )
    if as_json:
        _say(json.dumps(result.summary(), sort_keys=True))


from ais.client.ga.cli import evolve_cmd  # noqa: E402  (the GA's command, issue 4)

app.command("evolve")(evolve_cmd)

from ais.client.calibrate.cli import calibrate_cmd  # noqa: E402  (issue 12)

app.command("calibrate")(calibrate_cmd)


if __name__ == "__main__":
    app()
