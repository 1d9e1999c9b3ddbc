"""aisc with its embedded server: aisd's own error always reaches the user; robot files work."""

from __future__ import annotations

import pytest

import json
import subprocess
import sys
import threading
from pathlib import Path

from ais.client.embedded import EmbeddedServer
from ais.drivers.description import builtin_robots

AISC = [sys.executable, "-m", "ais.client.cli"]


def _aisc(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([*AISC, *args], capture_output=True, text=True, timeout=240, cwd=cwd)


def _one_error_line(out: subprocess.CompletedProcess) -> str:
    assert out.returncode == 2, (out.stdout, out.stderr)
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    return lines[0]


@pytest.mark.slow
def test_an_embedded_server_that_fails_always_raises_its_own_error():
    """Four at once, three times: the start-up race ("no aisd server" instead of aisd's error)
    used to hit about half of these on this 2-core machine."""
    errors: list[str] = []
    returned: list[int] = []

    def start() -> None:
        try:
            server = EmbeddedServer("nosuch.toml")
        except RuntimeError as exc:
            errors.append(str(exc))
        else:  # it claimed to be ready: the race
            returned.append(server.pid)
            server.stop()

    for _ in range(3):
        threads = [threading.Thread(target=start) for _ in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    assert not returned and len(errors) == 12
    assert all(e == "the embedded aisd server did not start: nosuch.toml: no such world file" for e in errors), errors


def test_aisc_run_and_evolve_report_aisds_error(tmp_path):
    line = _one_error_line(_aisc("run", "idiotypic", "--world", "nosuch.toml"))  # in process
    assert line == "aisc: error: nosuch.toml: no such world file"
    line = _one_error_line(_aisc("run", "idiotypic", "--world", "nosuch.toml", "--transport", "zenoh"))
    assert line == "aisc: error: the embedded aisd server did not start: nosuch.toml: no such world file"
    line = _one_error_line(_aisc("evolve", "--world", "W9", "--out", str(tmp_path / "g.txt"), "--populations", "1",
                                 "--size", "2", "--generations", "1"))
    assert "unknown world 'W9'" in line and line.startswith("aisc evolve: error:"), line
    assert not (tmp_path / "g.txt").exists()


def test_aisc_run_with_a_robot_file_and_no_server(tmp_path):
    """The issue's case: a robot file whose platform is not its file name ('world E has robots ...')."""
    text = builtin_robots()["epuck"].read_text().replace('platform = "epuck"', 'platform = "epuck2"')
    robot = tmp_path / "my-epuck.toml"
    robot.write_text(text)
    out = _aisc("run", "rl", "--world", "E", "--robot", str(robot), "--profile", "epuck", "--max-time", "2", "--json")
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert (result["robot"], result["platform"], result["world"]) == ("epuck2", "epuck2", "E")
    assert result["time_s"] >= 2.0 - 1e-6
