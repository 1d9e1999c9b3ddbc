"""Equation (1): the relative fitness of a solution set from its task time and collisions.

The paper prints ``mu_i = 1/(t_i + rho c_i) * (sum_k (t_k + rho c_k))^-1`` and calls it a
*relative* fitness used for roulette-wheel selection and for weighting the paratope matrix.
Read literally the values do not sum to one and shrink with the square of the task time; the
reading that makes them relative (and a roulette wheel) is the normalised inverse cost

    mu_i = (t_i + rho c_i)^-1 / sum_k (t_k + rho c_k)^-1,

which keeps the paper's ordering (lower cost, higher fitness) and sums to 1. This module
implements that reading; docs/controller.md says why.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

RHO_LTL = 1.0  # weight of collisions in the GA (section 3.2)
RHO_STL = 8.0  # weight of collisions when seeding the immune network (section 3.3)


def task_cost(time_s: float, collisions: float, rho: float) -> float:
    """t + rho c: the cost of one task run (time [s] plus weighted collisions)."""
    return float(time_s) + float(rho) * float(collisions)


def relative_fitness(times_s: Sequence[float], collisions: Sequence[float], *, rho: float,
                     form: str = "normalised") -> np.ndarray:
    """Equation (1): per set, the share of the inverse task cost; the values sum to 1.

    ``form="printed"`` is the equation as typeset instead, (t_i + rho c_i)^-1 (sum_k (t_k +
    rho c_k))^-1 (same order, does not sum to 1). Raises ValueError if the lists differ in
    length, are empty, or a cost is not positive.
    """
    if form not in ("normalised", "printed"):
        raise ValueError(f"relative_fitness: form {form!r}: 'normalised' or 'printed'")
    t = np.asarray(times_s, dtype=float)
    c = np.asarray(collisions, dtype=float)
    if t.shape != c.shape or t.ndim != 1 or t.size == 0:
        raise ValueError(f"relative_fitness: need two equal non-empty lists, got {t.shape} and {c.shape}")
    if rho < 0:
        raise ValueError(f"relative_fitness: rho must be >= 0, got {rho}")
    if np.any(t < 0) or np.any(c < 0):
        raise ValueError(f"relative_fitness: times and collisions must be >= 0, got {t.tolist()} {c.tolist()}")
    cost = t + rho * c
    if np.any(cost <= 0):
        bad = int(np.flatnonzero(cost <= 0)[0])
        raise ValueError(f"relative_fitness: set {bad + 1} has cost t + rho c = {cost[bad]}, must be > 0")
    inv = 1.0 / cost
    return inv / cost.sum() if form == "printed" else inv / inv.sum()
