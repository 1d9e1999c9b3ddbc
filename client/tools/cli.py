"""``aisc devices|echo|record|replay|view``: the tools' commands, registered on aisc's app.

    aisc devices --connect tcp/HOST:7447 [--json]
    aisc echo pioneer/sonar/0 --connect tcp/HOST:7447 [--count N] [--json]
    aisc record --connect tcp/HOST:7447 --out run.mcap [--duration S] [--format both|foxglove|wire]
    aisc replay run.mcap [--speed N] [--listen tcp/127.0.0.1:7447] [--clock auto|wall|sim]
    aisc view [run.mcap] [--connect tcp/HOST:7447] [--port 8080] [--host 127.0.0.1]

Bad input prints one line naming it and exits with code 2; Ctrl-C ends a command cleanly
(exit code 0 for the open-ended ones: echo, record, replay, view).
"""

from __future__ import annotations

import json
import sys
import threading
import time
import warnings
from pathlib import Path
from typing import Annotated, Optional

import typer

from ais.client.bus import server_bus
from ais.proto.transport import DEFAULT_CONNECT

USER_ERRORS = (ValueError, TypeError, LookupError, ConnectionError, OSError, TimeoutError, RuntimeError)

Connect = Annotated[str, typer.Option("--connect", help="aisd endpoint, e.g. tcp/HOST:7447")]
Prefix = Annotated[str, typer.Option("--prefix", help="key prefix")]
Timeout = Annotated[float, typer.Option("--timeout", help="(s) bounded wait for the server")]
Json = Annotated[bool, typer.Option("--json", help="JSON output (no progress bar)")]
Config = Annotated[Optional[Path], typer.Option("--config", help="Zenoh JSON5 file for the session (TLS,"
                                                " user/password; default $ZENOH_CONFIG)")]


def _fail(exc: BaseException) -> typer.Exit:
    typer.echo(f"aisc: error: {' '.join(str(exc).split())}", err=True)
    return typer.Exit(code=2)


def _say(line: str, *, err: bool = False) -> None:
    typer.echo(line, err=err)
    (sys.stderr if err else sys.stdout).flush()


def devices(connect: Connect = DEFAULT_CONNECT, prefix: Prefix = "ais", timeout: Timeout = 5.0,
            as_json: Json = False, config: Config = None) -> None:
    """List the robots, their devices (interface, index, key) and who controls each position2d."""
    from ais.client.bus import Bus
    from ais.client.player import PlayerClient
    from ais.client.tools.devices import client_labels, device_rows, devices_json, devices_text
    from ais.client.tools.messages import DecodeError
    from ais.proto import decode
    from ais.proto.sim import Clock

    try:
        with PlayerClient(connect, prefix=prefix, timeout_s=timeout, config_file=config) as client, \
                Bus.attach(client) as bus:
            info = client.world_info()
            control = None
            with bus.subscribe("sim/clock") as sub:  # the holders ride on every clock
                sample = sub.recv(max(0.5, 3 * info.period_s / info.speed)) if not client.lockstep else None
            if sample is not None:
                try:
                    control = dict(decode(sample.payload, Clock, key=sample.key).control)
                except DecodeError:
                    control = None
            labels = client_labels(bus.tokens("@client/**"))
            rows = device_rows(info, client.devices(), client.keys.data, control, labels)
    except USER_ERRORS as exc:
        raise _fail(exc) from None
    if as_json:
        _say(json.dumps(devices_json(info, rows)))
    else:
        for line in devices_text(info, rows):
            _say(line)


def echo(
    path: Annotated[str, typer.Argument(help="device path (pioneer/sonar/0), sim/clock, or a key expression")],
    connect: Connect = DEFAULT_CONNECT, prefix: Prefix = "ais", timeout: Timeout = 5.0, config: Config = None,
    count: Annotated[Optional[int], typer.Option("--count", help="stop after N samples")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="one JSON object per line")] = False,
) -> None:
    """Print the decoded samples of one key as they arrive, one line each."""
    from ais.client.tools.echo import echo_key, echo_line

    try:
        if count is not None and count < 1:
            raise ValueError(f"--count {count}: must be >= 1")
        bus = server_bus(connect, prefix=prefix, timeout_s=timeout, config_file=config)
    except USER_ERRORS as exc:
        raise _fail(exc) from None
    try:
        with bus, bus.subscribe(echo_key(path, bus.keys)) as sub:
            for sample in sub.take(count):
                _say(echo_line(sample, as_json=as_json))
    except KeyboardInterrupt:
        pass
    except USER_ERRORS as exc:
        raise _fail(exc) from None


