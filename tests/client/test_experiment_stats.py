"""The paper's statistics and tables against hand-computed cases."""

from __future__ import annotations

import csv
import io
import math

import pytest

from ais.client.experiment import paper
from ais.client.experiment.stats import (
    a_idiotypic_better,
    effect_size,
    fail_percent,
    mann_whitney_p,
    mean_sd,
    median_iqr,
    shapiro_wilk,
    vargha_delaney_a,
)
from ais.client.experiment.store import TrialRecord
from ais.client.experiment.tables import (
    difference_rate_table,
    shapiro_table,
    table3,
    table3_md,
    table4,
    table4_md,
    to_csv,
)


def test_a_from_rank_sums_by_hand() -> None:
    # x = 1, 2, 3 and y = 2, 4 ranked together: 1 -> 1, the two 2s -> 2.5, 3 -> 4, 4 -> 5.
    # R1 = 1 + 2.5 + 4 = 7.5, m = 3, n = 2: A = (7.5 / 3 - 4 / 2) / 2 = 0.25.
    assert vargha_delaney_a([1, 2, 3], [2, 4]) == pytest.approx(0.25)
    # The same as P(X > Y) + 0.5 P(X = Y) over the 6 pairs: one greater, one tie -> 1.5 / 6.
    assert vargha_delaney_a([2, 4], [1, 2, 3]) == pytest.approx(0.75)  # the mirror


def test_a_equal_and_separated_samples() -> None:
    assert vargha_delaney_a([5, 5, 5], [5, 5]) == pytest.approx(0.5)
    assert vargha_delaney_a([1, 2, 3], [1, 2, 3]) == pytest.approx(0.5)
    assert vargha_delaney_a([10, 11, 12], [1, 2]) == pytest.approx(1.0)
    assert vargha_delaney_a([1, 2], [10, 11, 12]) == pytest.approx(0.0)
    with pytest.raises(ValueError, match="both samples"):
        vargha_delaney_a([], [1.0])


def test_a_orientation_lower_is_better_for_the_idiotypic_robot() -> None:
    # Idiotypic trials all faster than RL-only ones: the idiotypic robot did better, A = 1.
    assert a_idiotypic_better(idiotypic=[100, 120], rl=[200, 300, 900]) == pytest.approx(1.0)
    assert a_idiotypic_better(idiotypic=[200, 300, 900], rl=[100, 120]) == pytest.approx(0.0)


@pytest.mark.parametrize("a, label", [(0.5, "negligible"), (0.55, "negligible"), (0.56, "small"),
                                      (0.44, "small"), (0.64, "medium"), (0.36, "medium"),
                                      (0.71, "large"), (0.29, "large"), (1.0, "large")])
def test_effect_size_cut_offs(a: float, label: str) -> None:
    assert effect_size(a) == label


def test_mann_whitney_exact_by_hand() -> None:
    # Fully separated 3 vs 3, no ties: U = 0, and only 1 of the C(6, 3) = 20 orderings is as
    # extreme on each side, so the exact two-sided p = 2 / 20.
    assert mann_whitney_p([1, 2, 3], [4, 5, 6]) == pytest.approx(0.1)
    assert mann_whitney_p([0, 0, 0], [0, 0]) == 1.0  # one value everywhere: no difference
    assert math.isnan(mann_whitney_p([], [1.0]))


def test_shapiro_wilk_cases() -> None:
    assert shapiro_wilk([1.0, 2.0]).note == "fewer than 3 values" and shapiro_wilk([1.0, 2.0]).normal is None
    assert shapiro_wilk([3.0] * 5).note == "all values equal"
    bimodal = [0.0] * 15 + [900.0] * 15  # like times of trials that either finish at once or fail
    r = shapiro_wilk(bimodal)
    assert r.n == 30 and r.p < 0.05 and r.normal is False
    spread = [-1.5, -1.0, -0.6, -0.3, 0.0, 0.3, 0.6, 1.0, 1.5]
    assert shapiro_wilk(spread).normal is True


def test_median_iqr_fail_mean() -> None:
    # numpy's linear quartiles of 1, 2, 3, 4: q1 = 1.75, q3 = 3.25.
    assert median_iqr([4, 1, 3, 2]) == pytest.approx((2.5, 1.5))
    assert fail_percent([True, False, True, True]) == pytest.approx(25.0)
    m, s = mean_sd([0.2, 0.4])
    assert m == pytest.approx(0.3) and s == pytest.approx(math.sqrt(0.02))


def _rec(world: str, ctrl: str, pair: int, t: float, c: int, done: bool = True, e: float = 0.0,
         status: str = "ok", contacts: int | None = None) -> TrialRecord:
    return TrialRecord(experiment="x", world=world, controller=ctrl, pair=pair, robot="pioneer", world_seed=pair,
                       controller_seed=pair, genes_digest="g", params_digest="", status=status, version="t",
                       completed=done, time_s=t, collisions=c, idiotypic_difference_rate=e, selections=10,
                       contacts=2 * c + 1 if contacts is None else contacts)


@pytest.fixture
def hand_trials() -> list[TrialRecord]:
    return [
        _rec("W1", "idiotypic", 0, 100, 0, e=0.7), _rec("W1", "idiotypic", 1, 120, 1, e=0.8),
        _rec("W1", "idiotypic", 2, 140, 2, e=0.9),
        _rec("W1", "rl", 0, 200, 1), _rec("W1", "rl", 1, 900, 3, done=False), _rec("W1", "rl", 2, 300, 2),
        _rec("W1", "rl", 3, 0, 0, status="error"),  # errors never enter the statistics
        _rec("Q", "idiotypic", 0, 50, 0),  # a world the paper does not have, one controller only
    ]


