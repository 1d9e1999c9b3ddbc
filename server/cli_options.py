"""aisd's options as reusable typer parameter types, grouped by what they set.

Each alias is an ``Annotated`` type carrying an option's name and help text; a command
declares ``seed: Seed = 0`` and keeps its default. ``aisd serve``'s groups are those of
:class:`~ais.server.serve_options.ServeOptions`; ``aisd emulate`` shares --seed and --verbose.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from ais.proto.transport import DEFAULT_LISTEN

# ---- shared by serve and emulate -------------------------------------------------------------

Seed = Annotated[int, typer.Option("--seed", help="seed of the layout and all noise")]
Verbose = Annotated[bool, typer.Option("--verbose", "-v", help="debug logging")]

# ---- serve: the robots and their world -------------------------------------------------------

Robots = Annotated[Optional[list[str]], typer.Option("--robot", help="platform name or robot .toml (repeatable)")]
Drivers = Annotated[Optional[list[str]], typer.Option("--driver", help="driver per --robot, by order (default sim)")]
Names = Annotated[
    Optional[list[str]], typer.Option("--name", help="robot name per --robot (default: platform name)")
]
ServeWorld = Annotated[
    Optional[str],
    typer.Option("--world", help="built-in world name or world .toml, for a driver that owns a world (default W1)"),
]

# ---- serve: the clock ------------------------------------------------------------------------

Speed = Annotated[float, typer.Option("--speed", help="real-time multiple (real-time mode)")]
Lockstep = Annotated[bool, typer.Option("--lockstep", help="advance one period per client step")]
Cpu = Annotated[
    Optional[int],
    typer.Option("--cpu", help="run the engine thread alone on this CPU, every other thread off it (Linux)"),
]

# ---- serve: the network ----------------------------------------------------------------------

Prefix = Annotated[str, typer.Option("--prefix", help="key prefix")]
Listen = Annotated[
    Optional[list[str]], typer.Option("--listen", help=f"endpoint to listen on (repeatable; default {DEFAULT_LISTEN})")
]
Connect = Annotated[Optional[list[str]], typer.Option("--connect", help="router or peer to connect to (repeatable)")]
Multicast = Annotated[bool, typer.Option("--multicast", help="enable multicast scouting")]
Config = Annotated[Optional[Path], typer.Option("--config", help="Zenoh JSON5 config laid under the options")]

# ---- serve: a hardware driver's robot and the camera images ----------------------------------

Device = Annotated[
    Optional[str], typer.Option("--device", help="hardware driver: serial port of the robot, e.g. /dev/ttyUSB0")
]
Baud = Annotated[Optional[int], typer.Option("--baud", help="hardware driver: serial baud rate")]
Camera = Annotated[
    Optional[str], typer.Option("--camera", help="hardware driver: camera (device index, video file or URL)")
]
Colors = Annotated[
    Optional[str], typer.Option("--colors", help="hardware driver: blobfinder colours file (default paper)")
]
ImageHz = Annotated[
    Optional[float],
    typer.Option("--image-hz", help="camera images per second (simulated seconds in a world); default: no camera device"),
]
ImageSize = Annotated[
    Optional[str], typer.Option("--image-size", help="WxH of the camera images (default: the robot's camera)")
]

# ---- serve: safety ---------------------------------------------------------------------------

CmdTimeout = Annotated[
    float,
    typer.Option("--cmd-timeout", help="(s) stop a base that gets no valid command this long; 0 turns it off"),
]
HoldTimeout = Annotated[
    float,
    typer.Option("--hold-timeout", help="(s) a controller that sends nothing with its grant this long loses"
                 " control; 0 turns it off"),
]

# ---- serve: ROS 2 ----------------------------------------------------------------------------

Ros2 = Annotated[
    bool, typer.Option("--ros2", help="also publish the robots to ROS 2 over rmw_zenoh's format (docs/ros2.md)")
]
RosDomain = Annotated[
    Optional[int],
    typer.Option("--ros-domain", help="ROS_DOMAIN_ID of --ros2 and of the ros2 driver (default: $ROS_DOMAIN_ID, else 0, or the"
                 " robot file's domain_id for the ros2 driver)"),
]
RosConnect = Annotated[
    Optional[str],
    typer.Option("--ros-connect", help="ros2 driver: the Zenoh router of the ROS 2 graph (default tcp/127.0.0.1:7447)"),
]

# ---- serve: the process ----------------------------------------------------------------------

ParentPid = Annotated[
    Optional[int], typer.Option("--parent-pid", help="stop when this process exits (embedded servers)")
]

# ---- emulate ---------------------------------------------------------------------------------

EmulatedRobot = Annotated[str, typer.Argument(help="platform name or robot .toml (pioneer, epuck)")]
EmulatedWorld = Annotated[str, typer.Option("--world", help="world the emulated robot lives in (name or .toml)")]
Protocol = Annotated[
    Optional[str], typer.Option("--driver", help="hardware protocol (default: the robot's, p2os or epuck)")
]
