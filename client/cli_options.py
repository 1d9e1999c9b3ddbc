"""aisc's options as reusable typer parameter types, grouped by what they set.

Each alias is an ``Annotated`` type carrying an option's name and help text: a command
declares ``timeout: Timeout = 10.0`` and keeps its default, so an option several commands
share reads the same in every ``--help``. ``aisc run``'s options are here too, in the groups
its body (:mod:`ais.client.run_command`) reads them by: which server, the trial, the output.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from ais.client.embedded import TRANSPORT_HELP

# ---- shared by several commands ------------------------------------------------------------

Timeout = Annotated[float, typer.Option("--timeout", help="(s) bounded wait for the server")]
Genes = Annotated[Optional[Path], typer.Option("--genes", help="genetic sequence file (default: shipped)")]
# The trials' transport of the commands that run many (evolve, calibrate, experiment).
Transport = Annotated[str, typer.Option("--transport", help=TRANSPORT_HELP)]
JsonSummary = Annotated[bool, typer.Option("--json", help="print a JSON summary as the last line")]
TrialRobot = Annotated[str, typer.Option("--robot", help="platform the trials run on")]
CandidateRuns = Annotated[int, typer.Option("--runs", help="idiotypic trials per world per candidate")]

# ---- aisc run: which server (an embedded lockstep one, or --connect's) -----------------------

RunConnect = Annotated[
    Optional[str], typer.Option("--connect", help="aisd endpoint, e.g. tcp/HOST:7447 (default: start one)")
]
RunReset = Annotated[
    bool,
    typer.Option("--reset", help="with --connect: rebuild the server's world first (with --seed if given,"
                 " else the server's own seed); without it only the task starts over, where the robot stands"),
]
RunPrefix = Annotated[Optional[str], typer.Option("--prefix", help="with --connect: key prefix  [default: ais]")]
RunConfig = Annotated[
    Optional[Path],
    typer.Option("--config", help="with --connect: Zenoh JSON5 file for the session (TLS, user/password;"
                 " default $ZENOH_CONFIG)"),
]
EmbeddedWorld = Annotated[
    Optional[str], typer.Option("--world", help="world of the embedded server  [default: W2; not with --connect]")
]
EmbeddedCpu = Annotated[
    Optional[int],
    typer.Option("--cpu", help="embedded server: its engine thread alone on this CPU, aisc off it (Linux)"),
]
EmbeddedTransport = Annotated[
    Optional[str],
    typer.Option("--transport", help="embedded server: inproc (a server core in this process) or zenoh (an aisd"
                 " child process, which a recorder or a live view can attach to)  [default: inproc; zenoh with"
                 " --record or --cpu]"),
]

# ---- aisc run: the trial ---------------------------------------------------------------------

RunRobot = Annotated[
    Optional[str],
    typer.Option("--robot", help="robot name on the server, or platform or robot .toml (default pioneer /"
                 " the only robot)"),
]
RunParams = Annotated[
    Optional[Path], typer.Option("--params", help="controller params file (default: the paper's, paper.toml)")
]
RunProfile = Annotated[
    Optional[str], typer.Option("--profile", help="robot profile .toml or shipped name (default: from the server)")
]
Zeta = Annotated[
    Optional[float],
    typer.Option("--zeta", help="override the profile's zeta: the turn-rate factor of the paper's equation (8),"
                 " w = zeta psi r_e (R - L) / a_e, mapping the e-puck behaviours' wheel speeds to this robot's"
                 " yaw rate (profiles: epuck 1.0, pioneer-sim 1.575, pioneer-real 0.75)"),
]
RunMaxTime = Annotated[
    Optional[float], typer.Option("--max-time", help="(s) trial time limit (default: the world's, else 900)")
]
RunSeed = Annotated[
    Optional[int],
    typer.Option("--seed", help="seed of the controller's random choices and of the world it builds: the"
                 " embedded server's, or with --connect --reset the rebuilt one  [default: 0]"),
]
TargetColor = Annotated[
    Optional[str],
    typer.Option("--target-color", help="0xRRGGBB colour to track (default: the world's task; needed without one)"),
]

# ---- aisc run: the output --------------------------------------------------------------------

ProgressEvery = Annotated[float, typer.Option("--progress-every", help="(s) simulated time between lines")]
RunJson = Annotated[bool, typer.Option("--json", help="print the result as one JSON object on the last line")]
Record = Annotated[Optional[Path], typer.Option("--record", help="record the trial into this MCAP file")]
