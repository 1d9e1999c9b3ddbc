"""Start an aisd server as a child process (``python -m ais.server serve ...``).

The client never imports the server: it runs it. The child listens on a free loopback port,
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
