"""An IR sensor's lookup table (distance -> raw counts) both ways, from a robot description.

The table is the one the simulated e-puck reads (``[[rangers]] lookup`` in the robot file,
Webots' E-puck.proto values): raw falls as distance grows, linear between rows. Forward, it
gives the noise-free reading at a distance (beyond the last row, the last row's reading, as
the simulator does); inverted, it turns a real sensor's counts into a range, clipped to the
array's [min_range_m, max_range_m] (a reading at or below the last row's is "nothing seen").
"""

from __future__ import annotations

import numpy as np

from ais.drivers.description import RangerSpec


def _table(spec: RangerSpec) -> tuple[np.ndarray, np.ndarray]:
    if spec.model != "ir_table" or not spec.lookup:
        raise ValueError(f"ranger {spec.interface}:{spec.index} has no IR lookup table (model {spec.model!r})")
    d = np.array([p.distance_m for p in spec.lookup], dtype=np.float64)
    raw = np.array([p.raw for p in spec.lookup], dtype=np.float64)
    return d, raw


def raw_from_distance(spec: RangerSpec, distance_m: np.ndarray) -> np.ndarray:
    """The table's reading at each distance [m] (no noise)."""
    d, raw = _table(spec)
    return np.interp(np.asarray(distance_m, dtype=np.float64), d, raw)


def distance_from_raw(spec: RangerSpec, raw_counts: np.ndarray) -> np.ndarray:
    """The range [m] each raw reading stands for: the table inverted, clipped to the array's range."""
    d, raw = _table(spec)
    if np.any(np.diff(raw) >= 0):
        raise ValueError(f"ranger {spec.interface}:{spec.index}: lookup raw values must fall with distance to invert")
    r = np.asarray(raw_counts, dtype=np.float64)
    dist = np.interp(r, raw[::-1], d[::-1])  # above the first row: 0; below the last: its distance
    dist = np.where(r <= raw[-1], spec.max_range_m, dist)
    return np.clip(dist, spec.min_range_m, spec.max_range_m)
