"""The experiment database and the trial plan (real SQLite files, no servers)."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest
from pydantic import ValidationError

from ais.client.experiment.plan import ExperimentSettings, derive_seed, plan_trials
from ais.client.experiment.store import ExperimentMismatch, Store, TrialRecord


def _settings(**kw) -> ExperimentSettings:
    base = dict(worlds=("W1", "W3"), runs=3, controllers=("idiotypic", "rl"), robot="pioneer", seed=5,
                genes_digest="abc")
    return ExperimentSettings(**{**base, **kw})


def _rec(exp: str, world: str, ctrl: str, pair: int, status: str = "ok", t: float = 10.0) -> TrialRecord:
    return TrialRecord(experiment=exp, world=world, controller=ctrl, pair=pair, robot="pioneer", world_seed=1,
                       controller_seed=2, genes_digest="abc", params_digest="", status=status, version="t",
                       error="boom" if status == "error" else None, completed=status == "ok", time_s=t,
                       collisions=1, antigen_periods=[1, 2, 3, 0, 0, 0, 0, 0],
                       trajectory=[(0.0, 1.0, 2.0), (1.0, 1.5, 2.0)])


def test_plan_pairs_share_the_world_seed_and_seeds_are_stable() -> None:
    s = _settings()
    plan = plan_trials(s)
    assert len(plan) == 2 * 3 * 2 and len({p.key for p in plan}) == len(plan)
    assert [p.world for p in plan[:6]] == ["W1"] * 6  # world-major
    by = {p.key: p for p in plan}
    for w in s.worlds:
        for pair in range(3):
            a, b = by[(w, "idiotypic", pair)], by[(w, "rl", pair)]
            assert a.world_seed == b.world_seed and a.controller_seed != b.controller_seed
    assert len({p.world_seed for p in plan}) == 6  # every scenario its own
    assert plan_trials(_settings()) == plan  # the same command gives the same trials
    # A trial's seeds depend on its own (world, pair, controller) only, not on what else is planned.
    alone = {p.key: p for p in plan_trials(_settings(worlds=("W3",), controllers=("rl",)))}
    assert alone[("W3", "rl", 2)] == by[("W3", "rl", 2)]
    assert plan_trials(_settings(seed=6))[0].world_seed != plan[0].world_seed
    assert 0 <= derive_seed(5, "x") < 2**31


def test_settings_are_checked() -> None:
    with pytest.raises(ValidationError, match="unknown controller 'pid'"):
        _settings(controllers=("idiotypic", "pid"))
    with pytest.raises(ValidationError, match="more than once"):
        _settings(worlds=("W1", "W1"))
    with pytest.raises(ValidationError):
        _settings(runs=0)


def test_open_experiment_resume_refuse_and_new(tmp_path: Path) -> None:
    db = tmp_path / "r.sqlite"
    with Store(db) as st:
        assert st.open_experiment(_settings()) == ("default", True)
        assert st.open_experiment(_settings()) == ("default", False)  # same settings: resume
        with pytest.raises(ExperimentMismatch, match=r"runs: stored 3, given 4.*--new NAME"):
            st.open_experiment(_settings(runs=4))
        assert st.open_experiment(_settings(runs=4), new="more") == ("more", True)
        assert st.open_experiment(_settings(runs=4)) == ("more", False)  # found by its settings
        assert st.open_experiment(_settings(runs=4), new="more") == ("more", False)
        with pytest.raises(ExperimentMismatch, match="'more' was run with other settings"):
            st.open_experiment(_settings(runs=5), new="more")
        assert list(st.experiments()) == ["default", "more"]
        assert st.resolve(None) == "more" and st.resolve("default") == "default"
        with pytest.raises(LookupError, match="no experiment 'nope'"):
            st.resolve("nope")
    with sqlite3.connect(db) as raw:
        assert raw.execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_one_row_per_trial_errors_retried_ok_kept(tmp_path: Path) -> None:
    db = tmp_path / "r.sqlite"
    with Store(db) as st:
        st.open_experiment(_settings())
        assert st.put(_rec("default", "W1", "rl", 0, "error"))
        assert st.done_keys("default") == set()
        assert st.count("default") == 1 and st.count("default", "error") == 1
        assert st.put(_rec("default", "W1", "rl", 0, "ok", t=12.5))  # a retried error becomes ok
        assert not st.put(_rec("default", "W1", "rl", 0, "ok", t=99.0))  # an ok row is never replaced
        assert not st.put(_rec("default", "W1", "rl", 0, "error"))
        st.put(_rec("default", "W1", "idiotypic", 0))
        assert st.done_keys("default") == {("W1", "rl", 0), ("W1", "idiotypic", 0)}
        got = {t.key: t for t in st.trials("default")}
        assert got[("W1", "rl", 0)].time_s == 12.5 and got[("W1", "rl", 0)].error is None
        assert got[("W1", "rl", 0)].trajectory == [(0.0, 1.0, 2.0), (1.0, 1.5, 2.0)]
        assert got[("W1", "rl", 0)].antigen_periods == [1, 2, 3, 0, 0, 0, 0, 0]
        assert got[("W1", "rl", 0)].completed is True and got[("W1", "rl", 0)].finished
        st.put_map("default", "W3", 7, {"segments": [[0, 0, 1, 1]], "kinds": ["wall"]})
        assert st.get_map("default", "W3", 7) == {"segments": [[0, 0, 1, 1]], "kinds": ["wall"]}
        assert st.get_map("default", "W3", 8) is None
    # Committed as stored: another connection sees every row.
    with sqlite3.connect(db) as raw:
        assert raw.execute("SELECT COUNT(*) FROM trials").fetchone()[0] == 2
        with pytest.raises(sqlite3.IntegrityError):  # the unique key, even for a raw insert
            raw.execute("INSERT INTO trials SELECT * FROM trials LIMIT 1")


def test_not_a_database(tmp_path: Path) -> None:
    bad = tmp_path / "x.sqlite"
    bad.write_text("this is not sqlite " * 100)
    with pytest.raises(ValueError, match="not an experiment database"):
        Store(bad)
    with pytest.raises(FileNotFoundError, match="no such experiment database"):
        Store(tmp_path / "missing.sqlite", create=False)
