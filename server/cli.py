"""``aisd``: host robots' devices on Zenoh (a simulated world or real robots); list worlds and robots.

    aisd serve --robot pioneer --world W2 [--lockstep] [--listen tcp/0.0.0.0:7447]
    aisd serve --robot pioneer --driver p2os --device /dev/ttyUSB0 [--baud 9600] [--camera 0 --colors FILE]
    aisd serve --robot pioneer --world W2 --ros2 [--ros-domain 0]   # also on the ROS 2 graph (docs/ros2.md)
    aisd serve --robot pioneer --driver ros2 --ros-connect tcp/127.0.0.1:7447 --listen tcp/0.0.0.0:7448
    aisd emulate pioneer --world W3      # a Pioneer's firmware on a pty, moving a simulated robot
    aisd worlds
    aisd robots

Bad input (unknown world, robot or driver, a bad file, a busy port) prints one line naming
what is wrong and exits with code 2; Ctrl-C or SIGTERM stops the robots, closes the session
and exits with code 0. ``serve`` and ``emulate`` collect their options (aliases in
``ais.server.cli_options``) and run their bodies, ``ais.server.serve_command`` and
``ais.server.emulate_command``.
"""

from __future__ import annotations

import logging
import sys
from typing import Annotated

import typer

from ais.drivers.base import available_drivers
from ais.drivers.description import builtin_robots, resolve_robot
from ais.server.cli_options import (
    Baud, Camera, CmdTimeout, Colors, Config, Connect, Cpu, Device, Drivers, EmulatedRobot, EmulatedWorld,
    HoldTimeout, ImageHz, ImageSize, Listen, Lockstep, Multicast, Names, ParentPid, Prefix, Protocol, Robots,
    Ros2, RosConnect, RosDomain, Seed, ServeWorld, Speed, Verbose,
)
from ais.server.serve_options import ServeOptions

app = typer.Typer(
    name="aisd",
    help="The ais device host: simulated or real robots' devices served on Zenoh.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # plain help: flags shown as flags (rich showed "--lockstep <bool>")
)


def _version(value: bool) -> None:
    if value:
        from ais.proto import version_line

        typer.echo(version_line("aisd"))
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[
        bool, typer.Option("--version", help="print the version and exit", callback=_version, is_eager=True)
    ] = False,
) -> None:
    """The ais device host: simulated or real robots' devices served on Zenoh."""

# What a user can get wrong; anything else is a bug and keeps its traceback.
_USER_ERRORS = (ValueError, LookupError, ConnectionError, OSError)


def _fail(exc: BaseException) -> "typer.Exit":
    text = " ".join(str(exc).split())  # one line, whatever the source formatted
    typer.echo(f"aisd: error: {text}", err=True)
    return typer.Exit(code=2)


def _log_to_stderr(verbose: bool) -> None:
    """aisd's log lines on stderr, prefixed "aisd: "; debug ones with --verbose."""
    logging.basicConfig(
        level=logging.DEBUG if verbose else logging.INFO, format="aisd: %(message)s", stream=sys.stderr
    )


@app.command()
def serve(
    robot: Robots = None,
    driver: Drivers = None,
    name: Names = None,
    world: ServeWorld = None,
    seed: Seed = 0,
    speed: Speed = 1.0,
    lockstep: Lockstep = False,
    prefix: Prefix = "ais",
    listen: Listen = None,
    connect: Connect = None,
    multicast: Multicast = False,
    config: Config = None,
    cpu: Cpu = None,
    device: Device = None,
    baud: Baud = None,
    camera: Camera = None,
    colors: Colors = None,
    image_hz: ImageHz = None,
    image_size: ImageSize = None,
    cmd_timeout: CmdTimeout = 2.0,
    hold_timeout: HoldTimeout = 30.0,
    ros2: Ros2 = False,
    ros_domain: RosDomain = None,
    ros_connect: RosConnect = None,
    verbose: Verbose = False,
    parent_pid: ParentPid = None,
) -> None:
    """Serve a world with its robots until Ctrl-C or SIGTERM."""
    options = ServeOptions(
        robot=robot, driver=driver, name=name, world=world, seed=seed, speed=speed, lockstep=lockstep, cpu=cpu,
        prefix=prefix, listen=listen, connect=connect, multicast=multicast, config=config, device=device, baud=baud,
        camera=camera, colors=colors, image_hz=image_hz, image_size=image_size, cmd_timeout=cmd_timeout,
        hold_timeout=hold_timeout, ros2=ros2, ros_domain=ros_domain, ros_connect=ros_connect, verbose=verbose,
        parent_pid=parent_pid,
    )
    _log_to_stderr(verbose)
    # Imported here so `aisd worlds`/`aisd robots` stay quick and need no physics.
    from ais.server.serve_command import open_node
    from ais.server.serve_command import serve as serve_node

    try:
        node = open_node(options)
    except _USER_ERRORS as exc:
        raise _fail(exc) from None
    serve_node(node, options)


@app.command()
def emulate(
    robot: EmulatedRobot,
    world: EmulatedWorld,
    seed: Seed = 0,
    driver: Protocol = None,
    verbose: Verbose = False,
) -> None:
    """Emulate a real robot's firmware on a pseudo-terminal, moving a simulated robot in a world.

    Prints the pty's path on stdout; serve it with `aisd serve --robot ROBOT --driver DRIVER
    --device PATH` as a real robot's port. Runs until Ctrl-C or SIGTERM.
    """
    from ais.server.emulate_command import EmulateOptions, open_emulator
    from ais.server.emulate_command import emulate as run_emulator

    options = EmulateOptions(robot=robot, world=world, seed=seed, driver=driver, verbose=verbose)
    _log_to_stderr(verbose)
    try:
        emulation = open_emulator(options)
    except _USER_ERRORS as exc:
        raise _fail(exc) from None
    run_emulator(emulation, options, say=typer.echo)


@app.command()
def worlds() -> None:
    """List the built-in worlds of the installed drivers (the simulator's) with their descriptions."""
    from ais.server.hosting import world_listing

    for _driver, wname, description in world_listing():
        typer.echo(f"{wname:<4}  {description}")


@app.command()
def robots() -> None:
    """List the built-in robot platforms with their drivers."""
    installed = set(available_drivers())
    for rname in sorted(builtin_robots()):
        try:
            desc = resolve_robot(rname)
        except _USER_ERRORS as exc:
            typer.echo(f"{rname:<8}  (unreadable: {' '.join(str(exc).split())})")
            continue
        drivers = ", ".join(d if d in installed else f"{d} (not installed)" for d in desc.drivers)
        typer.echo(f"{rname:<8}  drivers: {drivers:<12}  {desc.description}")
    typer.echo(f"installed drivers: {', '.join(sorted(installed)) or 'none'}")


if __name__ == "__main__":  # pragma: no cover
    app(prog_name="aisd")
