"""Short evolutions through the real middleware: valid output, determinism, resume, CLI."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from ais.client.controller.genes import read_genes
from ais.client.ga.evolve import EvolveConfig, checkpoint_path_for, evolve
from ais.client.ga.jobs import EvalSettings

CFG = EvolveConfig(populations=2, size=3, generations=3, seed=5, eval=EvalSettings(time_limit_s=6.0))


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("ga") / "genes.txt"
    summary = evolve(CFG, out, workers=2, header="test run")
    return out, summary


def test_short_evolution_writes_a_genetic_file_the_controller_runs(uninterrupted):
    out, summary = uninterrupted
    seq = read_genes(out)
    assert seq.n == 2 and seq.results is not None
    assert summary.generations == [3, 3] and summary.evaluations == [9, 9]
    assert summary.converged_by == ["cap", "cap"]
    for k, r in enumerate(seq.results):
        # the file's task results are the solution sets' own: best cost = t + c (rho = 1)
        assert r.time_s + r.collisions == pytest.approx(summary.best_fitness[k], abs=1e-3)
        assert r.time_s >= CFG.eval.time_limit_s  # 6 s is too short to finish: extrapolated
    lines = [ln for ln in out.read_text().splitlines() if ln and not ln.startswith("#")]
    assert len(lines) == 16 and all(len(ln.split()) == 9 for ln in lines)
    proc = subprocess.run(
        [sys.executable, "-m", "ais.client.cli", "run", "idiotypic", "--genes", str(out), "--world", "E",
         "--robot", "epuck", "--max-time", "2", "--json"],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["world"] == "E" and result["steps"] >= 20


def test_same_seed_gives_the_same_file_whatever_the_worker_count(uninterrupted, tmp_path):
    out, _ = uninterrupted
    again = tmp_path / "again.txt"
    evolve(CFG, again, workers=1, header="test run")
    assert again.read_bytes() == out.read_bytes()


def test_the_zenoh_transport_evolves_the_same_file_as_in_process(uninterrupted, tmp_path):
    out, _ = uninterrupted  # evolved in process (the default)
    over_zenoh = tmp_path / "zenoh.txt"
    evolve(CFG, over_zenoh, workers=2, header="test run", transport="zenoh")
    assert over_zenoh.read_bytes() == out.read_bytes()


def test_resume_equals_uninterrupted(uninterrupted, tmp_path):
    out, summary = uninterrupted
    part = tmp_path / "part.txt"
    first = evolve(CFG, part, workers=1, header="test run", stop_after=1)
    assert not part.exists() and first.out == "" and first.generations == [1, 1]
    ckpt = json.loads(checkpoint_path_for(part).read_text())
    assert [p["generation"] for p in ckpt["populations"]] == [1, 1]
    second = evolve(CFG, part, workers=2, header="test run", resume=True)
    assert part.read_bytes() == out.read_bytes()
    assert second.evaluations == summary.evaluations
    # resuming a finished run only rewrites the same file
    third = evolve(CFG, part, workers=2, header="test run", resume=True)
    assert part.read_bytes() == out.read_bytes() and third.evaluations == summary.evaluations


def test_resume_refuses_a_checkpoint_of_other_settings(uninterrupted, tmp_path):
    part = tmp_path / "p.txt"
    evolve(CFG, part, workers=1, stop_after=1)
    other = CFG.model_copy(update={"mutation": 0.1})
    with pytest.raises(ValueError, match="mutation"):
        evolve(other, part, workers=1, resume=True)


def test_cli_prints_a_json_summary_and_names_bad_input(tmp_path):
    out = tmp_path / "cli.txt"
    proc = subprocess.run(
        [sys.executable, "-m", "ais.client.cli", "evolve", "--out", str(out), "--populations", "1", "--size", "2",
         "--generations", "1", "--time-limit", "3", "--seed", "2", "--workers", "1", "--json"],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    for key in ("generations", "evaluations", "best_fitness", "wall_seconds", "out"):
        assert key in summary
    assert summary["generations"] == [1] and summary["evaluations"] == [2] and summary["out"] == str(out)
    assert read_genes(out).n == 1
    assert "Evolved by: aisc evolve" in out.read_text() and "--seed 2" in out.read_text()
    bad = subprocess.run(
        [sys.executable, "-m", "ais.client.cli", "evolve", "--out", str(out), "--mutation", "1.5"],
        capture_output=True, text=True, timeout=60,
    )
    assert bad.returncode == 2 and "mutation" in bad.stderr
    missing = subprocess.run(
        [sys.executable, "-m", "ais.client.cli", "evolve", "--out", str(tmp_path / "none.txt"), "--resume"],
        capture_output=True, text=True, timeout=60,
    )
    assert missing.returncode == 2 and "no checkpoint" in missing.stderr


def _body(path) -> list[str]:
    """The file without its header comment (the command that made it)."""
    return [ln for ln in path.read_text().splitlines() if not ln.startswith(("# Evolved by", "# test run"))]


def test_ctrl_c_then_resume_loses_nothing(uninterrupted, tmp_path):
    """A real interrupt (SIGINT to the whole process group, as Ctrl-C sends) after the first
    checkpoint, then --resume: the same genes as the uninterrupted run."""
    import os
    import signal
    import time

    out, _ = uninterrupted
    part = tmp_path / "ki.txt"
    args = [sys.executable, "-m", "ais.client.cli", "evolve", "--out", str(part), "--populations", "2",
            "--size", "3", "--generations", "3", "--seed", "5", "--time-limit", "6", "--workers", "2"]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    ckpt = checkpoint_path_for(part)
    deadline = time.monotonic() + 120
    while not ckpt.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert ckpt.exists(), proc.communicate()[1]
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    if proc.returncode != 0:  # interrupted in time (else it had already finished: still a valid check)
        assert "--resume" in err and not part.exists()
    done = subprocess.run(args + ["--resume"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert _body(part) == _body(out)
