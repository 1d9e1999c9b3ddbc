"""The behaviour encoding the GA works on: attribute columns, their limits, random behaviours.

Inside the GA a robot's genome is a plain ``(8, 7)`` int64 array, one row per antigen
(antigen 1..8 -> row 0..7) and one column per attribute ``T, S, F, A, D, Rf, Ra``; the final
reinforcement scores sit beside it in an ``(8,)`` float array. The genetic file (written by
:mod:`ais.client.controller.genes`) is produced from these arrays only at the very end.

Limits (inclusive, enforced after every operator; see docs/evolution.md):

====  ===========================================  =========
T     behaviour type (Table 1)                     1 .. 6
S     wheel speed [psi/s], psi = 0.00683 rad       200 .. 900
F     frequency of turn [% of time]                0 .. 100
A     angle of turn [% reduction of one wheel]     0 .. 100
D     direction of turn (1 = left, 2 = right)      1 .. 2
Rf    frequency of right turn [% of turning time]  0 .. 100
Ra    angle of right turn [% reduction, right]     0 .. 100
====  ===========================================  =========

S stops at 900 psi/s because the e-puck's motors top out at 1000 steps/s = 6.28 rad/s
= 919 psi/s; it starts at 200 psi/s (1.37 rad/s, 2.8 cm/s) so that no behaviour crawls.
"""

from __future__ import annotations

import numpy as np

from ais.client.controller.params import AttributeLimits

N_ANTIGENS = 8
ATTRIBUTES = ("T", "S", "F", "A", "D", "Rf", "Ra")
N_ATTRIBUTES = len(ATTRIBUTES)
COL = {name: i for i, name in enumerate(ATTRIBUTES)}
# Attributes crossover and mutation act on: T is fixed within a crossover (same type) and only
# complete replacement changes it.
TRAIT_COLS = (COL["S"], COL["F"], COL["A"], COL["D"], COL["Rf"], COL["Ra"])


DEFAULT_LIMITS = AttributeLimits()


def random_behaviour(rng: np.random.Generator, limits: AttributeLimits = DEFAULT_LIMITS) -> np.ndarray:
    """A new random behaviour: every attribute uniform over its inclusive limits, ``(7,)``."""
    lo, hi = limits.arrays()
    return rng.integers(lo, hi + 1, dtype=np.int64)


def random_genome(rng: np.random.Generator, limits: AttributeLimits = DEFAULT_LIMITS) -> np.ndarray:
    """A robot with one random behaviour per antigen, ``(8, 7)``."""
    lo, hi = limits.arrays()
    return rng.integers(lo, hi + 1, size=(N_ANTIGENS, N_ATTRIBUTES), dtype=np.int64)


def clip_behaviour(b: np.ndarray, limits: AttributeLimits = DEFAULT_LIMITS) -> np.ndarray:
    """Clip a behaviour (or a stack of them, last axis = attributes) into the limits."""
    lo, hi = limits.arrays()
    return np.clip(b, lo, hi).astype(np.int64)


def check_genome(g: np.ndarray, limits: AttributeLimits = DEFAULT_LIMITS, *, where: str = "genome") -> None:
    """Raise ValueError naming the antigen and attribute of the first value off its limits."""
    if g.shape != (N_ANTIGENS, N_ATTRIBUTES):
        raise ValueError(f"{where}: shape {g.shape}, expected ({N_ANTIGENS}, {N_ATTRIBUTES})")
    lo, hi = limits.arrays()
    bad = np.argwhere((g < lo) | (g > hi))
    if len(bad):
        row, col = bad[0]
        name = ATTRIBUTES[col]
        raise ValueError(
            f"{where}: antigen {row + 1} attribute {name} = {g[row, col]} outside {getattr(limits, name)}"
        )
