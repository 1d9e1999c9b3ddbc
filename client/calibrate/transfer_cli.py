"""``aisc calibrate-transfer``: the target robot's transfer profile (zeta, tau1, tau2) measured.

    aisc calibrate-transfer --out pioneer-sim-transfer.toml [--name N] [--profile BASE]
        [--robot pioneer] [--connect ENDPOINT] [--genes FILE] [--params FILE]
        [--floor T1] [--world C1 --world C2] [--runs 4] [--seed 0] [--tau1 0.15,0.2,...]
        [--tau2 0.04,...] [--min-completion 0.95] [--no-thresholds] [--grouping paper|position]
        [--workers N]

Prints its progress; writes the profile only when every measurement succeeded (exit 0); bad
input or a calibration that cannot give a value (a robot that does not turn, worlds no
candidate finishes) exits 2 with the reason and writes nothing.
"""

from __future__ import annotations

import os
import shlex
import sys
from pathlib import Path
from typing import Annotated, Optional

import typer

from ais.client.cli_options import CandidateRuns, Genes, Transport
from ais.client.embedded import check_transport, default_workers
from ais.client.stopsignals import exit_code, stop_on_signals

_USER_ERRORS = (ValueError, TypeError, LookupError, ConnectionError, OSError, TimeoutError, RuntimeError)


def _fail(exc: BaseException) -> typer.Exit:
    typer.echo(f"aisc calibrate-transfer: error: {' '.join(str(exc).split())}", err=True)
    return typer.Exit(code=2)


def _floats(text: str, option: str) -> tuple[float, ...]:
    try:
        vals = tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise ValueError(f"{option} {text!r}: give comma-separated metres, e.g. 0.15,0.2,0.3") from None
    if not vals or any(not v > 0 for v in vals):
        raise ValueError(f"{option} {text!r}: give positive metres, e.g. 0.15,0.2,0.3")
    return vals


def calibrate_transfer_cmd(
    out: Annotated[Path, typer.Option("--out", help="profile TOML file to write")],
    name: Annotated[Optional[str], typer.Option("--name", help="name of the written profile (default: the file's"
                                                " stem)")] = None,
    profile: Annotated[str, typer.Option("--profile", help="base profile of the target, a shipped name or a"
                                         " .toml (its groups and blobfinder are kept)")] = "pioneer-sim",
    robot: Annotated[str, typer.Option("--robot", help="target platform simulated for the tests")] = "pioneer",
    connect: Annotated[Optional[str], typer.Option("--connect", help="aisd endpoint serving the target (a real"
                                                   " robot): its turning tests run there")] = None,
    genes: Genes = None,
    params: Annotated[Optional[Path], typer.Option("--params", help="controller params file (default: the"
                                                   " paper's)")] = None,
    floor: Annotated[str, typer.Option("--floor", help="world of the simulated turning tests")] = "T1",
    world: Annotated[Optional[list[str]], typer.Option("--world", help="calibration world (repeatable; default"
                                                       " C1, C2)")] = None,
    runs: CandidateRuns = 4,
    seed: Annotated[int, typer.Option("--seed", help="seed of the calibration seeds")] = 0,
    tau1: Annotated[str, typer.Option("--tau1", help="(m) obstacle thresholds to try")] = "0.15,0.2,0.25,0.3,0.4,0.5",
    tau2: Annotated[str, typer.Option("--tau2", help="(m) collision thresholds to try")] = "0.04,0.08,0.12",
    min_completion: Annotated[float, typer.Option("--min-completion", help="share of trials a candidate must"
                                                  " complete")] = 0.95,
    thresholds: Annotated[bool, typer.Option("--thresholds/--no-thresholds", help="search tau1 and tau2 (else"
                                             " the base profile's stay)")] = True,
    grouping: Annotated[str, typer.Option("--grouping", help="the target's right/rear/left sensors: 'paper' (the"
                                          " base profile's) or 'position' (nearest e-puck sensor by bearing)")]
    = "paper",
    workers: Annotated[int, typer.Option("--workers", help="worker processes (default: one per CPU)")] = 0,
    transport: Transport = "inproc",
) -> None:
    """Measure a target robot's transfer profile: zeta by turning tests, tau1 and tau2 by trials."""
    from ais.client.calibrate.transfer import TransferPlan, calibrate_transfer
    from ais.client.controller.params import load_params
    from ais.client.controller.profile import profile_text, resolve_profile
    from ais.client.experiment.cli import check_names
    from ais.client.trial import load_genes

    try:
        check_transport(transport)
        if runs < 1:
            raise ValueError(f"--runs {runs}: must be >= 1")
        if not 0 < min_completion <= 1:
            raise ValueError(f"--min-completion {min_completion}: a share in (0, 1]")
        if workers < 0:
            raise ValueError(f"--workers {workers}: must be >= 1 (or 0 for the default)")
        if out.suffix != ".toml":
            raise ValueError(f"--out {out}: a .toml file")
        base = resolve_profile(profile)
        seq = load_genes(genes)
        ctrl = load_params(params) if params is not None else None
        worlds = tuple(world or ("C1", "C2"))
        check_names(list(worlds) + [floor], robot)
        plan = TransferPlan(target_robot=robot, connect=connect, floor=floor, thresholds=thresholds, worlds=worlds,
                            runs=runs, seed=seed, tau1_m=_floats(tau1, "--tau1"), tau2_m=_floats(tau2, "--tau2"),
                            min_completion=min_completion, workers=workers or default_workers(transport),
                            transport=transport, grouping=grouping)
        command = "aisc calibrate-transfer " + " ".join(shlex.quote(a) for a in sys.argv[1:] if a != "calibrate-transfer")
        with stop_on_signals():
            result = calibrate_transfer(base, seq, ctrl, plan, name=name or out.stem, command=command,
                                        progress=lambda m: typer.echo(m, err=True))
    except KeyboardInterrupt as exc:
        typer.echo("aisc calibrate-transfer: interrupted; nothing written", err=True)
        raise typer.Exit(code=exit_code(exc)) from None
    except _USER_ERRORS as exc:
        raise _fail(exc) from None
    text = profile_text(result.profile, header=(
        f"{result.profile.name}: transfer profile measured by aisc calibrate-transfer (see [provenance]).\n"
        f"Base: {base.name}. Use it with --profile {out}."))
    tmp = out.with_name(out.name + ".part")
    tmp.write_text(text)
    os.replace(tmp, out)  # whole or not at all
    p = result.profile
    typer.echo(f"wrote {out}: zeta {p.transfer.zeta:g}, tau1 {p.distance.obstacle_threshold:g} m,"
               f" tau2 {p.distance.collision_threshold:g} m", err=True)
