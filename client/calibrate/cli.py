"""``aisc calibrate``: search the knobs that set e for a params file whose mean e is in a band.

    aisc calibrate --target-e 0.75 --band 0.10 [--world W1 ...] [--runs 4] [--budget 12]
                   [--seed 0] [--params BASE] [--genes FILE] [--knob KEY=LO:HI ...]
                   [--max-time S] [--workers N] --out params.toml [--json]

Prints one line per candidate and the mean e it measured for the one it wrote; the file holds
every parameter, each with where its value comes from (calibrated, the base file, or the
paper/this implementation). Exit code 0 when the mean e is in the band, 1 when the budget ran
out first (the nearest candidate is written all the same), 2 for bad input.
"""

from __future__ import annotations

import json
import shlex
import sys
from pathlib import Path
from typing import Annotated, Optional

import typer
from pydantic import ValidationError

from ais.client.cli_options import CandidateRuns, JsonSummary, TrialRobot, Transport
from ais.client.embedded import check_transport, default_workers
from ais.client.errors import option_error
from ais.client.stopsignals import exit_code, stop_on_signals

_USER_ERRORS = (ValueError, TypeError, LookupError, ConnectionError, OSError, TimeoutError, RuntimeError)


def _fail(exc: BaseException) -> typer.Exit:
    typer.echo(f"aisc calibrate: error: {' '.join(str(exc).split())}", err=True)
    return typer.Exit(code=2)


def _knob(text: str) -> tuple[str, tuple[float, float]]:
    key, sep, rng = text.partition("=")
    lo, sep2, hi = rng.partition(":")
    try:
        if not sep or not sep2:
            raise ValueError
        return key.strip(), (float(lo), float(hi))
    except ValueError:
        raise ValueError(f"--knob {text!r}: give KEY=LOW:HIGH, e.g. network.k1=0.1:10") from None


