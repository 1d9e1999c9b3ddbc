"""Every script in bench/ runs: perf scripts with ``--quick --json FILE``, research scripts with
``--quick`` (or ``--help``), each as a subprocess of this interpreter, so none can rot.

The scripts start servers, pools and children, so most take five seconds or more even at
their tiny ``--quick`` sizes (marked slow). The selected ones run two at a time (this
machine's two cores) from the first test on; each test waits for its own.
"""

from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
import sys
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "bench"
TIMEOUT_S = 240.0


def _harness():
    """bench/perf/harness.py as a module (it is no package)."""
    spec = importlib.util.spec_from_file_location("bench_harness", BENCH / "perf" / "harness.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


harness = _harness()


@dataclass(frozen=True)
class Script:
    """One script's smoke run: ``{tmp}`` in an argument is a fresh folder."""

    path: str  # under bench/
    args: tuple[str, ...] = ("--quick",)
    slow: bool = True
    record: bool = False  # writes a harness record to {tmp}/record.json
    then: tuple[tuple[str, ...], ...] = field(default=())  # more commands after it (script path + args)
    runs: tuple[str, ...] = ()  # scripts it runs itself, whose records its own rounds hold


PY = sys.executable
SCRIPTS = [
    Script("perf/evolve.py", ("--quick", "--json", "{tmp}/record.json"), slow=False, record=True),
    Script("perf/trials.py", ("--quick", "--json", "{tmp}/record.json"), slow=False, record=True),
    # The side by side (--against) runs it once more per side, here both on this interpreter.
    Script("perf/reset.py", ("--quick", "--json", "{tmp}/record.json"), slow=False, record=True,
           then=(("perf/reset.py", "--quick", "--against", PY),)),
    # --against this interpreter: its worker process is run too
    Script("perf/controller.py", ("--quick", "--against", PY, "--json", "{tmp}/record.json"), slow=False, record=True),
    Script("analysis/replay_network.py", slow=False),
    Script("analysis/protocol_summary.py", ("--help",), slow=False),
    # Under valgrind a --quick run first compiles the numba kernels for valgrind's CPU (minutes):
    # its parts are tested below instead.
    Script("perf/instructions.py", ("--help",), slow=False),
    Script("analysis/transfer_mechanism.py", slow=False),
    # engine.py runs as ab_trees.py's A and B (each with --quick and a record of its own).
    Script("perf/ab_trees.py", ("--quick", "--a", PY, "--b", PY, "--json", "{tmp}/record.json"), record=True,
           runs=("perf/engine.py",)),
    Script("perf/lockstep.py", ("--quick", "--json", "{tmp}/record.json"), record=True),
    Script("perf/lockstep_ab.py", ("--quick", "--json", "{tmp}/record.json"), record=True),
    Script("perf/flood.py", ("--quick", "--json", "{tmp}/record.json"), record=True),
    Script("perf/soak.py", ("--quick", "--json", "{tmp}/record.json"), record=True),
    Script("perf/emulated_trial.py", ("--quick", "--json", "{tmp}/record.json"), record=True),
    # The experiment's database then feeds protocol_summary.py.
    Script("perf/experiment.py", ("--quick", "--out", "{tmp}/exp", "--json", "{tmp}/record.json"), record=True,
           then=(("analysis/protocol_summary.py", "{tmp}/exp/results_w1_r1.sqlite"),)),
    Script("analysis/collisions.py"),
    Script("analysis/run_sets.py"),
    Script("analysis/trace_network.py"),
    Script("analysis/sweep_params.py"),
    Script("analysis/sweep_ga.py", ("--quick", "--out-dir", "{tmp}/sweep")),
]


def _run(script: Script, tmp: Path) -> list[subprocess.CompletedProcess]:
    """The script and its follow-ups, from a scratch directory; stops at the first failure."""
    out = []
    for path, *args in ((script.path, *script.args), *script.then):
        cmd = [PY, str(BENCH / path), *(a.replace("{tmp}", str(tmp)) for a in args)]
        p = subprocess.run(cmd, cwd=tmp, capture_output=True, text=True, timeout=TIMEOUT_S)
        out.append(p)
        if p.returncode != 0:
            break
    return out


@pytest.fixture(scope="module")
def started(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
    """Every selected script of this module, started two at a time: {path: (future, tmp)}."""
    wanted = [item.callspec.params["script"] for item in request.session.items
              if item.module is request.module and hasattr(item, "callspec") and "script" in item.callspec.params]
    pool = ThreadPoolExecutor(max_workers=2)
    runs: dict[str, tuple[Future, Path]] = {}
    for s in wanted:
        tmp = tmp_path_factory.mktemp(Path(s.path).stem)
        runs[s.path] = (pool.submit(_run, s, tmp), tmp)
    yield runs
    pool.shutdown(wait=True, cancel_futures=True)


@pytest.mark.parametrize("script", [pytest.param(s, id=s.path, marks=[pytest.mark.slow] if s.slow else [])
                                    for s in SCRIPTS])
def test_script_runs(script: Script, started) -> None:
    future, tmp = started[script.path]
    for p in future.result(timeout=2 * TIMEOUT_S):
        assert p.returncode == 0, f"{' '.join(p.args)} exited {p.returncode}:\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}"
        assert p.stdout.strip(), f"{' '.join(p.args)} printed nothing"
    if script.record:
        rec = json.loads((tmp / "record.json").read_text())
        _check_record(rec, script.path)
        if script.path == "perf/lockstep.py":  # the floor's timers wrap calls the trial makes
            assert all(rec["results"][f"t_floor_{k}_us"] > 0 for k in ("engine", "main", "robot")), rec["results"]
        for side in ("A", "B") if script.runs else ():
            inner = rec["rounds"][0][side]["records"]
            assert len(inner) == len(script.runs)
            for r, path in zip(inner, script.runs):
                _check_record(r, path)


def _check_record(rec: dict, path: str) -> None:
    """A harness record of a --quick run of ``path``, with figures in it."""
    assert set(harness.RECORD_KEYS) <= set(rec), rec.keys()
    assert rec["script"] == Path(path).name and rec["quick"] is True
    for when in ("start", "end"):
        assert len(rec[when]["loadavg"]) == 3 and rec[when]["reference_s"] > 0
    assert rec["rounds"] or rec["results"], "the record holds no figures"


def test_every_script_is_run() -> None:
    """A script added to bench/ is added above too."""
    on_disk = {str(p.relative_to(BENCH)) for p in BENCH.glob("*/*.py")} - {"perf/harness.py", "analysis/common.py"}
    assert on_disk == {s.path for s in SCRIPTS} | {p for s in SCRIPTS for p in s.runs}


def _instructions():
    """bench/perf/instructions.py as a module (its directory holds the harness it imports)."""
    sys.path.insert(0, str(BENCH / "perf"))
    try:
        spec = importlib.util.spec_from_file_location("bench_instructions", BENCH / "perf" / "instructions.py")
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
    finally:
        sys.path.remove(str(BENCH / "perf"))
    return mod


def test_instructions_child_runs_the_main_job_trial() -> None:
    """What instructions.py counts: the cold trial, then N more, and a RESULT line of them."""
    ins = _instructions()
    p = subprocess.run([PY, "-c", ins._CHILD, "2", "1.0"], capture_output=True, text=True, timeout=TIMEOUT_S)
    assert p.returncode == 0, p.stderr[-3000:]
    line = next(ln for ln in p.stdout.splitlines() if ln.startswith("RESULT"))
    assert line.split()[1:3] == ["20", "1.0"]  # two more trials of 10 steps (1.0 s each)


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
def test_instructions_counts_a_program_under_valgrind(tmp_path: Path) -> None:
    """The count is read from cachegrind's summary, and more work counts more."""
    ins = _instructions()
    small, line = ins.counted([PY, "-S", "-c", "print('RESULT small')"], tmp_path / "a")
    big, _ = ins.counted([PY, "-S", "-c", "sum(range(2_000_000)); print('RESULT big')"], tmp_path / "b")
    assert line == "RESULT small" and 0 < small < big


def test_harness_rounds_and_ratios() -> None:
    """interleave takes turns (reversed in odd rounds with alternate); ratios are per round."""
    calls: list[str] = []
    values = {"A": iter([1.0, 2.0, 4.0]), "B": iter([2.0, 3.0, 2.0])}
    parts = {k: (lambda k=k: calls.append(k) or next(values[k])) for k in ("A", "B")}
    rows = harness.interleave(parts, 3, alternate=True)
    assert calls == ["A", "B", "B", "A", "A", "B"]
    assert [list(r) for r in rows] == [["A", "B"]] * 3
    per, med = harness.ratios([r["A"] for r in rows], [r["B"] for r in rows])
    assert per == [2.0, 1.5, 0.5] and med == 1.5


def test_record_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--json FILE writes the record; --json alone prints it as the last line."""
    import argparse

    ap = harness.add_options(argparse.ArgumentParser())
    ap.add_argument("--rounds", type=int, default=5)
    args = harness.apply_quick(ap.parse_args(["--quick", "--json", "out.json"]), rounds=1)
    assert args.rounds == 1 and args.json == "out.json"
    rec = harness.Record("bench/perf/x.py", args)
    rec.rounds.append({"a": 1.0})
    assert rec.ratio("b / a", [1.0, 2.0], [2.0, 2.0]) == 1.5
    (tmp_path / "sub").mkdir()
    rec.finish(str(tmp_path / "sub" / "r.json"))
    got = json.loads((tmp_path / "sub" / "r.json").read_text())
    assert list(got) == list(harness.RECORD_KEYS) and got["script"] == "x.py" and got["args"]["rounds"] == 1
    assert got["ratios"]["b / a"] == {"per_round": [2.0, 1.0], "median": 1.5}
    assert ap.parse_args(["--json"]).json == "-"
    capsys.readouterr()
    rec.finish("-")
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["rounds"] == [{"a": 1.0}]


def test_pair_scaling_runs_two_spawned_loops() -> None:
    """The machine's 1 -> 2 ceiling that experiment.py prints: a ratio of two loops' work to one's."""
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import harness, math; x = harness.pair_scaling(0.3);"
            " print(x)")
    p = subprocess.run([sys.executable, "-c", code, str(BENCH / "perf")], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    x = float(p.stdout.strip().splitlines()[-1])
    assert 0.3 < x < 3.0  # a ratio of rounds done, not a timing: two loops cannot do 3x one's work
