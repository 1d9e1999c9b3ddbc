"""aisc evolve's progress: bars count generations (not evaluations), and say "converged" only
when the convergence criterion stopped a population, not the generation cap."""

from __future__ import annotations

import pytest

from ais.client.ga.cli import _Bars
from ais.client.ga.evolve import Progress


def _ev(pop: int, gen: int, evaluated: int, stopped_by: str | None = None) -> Progress:
    return Progress(pop=pop, generation=gen, evaluated=evaluated, size=10, best_cost=123.4,
                    converged=stopped_by is not None, stopped_by=stopped_by)


def test_bars_count_generations_and_name_why_a_population_stopped() -> None:
    bars = _Bars(2, cap=10, size=10, enabled=True)
    try:
        bars(_ev(0, 3, 5))
        t0 = bars._progress.tasks[0]
        assert t0.total == 10 and t0.completed == pytest.approx(3.5)
        assert t0.fields["gens"] == "3/10 generations (5/10)" and "converged" not in t0.description
        bars(_ev(0, 10, 0, "cap"))
        t0 = bars._progress.tasks[0]
        assert t0.completed == 10 and "stopped at the generation cap" in t0.description
        assert "converged" not in t0.description
        bars(_ev(1, 6, 0, "complete"))
        t1 = bars._progress.tasks[1]
        assert t1.completed == 10 and t1.description.endswith("converged") and t1.fields["gens"] == "6/10 generations"
    finally:
        bars.close()


def test_lines_without_a_terminal_say_the_same(capsys: pytest.CaptureFixture[str]) -> None:
    bars = _Bars(1, cap=10, size=10, enabled=False)
    bars(_ev(0, 10, 0, "cap"))
    bars(_ev(0, 4, 3))  # mid-generation: no line
    err = capsys.readouterr().err
    assert err.strip() == "population 1: generation 10 done, best t + c = 123.4, stopped at the generation cap"