def test_table3_by_hand(hand_trials: list[TrialRecord]) -> None:
    rows = {(r["world"], r["controller"]): r for r in table3(hand_trials)}
    i, r = rows[("W1", "idiotypic")], rows[("W1", "rl")]
    assert (i["n"], i["time_median_s"], i["time_iqr_s"]) == (3, 120.0, 20.0)  # q1 110, q3 130
    assert (i["collisions_median"], i["collisions_iqr"], i["fail_percent"]) == (1.0, 1.0, 0.0)
    assert (r["n"], r["time_median_s"], r["time_iqr_s"]) == (3, 300.0, 350.0)  # sorted 200 300 900: 250, 600
    assert r["fail_percent"] == pytest.approx(100 / 3)
    assert (i["paper_time_median_s"], r["paper_time_iqr_s"], r["paper_fail_percent"]) == (148, 277, 17)
    assert rows[("Q", "idiotypic")]["paper_time_median_s"] is None
    md = table3_md(table3(hand_trials))
    assert (i["contacts_median"], i["contacts_iqr"]) == (3.0, 2.0)  # contacts 1 3 5
    assert "| W1 | idiotypic | ours | 3 | 120.0 | 20.0 | 1.0 | 1.0 | 3.0 | 2.0 | 0 |" in md
    assert "|  |  | paper | 30 | 148 | 109 | 1.0 | 2.0 |  |  | 0 |" in md
    assert "| W1 | RL-only | ours | 3 | 300.0 | 350.0 | 2.0 | 1.0 | 5.0 | 2.0 | 33 |" in md
    # A server that counts no contacts (-1) leaves the column empty rather than wrong.
    none = table3([_rec("W1", "rl", k, 100, 1, contacts=-1) for k in range(3)])
    assert none[0]["contacts_median"] is None


def test_table4_by_hand(hand_trials: list[TrialRecord]) -> None:
    rows = table4(hand_trials)
    assert [r["world"] for r in rows] == ["W1"]  # Q has no RL-only sample
    r = rows[0]
    assert r["a_time"] == pytest.approx(1.0)  # every RL-only time above every idiotypic one
    # collisions RL 1, 3, 2 against idiotypic 0, 1, 2: over the 9 pairs RL is greater 6 times
    # and equal twice -> (6 + 0.5 * 2) / 9
    assert r["a_collisions"] == pytest.approx(7 / 9)
    assert r["p_time"] == pytest.approx(0.1)  # exact, as by hand above
    assert 0 < r["p_collisions"] <= 1
    # contacts (2c + 1): RL 3, 7, 5 against idiotypic 1, 3, 5: greater 6 times, equal twice
    assert r["a_contacts"] == pytest.approx(7 / 9) and 0 < r["p_contacts"] <= 1
    # a server that counts no contacts (-1): no A or p for them, and the rest of the row stands
    blind = table4([_rec("W1", c, k, 100 + k, 1, contacts=-1) for c in ("idiotypic", "rl") for k in range(3)])
    assert blind[0]["a_contacts"] is None and blind[0]["p_contacts"] is None and blind[0]["a_time"] == 0.5
    assert (r["effect_time"], r["effect_collisions"]) == ("large", "large")
    assert (r["paper_p_time"], r["paper_a_time"], r["paper_a_collisions"]) == (0.016, 0.68, 0.63)
    md = table4_md(rows)
    assert "| W1 | ours | 3 / 3 | 0.100 |" in md and "1.00 (large)" in md and "0.78 (large)" in md
    parsed = list(csv.DictReader(io.StringIO(to_csv(rows))))
    assert float(parsed[0]["a_collisions"]) == pytest.approx(7 / 9) and parsed[0]["paper_p_time"] == "0.016"


def test_shapiro_and_difference_rate_tables(hand_trials: list[TrialRecord]) -> None:
    sw = {(r["world"], r["controller"], r["measure"]): r for r in shapiro_table(hand_trials)}
    assert sw[("W1", "idiotypic", "time_s")]["n"] == 3 and sw[("Q", "idiotypic", "time_s")]["note"]
    dr = {(r["world"], r["controller"]): r for r in difference_rate_table(hand_trials)}
    assert dr[("W1", "idiotypic")]["e_mean"] == pytest.approx(0.8)
    assert dr[("W1", "idiotypic")]["e_sd"] == pytest.approx(0.1)


def test_paper_tables_are_the_published_values() -> None:
    # Spot checks against Table 3 and Table 4 of the paper, and their shape.
    assert set(paper.TABLE4) == {"W1", "W2", "W3", "W4"} and len(paper.TABLE3) == 8
    assert paper.TABLE3[("W2", "rl")] == paper.PaperRow3(469, 363, 2.5, 6.0, 17)
    assert paper.TABLE3[("W4", "rl")].fail_percent == 4 and paper.TABLE3[("W3", "rl")].fail_percent == 7
    assert paper.TABLE4["W4"] == paper.PaperRow4(0.005, 0.000, 0.71, 0.78)
    assert all(r.fail_percent == 0 for (w, c), r in paper.TABLE3.items() if c == "idiotypic")
