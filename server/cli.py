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
and exits with code 0.
"""

from __future__ import annotations

import logging
import os
import signal
import sys
import threading
from pathlib import Path
from typing import Annotated, Optional

import typer

from ais.drivers.base import available_drivers, load_driver
from ais.drivers.description import builtin_robots, resolve_robot
from ais.proto.transport import DEFAULT_LISTEN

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


def _hardware_options(drivers: list[str], **values: object) -> dict[str, dict[str, object]] | None:
    """--device/--baud/--camera/--colors as options of every driver in use that owns no world
    and talks to hardware (not ros2, whose robot is on the ROS 2 graph)."""
    opts = {k: v for k, v in values.items() if v is not None}
    if not opts:
        return None
    targets = [d for d in dict.fromkeys(drivers) if not load_driver(d).owns_world and d != "ros2"]
    if not targets:
        given = ", ".join(f"--{k}" for k in opts)
        raise ValueError(f"{given}: options of a hardware driver (--driver p2os, --driver epuck); the simulator takes none")
    return {d: opts for d in targets}


def parse_size(text: str | None) -> tuple[int, int] | None:
    """``WxH`` (``160x120``) as (width, height) pixels; ValueError naming the option if bad."""
    if text is None:
        return None
    parts = text.lower().split("x")
    if len(parts) != 2 or not all(p.strip().isdigit() for p in parts) or min(int(p) for p in parts) < 1:
        raise ValueError(f"--image-size {text!r}: give width x height in pixels, e.g. 160x120")
    return int(parts[0]), int(parts[1])


def _with_image_options(drivers: list[str], hw: dict[str, dict[str, object]] | None, image_hz: float | None,
                        image_size: str | None) -> dict[str, dict[str, object]] | None:
    """--image-hz/--image-size as options of every driver in use (the sim's robots, a hardware
    driver's --camera); without them no server offers a camera device."""
    size = parse_size(image_size)
    if image_hz is None:
        if size is not None:
            raise ValueError("--image-size: give --image-hz too (images are off unless a rate is given)")
        return hw
    opts: dict[str, object] = {"image_hz": float(image_hz)}
    if size is not None:
        opts["image_width_px"], opts["image_height_px"] = size
    out = {k: dict(v) for k, v in (hw or {}).items()}
    for d in dict.fromkeys(drivers or ["sim"]):
        out.setdefault(d, {}).update(opts)
    return out


def ros_domain_of(option: int | None) -> int:
    """--ros-domain, else $ROS_DOMAIN_ID (as ROS 2 reads it), else 0; ValueError naming the bad value."""
    text = os.environ.get("ROS_DOMAIN_ID", "").strip() if option is None else str(option)
    if not text:
        return 0
    where = "--ros-domain" if option is not None else "$ROS_DOMAIN_ID"
    if not text.isdigit() or not 0 <= int(text) <= 232:
        raise ValueError(f"{where} {text!r}: a ROS domain id from 0 to 232")
    return int(text)


def _with_ros2_options(drivers: list[str], hw: dict[str, dict[str, object]] | None, domain: int | None,
                       connect: str | None) -> dict[str, dict[str, object]] | None:
    """--ros-domain/--ros-connect as the ros2 driver's options (when a robot uses that driver)."""
    if "ros2" not in drivers:
        if connect is not None:
            raise ValueError("--ros-connect: an option of the ros2 driver (--driver ros2)")
        return hw
    out = {k: dict(v) for k, v in (hw or {}).items()}
    opts = out.setdefault("ros2", {})
    if domain is not None:
        opts["domain"] = domain
    if connect is not None:
        opts["connect"] = connect
    return out


@app.command()
def serve(
    robot: Annotated[
        Optional[list[str]], typer.Option("--robot", help="platform name or robot .toml (repeatable)")
    ] = None,
    driver: Annotated[
        Optional[list[str]], typer.Option("--driver", help="driver per --robot, by order (default sim)")
    ] = None,
    name: Annotated[
        Optional[list[str]], typer.Option("--name", help="robot name per --robot (default: platform name)")
    ] = None,
    world: Annotated[
        Optional[str],
        typer.Option("--world", help="built-in world name or world .toml, for a driver that owns a world (default W1)"),
    ] = None,
    seed: Annotated[int, typer.Option("--seed", help="seed of the layout and all noise")] = 0,
    speed: Annotated[float, typer.Option("--speed", help="real-time multiple (real-time mode)")] = 1.0,
    lockstep: Annotated[bool, typer.Option("--lockstep", help="advance one period per client step")] = False,
    prefix: Annotated[str, typer.Option("--prefix", help="key prefix")] = "ais",
    listen: Annotated[
        Optional[list[str]], typer.Option("--listen", help=f"endpoint to listen on (repeatable; default {DEFAULT_LISTEN})")
    ] = None,
    connect: Annotated[
        Optional[list[str]], typer.Option("--connect", help="router or peer to connect to (repeatable)")
    ] = None,
    multicast: Annotated[bool, typer.Option("--multicast", help="enable multicast scouting")] = False,
    config: Annotated[
        Optional[Path], typer.Option("--config", help="Zenoh JSON5 config laid under the options")
    ] = None,
    cpu: Annotated[
        Optional[int],
        typer.Option("--cpu", help="run the engine thread alone on this CPU, every other thread off it (Linux)"),
    ] = None,
    device: Annotated[
        Optional[str], typer.Option("--device", help="hardware driver: serial port of the robot, e.g. /dev/ttyUSB0")
    ] = None,
    baud: Annotated[Optional[int], typer.Option("--baud", help="hardware driver: serial baud rate")] = None,
    camera: Annotated[
        Optional[str], typer.Option("--camera", help="hardware driver: camera (device index, video file or URL)")
    ] = None,
    colors: Annotated[
        Optional[str], typer.Option("--colors", help="hardware driver: blobfinder colours file (default paper)")
    ] = None,
    image_hz: Annotated[
        Optional[float],
        typer.Option("--image-hz", help="camera images per second (simulated seconds in a world); default: no camera device"),
    ] = None,
    image_size: Annotated[
        Optional[str], typer.Option("--image-size", help="WxH of the camera images (default: the robot's camera)")
    ] = None,
    cmd_timeout: Annotated[
        float,
        typer.Option("--cmd-timeout", help="(s) stop a base that gets no valid command this long; 0 turns it off"),
    ] = 2.0,
    hold_timeout: Annotated[
        float,
        typer.Option("--hold-timeout", help="(s) a controller that sends nothing with its grant this long loses"
                     " control; 0 turns it off"),
    ] = 30.0,
    ros2: Annotated[
        bool, typer.Option("--ros2", help="also publish the robots to ROS 2 over rmw_zenoh's format (docs/ros2.md)")
    ] = False,
    ros_domain: Annotated[
        Optional[int],
        typer.Option("--ros-domain", help="ROS_DOMAIN_ID of --ros2 and of the ros2 driver (default: $ROS_DOMAIN_ID, else 0, or the"
                     " robot file's domain_id for the ros2 driver)"),
    ] = None,
    ros_connect: Annotated[
        Optional[str],
        typer.Option("--ros-connect", help="ros2 driver: the Zenoh router of the ROS 2 graph (default tcp/127.0.0.1:7447)"),
    ] = None,
    verbose: Annotated[bool, typer.Option("--verbose", "-v", help="debug logging")] = False,
    parent_pid: Annotated[
        Optional[int], typer.Option("--parent-pid", help="stop when this process exits (embedded servers)")
    ] = None,
) -> None:
    """Serve a world with its robots until Ctrl-C or SIGTERM."""
    logging.basicConfig(
        level=logging.DEBUG if verbose else logging.INFO, format="aisd: %(message)s", stream=sys.stderr
    )
    # Imported here so `aisd worlds`/`aisd robots` stay quick and need no physics.
    from ais.server.hosting import open_host
    from ais.server.node import Node

    try:
        hw = _hardware_options(driver or [], device=device, baud=baud, camera=camera, colors=colors)
        hw = _with_image_options(driver or [], hw, image_hz, image_size)
        domain = ros_domain_of(ros_domain)
        # The ros2 driver keeps its robot file's domain_id unless the option or $ROS_DOMAIN_ID says otherwise.
        explicit = ros_domain is not None or bool(os.environ.get("ROS_DOMAIN_ID", "").strip())
        hw = _with_ros2_options(driver or [], hw, domain if explicit else None, ros_connect)
        host = open_host(robot or ["pioneer"], driver or [], name or [], world=world, seed=seed, driver_options=hw)
    except _USER_ERRORS as exc:
        raise _fail(exc) from None
    try:
        node = Node(
            host,
            lockstep=lockstep,
            speed=speed,
            prefix=prefix,
            listen=listen or [DEFAULT_LISTEN],
            connect=connect or [],
            multicast=multicast,
            config_file=config,
            cpu=cpu,
            cmd_timeout_s=cmd_timeout,
            hold_timeout_s=hold_timeout,
            ros2_domain=domain if ros2 else None,
        )
    except _USER_ERRORS as exc:
        host.close()
        raise _fail(exc) from None
    try:
        node.open()
    except _USER_ERRORS as exc:
        node.close()
        raise _fail(exc) from None

    def on_signal(signum: int, _frame: object) -> None:
        node.stop()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    # The serving thread owns the engine and blocks in Zenoh (where Python cannot run signal
    # handlers); this thread waits for the signals and asks it to stop.
    server = threading.Thread(target=node.serve, name="aisd-serve")
    mode = "lockstep" if lockstep else f"real time x{speed:g}"
    robots = ", ".join(f"{r.name} ({r.platform}, {r.driver})" for r in host.robots)
    where = f"world {host.world.world_name}" if host.world is not None else "no world"
    logging.getLogger("ais.server").info(
        "ready: %s (%s, seed %d, period %g s) on %s, prefix %s; robots: %s",
        where, mode, seed, node.period_s, " ".join(node.endpoints), prefix, robots,
    )
    if not node.watchdog.enabled:
        logging.getLogger("ais.server").warning(
            "command watchdog OFF (--cmd-timeout 0): a base keeps its last speed if its client goes silent")
    server.start()
    while server.is_alive():
        server.join(timeout=0.5)
        # An embedded server must not outlive the client that started it (killed, crashed):
        # once the parent is gone the child is re-parented and getppid() changes.
        if parent_pid is not None and os.getppid() != parent_pid:
            logging.getLogger("ais.server").info("parent process %d exited; stopping", parent_pid)
            node.stop()
            parent_pid = None
    st = node.stats
    logging.getLogger("ais.server").info(
        "stopped after %d steps (%.0f us each to step and publish, %.0f us of it in the engine),"
        " %d commands, %d requests, %d bad payloads",
        st.steps, st.mean_step_s * 1e6, st.mean_engine_s * 1e6, st.commands, st.queries, st.decode_errors,
    )


@app.command()
def emulate(
    robot: Annotated[str, typer.Argument(help="platform name or robot .toml (pioneer, epuck)")],
    world: Annotated[str, typer.Option("--world", help="world the emulated robot lives in (name or .toml)")],
    seed: Annotated[int, typer.Option("--seed", help="seed of the layout and all noise")] = 0,
    driver: Annotated[
        Optional[str], typer.Option("--driver", help="hardware protocol (default: the robot's, p2os or epuck)")
    ] = None,
    verbose: Annotated[bool, typer.Option("--verbose", "-v", help="debug logging")] = False,
) -> None:
    """Emulate a real robot's firmware on a pseudo-terminal, moving a simulated robot in a world.

    Prints the pty's path on stdout; serve it with `aisd serve --robot ROBOT --driver DRIVER
    --device PATH` as a real robot's port. Runs until Ctrl-C or SIGTERM.
    """
    logging.basicConfig(
        level=logging.DEBUG if verbose else logging.INFO, format="aisd: %(message)s", stream=sys.stderr
    )
    log = logging.getLogger("ais.server")
    try:
        desc = resolve_robot(robot)
        installed = available_drivers()
        names = [d for d in desc.drivers if d in installed]
        world_drv = next((load_driver(d) for d in names if load_driver(d).owns_world), None)
        if world_drv is None:
            raise ValueError(f"robot {desc.platform!r}: none of its drivers ({', '.join(desc.drivers)}) owns a world")
        hw_name = driver or next((d for d in names if not load_driver(d).owns_world), None)
        if hw_name is None:
            raise ValueError(f"robot {desc.platform!r} lists no hardware driver to emulate (drivers: {', '.join(desc.drivers)})")
        hw_drv = load_driver(hw_name)
        backend = world_drv.robot_backend(desc, world=world, seed=seed)
    except _USER_ERRORS as exc:
        raise _fail(exc) from None
    try:
        emu = hw_drv.emulator(backend)
    except _USER_ERRORS as exc:
        backend.close()
        raise _fail(exc) from None
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    emu.start()
    typer.echo(emu.path)
    sys.stdout.flush()
    log.info("emulating %s firmware (%s) in world %s, seed %d, on %s: aisd serve --robot %s --driver %s --device %s",
             desc.platform, hw_name, world, seed, emu.path, robot, hw_name, emu.path)
    try:
        while not stop.wait(0.5):
            pass
    finally:
        emu.stop()
        backend.close()
    log.info("emulator stopped")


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
