"""``aisc devices|keys|echo|hz|record|replay|view``: the tools' commands, registered on aisc's app.

    aisc devices --connect tcp/HOST:7447 [--json] [--window S]     (also: aisc keys)
    aisc echo pioneer/sonar/0 --connect tcp/HOST:7447 [--count N] [--field ranges.3] [--json]
    aisc hz sim/frame --connect tcp/HOST:7447 [--window N] [--count N] [--json]
    aisc record --connect tcp/HOST:7447 --out run.mcap [--duration S] [--format both|foxglove|wire]
    aisc replay run.mcap [--speed N] [--listen tcp/127.0.0.1:7447] [--clock auto|wall|sim] [--loop] [--start S]
                [--topics pioneer/sonar/0,sim/*]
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
from typing import TYPE_CHECKING, Annotated, Optional

import typer

from ais.client.bus import server_bus
from ais.client.cli_options import JsonSummary, Timeout
from ais.proto.transport import DEFAULT_CONNECT

if TYPE_CHECKING:
    from ais.proto.sim import WorldInfo

USER_ERRORS = (ValueError, TypeError, LookupError, ConnectionError, OSError, TimeoutError, RuntimeError)

Connect = Annotated[str, typer.Option("--connect", help="aisd endpoint, e.g. tcp/HOST:7447")]
Prefix = Annotated[str, typer.Option("--prefix", help="key prefix")]
Json = Annotated[bool, typer.Option("--json", help="JSON output (no progress bar)")]
Config = Annotated[Optional[Path], typer.Option("--config", help="Zenoh JSON5 file for the session (TLS,"
                                                " user/password; default $ZENOH_CONFIG)")]


def _fail(exc: BaseException) -> typer.Exit:
    typer.echo(f"aisc: error: {' '.join(str(exc).split())}", err=True)
    return typer.Exit(code=2)


def _say(line: str, *, err: bool = False) -> None:
    typer.echo(line, err=err)
    (sys.stderr if err else sys.stdout).flush()


def _world_info(bus) -> "WorldInfo":
    """The server's world info through a tools bus (what checks a key against the server)."""
    from ais.proto import decode, encode
    from ais.proto.sim import InfoReq, WorldInfo

    return decode(bus.request("sim/req/info", encode(InfoReq())), WorldInfo, key=bus.key("sim/req/info"))


Window = Annotated[float, typer.Option("--window", help="(s) how long to listen for rates and the real-time factor")]


def devices(connect: Connect = DEFAULT_CONNECT, prefix: Prefix = "ais", timeout: Timeout = 5.0,
            as_json: Json = False, config: Config = None, window: Window = 1.0) -> None:
    """List the robots and devices, every key with its message type and rate, the real-time factor."""
    from ais.client.bus import Bus
    from ais.client.player import PlayerClient
    from ais.client.tools.devices import client_labels, device_rows, devices_json, devices_text, listen_keys
    from ais.client.tools.messages import DecodeError
    from ais.proto import decode
    from ais.proto.sim import Clock

    try:
        if not window > 0:
            raise ValueError(f"--window {window}: must be > 0")
        with PlayerClient(connect, prefix=prefix, timeout_s=timeout, config_file=config) as client, \
                Bus.attach(client) as bus:
            info = client.world_info()
            rates, clocks = listen_keys(bus, max(window, 3 * info.period_s / info.speed))
            control = dict(info.control)  # the server says who holds what, whether or not it steps
            if clocks:  # and the holders ride on every clock, newer than the info
                try:
                    control = dict(decode(clocks[-1][1], Clock, key=bus.key("sim/clock")).control)
                except DecodeError:
                    pass
            labels = {**info.control_labels, **client_labels(bus.tokens("@client/**"))}
            rows = device_rows(info, client.devices(), client.keys.data, control, labels)
            labels.pop(client.client_id, None)  # this command's own session is no client of interest
    except USER_ERRORS as exc:
        raise _fail(exc) from None
    if as_json:
        _say(json.dumps(devices_json(info, rows, rates=rates, clocks=clocks, labels=labels, window_s=window)))
    else:
        for line in devices_text(info, rows, rates=rates, clocks=clocks, labels=labels, window_s=window):
            _say(line)


def echo(
    path: Annotated[str, typer.Argument(help="device path (pioneer/sonar/0), sim/clock, pioneer/ais/state, or a"
                                             " key expression with * or **")],
    connect: Connect = DEFAULT_CONNECT, prefix: Prefix = "ais", timeout: Timeout = 5.0, config: Config = None,
    count: Annotated[Optional[int], typer.Option("--count", help="stop after N samples")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="one JSON object per line")] = False,
    field: Annotated[Optional[str], typer.Option("--field", help="print only this part, e.g. ranges.3 or stamp.time_s")] = None,
) -> None:
    """Print the decoded samples of one key as they arrive: YAML with units, or JSON lines."""
    from ais.client.tools.echo import FieldError, echo_line
    from ais.client.tools.keys import resolve_key

    try:
        if count is not None and count < 1:
            raise ValueError(f"--count {count}: must be >= 1")
        bus = server_bus(connect, prefix=prefix, timeout_s=timeout, config_file=config)
    except USER_ERRORS as exc:
        raise _fail(exc) from None
    try:
        with bus:
            try:
                info = _world_info(bus)
            except USER_ERRORS:
                info = None  # a stand-in that cannot answer: the key is taken as given
            rel = resolve_key(path, bus.keys, info)
            with bus.subscribe(rel) as sub:
                for sample in sub.take(count):
                    _say(echo_line(sample, as_json=as_json, field=field))
    except KeyboardInterrupt:
        pass
    except FieldError as exc:
        raise _fail(exc) from None
    except USER_ERRORS as exc:
        raise _fail(exc) from None


