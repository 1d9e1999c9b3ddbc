"""The report's figures with matplotlib (Agg): the paper's Figures 9 and 10 and Figure 7.

- Box-and-whisker plots of time and of collisions, one panel per world, idiotypic beside
  RL-only; as in the paper's Figures 9 and 10 the box is the quartiles, the line the median
  and the whiskers the minimum and maximum. Every trial is drawn as a point over its box
  (a box of three trials alone would mislead), a trial that failed at the time limit as a
  cross, the paper's median (Table 3) as a diamond beside ours, and n under each box.
- Trajectories of an idiotypic and an RL-only trial of the same W3 pair side by side over the
  map of that pair's scenario (Figure 7), when the server described the map.
Each figure is written as PNG (200 dpi) and SVG.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only: no display on a server or in CI

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from ais.client.experiment import paper  # noqa: E402
from ais.client.experiment.store import TrialRecord  # noqa: E402
from ais.client.experiment.tables import CONTROLLER_NAMES, group  # noqa: E402

_KIND_STYLE = {  # map segment kind -> (colour, line width)
    "wall": ("#202020", 2.0),
    "obstacle": ("#606060", 1.5),
    "block": ("#d01010", 2.5),
    "marker": ("#3060d0", 1.0),
}


DPI = 200  # print quality: the figures go into papers and reports
_POINT, _FAILED, _PAPER = "#1f77b4", "#d62728", "#2ca02c"


def _save(fig: Any, out: Path, stem: str) -> list[Path]:
    paths = [out / f"{stem}.png", out / f"{stem}.svg"]
    fig.savefig(paths[0], dpi=DPI)
    fig.savefig(paths[1])
    plt.close(fig)
    return paths


def boxplot_figure(trials: Sequence[TrialRecord], measure: str) -> Any:
    """The figure of :func:`boxplots` (None without trials), for saving or inspecting."""
    g = group(trials)
    worlds = list(dict.fromkeys(w for w, _ in g))
    if not worlds:
        return None
    # Wide enough for the title and legend even with one world (3.2 in a panel cut them off).
    fig, axes = plt.subplots(1, len(worlds), figsize=(max(6.4, 3.2 * len(worlds)), 4.2), squeeze=False,
                             layout="constrained")
    label = "time (s)" if measure == "time_s" else "collisions"
    paper_key = "time_median_s" if measure == "time_s" else "collisions_median"
    jitter = np.random.default_rng(0)  # the same figure from the same trials
    failed_any = paper_any = False
    for ax, world in zip(axes[0], worlds):
        ctrls = [c for (w, c) in g if w == world]
        data = [[float(getattr(t, measure)) for t in g[(world, c)]] for c in ctrls]
        ax.boxplot(data, whis=(0, 100), widths=0.5, showfliers=False)  # whiskers at min and max, as the paper's
        for i, c in enumerate(ctrls, start=1):
            ts = g[(world, c)]
            xs = i + jitter.uniform(-0.12, 0.12, len(ts))
            ok = np.array([bool(t.completed) for t in ts])
            ys = np.array([float(getattr(t, measure)) for t in ts])
            ax.scatter(xs[ok], ys[ok], s=14, color=_POINT, alpha=0.7, zorder=3, label="_trial")
            if (~ok).any():
                failed_any = True
                ax.scatter(xs[~ok], ys[~ok], s=28, marker="x", color=_FAILED, zorder=4, label="_failed")
            p = paper.TABLE3.get((world, c))
            if p is not None:
                paper_any = True
                ax.scatter([i + 0.33], [getattr(p, paper_key)], s=40, marker="D", color=_PAPER, zorder=4,
                           label="_paper")
        limits = {t.time_limit_s for c in ctrls for t in g[(world, c)] if t.time_limit_s}
        if measure == "time_s" and limits:
            ax.axhline(max(limits), color=_FAILED, lw=0.8, ls="--", alpha=0.6)
        ax.set_xticks(range(1, len(ctrls) + 1),
                      [f"{CONTROLLER_NAMES.get(c, c)}\nn = {len(g[(world, c)])}" for c in ctrls])
        ax.set_title(world)
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
    handles = [Line2D([], [], marker="o", ls="", color=_POINT, label="one trial"),
               Line2D([], [], color="#ff7f0e", label="our median"),
               Patch(facecolor="none", edgecolor="black", label="quartiles; whiskers min-max")]
    if failed_any:
        handles.append(Line2D([], [], marker="x", ls="", color=_FAILED, label="failed (time limit)"))
    if paper_any:
        handles.append(Line2D([], [], marker="D", ls="", color=_PAPER, label="paper's median (Table 3)"))
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 3), fontsize=8, frameon=False)
    fig.suptitle(f"{label}: every trial, median, quartiles, minimum and maximum", fontsize=10)
    return fig


def boxplots(trials: Sequence[TrialRecord], out: Path, measure: str, stem: str) -> list[Path]:
    """One box-and-whisker panel per world for ``measure`` ("time_s" or "collisions"), with
    every trial as a point, failures marked, the paper's medians and n."""
    fig = boxplot_figure(trials, measure)
    return [] if fig is None else _save(fig, out, stem)


