"""``aisc report`` and ``aisc export``: the paper's tables and figures from an experiment database.

``write_report`` writes into one folder: ``table3``, ``table4``, ``shapiro`` and
``difference_rate`` each as ``.md`` and ``.csv`` (the paper's values beside ours), the box
plots ``fig9_time`` and ``fig10_collisions`` and the W3 trajectories ``fig7_w3_trajectories``
as ``.png`` and ``.svg``, and ``report.md``, which holds it all with the experiment's settings.
``export_csv`` writes one row per stored trial.
"""

from __future__ import annotations

import csv
import json
import sys
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any

from ais.client.experiment import paper, plots, tables
from ais.client.experiment.plan import plan_trials
from ais.client.experiment.stats import ALPHA
from ais.client.experiment.store import Store, TrialRecord

FIG7_WORLD = "W3"


def _write(out: Path, stem: str, md: str, rows: list[dict[str, Any]]) -> list[Path]:
    (out / f"{stem}.md").write_text(md)
    (out / f"{stem}.csv").write_text(tables.to_csv(rows))
    return [out / f"{stem}.md", out / f"{stem}.csv"]


def _check_params(params: str | Path | None, stored: str) -> str:
    """The params file's name if its digest is the experiment's (ValueError naming both if not)."""
    if params is None:
        return ""
    from ais.client.controller.params import ControllerParams, load_params

    digest = load_params(params).digest()
    want = stored or ControllerParams().digest()
    if digest != want:
        raise ValueError(f"--params {params}: its values (sha256 {digest[:12]}) are not the ones the experiment ran"
                         f" with (sha256 {want[:12]}{', the defaults' if not stored else ''})")
    return Path(params).name


def write_report(db: str | Path, out: str | Path, experiment: str | None = None,
                 params: str | Path | None = None) -> dict[str, Any]:
    """Write every table and figure of one experiment (default: the newest) into ``out``.

    ``params``: the params file the experiment ran with; its digest must be the one stored
    (ValueError otherwise) and the report names it. Returns a summary: experiment, trial
    counts, the files written, and notes on what could not be drawn.
    """
    out = Path(out)
    with Store(db, create=False) as store:
        name = store.resolve(experiment)
        settings = store.settings(name)
        params_name = _check_params(params, settings.params_digest)
        trials = store.trials(name)
        pair = plots.pick_pair(trials, FIG7_WORLD)
        world_map = store.get_map(name, FIG7_WORLD, pair[0].world_seed) if pair else None
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OSError(f"--out {out}: cannot create the folder ({exc.strerror})") from None
    planned = len(plan_trials(settings))
    ok = [t for t in trials if t.status == "ok"]
    errors = [t for t in trials if t.status == "error"]
    notes: list[str] = []
    t3, t4 = tables.table3(trials), tables.table4(trials)
    sw, dr = tables.shapiro_table(trials), tables.difference_rate_table(trials)
    files: list[Path] = []
    md3, md4 = tables.table3_md(t3), tables.table4_md(t4)
    mdsw, mddr = tables.shapiro_md(sw), tables.difference_rate_md(dr)
    files += _write(out, "table3", md3, t3)
    files += _write(out, "table4", md4, t4)
    files += _write(out, "shapiro", mdsw, sw)
    files += _write(out, "difference_rate", mddr, dr)
    files += plots.boxplots(trials, out, "time_s", "fig9_time")
    files += plots.boxplots(trials, out, "collisions", "fig10_collisions")
    if pair is None:
        notes.append(f"Figure 7 not drawn: no {FIG7_WORLD} pair with both controllers stored as ok")
    else:
        if world_map is None:
            notes.append(f"Figure 7 drawn without the map: the server did not describe {FIG7_WORLD}'s geometry")
        files += plots.trajectories(pair, world_map, out, "fig7_w3_trajectories")
    if len(ok) < planned:
        notes.append(f"{planned - len(ok)} of {planned} planned trials are not stored as ok"
                     f" ({len(errors)} errors): rerun the experiment command to complete it")
    if not t4:
        notes.append("Table 4 is empty: no world has both an idiotypic and an RL-only sample")

    s = settings
    limit = f"{s.max_time_s:g} s" if s.max_time_s else "each world's own (900 s in W1-W4)"
    figs = [f"![{p.stem}]({p.name})" for p in files if p.suffix == ".png"]
    text = "\n".join([
        f"# Experiment {name!r}",
        "",
        f"Worlds {', '.join(s.worlds)}; {s.runs} pairs per world; controllers {', '.join(s.controllers)};"
        f" robot {s.robot}; seed {s.seed}; time limit {limit}; genes sha256 {s.genes_digest[:12]};"
        f" params {params_name + ' ' if params_name else ''}"
        f"{'sha256 ' + s.params_digest[:12] if s.params_digest else '(the defaults, paper.toml)'}.",
        f"Trials stored ok: {len(ok)} of {planned} planned; errors: {len(errors)}.",
        "Time is the task time; a trial that did not complete counts as the time limit, as the paper's 900 s.",
        "",
        "## Table 3: medians, interquartile ranges and fail rates",
        "",
        md3,
        "## Table 4: Mann-Whitney U (two-tailed) and Vargha-Delaney A",
        "",
        f"A > 0.5 means the idiotypic robot did better (A = P(RL-only > idiotypic) + 0.5 P(equal), for time and for"
        f" collisions); significant at p < {ALPHA}. Effects: 0.56 small, 0.64 medium, 0.71 large (mirrored below 0.5).",
        "",
        md4,
        "## Shapiro-Wilk normality per sample",
        "",
        mdsw,
        "## Idiotypic difference rate e",
        "",
        "The paper selected its parameters for a mean e of about 75 +- 10 %.",
        "",
        mddr,
        "## Figures",
        "",
        *figs,
        "",
        f"Paper values: {paper.SOURCE} (30 trials per controller and world; its W4 is the real laboratory pen).",
        *(["", "## Notes", "", *[f"- {n}" for n in notes]] if notes else []),
        "",
    ])
    (out / "report.md").write_text(text)
    files.append(out / "report.md")
    return {"experiment": name, "planned": planned, "ok": len(ok), "errors": len(errors),
            "out": str(out), "files": [str(p) for p in files], "notes": notes}


def export_csv(db: str | Path, path: str | Path, experiment: str | None = None) -> int:
    """One CSV row per stored trial of one experiment (default: every experiment); returns the count.

    The trajectory stays in the database (its point count is a column); antigen periods are JSON.
    """
    with Store(db, create=False) as store:
        names = [store.resolve(experiment)] if experiment else list(store.experiments())
        rows = [t for n in names for t in store.trials(n)]
    header = [f.name for f in fields(TrialRecord) if f.name != "trajectory"] + ["trajectory_points"]

    def write(f) -> None:
        w = csv.DictWriter(f, fieldnames=header, lineterminator="\n")
        w.writeheader()
        for t in rows:
            d = asdict(t)
            d["trajectory_points"] = len(d.pop("trajectory"))
            d["antigen_periods"] = json.dumps(d["antigen_periods"])
            w.writerow({k: ("" if v is None else v) for k, v in d.items()})

    if str(path) == "-":  # standard output, as every Unix tool reads "-"
        write(sys.stdout)
        sys.stdout.flush()
        return len(rows)
    try:
        with open(path, "w", newline="") as f:
            write(f)
    except OSError as exc:
        raise OSError(f"--csv {path}: cannot write ({exc.strerror})") from None
    return len(rows)