def hz(
    path: Annotated[str, typer.Argument(help="device path (pioneer/sonar/0), sim/frame, or a key expression")],
    connect: Connect = DEFAULT_CONNECT, prefix: Prefix = "ais", timeout: Timeout = 5.0, config: Config = None,
    window: Annotated[int, typer.Option("--window", help="samples the statistics cover (a sliding window)")] = 100,
    count: Annotated[Optional[int], typer.Option("--count", help="stop after N reports (one a second)")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="one JSON object per report")] = False,
) -> None:
    """Measure how often a key is published, as ros2 topic hz does: a report every second."""
    from ais.client.tools.keys import Rate, resolve_key, sample_time_s

    try:
        if count is not None and count < 1:
            raise ValueError(f"--count {count}: must be >= 1")
        if window < 2:
            raise ValueError(f"--window {window}: must be >= 2 samples")
        bus = server_bus(connect, prefix=prefix, timeout_s=timeout, config_file=config)
    except USER_ERRORS as exc:
        raise _fail(exc) from None
    reports = 0
    try:
        with bus:
            try:
                info = _world_info(bus)
            except USER_ERRORS:
                info = None
            rel = resolve_key(path, bus.keys, info)
            samples: list[tuple[int, float | None, int]] = []
            with bus.subscribe(rel) as sub:
                next_report = time.monotonic() + 1.0
                while count is None or reports < count:
                    sample = sub.recv(max(0.0, next_report - time.monotonic()))
                    if sample is not None:
                        samples.append((sample.time_ns, sample_time_s(sample.payload, sample.key), len(sample.payload)))
                        del samples[:-window]
                    if time.monotonic() < next_report:
                        continue
                    next_report += 1.0
                    rate = Rate()
                    for wall_ns, sim_s, size in samples:
                        rate.add(wall_ns, sim_s, size)
                    reports += 1
                    numbers = rate.summary()
                    if as_json:
                        _say(json.dumps({"key": bus.key(rel), **numbers}))
                    elif rate.count < 2:
                        _say(f"{bus.key(rel)}: no new messages" if not rate.count else f"{bus.key(rel)}: 1 message")
                    else:
                        sim = f"  ({numbers['sim_rate_hz']:g} per simulated s)" if numbers["sim_rate_hz"] else ""
                        _say(f"{bus.key(rel)}: average rate {numbers['rate_hz']:g} Hz{sim}\n"
                             f"\tmin: {numbers['min_s']:g} s  max: {numbers['max_s']:g} s  std dev: {numbers['std_s'] or 0:g} s"
                             f"  window: {rate.count}  {numbers['bytes_per_s'] or 0:.0f} B/s")
                    if samples and samples[-1][0] < time.time_ns() - 5_000_000_000:
                        samples.clear()  # nothing for 5 s: start over rather than report stale numbers
    except KeyboardInterrupt:
        pass
    except USER_ERRORS as exc:
        raise _fail(exc) from None


def record(
    out: Annotated[Path, typer.Option("--out", help="MCAP file to write")],
    connect: Connect = DEFAULT_CONNECT, prefix: Prefix = "ais", timeout: Timeout = 5.0, config: Config = None,
    duration: Annotated[Optional[float], typer.Option("--duration", help="(s) wall time to record (default: until Ctrl-C)")] = None,
    as_json: JsonSummary = False,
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
    summary = {"out": str(out), "format": fmt, "messages": w.messages, "wire_messages": w.wire_messages,
               "foxglove_messages": w.messages - w.wire_messages, "bytes": w.bytes, "channels": w.channels,
               "frames": rec.frames, "wall_s": round(time.monotonic() - t0, 3), "interrupted": interrupted,
               "not_recorded": rec.notes}
    _say(f"wrote {out}: {w.messages} messages ({w.wire_messages} wire, {w.messages - w.wire_messages} Foxglove;"
         f" {w.bytes} bytes) on {w.channels} channels,"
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
    as_json: JsonSummary = False,
    loop: Annotated[bool, typer.Option("--loop", help="play again from the start until Ctrl-C")] = False,
    start: Annotated[float, typer.Option("--start", help="(s) skip this much play time first")] = 0.0,
    topics: Annotated[Optional[list[str]], typer.Option(
        "--topics", help="publish only keys matching this key expression (repeatable, or comma-separated):"
                         " pioneer/sonar/0, sim/*, **/data")] = None,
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
            exprs = [t.strip() for arg in topics or [] for t in arg.split(",") if t.strip()]
            rp = Replay(recording, bus, speed=speed, clock=clock, inputs=inputs,  # type: ignore[arg-type]
                        start_s=start, topics=exprs or None, loop=loop)
            world = p.world.world if p.world else "?"
            _say(f"replaying {recording} (world {world}, {p.messages} messages, {p.duration_s:.1f} s at x1,"
                 f" {p.clock} clock) on {listen} at x{speed:g}" + (f", from {start:g} s" if start else "")
                 + (f", only {', '.join(exprs)}" if exprs else "") + (", looping" if loop else ""), err=True)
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
    summary = {"recording": str(recording), "published": rp.published, "passes": rp.passes,
               "wall_s": round(time.monotonic() - t0, 3)}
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
    app.command("keys", help="The same as devices: robots, devices, every key with its type and rate.")(devices)
    app.command("echo")(echo)
    app.command("hz")(hz)
    app.command("record")(record)
    app.command("replay")(replay)
    app.command("view")(view)
