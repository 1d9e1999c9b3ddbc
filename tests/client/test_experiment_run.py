"""Whole experiments on real lockstep servers: the CLI end to end, kill -9 and resume, a Dask cluster.

The small experiment: W3 and W4 (seeded layouts, so every pair is its own scenario), 3 pairs,
both controllers, 20 s trials. Every run of it must store the same 12 results, however it ran.
"""

from __future__ import annotations

import csv
import json
import os
import queue
import signal
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from ais.client.experiment.plan import ExperimentSettings
from ais.client.experiment.run import run_experiment
from ais.client.experiment.runner import TrialTask, TrialWorker
from ais.client.experiment.store import Store, TrialRecord
from ais.client.trial import TrialSpec, load_genes

WORLDS = ("W3", "W4")
SMALL = ["--world", "W3", "--world", "W4", "--runs", "3", "--max-time", "20", "--seed", "3"]
N_TRIALS = 12


def _aisc(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ais.client.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


def _results(db: Path) -> dict[tuple[str, str, int], dict]:
    with Store(db, create=False) as st:
        return {t.key: t.result_fields() for t in st.trials("default")}


def _small_settings() -> ExperimentSettings:
    return ExperimentSettings(worlds=WORLDS, runs=3, controllers=("idiotypic", "rl"), robot="pioneer", seed=3,
                              genes_digest=load_genes(None).digest(), max_time_s=20.0)


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    """The small experiment run once, uninterrupted, by the CLI on two local workers."""
    db = tmp_path_factory.mktemp("ref") / "results.sqlite"
    p = _aisc("experiment", *SMALL, "--db", str(db), "--workers", "2", "--json")
    assert p.returncode == 0, p.stderr
    summary = json.loads(p.stdout.strip().splitlines()[-1])
    assert (summary["planned"], summary["ran"], summary["ok"], summary["errors"]) == (N_TRIALS, N_TRIALS, N_TRIALS, 0)
    assert p.stderr == ""  # --json is quiet
    return db, _results(db)


@pytest.mark.slow
def test_small_experiment_end_to_end(reference: tuple[Path, dict], tmp_path: Path) -> None:
    db, ref = reference
    assert len(ref) == N_TRIALS and {r["status"] for r in ref.values()} == {"ok"}
    by = {k: TrialRecord(**{**v, "finished": "", "wall_s": None}) for k, v in ref.items()}
    for (w, c, pair), t in by.items():
        assert t.world_seed == by[(w, "rl", pair)].world_seed  # a pair shares its scenario
        assert t.time_limit_s == 20.0 and t.time_s <= 20.0 + 1e-9
        assert t.completed or t.time_s == 20.0  # a failure counts as the limit
        assert t.trajectory and t.trajectory[0][0] <= 0.1 + 1e-9 and t.steps and t.selections > 0  # from step 1
        assert t.version and t.genes_digest == _small_settings().genes_digest
    # The pairs are different scenarios: the start differs from pair to pair.
    assert len({by[("W3", "idiotypic", p)].trajectory[0][1:] for p in range(3)}) == 3
    with Store(db, create=False) as st:
        for (w, c, pair), t in by.items():
            m = st.get_map("default", w, t.world_seed)
            assert m is not None and m["world"] == w
            assert {"wall", "obstacle", "block"} <= set(m["kinds"]) and m["block_center_m"] is not None
            sx, sy = m["starts"][0]["x"], m["starts"][0]["y"]  # the map is of the scenario driven:
            # the trail starts at its start slot
            assert abs(t.trajectory[0][1] - sx) < 0.1 and abs(t.trajectory[0][2] - sy) < 0.1  # one step away

    out = tmp_path / "report"
    p = _aisc("report", "--db", str(db), "--out", str(out), "--json")
    assert p.returncode == 0, p.stderr
    rep = json.loads(p.stdout)
    assert rep["ok"] == N_TRIALS and rep["notes"] == []
    for stem in ("table3", "table4", "shapiro", "difference_rate"):
        assert (out / f"{stem}.md").read_text().startswith("| World")
        rows = list(csv.DictReader((out / f"{stem}.csv").open()))
        assert rows and {r["world"] for r in rows} == set(WORLDS)
    t3 = {(r["world"], r["controller"]): r for r in csv.DictReader((out / "table3.csv").open())}
    ours = sorted(by[("W4", "rl", p)].time_s for p in range(3))
    assert float(t3[("W4", "rl")]["time_median_s"]) == pytest.approx(ours[1])
    assert t3[("W3", "rl")]["paper_time_median_s"] == "361"
    for stem in ("fig9_time", "fig10_collisions", "fig7_w3_trajectories"):
        assert (out / f"{stem}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert b"<svg" in (out / f"{stem}.svg").read_bytes()[:2000]
    text = (out / "report.md").read_text()
    assert "Table 4" in text and "paper" in text and "fig7_w3_trajectories.png" in text
    # --params names the file the experiment ran with, and refuses one with other values.
    from ais.client.controller.params import paper_params_path

    p = _aisc("report", "--db", str(db), "--out", str(out), "--params", str(paper_params_path()), "--json")
    assert p.returncode == 0, p.stderr
    assert "params paper.toml" in (out / "report.md").read_text()
    other = tmp_path / "other.toml"
    other.write_text("[reward]\neta = 0.1\n")
    p = _aisc("report", "--db", str(db), "--out", str(out), "--params", str(other))
    assert p.returncode == 2 and "--params" in p.stderr and "not the ones the experiment ran with" in p.stderr

    csv_path = tmp_path / "trials.csv"
    p = _aisc("export", "--db", str(db), "--csv", str(csv_path))
    assert p.returncode == 0, p.stderr
    rows = list(csv.DictReader(csv_path.open()))
    assert len(rows) == N_TRIALS and {(r["world"], r["controller"], int(r["pair"])) for r in rows} == set(ref)
    p = _aisc("export", "--db", str(db), "--csv", "-")  # standard output, no file named "-"
    assert p.returncode == 0 and p.stdout == csv_path.read_text() and not Path("-").exists()


@pytest.mark.slow
def test_rerun_runs_nothing_and_other_settings_are_refused(reference: tuple[Path, dict], tmp_path: Path) -> None:
    db = tmp_path / "copy.sqlite"
    with sqlite3.connect(reference[0]) as src, sqlite3.connect(db) as dst:
        src.backup(dst)
    p = _aisc("experiment", *SMALL, "--db", str(db), "--json")
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout.strip().splitlines()[-1])
    assert (s["already_done"], s["ran"], s["stored_ok"]) == (N_TRIALS, 0, N_TRIALS)
    p = _aisc("experiment", *SMALL[:-2], "--seed", "4", "--db", str(db))
    assert p.returncode == 2 and "seed: stored 3, given 4" in p.stderr and "--new NAME" in p.stderr
    assert "Traceback" not in p.stderr
    p = _aisc("experiment", *SMALL, "--db", str(db), "--params", str(tmp_path / "none.toml"))
    assert p.returncode == 2 and "none.toml" in p.stderr and "Traceback" not in p.stderr
    from ais.client.controller.params import paper_params_path

    other = tmp_path / "other.toml"  # other controller parameters are other settings
    other.write_text(paper_params_path().read_text().replace("k1 = 0.3\n", "k1 = 0.6\n", 1))
    assert other.read_text() != paper_params_path().read_text()
    p = _aisc("experiment", *SMALL, "--db", str(db), "--params", str(other))
    assert p.returncode == 2 and "params_digest" in p.stderr and "--new NAME" in p.stderr
    p = _aisc("experiment", "--world", "W9", "--db", str(db))
    assert p.returncode == 2 and "--world W9: unknown world" in p.stderr
    p = _aisc("experiment", *SMALL, "--db", str(db), "--runs", "0")
    assert p.returncode == 2 and "--runs" in p.stderr
    # A trial stored as an error is run again by the next run, and comes out as before.
    with sqlite3.connect(db) as raw:
        raw.execute("UPDATE trials SET status = 'error', error = 'injected' WHERE world = 'W4' AND pair = 1"
                    " AND controller = 'rl'")
    p = _aisc("experiment", *SMALL, "--db", str(db), "--workers", "1", "--json")
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout.strip().splitlines()[-1])["ran"] == 1
    assert _results(db) == reference[1]