def record(
    out: Annotated[Path, typer.Option("--out", help="MCAP file to write")],
    connect: Connect = DEFAULT_CONNECT, prefix: Prefix = "ais", timeout: Timeout = 5.0, config: Config = None,
    duration: Annotated[Optional[float], typer.Option("--duration", help="(s) wall time to record (default: until Ctrl-C)")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print a JSON summary as the last line")] = False,
    fmt: Annotated[str, typer.Option("--format", help="both (Foxglove's schemas and the wire bytes), foxglove"
                                     " (Foxglove only) or wire (the wire bytes only)")] = "both",
) -> None:
    """Record every sample under the prefix into MCAP: in Foxglove's schemas and as wire bytes."""
    from ais.client.tools.progress import Bar
    from ais.client.tools.record import Recorder

    try:
        if duration is not None and not duration > 0:
            raise ValueError(f"--duration {duration}: must be > 0")
        from ais.client.tools.mcapfile import FORMATS

        if fmt not in FORMATS:
            raise ValueError(f"--format {fmt!r}: choose {', '.join(FORMATS)}")
        bus = server_bus(connect, prefix=prefix, timeout_s=timeout, config_file=config)
    except USER_ERRORS as exc:
        raise _fail(exc) from None
    t0 = time.monotonic()
    interrupted = False
    try:
        with bus:
            rec = Recorder(bus, out, source=connect, format=fmt)
            bar = Bar(f"record {out.name}", duration or 1.0, enabled=None if duration and not as_json else False)
            try:
                _say(f"recording {bus.keys.prefix}/** from {connect} into {out}" + (
                    f" for {duration:g} s" if duration else " until Ctrl-C"), err=True)
                stop = threading.Event()
                while not stop.wait(0.2):
                    elapsed = time.monotonic() - t0
                    bar.update(min(elapsed, duration or 0.0), f"{rec.writer.messages} msgs")
                    if duration is not None and elapsed >= duration:
                        break
            except KeyboardInterrupt:
                interrupted = True
            finally:
                bar.close()
                rec.stop()
    except USER_ERRORS as exc:
        raise _fail(exc) from None
    w = rec.writer
    summary = {"out": str(out), "messages": w.messages, "bytes": w.bytes, "channels": w.channels,
               "frames": rec.frames, "wall_s": round(time.monotonic() - t0, 3), "interrupted": interrupted,
               "not_recorded": rec.notes}
    _say(f"wrote {out}: {w.messages} messages ({w.bytes} bytes) on {w.channels} channels,"
         f" {rec.frames} frames in {summary['wall_s']:.1f} s", err=True)
    if as_json:
        _say(json.dumps(summary))


def replay(
    recording: Annotated[Path, typer.Argument(help="MCAP recording (aisc record)")],
    listen: Annotated[str, typer.Option("--listen", help="endpoint clients connect to")] = "tcp/127.0.0.1:7447",
    speed: Annotated[float, typer.Option("--speed", help="N x the recorded pace (0: as fast as possible)")] = 1.0,
    clock: Annotated[str, typer.Option("--clock", help="pace by auto, wall (arrival) or sim (simulated) time")] = "auto",
    wait: Annotated[bool, typer.Option("--wait/--no-wait", help="start when a subscriber appears")] = True,
    inputs: Annotated[bool, typer.Option("--inputs", help="publish recorded commands and step requests too")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="print a JSON summary as the last line")] = False,
) -> None:
    """Publish a recording again on its keys with its timing, standing in for the server."""
    from ais.client.bus import Bus
    from ais.client.tools.progress import Bar
    from ais.client.tools.replay import Replay, plan

    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            p = plan(recording, clock)  # type: ignore[arg-type]
        for w in caught:
            _say(f"aisc: warning: {w.message}", err=True)
        bus = Bus(None, prefix=p.info.prefix, listen=[listen], mode="router")
    except USER_ERRORS as exc:
        raise _fail(exc) from None
    t0 = time.monotonic()
    try:
        with bus, warnings.catch_warnings():
            warnings.simplefilter("ignore")  # said once above
            rp = Replay(recording, bus, speed=speed, clock=clock, inputs=inputs)  # type: ignore[arg-type]
            world = p.world.world if p.world else "?"
            _say(f"replaying {recording} (world {world}, {p.messages} messages, {p.duration_s:.1f} s at x1,"
                 f" {p.clock} clock) on {listen} at x{speed:g}", err=True)
            try:
                if wait:
                    _say("waiting for a subscriber (aisc echo, aisc view, a PlayerClient) ...", err=True)
                    rp.wait_for_subscriber()
                    t0 = time.monotonic()
                with Bar(f"replay {recording.name}", p.duration_s, enabled=False if as_json else None) as bar:
                    rp.run(lambda t, total: bar.update(t, f"t={t:.1f} s"))
            except KeyboardInterrupt:
                rp.stop()
    except USER_ERRORS as exc:
        raise _fail(exc) from None
    summary = {"recording": str(recording), "published": rp.published, "wall_s": round(time.monotonic() - t0, 3)}
    _say(f"published {rp.published} samples in {summary['wall_s']:.1f} s", err=True)
    if as_json:
        _say(json.dumps(summary))


def view(
    recording: Annotated[Optional[Path], typer.Argument(help="MCAP recording to show (default: live)")] = None,
    connect: Connect = DEFAULT_CONNECT, prefix: Prefix = "ais", timeout: Timeout = 5.0, config: Config = None,
    port: Annotated[int, typer.Option("--port", help="HTTP port of the page")] = 8080,
    host: Annotated[str, typer.Option("--host", help="address to serve on (0.0.0.0: the network)")] = "127.0.0.1",
) -> None:
    """Serve a page that draws the world, robots, sensors and controller state, live or recorded."""
    from ais.client.tools.view.server import serve_view

    try:
        serve_view(recording=recording, connect=connect, prefix=prefix, timeout_s=timeout, host=host, port=port,
                   say=lambda line: _say(line, err=True), config_file=config)
    except KeyboardInterrupt:
        pass
    except USER_ERRORS as exc:
        raise _fail(exc) from None


def register(app: typer.Typer) -> None:
    """Add the tools' commands to aisc's app."""
    app.command("devices")(devices)
    app.command("echo")(echo)
    app.command("record")(record)
    app.command("replay")(replay)
    app.command("view")(view)
