"""The paper's statistics (section 6): medians and IQR, fail %, Shapiro-Wilk, Mann-Whitney U, A.

Orientation of A, as the paper reads it (Table 4, "A > 0.5 means the idiotypic robot did
better"): for a measure where lower is better (task time, collisions),
``a_idiotypic_better(idio, rl) = A(rl, idio) = P(RL > idiotypic) + 0.5 P(RL = idiotypic)``,
the probability that a random RL-only trial took longer (or collided more) than a random
idiotypic one. So 0.5 is no effect, above 0.5 favours the idiotypic controller and below 0.5
favours RL-only. Effect sizes use Vargha and Delaney's cut-offs (A. Vargha and H. D. Delaney,
"A critique and improvement of the CL common language effect size statistics of McGraw and
Wong", J. Educational and Behavioral Statistics 25(2), 2000): 0.56 small, 0.64 medium, 0.71
large, mirrored below 0.5.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats as sps

ALPHA = 0.05  # the paper's significance level


def vargha_delaney_a(x: Sequence[float], y: Sequence[float]) -> float:
    """Vargha-Delaney A of ``x`` against ``y`` from the rank sum of ``x``.

    A = (R1/m - (m + 1)/2) / n, with R1 the sum of the ranks of the m values of ``x`` ranked
    together with the n values of ``y`` (ties get their average rank); it equals
    P(X > Y) + 0.5 P(X = Y).
    """
    xa, ya = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    m, n = len(xa), len(ya)
    if m == 0 or n == 0:
        raise ValueError(f"A-test: both samples need values (got {m} and {n})")
    ranks = sps.rankdata(np.concatenate([xa, ya]))  # average ranks for ties
    r1 = float(ranks[:m].sum())
    return (r1 / m - (m + 1) / 2.0) / n


def a_idiotypic_better(idiotypic: Sequence[float], rl: Sequence[float]) -> float:
    """A for a lower-is-better measure, oriented so that > 0.5 means idiotypic did better."""
    return vargha_delaney_a(rl, idiotypic)


def effect_size(a: float) -> str:
    """Vargha and Delaney's magnitude of an A value: negligible, small, medium or large."""
    if math.isnan(a):
        return "n/a"
    d = round(abs(a - 0.5), 9)  # 0.71 - 0.5 is 0.20999... in floating point
    if d >= 0.21:
        return "large"
    if d >= 0.14:
        return "medium"
    if d >= 0.06:
        return "small"
    return "negligible"


def mann_whitney_p(x: Sequence[float], y: Sequence[float]) -> float:
    """Two-tailed Mann-Whitney U p-value (scipy's exact or tie-corrected normal method).

    Two samples made of one and the same value are not different: p = 1.
    """
    xa, ya = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if len(xa) == 0 or len(ya) == 0:
        return math.nan
    pooled = np.concatenate([xa, ya])
    if np.all(pooled == pooled[0]):
        return 1.0
    return float(sps.mannwhitneyu(xa, ya, alternative="two-sided").pvalue)


@dataclass(frozen=True)
class Normality:
    """Shapiro-Wilk on one sample: W, p, and whether normality is rejected at ALPHA."""

    n: int
    w: float
    p: float
    note: str = ""  # why there is no test (too few values, all equal)

    @property
    def normal(self) -> bool | None:
        """False if rejected at ALPHA, True if not, None if untestable."""
        return None if math.isnan(self.p) else bool(self.p >= ALPHA)


def shapiro_wilk(x: Sequence[float]) -> Normality:
    """Shapiro-Wilk (scipy); fewer than 3 values or a constant sample cannot be tested."""
    xa = np.asarray(x, dtype=float)
    if len(xa) < 3:
        return Normality(len(xa), math.nan, math.nan, "fewer than 3 values")
    if np.all(xa == xa[0]):
        return Normality(len(xa), math.nan, math.nan, "all values equal")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy warns above n = 5000 only; the p is still given
        res = sps.shapiro(xa)
    return Normality(len(xa), float(res.statistic), float(res.pvalue))


def median_iqr(x: Sequence[float]) -> tuple[float, float]:
    """Median and interquartile range (numpy's linear-interpolation quartiles)."""
    xa = np.asarray(x, dtype=float)
    if len(xa) == 0:
        return math.nan, math.nan
    q1, med, q3 = np.percentile(xa, [25, 50, 75])
    return float(med), float(q3 - q1)


def fail_percent(completed: Sequence[bool]) -> float:
    """Share of trials that did not complete their task, in %."""
    c = np.asarray(completed, dtype=bool)
    return math.nan if len(c) == 0 else float(100.0 * np.count_nonzero(~c) / len(c))


def mean_sd(x: Sequence[float]) -> tuple[float, float]:
    """Mean and sample standard deviation (ddof 1; nan for fewer than 2 values)."""
    xa = np.asarray(x, dtype=float)
    if len(xa) == 0:
        return math.nan, math.nan
    return float(xa.mean()), float(xa.std(ddof=1)) if len(xa) > 1 else math.nan
