"""The report's figures with matplotlib (Agg): the paper's Figures 9 and 10 and Figure 7.

- Box-and-whisker plots of time and of collisions, one panel per world, idiotypic beside
  RL-only; as in the paper's Figures 9 and 10 the box is the quartiles, the line the median
  and the whiskers the minimum and maximum.
- Trajectories of an idiotypic and an RL-only trial of the same W3 pair side by side over the
  map of that pair's scenario (Figure 7), when the server described the map.
Each figure is written as PNG and SVG.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only: no display on a server or in CI

import matplotlib.pyplot as plt  # noqa: E402

from ais.client.experiment.store import TrialRecord  # noqa: E402
from ais.client.experiment.tables import CONTROLLER_NAMES, group  # noqa: E402

_KIND_STYLE = {  # map segment kind -> (colour, line width)
    "wall": ("#202020", 2.0),
    "obstacle": ("#606060", 1.5),
    "block": ("#d01010", 2.5),
    "marker": ("#3060d0", 1.0),
}


def _save(fig: Any, out: Path, stem: str) -> list[Path]:
    paths = [out / f"{stem}.png", out / f"{stem}.svg"]
    fig.savefig(paths[0], dpi=120)
    fig.savefig(paths[1])
    plt.close(fig)
    return paths


def boxplots(trials: Sequence[TrialRecord], out: Path, measure: str, stem: str) -> list[Path]:
    """One box-and-whisker panel per world for ``measure`` ("time_s" or "collisions")."""
    g = group(trials)
    worlds = list(dict.fromkeys(w for w, _ in g))
    if not worlds:
        return []
    fig, axes = plt.subplots(1, len(worlds), figsize=(3.2 * len(worlds), 3.6), squeeze=False)
    label = "time (s)" if measure == "time_s" else "collisions"
    for ax, world in zip(axes[0], worlds):
        ctrls = [c for (w, c) in g if w == world]
        data = [[float(getattr(t, measure)) for t in g[(world, c)]] for c in ctrls]
        ax.boxplot(data, whis=(0, 100), widths=0.5)  # whiskers at min and max, as the paper's
        ax.set_xticks(range(1, len(ctrls) + 1), [CONTROLLER_NAMES.get(c, c) for c in ctrls])
        ax.set_title(world)
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
    fig.suptitle(f"{label}: median, quartiles, minimum and maximum")
    fig.tight_layout()
    return _save(fig, out, stem)


def draw_map(ax: Any, world_map: dict[str, Any] | None) -> None:
    """Walls, obstacles, block and goal zone of a scenario; nothing if there is no map."""
    if not world_map:
        return
    for seg, kind in zip(world_map.get("segments_m", []), world_map.get("kinds", [])):
        color, lw = _KIND_STYLE.get(kind, ("#808080", 1.0))
        ax.plot([seg[0], seg[2]], [seg[1], seg[3]], color=color, lw=lw, solid_capstyle="round")
    zone = world_map.get("zone_m")
    if zone:
        x0, y0, x1, y1 = zone
        ax.add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, color="#40a040", alpha=0.25, lw=0))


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
