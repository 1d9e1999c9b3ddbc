"""The experiment database: SQLite (stdlib sqlite3) in WAL mode, one row per trial.

Tables: ``experiments`` (name, settings JSON, created) and ``trials``, whose primary key
(experiment, world, controller, pair) is the trial's identity, so a trial can be stored once
and only once; ``maps`` keeps the geometry of each scenario a trial ran in (for the report's
trajectory plot), when the server described it. Every trial is committed as it finishes, so a
crash, ``kill -9`` or Ctrl-C loses at most the trials that were running. A trial that raised is
stored with status ``error`` and its message, and is run again by the next run; an ``ok`` row is
never overwritten.
"""

from __future__ import annotations

import json
import sqlite3
from dataclasses import asdict, dataclass, field, fields
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from ais.client.experiment.plan import ExperimentSettings

DEFAULT_EXPERIMENT = "default"

_SCHEMA = """
CREATE TABLE IF NOT EXISTS experiments (
    name TEXT PRIMARY KEY,
    settings TEXT NOT NULL,
    created TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS trials (
    experiment TEXT NOT NULL REFERENCES experiments(name),
    world TEXT NOT NULL,
    controller TEXT NOT NULL,
    pair INTEGER NOT NULL,
    robot TEXT NOT NULL,
    platform TEXT,
    profile TEXT,
    world_seed INTEGER NOT NULL,
    controller_seed INTEGER NOT NULL,
    genes_digest TEXT NOT NULL,
    params_digest TEXT NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('ok', 'error')),
    error TEXT,
    completed INTEGER,
    time_s REAL,
    run_time_s REAL,
    time_limit_s REAL,
    collisions INTEGER,
    contacts INTEGER,
    idiotypic_difference_rate REAL,
    selections INTEGER,
    antigen_periods TEXT,
    trajectory TEXT,
    trajectory_length_m REAL,
    steps INTEGER,
    stop_reason TEXT,
    wall_s REAL,
    version TEXT NOT NULL,
    finished TEXT NOT NULL,
    PRIMARY KEY (experiment, world, controller, pair)
);
CREATE TABLE IF NOT EXISTS maps (
    experiment TEXT NOT NULL REFERENCES experiments(name),
    world TEXT NOT NULL,
    world_seed INTEGER NOT NULL,
    map TEXT NOT NULL,
    PRIMARY KEY (experiment, world, world_seed)
);
"""


class ExperimentMismatch(ValueError):
    """The command's settings differ from the experiment stored under that name."""


@dataclass
class TrialRecord:
    """One row of ``trials``: a finished trial (status ok) or one that raised (status error).

    ``time_s`` is the paper's task time: the completion time, or the limit for a trial that
    did not complete (the paper counts a failure as 900 s); ``run_time_s`` is the simulated
    time the trial actually ran.
    """

    experiment: str
    world: str
    controller: str
    pair: int
    robot: str
    world_seed: int
    controller_seed: int
    genes_digest: str
    params_digest: str
    status: str  # "ok" | "error"
    version: str
    finished: str = ""  # ISO 8601 UTC, set when stored
    error: str | None = None
    platform: str | None = None
    profile: str | None = None
    completed: bool | None = None
    time_s: float | None = None
    run_time_s: float | None = None
    time_limit_s: float | None = None
    collisions: int | None = None
    contacts: int | None = None
    idiotypic_difference_rate: float | None = None
    selections: int | None = None
    antigen_periods: list[int] = field(default_factory=list)
    trajectory: list[tuple[float, float, float]] = field(default_factory=list)  # (t [s], x [m], y [m])
    trajectory_length_m: float | None = None
    steps: int | None = None
    stop_reason: str | None = None
    wall_s: float | None = None  # [s] wall time of the trial on its worker

    @property
    def key(self) -> tuple[str, str, int]:
        """(world, controller, pair): the trial's identity within its experiment."""
        return (self.world, self.controller, self.pair)

    def result_fields(self) -> dict[str, Any]:
        """What the trial measured: every field except when and how fast it ran."""
        d = asdict(self)
        for k in ("finished", "wall_s"):
            d.pop(k)
        return d


_COLUMNS = [f.name for f in fields(TrialRecord)]
_JSON_COLUMNS = ("antigen_periods", "trajectory")


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _row_to_record(row: sqlite3.Row) -> TrialRecord:
    d = {k: row[k] for k in _COLUMNS}
    for k in _JSON_COLUMNS:
        d[k] = json.loads(d[k]) if d[k] else []
    d["trajectory"] = [tuple(p) for p in d["trajectory"]]
    if d["completed"] is not None:
        d["completed"] = bool(d["completed"])
    return TrialRecord(**d)


