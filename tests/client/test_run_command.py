"""``aisc run``'s body as a library (ais.client.run_command): the options' checks raise what the
command prints, in the command's order, and a run through the library prints and returns what
the command does."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from ais.client.cli import app
from ais.client.run_command import RunOptions, parse_color, result_lines, run


def _error(options: RunOptions) -> str:
    said: list[str] = []
    with pytest.raises(ValueError) as info:
        run(options, say=said.append)
    assert not said  # refused before any server starts
    return str(info.value)


@pytest.mark.parametrize(("options", "message"), [
    (RunOptions("idiotypic", connect="tcp/127.0.0.1:1", world="W1"),
     "--world is for the embedded server, not with --connect: the server's world is the one it serves"),
    (RunOptions("idiotypic", connect="tcp/127.0.0.1:1", cpu=0),
     "--cpu is for the embedded server, not with --connect: start aisd with --cpu"),
    (RunOptions("idiotypic", connect="tcp/127.0.0.1:1", transport="zenoh"),
     "--transport is for the embedded server, not with --connect: --connect always reaches its server over Zenoh"),
    (RunOptions("idiotypic", reset=True),
     "--reset is for --connect: the embedded server starts a fresh world with --seed"),
    (RunOptions("idiotypic", config=Path("x.json5")),
     "--config is for --connect: the embedded server and aisc share a private loopback link"),
    (RunOptions("idiotypic", prefix="x"), "--prefix is for --connect: the embedded server uses its own"),
    (RunOptions("idiotypic", target_color="zz"), "--target-color 'zz': give 0xRRGGBB, e.g. 0x0000FF"),
    (RunOptions("idiotypic", max_time=0.0), "--max-time 0.0: must be > 0"),
    (RunOptions("idiotypic", seed=-1), "--seed -1: must be >= 0"),
    # The gene file is read before the limits are checked: its error is the one named.
    (RunOptions("idiotypic", genes=Path("/nonexist"), max_time=0.0), "/nonexist: no such genetic sequence file"),
])
def test_bad_options_raise_what_the_command_prints(options: RunOptions, message: str) -> None:
    assert _error(options) == message
    args = ["run", options.controller]
    for flag, value in (("--connect", options.connect), ("--world", options.world), ("--cpu", options.cpu),
                        ("--transport", options.transport), ("--config", options.config),
                        ("--prefix", options.prefix), ("--target-color", options.target_color),
                        ("--max-time", options.max_time), ("--seed", options.seed), ("--genes", options.genes)):
        if value is not None:
            args += [flag, str(value)]
    if options.reset:
        args.append("--reset")
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2 and result.stderr == f"aisc: error: {message}\n"


def test_colours_and_the_embedded_transport() -> None:
    assert parse_color("0x0000FF") == parse_color("#0000ff") == parse_color("255") == 0x0000FF
    with pytest.raises(ValueError, match=r"--target-color '0x1000000': must be 0x000000\.\.0xFFFFFF"):
        parse_color("0x1000000")
    assert RunOptions("rl").target_rgb() is None
    assert RunOptions("rl").embedded_transport() == "inproc"
    assert RunOptions("rl", record=Path("r.mcap")).embedded_transport() == "zenoh"
    assert RunOptions("rl", cpu=0).embedded_transport() == "zenoh"
    assert RunOptions("rl", cpu=0, transport="inproc").embedded_transport() == "inproc"
    with pytest.raises(ValueError, match="--transport 'foo': choose inproc or zenoh"):
        RunOptions("rl", transport="foo").embedded_transport()


def test_a_run_through_the_library_is_the_commands() -> None:
    args = ["run", "rl", "--world", "E", "--robot", "epuck", "--seed", "3", "--max-time", "20", "--json"]
    cli = CliRunner().invoke(app, args)
    assert cli.exit_code == 0, cli.output
    said: list[str] = []
    options = RunOptions("rl", world="E", robot="epuck", seed=3, max_time=20.0, as_json=True)
    result = run(options, say=said.append)
    lines = said + result_lines(result, as_json=True)
    assert cli.stdout.splitlines() == lines
    assert lines[0] == "starting an embedded lockstep aisd in this process: world E, robot epuck, seed 3"
    assert lines[-2].startswith("rl on epuck in E: FAILED (time limit) at t = 20.0 s,")
    assert (result.robot, result.world, result.seed, result.time_s, result.reset) == ("epuck", "E", 3, 20.0, "world")
