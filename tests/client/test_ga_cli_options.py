"""aisc evolve names the option a bad value came from, and checks where it writes before it runs."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from ais.client.cli import app


def _error(args: list[str]) -> str:
    result = CliRunner().invoke(app, ["evolve", *args])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr  # one line, not a pydantic dump
    return lines[0]


@pytest.mark.parametrize(
    "args, named",
    [
        (["--populations", "0"], "--populations 0: input should be greater than or equal to 1"),
        (["--size", "1"], "--size 1: input should be greater than or equal to 2"),
        (["--mutation", "1.5"], "--mutation 1.5: input should be less than or equal to 1"),
        (["--complete-fraction", "0"], "--complete-fraction 0.0: input should be greater than 0"),
        (["--time-limit", "-3"], "--time-limit -3.0: input should be greater than 0"),
        (["--workers", "0"], "--workers 0: must be >= 1"),
    ],
)
def test_a_bad_value_names_its_option(tmp_path, args, named):
    assert _error(["--out", str(tmp_path / "g.txt"), *args]).startswith(f"aisc evolve: error: {named}")


def test_an_output_in_a_missing_directory_fails_before_any_evaluation(tmp_path):
    # --world W9 would fail the first evaluation: the --out error coming instead shows none ran
    out = tmp_path / "no" / "such" / "g.txt"
    line = _error(["--out", str(out), "--world", "W9", "--populations", "1", "--size", "2"])
    assert line == f"aisc evolve: error: --out {out}: no directory {out.parent} to write it in"
    ckpt = tmp_path / "missing" / "c.json"
    line = _error(["--out", str(tmp_path / "g.txt"), "--checkpoint", str(ckpt), "--world", "W9"])
    assert line == f"aisc evolve: error: --checkpoint {ckpt}: no directory {ckpt.parent} to write it in"
    assert _error(["--out", str(tmp_path), "--world", "W9"]) == f"aisc evolve: error: --out {tmp_path}: is a directory"


def test_the_workers_help_says_its_real_default():
    result = CliRunner().invoke(app, ["evolve", "--help"])
    text = " ".join(result.output.split())
    import os

    assert f"evaluation processes [default: one per CPU, here {len(os.sched_getaffinity(0))};" in text