def _leaves(d: dict, prefix: str = "") -> dict[str, object]:
    out: dict[str, object] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_leaves(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def calibrate_cmd(
    out: Annotated[Path, typer.Option("--out", help="params file to write")],
    target_e: Annotated[float, typer.Option("--target-e", help="target mean idiotypic difference rate")] = 0.75,
    band: Annotated[float, typer.Option("--band", help="accepted distance of the mean e from the target")] = 0.10,
    world: Annotated[
        Optional[list[str]], typer.Option("--world", help="calibration world (repeatable; default W1-W4)")
    ] = None,
    runs: CandidateRuns = 4,
    budget: Annotated[int, typer.Option("--budget", help="candidates measured at most")] = 12,
    seed: Annotated[int, typer.Option("--seed", help="seed of the calibration trials and the search")] = 0,
    params: Annotated[Optional[Path], typer.Option("--params", help="base params (default: paper.toml's)")] = None,
    genes: Annotated[Optional[Path], typer.Option("--genes", help="genetic sequence (default: shipped)")] = None,
    knob: Annotated[
        Optional[list[str]],
        typer.Option("--knob", help="KEY=LOW:HIGH to search (repeatable; replaces the default knobs"
                     " network.b, k1, k2, phi, p_scale and reward.eta)"),
    ] = None,
    robot: TrialRobot = "pioneer",
    max_time: Annotated[Optional[float], typer.Option("--max-time", help="(s) trial limit (default: each world's)")]
    = None,
    workers: Annotated[int, typer.Option("--workers", help="trial processes (default: one per CPU, one more with"
                                         " --transport zenoh)")] = 0,
    transport: Transport = "inproc",
    as_json: JsonSummary = False,
) -> None:
    """Find params whose mean idiotypic difference rate e is in the target band, and write them."""
    from ais.client.calibrate.search import CalibrationSpec, calibrate, check_knobs
    from ais.client.controller.params import ControllerParams, resolve_params
    from ais.client.controller.params_toml import params_text
    from ais.client.trial import load_genes

    try:
        base = resolve_params(params)
        seq = load_genes(genes)
        spec_args = dict(target_e=target_e, band=band, runs=runs, robot=robot, seed=seed, budget=budget,
                         max_time_s=max_time)
        if world:
            spec_args["worlds"] = tuple(world)
        if knob:
            spec_args["knobs"] = dict(_knob(k) for k in knob)
        spec = CalibrationSpec(**spec_args)
        check_knobs(base, list(spec.knobs))
    except ValidationError as exc:
        raise _fail(option_error(exc)) from None
    except _USER_ERRORS as exc:
        raise _fail(exc) from None
    if workers < 0:
        raise _fail(ValueError(f"--workers {workers}: must be >= 1 (or 0 for the default)"))
    try:
        check_transport(transport)
    except ValueError as exc:
        raise _fail(exc) from None
    n_workers = workers or default_workers(transport)

    def say(k: int, c) -> None:
        vals = " ".join(f"{key.split('.')[-1]}={v:g}" for key, v in c.values.items())
        typer.echo(f"candidate {k}: {vals} -> mean e = {c.mean_e:.4f} ({c.completed}/{len(c.e)} trials completed)",
                   err=True)

    try:
        with stop_on_signals():  # SIGTERM, SIGHUP: as Ctrl-C
            result = calibrate(spec, base, seq, workers=n_workers, progress=None if as_json else say,
                               transport=transport)
    except KeyboardInterrupt as exc:
        typer.echo("aisc calibrate: interrupted; nothing written", err=True)
        raise typer.Exit(code=exit_code(exc)) from None
    except _USER_ERRORS as exc:
        raise _fail(exc) from None
    best = result.best
    n = len(best.e)
    lo_b, hi_b = spec.target_e - spec.band, spec.target_e + spec.band
    cmd = ["aisc", "calibrate", "--target-e", f"{spec.target_e:g}", "--band", f"{spec.band:g}"]
    for w in spec.worlds:
        cmd += ["--world", w]
    cmd += ["--runs", str(spec.runs), "--budget", str(spec.budget), "--seed", str(spec.seed)]
    if params is not None:
        cmd += ["--params", params.name]
    if genes is not None:
        cmd += ["--genes", genes.name]
    if knob:
        for k in knob:
            cmd += ["--knob", k]
    if max_time is not None:
        cmd += ["--max-time", f"{max_time:g}"]
    cmd += ["--out", out.name]
    genes_sha = seq.digest()
    header = "\n".join([
        f"Calibrated by: {' '.join(shlex.quote(c) for c in cmd)}",
        f"Measured: mean e = {best.mean_e:.4f} over {n} idiotypic trials ({', '.join(spec.worlds)}, {spec.runs} each,"
        f" calibration seeds named 'calibrate' from seed {spec.seed}), {best.completed} completed;"
        f" {'in' if result.in_band else 'NOT in'} the band {lo_b:.2f}-{hi_b:.2f} after {len(result.history)}"
        " candidates",
        f"Genes sha256 {genes_sha}; robot {spec.robot}",
    ])
    origins: dict[str, str] = {}
    defaults = _leaves(ControllerParams().file_dict())
    for key, value in _leaves(base.file_dict()).items():
        if value != defaults.get(key):
            origins[key] = f"from {params.name if params is not None else 'the base params'}"
    for key in best.values:
        origins[key] = f"calibrated: mean e {best.mean_e:.4f} (searched {spec.knobs[key][0]:g}..{spec.knobs[key][1]:g})"
    try:
        out.write_text(params_text(result.params, header=header, origins=origins))
    except OSError as exc:
        raise _fail(exc) from None
    verdict = "in" if result.in_band else "NOT in"
    typer.echo(f"mean e = {best.mean_e:.4f} over {n} idiotypic trials: {verdict} the band {lo_b:.2f}-{hi_b:.2f};"
               f" wrote {out}")
    if as_json:
        typer.echo(json.dumps({"out": str(out), "mean_e": best.mean_e, "in_band": result.in_band, "trials": n,
                               "values": best.values, "candidates": len(result.history),
                               "history": [{"values": c.values, "mean_e": c.mean_e} for c in result.history]}))
    sys.stdout.flush()
    if not result.in_band:
        raise typer.Exit(code=1)
