"""aisc run on a terminal: its output lines are printed above the progress bar, never into it
(a real pseudo-terminal holds both stdout and stderr, as a user's terminal does)."""

from __future__ import annotations

import os
import pty
import re
import select
import subprocess
import sys
from pathlib import Path

AISC = str(Path(sys.executable).with_name("aisc"))


def _run_on_a_terminal(args: list[str], timeout_s: float = 120.0) -> str:
    master, slave = pty.openpty()
    proc = subprocess.Popen([AISC, *args], stdin=slave, stdout=slave, stderr=slave, close_fds=True,
                            env={**os.environ, "COLUMNS": "120", "TERM": "xterm"})
    os.close(slave)
    out = b""
    try:
        while True:
            ready, _, _ = select.select([master], [], [], timeout_s)
            if not ready:
                break
            try:
                chunk = os.read(master, 65536)
            except OSError:  # the child closed the terminal
                break
            if not chunk:
                break
            out += chunk
    finally:
        proc.wait(timeout=timeout_s)
        os.close(master)
    assert proc.returncode in (0, 1), out.decode(errors="replace")[-2000:]
    return out.decode(errors="replace")


def test_run_status_lines_start_on_their_own_line_above_the_bar() -> None:
    text = _run_on_a_terminal(["run", "idiotypic", "--world", "W2", "--max-time", "3", "--progress-every", "1"])
    assert "ETA" in text  # the bar drew
    # After the bar's ETA comes a carriage return (the bar redraws), never a line of output.
    glued = re.findall(r"ETA \x1b\[36m[-:\d]+\x1b\[0m([^\r\n\x1b])", text)
    assert not glued, glued
    starts = [m.start() for m in re.finditer(r"(idiotypic controller on|t=\s+\d+\.\d s  antigen)", text)]
    assert len(starts) >= 4
    for i in starts:
        before = text[max(0, i - 4):i]
        assert before.endswith("\n") or before.endswith("\x1b[2K"), repr(text[max(0, i - 80):i + 20])


def test_evolve_bars_count_generations_and_say_the_cap_stopped_it(tmp_path: Path) -> None:
    text = _run_on_a_terminal(["evolve", "--populations", "1", "--size", "2", "--generations", "2", "--time-limit", "5",
                               "--workers", "1", "--out", str(tmp_path / "g.txt")])
    plain = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", text)
    assert "2/2 generations" in plain and "stopped at the generation cap" in plain, plain[-1500:]
    assert "converged" not in plain  # in 5 s no e-puck reaches the goal: the criterion cannot fire
    # Without a terminal: one line per finished generation, saying the same.
    out = subprocess.run([AISC, "evolve", "--populations", "1", "--size", "2", "--generations", "1", "--time-limit", "5",
                          "--workers", "1", "--out", str(tmp_path / "g1.txt")], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "population 1: generation 1 done, best t + c = " in out.stderr and "stopped at the generation cap" in out.stderr