def draw_map(ax: Any, world_map: dict[str, Any] | None) -> None:
    """Walls, obstacles, block and goal zone of a scenario; nothing if there is no map."""
    if not world_map:
        return
    names = {"wall": "wall", "obstacle": "obstacle", "block": "target block", "marker": "door marker"}
    labelled: set[str] = set()
    for seg, kind in zip(world_map.get("segments_m", []), world_map.get("kinds", [])):
        color, lw = _KIND_STYLE.get(kind, ("#808080", 1.0))
        # One legend entry per kind the map has (the target block was drawn but not named).
        label = names.get(kind, kind) if kind not in labelled and kind != "wall" else "_nolegend_"
        labelled.add(kind)
        ax.plot([seg[0], seg[2]], [seg[1], seg[3]], color=color, lw=lw, solid_capstyle="round", label=label)
    zone = world_map.get("zone_m")
    if zone:
        x0, y0, x1, y1 = zone
        ax.add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, color="#40a040", alpha=0.25, lw=0, label="goal zone"))


def pick_pair(trials: Sequence[TrialRecord], world: str) -> tuple[TrialRecord, TrialRecord] | None:
    """The first pair of ``world`` where both controllers ran ok, preferring one the idiotypic completed."""
    g = group(trials)
    idio = {t.pair: t for t in g.get((world, "idiotypic"), [])}
    rl = {t.pair: t for t in g.get((world, "rl"), [])}
    pairs = sorted(set(idio) & set(rl))
    if not pairs:
        return None
    good = [p for p in pairs if idio[p].completed] or pairs
    return idio[good[0]], rl[good[0]]


def trajectories(pair: tuple[TrialRecord, TrialRecord], world_map: dict[str, Any] | None, out: Path,
                 stem: str) -> list[Path]:
    """Figure 7: the idiotypic (left) and RL-only (right) trails of one pair over its map."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 5), squeeze=False)
    for ax, t in zip(axes[0], pair):
        draw_map(ax, world_map)
        if t.trajectory:
            xs = [p[1] for p in t.trajectory]
            ys = [p[2] for p in t.trajectory]
            ax.plot(xs, ys, color="#1f77b4", lw=1.0)
            ax.plot(xs[0], ys[0], "o", color="#1f77b4", ms=6, label="start")
            ax.plot(xs[-1], ys[-1], "s", color="#ff7f0e", ms=6, label="end")
        verdict = f"completed at {t.time_s:.0f} s" if t.completed else f"failed ({t.time_s:.0f} s limit)"
        ax.set_title(f"{CONTROLLER_NAMES.get(t.controller, t.controller)}: {verdict}, {t.collisions} collisions",
                     fontsize=10)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        if world_map and world_map.get("size_m"):
            w, h = world_map["size_m"]
            ax.set_xlim(-0.2, w + 0.2)
            ax.set_ylim(-0.2, h + 0.2)
        ax.legend(loc="upper right", fontsize=8)
    a = pair[0]
    where = "" if world_map else " (no map: the server did not describe its geometry)"
    fig.suptitle(f"{a.world} pair {a.pair + 1} (world seed {a.world_seed}){where}")
    fig.tight_layout()
    return _save(fig, out, stem)