class Store:
    """An experiment database file; a context manager that closes it."""

    def __init__(self, path: str | Path, *, create: bool = True) -> None:
        self.path = Path(path)
        if not create and not self.path.is_file():
            raise FileNotFoundError(f"{self.path}: no such experiment database")
        try:
            self._db = sqlite3.connect(self.path, timeout=30.0)
            self._db.row_factory = sqlite3.Row
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA foreign_keys=ON")
            self._db.executescript(_SCHEMA)
        except sqlite3.DatabaseError as exc:
            raise ValueError(f"{self.path}: not an experiment database ({exc})") from None

    # ---- experiments ----------------------------------------------------------------------

    def experiments(self) -> dict[str, ExperimentSettings]:
        """Every experiment in the file, oldest first."""
        rows = self._db.execute("SELECT name, settings FROM experiments ORDER BY created, rowid").fetchall()
        return {r["name"]: ExperimentSettings.model_validate_json(r["settings"]) for r in rows}

    def settings(self, name: str) -> ExperimentSettings:
        """The settings of experiment ``name``; LookupError names the ones there are."""
        exps = self.experiments()
        if name not in exps:
            raise LookupError(f"{self.path}: no experiment {name!r} (it holds {', '.join(exps) or 'none'})")
        return exps[name]

    def open_experiment(self, settings: ExperimentSettings, new: str | None = None) -> tuple[str, bool]:
        """The experiment these settings run as: (name, created now).

        Without ``new``: the stored experiment with equal settings (resume), or the first one in
        an empty file; another stored experiment with other settings is refused. With ``new``:
        that name, created if absent, resumed if its settings are equal, refused otherwise.
        """
        exps = self.experiments()
        if new is not None:
            if not new.strip():
                raise ValueError("--new: the experiment name is empty")
            if new not in exps:
                self._create(new, settings)
                return new, True
            if exps[new] == settings:
                return new, False
            raise ExperimentMismatch(
                f"{self.path}: experiment {new!r} was run with other settings"
                f" ({'; '.join(settings.differences(exps[new]))}); choose another --new name"
            )
        same = [n for n, s in exps.items() if s == settings]
        if same:
            return same[0], False
        if not exps:
            self._create(DEFAULT_EXPERIMENT, settings)
            return DEFAULT_EXPERIMENT, True
        name, stored = next(reversed(exps.items()))
        raise ExperimentMismatch(
            f"{self.path} holds experiment {name!r} with other settings"
            f" ({'; '.join(settings.differences(stored))}): run the same command to resume it,"
            f" or add --new NAME to start another experiment in this file"
        )

    def _create(self, name: str, settings: ExperimentSettings) -> None:
        with self._db:
            self._db.execute("INSERT INTO experiments (name, settings, created) VALUES (?, ?, ?)",
                             (name, settings.to_json(), _now()))

    def resolve(self, name: str | None) -> str:
        """The experiment a report reads: ``name``, or the only/newest one in the file."""
        exps = self.experiments()
        if not exps:
            raise LookupError(f"{self.path}: holds no experiment yet (run aisc experiment first)")
        if name is None:
            return next(reversed(exps))
        self.settings(name)
        return name

    # ---- trials ---------------------------------------------------------------------------

    def put(self, rec: TrialRecord) -> bool:
        """Store a trial and commit; an ok row already there is kept. True if the row was written."""
        rec.finished = rec.finished or _now()
        row = asdict(rec)
        for k in _JSON_COLUMNS:
            row[k] = json.dumps(row[k], separators=(",", ":"))
        cols = ", ".join(_COLUMNS)
        marks = ", ".join(f":{c}" for c in _COLUMNS)
        update = ", ".join(f"{c} = excluded.{c}" for c in _COLUMNS if c not in ("experiment", "world",
                                                                                  "controller", "pair"))
        with self._db:
            cur = self._db.execute(
                f"INSERT INTO trials ({cols}) VALUES ({marks})"
                f" ON CONFLICT (experiment, world, controller, pair) DO UPDATE SET {update}"
                " WHERE trials.status = 'error'",
                row,
            )
        return cur.rowcount == 1

    def trials(self, experiment: str, *, status: str | None = None) -> list[TrialRecord]:
        """The experiment's stored trials, by world, controller and pair."""
        q = "SELECT * FROM trials WHERE experiment = ?"
        args: list[Any] = [experiment]
        if status is not None:
            q += " AND status = ?"
            args.append(status)
        q += " ORDER BY world, controller, pair"
        return [_row_to_record(r) for r in self._db.execute(q, args).fetchall()]

    def done_keys(self, experiment: str) -> set[tuple[str, str, int]]:
        """Keys of the trials stored as ok (the ones a resumed run skips)."""
        rows = self._db.execute("SELECT world, controller, pair FROM trials WHERE experiment = ? AND status = 'ok'",
                                (experiment,)).fetchall()
        return {(r[0], r[1], int(r[2])) for r in rows}

    def count(self, experiment: str, status: str | None = None) -> int:
        """How many trials are stored (of one status, or all)."""
        q, args = "SELECT COUNT(*) FROM trials WHERE experiment = ?", [experiment]
        if status is not None:
            q += " AND status = ?"
            args.append(status)
        return int(self._db.execute(q, args).fetchone()[0])

    # ---- maps -----------------------------------------------------------------------------

    def put_map(self, experiment: str, world: str, world_seed: int, world_map: dict[str, Any]) -> None:
        """Keep the geometry of one scenario (the first one stored wins: it is the same)."""
        with self._db:
            self._db.execute("INSERT OR IGNORE INTO maps (experiment, world, world_seed, map) VALUES (?, ?, ?, ?)",
                             (experiment, world, int(world_seed), json.dumps(world_map, separators=(",", ":"))))

    def get_map(self, experiment: str, world: str, world_seed: int) -> dict[str, Any] | None:
        """The stored geometry of a scenario, or None."""
        row = self._db.execute("SELECT map FROM maps WHERE experiment = ? AND world = ? AND world_seed = ?",
                               (experiment, world, int(world_seed))).fetchone()
        return json.loads(row[0]) if row else None

    def close(self) -> None:
        """Close the file."""
        self._db.close()

    def __enter__(self) -> "Store":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
