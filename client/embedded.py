"""Embedded lockstep servers: a server core in this process, or aisd as a child process.

:func:`open_embedded` gives a connected PlayerClient on a lockstep server of its own, by the
``transport`` asked for: ``"inproc"`` (the default of every batch command: a server core in
this process, ``ais.client.inproc``) or ``"zenoh"`` (an aisd child process on a free loopback
port, reached over Zenoh like any remote server: what a recorder or a live view attaches to).

For the child process the client never imports the server: it runs it
(``python -m ais.server serve ...``). The child listens on a free loopback port,
and :class:`EmbeddedServer` returns once the server logs that it is ready, or raises with the
server's own error line if it exits first (waiting for the exit, not only for the end of its
output, so the error always wins the race against the client's "no server" error). The child
does not inherit ``$ZENOH_CONFIG``: its link is private, set by its options (``args`` may
carry a ``--config``).
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
from collections.abc import Sequence
from typing import Any, Literal

TransportName = Literal["inproc", "zenoh"]
TRANSPORTS: tuple[str, ...] = ("inproc", "zenoh")


def free_tcp_port(host: str = "127.0.0.1") -> int:
    """A TCP port on ``host`` that nothing listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return s.getsockname()[1]


class EmbeddedServer:
    """An aisd child process on a free loopback port; a context manager that stops it.

    ``robots``: platform names or robot .toml paths (one robot each); ``cpu``: give the
    server's engine thread this CPU alone (``aisd serve --cpu``); ``args``: more aisd options
    (e.g. ``["--name", "a"]``); ``protocol``: of the endpoint (``tls`` with a ``--config`` that
    gives certificates). Raises RuntimeError with aisd's own error if it does not start.
    """

    def __init__(
        self,
        world: str,
        robots: Sequence[str] = ("pioneer",),
        *,
        lockstep: bool = True,
        seed: int = 0,
        speed: float = 1.0,
        prefix: str = "ais",
        port: int | None = None,
        cpu: int | None = None,
        args: Sequence[str] = (),
        startup_timeout_s: float = 60.0,
        protocol: str = "tcp",
    ) -> None:
        self.endpoint = f"{protocol}/127.0.0.1:{port or free_tcp_port()}"
        self.prefix = prefix
        cmd = [sys.executable, "-m", "ais.server", "serve", "--world", world, "--seed", str(seed)]
        for r in robots:
            cmd += ["--robot", r]
        cmd += ["--listen", self.endpoint, "--prefix", prefix, "--speed", str(speed)]
        cmd += ["--parent-pid", str(os.getpid())]  # the server stops if this process dies
        if lockstep:
            cmd.append("--lockstep")
        if cpu is not None:
            cmd += ["--cpu", str(cpu)]
        cmd += list(args)
        self.command = cmd
        self.log: list[str] = []  # the server's stderr lines
        self._ready = threading.Event()  # set on the ready line, or when the output ends
        self._started = False  # the ready line came
        env = {k: v for k, v in os.environ.items() if k != "ZENOH_CONFIG"}
        self.process = subprocess.Popen(
            cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
            env={**env, "PYTHONUNBUFFERED": "1"},
        )
        self._reader = threading.Thread(target=self._read_log, name="aisd-log", daemon=True)
        self._reader.start()
        in_time = self._ready.wait(startup_timeout_s)
        if not self._started:
            self.stop()  # waits for the exit: the whole of its output is in the log now
            last = next((line for line in reversed(self.log) if line.strip()), "no output")
            why = last.removeprefix("aisd: error: ")
            if not in_time:
                why = f"not ready within {startup_timeout_s:g} s (last said: {why})"
            raise RuntimeError(f"the embedded aisd server did not start: {why}")

    def _read_log(self) -> None:
        assert self.process.stderr is not None
        for line in self.process.stderr:
            self.log.append(line.rstrip("\n"))
            if not self._started and "ready:" in line:
                self._started = True
                self._ready.set()
        self._ready.set()  # the output ended (the process is exiting): wake the constructor

    @property
    def pid(self) -> int:
        """The server's process id."""
        return self.process.pid

    def stop(self, timeout_s: float = 10.0) -> int:
        """SIGTERM the server and wait; returns its exit code (kills it after timeout_s)."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self._reader.join(timeout=timeout_s)
        return self.process.returncode

    def __enter__(self) -> "EmbeddedServer":
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


TRANSPORT_HELP = ("inproc: each worker runs its trials on a server core in its own process; zenoh: on an aisd"
                  " child process over Zenoh (the results are the same)")


def default_workers(transport: str) -> int:
    """Local workers when none are asked for: one per usable CPU in process (a trial there
    keeps one core busy); one more than that over Zenoh, where a worker's client and server
    wait on each other every step and the extra worker fills those gaps."""
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return cpus if transport == "inproc" else cpus + 1


def check_transport(name: str) -> TransportName:
    """``name`` if it is a transport an embedded server can use, else ValueError naming them."""
    if name not in TRANSPORTS:
        raise ValueError(f"--transport {name!r}: choose {' or '.join(TRANSPORTS)}")
    return name  # type: ignore[return-value]


class Embedded:
    """A PlayerClient on a lockstep server of its own; a context manager that closes both.

    ``server`` is the aisd child process with the ``zenoh`` transport, None in process.
    """

    def __init__(self, client: Any, server: EmbeddedServer | None) -> None:
        self.client = client
        self.server = server

    def close(self) -> None:
        """Close the client (in process: the core and its drivers), then stop the child."""
        try:
            self.client.close()
        finally:
            if self.server is not None:
                self.server.stop()

    def __enter__(self) -> "Embedded":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_embedded(
    world: str,
    robots: Sequence[str] = ("pioneer",),
    *,
    seed: int = 0,
    transport: str = "inproc",
    timeout_s: float = 30.0,
    cpu: int | None = None,
    start_tries: int = 1,
) -> Embedded:
    """A client on a lockstep server of ``world`` built with ``seed`` for ``robots``.

    ``transport`` "inproc" runs the server core here; "zenoh" starts aisd as a child process
    (``cpu``: its engine thread alone on that CPU; ``start_tries``: starts before giving up,
    for a busy machine). Raises ValueError for bad input, RuntimeError if aisd does not start.
    """
    from ais.client.player import PlayerClient

    if check_transport(transport) == "inproc":
        if cpu is not None:
            raise ValueError("--cpu pins the engine thread of an aisd child process: use it with --transport zenoh")
        return Embedded(PlayerClient.in_process(world, robots, seed=seed, timeout_s=timeout_s), None)
    server = None
    for attempt in range(start_tries):
        try:
            server = EmbeddedServer(world, robots, lockstep=True, seed=seed, cpu=cpu)
            break
        except RuntimeError as exc:  # an aisd that did not come up (a busy machine): try again
            if attempt == start_tries - 1 or "unknown" in str(exc):
                raise
    assert server is not None
    try:
        client = PlayerClient(server.endpoint, prefix=server.prefix, timeout_s=timeout_s, env_config=False)
    except BaseException:
        server.stop()
        raise
    return Embedded(client, server)
