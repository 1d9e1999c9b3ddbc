"""The paper's published results, to print beside ours.

Transcribed from Whitbrook, Aickelin and Garibaldi, *Real-world transfer of evolved artificial
immune system behaviours between small and large scale robotic platforms*, section 6:
Table 3 ("Results of experiments using idiotypic and RL-only systems. F = % fail rate, IQR =
interquartile range, med = median") and Table 4 ("Mann-Whitney and A-test results for
differences between the idiotypic and RL-only control systems"). 30 trials per controller and
world; W1-W3 in Stage, W4 the real laboratory pen. The paper prints its p-values with three
decimals, so ".000" there means p < 0.0005; it is kept as 0.0 here.
"""

from __future__ import annotations

from dataclasses import dataclass

SOURCE = "Whitbrook, Aickelin & Garibaldi, Tables 3 and 4"


@dataclass(frozen=True)
class PaperRow3:
    """One controller in one world of Table 3."""

    time_median_s: float
    time_iqr_s: float
    collisions_median: float
    collisions_iqr: float
    fail_percent: float


@dataclass(frozen=True)
class PaperRow4:
    """One world of Table 4 (A > 0.5: the idiotypic robots did better)."""

    p_time: float
    p_collisions: float
    a_time: float
    a_collisions: float


# Table 3: (world, controller) -> row.
TABLE3: dict[tuple[str, str], PaperRow3] = {
    ("W1", "idiotypic"): PaperRow3(148, 109, 1.0, 2.0, 0),
    ("W1", "rl"): PaperRow3(180, 277, 2.0, 2.0, 17),
    ("W2", "idiotypic"): PaperRow3(299, 120, 2.0, 2.0, 0),
    ("W2", "rl"): PaperRow3(469, 363, 2.5, 6.0, 17),
    ("W3", "idiotypic"): PaperRow3(117, 173, 1.0, 1.0, 0),
    ("W3", "rl"): PaperRow3(361, 475, 1.0, 2.0, 7),
    ("W4", "idiotypic"): PaperRow3(174, 81, 2.0, 4.0, 0),
    ("W4", "rl"): PaperRow3(236, 555, 6.0, 9.0, 4),
}

# Table 4: world -> row.
TABLE4: dict[str, PaperRow4] = {
    "W1": PaperRow4(0.016, 0.090, 0.68, 0.63),
    "W2": PaperRow4(0.000, 0.067, 0.79, 0.64),
    "W3": PaperRow4(0.000, 0.146, 0.77, 0.61),
    "W4": PaperRow4(0.005, 0.000, 0.71, 0.78),
}
