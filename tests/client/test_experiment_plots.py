"""The report's figures: every trial as a point, failures at the time limit marked, the paper's
medians beside ours, n per box, a title that fits a single world, 200 dpi; Figure 7's legend
names the target block (drawn with matplotlib on the Agg backend, inspected as drawn)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

from ais.client.experiment import paper, plots
from ais.client.experiment.store import TrialRecord
from ais.drivers.base import RobotSpec
from ais.drivers.description import resolve_robot
from ais.drivers.sim.driver import SimDriver


def _trial(world: str, ctrl: str, pair: int, time_s: float, completed: bool, collisions: int) -> TrialRecord:
    return TrialRecord(experiment="x", world=world, controller=ctrl, pair=pair, robot="pioneer", world_seed=pair,
                       controller_seed=pair, genes_digest="g", params_digest="p", status="ok", version="0",
                       completed=completed, time_s=time_s, run_time_s=time_s, time_limit_s=900.0,
                       collisions=collisions, trajectory=[(0.0, 1.0, 1.0), (time_s, 2.0, 3.0)])


TRIALS = [_trial("W2", "idiotypic", 0, 210.0, True, 1), _trial("W2", "idiotypic", 1, 340.0, True, 3),
          _trial("W2", "idiotypic", 2, 280.0, True, 0), _trial("W2", "rl", 0, 900.0, False, 5),
          _trial("W2", "rl", 1, 455.0, True, 2), _trial("W2", "rl", 2, 610.0, True, 4)]


def _points(ax) -> list[tuple[str, np.ndarray]]:
    return [(c.get_label(), np.asarray(c.get_offsets())) for c in ax.collections]


def test_box_plot_shows_every_trial_failures_paper_medians_and_n() -> None:
    fig = plots.boxplot_figure(TRIALS, "time_s")
    (ax,) = fig.axes
    pts = _points(ax)
    trials = np.concatenate([p for label, p in pts if label == "_trial"])
    failed = np.concatenate([p for label, p in pts if label == "_failed"])
    assert sorted(trials[:, 1]) == [210.0, 280.0, 340.0, 455.0, 610.0]
    assert failed[:, 1].tolist() == [900.0] and abs(failed[0, 0] - 2) < 0.2  # the RL-only failure, at its box
    medians = sorted(p[0, 1] for label, p in pts if label == "_paper")
    assert medians == [paper.TABLE3[("W2", "idiotypic")].time_median_s, paper.TABLE3[("W2", "rl")].time_median_s]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["idiotypic\nn = 3", "RL-only\nn = 3"]
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert {"one trial", "failed (time limit)", "paper's median (Table 3)"} <= set(legend)
    # The title fits the figure with one world (it was cut off at 3.2 inches).
    fig.canvas.draw()
    box = fig._suptitle.get_window_extent()
    width, _ = fig.canvas.get_width_height()
    assert box.x0 >= 0 and box.x1 <= width
    collisions = plots.boxplot_figure(TRIALS, "collisions")
    assert sorted(p[0, 1] for label, p in _points(collisions.axes[0]) if label == "_paper") == [
        paper.TABLE3[("W2", "idiotypic")].collisions_median, paper.TABLE3[("W2", "rl")].collisions_median]


def test_saved_at_200_dpi(tmp_path: Path) -> None:
    png, svg = plots.boxplots(TRIALS, tmp_path, "time_s", "fig9_time")
    fig = plots.boxplot_figure(TRIALS, "time_s")
    w_in, h_in = fig.get_size_inches()
    img = mpimg.imread(png)
    assert img.shape[:2] == (round(h_in * 200), round(w_in * 200))
    assert svg.read_bytes()[:200].count(b"<") > 0


def test_figure7_legend_names_the_target_block_and_the_goal(tmp_path: Path) -> None:
    world = SimDriver().open([RobotSpec("pioneer", resolve_robot("pioneer"))], world="W3")
    try:
        wmap = world.world_map().model_dump(mode="json")
    finally:
        world.close()
    assert "block" in wmap["kinds"]
    pair = (_trial("W3", "idiotypic", 0, 120.0, True, 1), _trial("W3", "rl", 0, 900.0, False, 2))
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    plots.draw_map(ax, wmap)
    ax.plot([0], [0], label="start")
    labels = [t.get_text() for t in ax.legend().get_texts()]
    assert "target block" in labels and "start" in labels and "wall" not in labels
    plt.close(fig)
    assert len(plots.trajectories(pair, wmap, tmp_path, "fig7")) == 2