@pytest.mark.parametrize("transport", ["inproc", "zenoh"])
def test_a_trial_that_raises_is_an_error_record(transport: str) -> None:
    task = TrialTask(experiment="x", world="NO_SUCH_WORLD", pair=0, world_seed=1,
                     spec=TrialSpec(robot="pioneer", controller="rl", genes=load_genes(None), seed=2, reset=False),
                     genes_digest="g")
    worker = TrialWorker(transport)
    try:
        rec, world_map = worker.run(task)
    finally:
        worker.close()
    assert rec.status == "error" and world_map is None
    assert "unknown world 'NO_SUCH_WORLD'" in rec.error and rec.key == ("NO_SUCH_WORLD", "rl", 0)


@pytest.mark.slow
def test_the_zenoh_transport_stores_the_same_results(reference: tuple[Path, dict], tmp_path: Path) -> None:
    db = tmp_path / "zenoh.sqlite"  # the reference ran in process (the default)
    p = _aisc("experiment", *SMALL, "--db", str(db), "--workers", "2", "--transport", "zenoh", "--json")
    assert p.returncode == 0, p.stderr
    assert _results(db) == reference[1]


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(d.name))
    return out


def _gone(pids: list[int], timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        alive = [p for p in pids if Path(f"/proc/{p}").exists()
                 and not (Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z")]
        if not alive:
            return True
        time.sleep(0.2)
    return False


@pytest.mark.slow
def test_sigkill_mid_way_then_rerun_gives_the_uninterrupted_results(reference: tuple[Path, dict],
                                                                     tmp_path: Path) -> None:
    db = tmp_path / "killed.sqlite"
    cmd = [sys.executable, "-m", "ais.client.cli", "experiment", *SMALL, "--db", str(db), "--workers", "2"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: [lines.put(line) for line in proc.stderr], daemon=True).start()
    try:
        while True:  # one line per stored trial: kill once the third is committed
            line = lines.get(timeout=600)  # bounded; a busy machine is slow, not stuck
            if line.startswith("[3/"):
                break
        kids = _children(proc.pid)
        assert kids, "the runner should have worker processes"
        grandkids = [g for k in kids for g in _children(k)]
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == -signal.SIGKILL
    # The orphaned workers and their servers notice and stop by themselves.
    assert _gone(kids + grandkids, timeout_s=120), "workers or servers outlived the killed runner"
    with Store(db, create=False) as st:
        stored = st.count("default")
    assert 3 <= stored < N_TRIALS, f"{stored} trials stored when the runner was killed after its third"
    p = _aisc("experiment", *SMALL, "--db", str(db), "--workers", "2", "--json")
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout.strip().splitlines()[-1])
    assert s["already_done"] == stored and s["ran"] == N_TRIALS - stored and s["stored_ok"] == N_TRIALS
    with sqlite3.connect(db) as raw:
        assert raw.execute("SELECT COUNT(*) FROM trials").fetchone()[0] == N_TRIALS
    assert _results(db) == reference[1]


@pytest.mark.slow
def test_local_dask_cluster_gives_the_same_results(reference: tuple[Path, dict], tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    db = tmp_path / "dask.sqlite"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None, silence_logs=40) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        s = run_experiment(db, _small_settings(), load_genes(None), scheduler=cluster.scheduler_address)
        with distributed.Client(cluster.scheduler_address) as client:
            ran_on = client.run(lambda: os.getpid())  # real worker processes, not this one
    assert (s.ran, s.ok, s.errors, s.scheduler) == (N_TRIALS, N_TRIALS, 0, cluster.scheduler_address)
    assert len(ran_on) == 2 and os.getpid() not in ran_on.values()
    assert _results(db) == reference[1]


@pytest.mark.slow
def test_ctrl_c_stops_at_once_and_the_rerun_completes(reference: tuple[Path, dict], tmp_path: Path) -> None:
    db = tmp_path / "interrupted.sqlite"
    cmd = [sys.executable, "-m", "ais.client.cli", "experiment", *SMALL, "--db", str(db), "--workers", "2"]
    # Its own process group, as a terminal's: Ctrl-C reaches the runner, its workers and servers.
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True)
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: [lines.put(line) for line in proc.stderr], daemon=True).start()
    try:
        while not lines.get(timeout=600).startswith("[2/"):
            pass
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(timeout=60)  # bounded: a full job pipe nobody reads once hung a 180-trial run here
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130
    said = []
    while not lines.empty():
        said.append(lines.get())
    assert any("interrupted" in s and "rerun the same command" in s for s in said), said
    p = _aisc("experiment", *SMALL, "--db", str(db), "--workers", "2", "--json")
    assert p.returncode == 0, p.stderr
    assert _results(db) == reference[1]
