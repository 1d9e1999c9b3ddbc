"""The report's tables from stored trials: Table 3, Table 4, Shapiro-Wilk, difference rate.

Each table is a list of plain rows (dicts, one key per CSV column) with the paper's values
beside ours where the paper has them, and renders as Markdown or CSV. Only trials stored as
``ok`` enter the statistics; time is the paper's task time (a failure counts as the limit).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from typing import Any

from ais.client.experiment import paper
from ais.client.experiment.stats import (
    a_idiotypic_better,
    effect_size,
    fail_percent,
    mann_whitney_p,
    mean_sd,
    median_iqr,
    shapiro_wilk,
)
from ais.client.experiment.store import TrialRecord

Row = dict[str, Any]
CONTROLLER_NAMES = {"idiotypic": "idiotypic", "rl": "RL-only"}


def group(trials: Sequence[TrialRecord]) -> dict[tuple[str, str], list[TrialRecord]]:
    """ok trials by (world, controller), worlds in first-seen order, pairs in order."""
    out: dict[tuple[str, str], list[TrialRecord]] = {}
    for t in trials:
        if t.status == "ok":
            out.setdefault((t.world, t.controller), []).append(t)
    for v in out.values():
        v.sort(key=lambda t: t.pair)
    return out


def _times(ts: Sequence[TrialRecord]) -> list[float]:
    return [float(t.time_s) for t in ts]  # type: ignore[arg-type]


def _colls(ts: Sequence[TrialRecord]) -> list[float]:
    return [float(t.collisions) for t in ts]  # type: ignore[arg-type]


def _contacts(ts: Sequence[TrialRecord]) -> list[float]:
    return [float(t.contacts) for t in ts if t.contacts is not None and t.contacts >= 0]


def table3(trials: Sequence[TrialRecord]) -> list[Row]:
    """Per world and controller: n, median and IQR of time and collisions, fail %; and the paper's.

    Also the physical contacts the simulator counted (median, IQR): the paper's count in its
    real-world W4 ("collisions" there are what an observer saw), beside the antigen count its
    simulated worlds report. None where the server did not count them.
    """
    rows = []
    for (world, ctrl), ts in group(trials).items():
        tm, ti = median_iqr(_times(ts))
        cm, ci = median_iqr(_colls(ts))
        contacts = _contacts(ts)
        km, ki = median_iqr(contacts) if contacts else (None, None)
        p = paper.TABLE3.get((world, ctrl))
        rows.append({
            "world": world, "controller": ctrl, "n": len(ts),
            "time_median_s": tm, "time_iqr_s": ti, "collisions_median": cm, "collisions_iqr": ci,
            "contacts_median": km, "contacts_iqr": ki,
            "fail_percent": fail_percent([bool(t.completed) for t in ts]),
            "paper_time_median_s": p.time_median_s if p else None,
            "paper_time_iqr_s": p.time_iqr_s if p else None,
            "paper_collisions_median": p.collisions_median if p else None,
            "paper_collisions_iqr": p.collisions_iqr if p else None,
            "paper_fail_percent": p.fail_percent if p else None,
        })
    return rows


def table4(trials: Sequence[TrialRecord]) -> list[Row]:
    """Per world with both controllers: Mann-Whitney p and A (> 0.5: idiotypic better) of time,
    collisions and physical contacts; and the paper's."""
    g = group(trials)
    rows = []
    for world in dict.fromkeys(w for w, _ in g):
        idio, rl = g.get((world, "idiotypic")), g.get((world, "rl"))
        if not idio or not rl:
            continue
        a_t = a_idiotypic_better(_times(idio), _times(rl))
        a_c = a_idiotypic_better(_colls(idio), _colls(rl))
        k_i, k_r = _contacts(idio), _contacts(rl)  # empty where a server counts no contacts
        a_k = a_idiotypic_better(k_i, k_r) if k_i and k_r else None
        p = paper.TABLE4.get(world)
        rows.append({
            "world": world, "n_idiotypic": len(idio), "n_rl": len(rl),
            "p_time": mann_whitney_p(_times(idio), _times(rl)),
            "p_collisions": mann_whitney_p(_colls(idio), _colls(rl)),
            "a_time": a_t, "a_collisions": a_c,
            # physical contacts: the paper's real-world collision measure (W4), beside the antigens
            "p_contacts": mann_whitney_p(k_i, k_r) if k_i and k_r else None, "a_contacts": a_k,
            "effect_time": effect_size(a_t), "effect_collisions": effect_size(a_c),
            "paper_p_time": p.p_time if p else None, "paper_p_collisions": p.p_collisions if p else None,
            "paper_a_time": p.a_time if p else None, "paper_a_collisions": p.a_collisions if p else None,
        })
    return rows


def shapiro_table(trials: Sequence[TrialRecord]) -> list[Row]:
    """Shapiro-Wilk of time and of collisions per world and controller."""
    rows = []
    for (world, ctrl), ts in group(trials).items():
        for measure, xs in (("time_s", _times(ts)), ("collisions", _colls(ts))):
            r = shapiro_wilk(xs)
            rows.append({"world": world, "controller": ctrl, "measure": measure, "n": r.n, "w": r.w, "p": r.p,
                         "normal_at_0.05": {None: "untestable", True: "not rejected", False: "rejected"}[r.normal],
                         "note": r.note})
    return rows


def difference_rate_table(trials: Sequence[TrialRecord]) -> list[Row]:
    """Mean and sd of the idiotypic difference rate e per world and controller (RL-only: 0 by design)."""
    rows = []
    for (world, ctrl), ts in group(trials).items():
        m, s = mean_sd([float(t.idiotypic_difference_rate) for t in ts])  # type: ignore[arg-type]
        rows.append({"world": world, "controller": ctrl, "n": len(ts), "e_mean": m, "e_sd": s,
                     "selections_mean": mean_sd([float(t.selections) for t in ts])[0]})  # type: ignore[arg-type]
    return rows


# ---- rendering ---------------------------------------------------------------------------

def _fmt(v: Any, digits: int = 2) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        if math.isnan(v):
            return "n/a"
        return f"{v:.{digits}f}"
    return str(v)


def _fmt_p(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float) and not math.isnan(v) and v < 0.0005:
        return "<.001" if v < 0.001 else f"{v:.3f}"
    return _fmt(v, 3)


def to_csv(rows: Sequence[Row]) -> str:
    """CSV text, one column per row key (empty cell for a missing paper value)."""
    if not rows:
        return ""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if v is None else v) for k, v in r.items()})
    return buf.getvalue()


def _md(header: Sequence[str], body: Sequence[Sequence[str]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(r) + " |" for r in body]
    return "\n".join(out) + "\n"


def table3_md(rows: Sequence[Row]) -> str:
    """Table 3 as Markdown: our row, then the paper's row of the same world and controller."""
    body = []
    for r in rows:
        name = CONTROLLER_NAMES.get(r["controller"], r["controller"])
        body.append([r["world"], name, "ours", str(r["n"]), _fmt(r["time_median_s"], 1), _fmt(r["time_iqr_s"], 1),
                     _fmt(r["collisions_median"], 1), _fmt(r["collisions_iqr"], 1), _fmt(r["contacts_median"], 1),
                     _fmt(r["contacts_iqr"], 1), _fmt(r["fail_percent"], 0)])
        if r["paper_time_median_s"] is not None:
            body.append(["", "", "paper", "30", _fmt(float(r["paper_time_median_s"]), 0),
                         _fmt(float(r["paper_time_iqr_s"]), 0), _fmt(r["paper_collisions_median"], 1),
                         _fmt(r["paper_collisions_iqr"], 1), "", "", _fmt(float(r["paper_fail_percent"]), 0)])
    return _md(["World", "Controller", "", "n", "time med (s)", "time IQR (s)", "coll. med", "coll. IQR",
                "contacts med", "contacts IQR", "F %"], body)


def table4_md(rows: Sequence[Row]) -> str:
    """Table 4 as Markdown: ours, then the paper's row; A > 0.5 means the idiotypic robot did better."""
    body = []
    for r in rows:
        body.append([r["world"], "ours", f"{r['n_idiotypic']} / {r['n_rl']}", _fmt_p(r["p_time"]),
                     _fmt_p(r["p_collisions"]), f"{_fmt(r['a_time'])} ({r['effect_time']})",
                     f"{_fmt(r['a_collisions'])} ({r['effect_collisions']})"])
        if r["paper_p_time"] is not None:
            body.append(["", "paper", "30 / 30", _fmt_p(r["paper_p_time"]), _fmt_p(r["paper_p_collisions"]),
                         _fmt(r["paper_a_time"]), _fmt(r["paper_a_collisions"])])
    return _md(["World", "", "n idio / RL", "p time", "p collisions", "A time", "A collisions"], body)


def shapiro_md(rows: Sequence[Row]) -> str:
    """Shapiro-Wilk table as Markdown."""
    body = [[r["world"], CONTROLLER_NAMES.get(r["controller"], r["controller"]), r["measure"], str(r["n"]),
             _fmt(r["w"], 3), _fmt_p(r["p"]), r["normal_at_0.05"] + (f" ({r['note']})" if r["note"] else "")]
            for r in rows]
    return _md(["World", "Controller", "measure", "n", "W", "p", "normality at 0.05"], body)


def difference_rate_md(rows: Sequence[Row]) -> str:
    """Difference-rate table as Markdown (e in %; the paper aimed at a mean of 75 +- 10 %)."""
    body = [[r["world"], CONTROLLER_NAMES.get(r["controller"], r["controller"]), str(r["n"]),
             _fmt(100 * r["e_mean"], 1), _fmt(100 * r["e_sd"], 1), _fmt(r["selections_mean"], 1)] for r in rows]
    return _md(["World", "Controller", "n", "e mean (%)", "e sd (%)", "selections mean"], body)
