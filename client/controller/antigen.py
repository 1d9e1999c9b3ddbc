"""Antigen coding (Table 1): what the robot perceives, as one of eight codes.

Priority is collision, then obstacle, then target: antigens 6-8 (collision right/rear/left)
when the closest reading passes tau2, 3-5 (obstacle right/rear/left) when it passes tau1,
else 2 (target seen) or 1 (target unseen). The side is the group (right, rear, left) holding
the index of the closest reading: the maximum IR value on the e-puck, the minimum sonar range
on the Pioneer (section 4).
"""

from __future__ import annotations

from enum import IntEnum

import math
from operator import itemgetter

import numpy as np

from ais.client.controller.profile import DistanceSpec


class Antigen(IntEnum):
    """Table 1's system antigens; the network's column is ``value - 1``."""

    TARGET_UNSEEN = 1
    TARGET_SEEN = 2
    OBSTACLE_RIGHT = 3
    OBSTACLE_REAR = 4
    OBSTACLE_LEFT = 5
    COLLISION_RIGHT = 6
    COLLISION_REAR = 7
    COLLISION_LEFT = 8

    # The properties read the plain int value: they run several times a control step.
    @property
    def index(self) -> int:
        """Column of the paratope matrix and antigen field of the gene file (0-7)."""
        return self._value_ - 1

    @property
    def is_collision(self) -> bool:
        """Antigens 6-8."""
        return self._value_ >= 6

    @property
    def is_obstacle(self) -> bool:
        """Antigens 3-5."""
        return 3 <= self._value_ <= 5

    @property
    def danger(self) -> int:
        """0 free (1, 2), 1 obstacle (3-5), 2 collision (6-8): the priority order."""
        return DANGER[self._value_]


DANGER = (0, 0, 0, 1, 1, 1, 2, 2, 2)  # Antigen.danger by value, for loops that index it (2: a collision)
_COLLISION = (Antigen.COLLISION_RIGHT, Antigen.COLLISION_REAR, Antigen.COLLISION_LEFT)  # by side
_OBSTACLE = (Antigen.OBSTACLE_RIGHT, Antigen.OBSTACLE_REAR, Antigen.OBSTACLE_LEFT)

SIDES = ("right", "rear", "left")


class AntigenCoder:
    """``closest_reading`` and ``encode_antigen`` for one DistanceSpec, with what the spec fixes
    (the group order, each index's side, the thresholds) worked out once instead of every step."""

    def __init__(self, spec: DistanceSpec) -> None:
        self.spec = spec
        groups = (spec.right, spec.rear, spec.left)
        self._order = tuple(spec.right + spec.rear + spec.left)
        pick = itemgetter(*self._order)
        self._pick = pick if len(self._order) > 1 else (lambda values: (pick(values),))
        side: dict[int, int] = {}
        for k, group in enumerate(groups):
            for i in group:
                side.setdefault(i, k)  # the first group that holds it, as side_of
        # by position in the group order: the antigen of a collision or an obstacle there
        self._collision_at = tuple(_COLLISION[side[i]] for i in self._order)
        self._obstacle_at = tuple(_OBSTACLE[side[i]] for i in self._order)
        self._most = spec.closest == "max"
        self._count_needed = spec.count_needed
        self._collision = spec.collision_threshold
        self._obstacle = spec.obstacle_threshold

    def _values(self, readings: np.ndarray) -> list[float]:
        r = np.asarray(readings, dtype=float)
        if r.ndim != 1 or r.size < self._count_needed:
            self._refuse(r)
        return r.tolist()

    def _refuse(self, r: np.ndarray) -> None:
        spec = self.spec
        raise ValueError(
            f"distance readings: need at least {spec.count_needed} values for groups"
            f" right={spec.right} rear={spec.rear} left={spec.left}, got shape {r.shape}"
        )

    def _closest(self, values: list[float]) -> tuple[int, float]:
        """(position in the group order, value) of the closest reading."""
        picked = self._pick(values)
        # min and max keep the first of equals, and index finds that first one. A NaN is never
        # chosen over a number, except as the first item: then the loop that skips NaNs decides.
        best = max(picked) if self._most else min(picked)
        if best != best:
            index, best = _closest_loop(values, self._order, self._most)
            return self._order.index(index), best
        return picked.index(best), best

    def closest(self, readings: np.ndarray) -> tuple[int, float]:
        """``closest_reading(readings, spec)``."""
        k, value = self._closest(self._values(readings))
        return self._order[k], value

    def encode(self, readings: np.ndarray | tuple[float, ...], *, target_seen: bool) -> Antigen:
        """``encode_antigen(readings, spec, target_seen=...)``."""
        # _closest(_values(readings)), written out: this runs every control period
        if readings.__class__ is tuple:  # a Perception's: Python floats already
            values = readings
            if len(values) < self._count_needed:
                self._refuse(np.asarray(values, dtype=float))
        else:
            r = np.asarray(readings, dtype=float)
            if r.ndim != 1 or r.size < self._count_needed:
                self._refuse(r)
            values = r.tolist()
        picked = self._pick(values)
        if self._most:
            value = max(picked)
            if value != value:
                k, value = self._closest(values)
            else:
                k = picked.index(value)
            if value >= self._collision:
                return self._collision_at[k]
            if value >= self._obstacle:
                return self._obstacle_at[k]
        else:
            value = min(picked)
            if value != value:
                k, value = self._closest(values)
            else:
                k = picked.index(value)
            if value <= self._collision:
                return self._collision_at[k]
            if value <= self._obstacle:
                return self._obstacle_at[k]
        return Antigen.TARGET_SEEN if target_seen else Antigen.TARGET_UNSEEN


_CODERS: dict[int, AntigenCoder] = {}


def antigen_coder(spec: DistanceSpec) -> AntigenCoder:
    """The coder of ``spec``, kept while the spec is the same object (specs are frozen)."""
    coder = _CODERS.get(id(spec))
    if coder is None or coder.spec is not spec:
        if len(_CODERS) >= 64:  # profiles made by the hundred (calibration): keep the recent ones
            _CODERS.clear()
        coder = _CODERS[id(spec)] = AntigenCoder(spec)
    return coder


def _closest_loop(values: list[float], order: tuple[int, ...], most: bool) -> tuple[int, float]:
    none = -math.inf if most else math.inf
    best_i, best = order[0], none
    for i in order:
        v = values[i]
        if v != v:  # NaN
            v = none
        if (v > best) if most else (v < best):
            best_i, best = i, v
    return best_i, float(best)


def closest_reading(readings: np.ndarray, spec: DistanceSpec) -> tuple[int, float]:
    """Index and value of the closest reading among the grouped sensors (the first of equals,
    in group order; a NaN, no reading, is never the closest)."""
    return antigen_coder(spec).closest(readings)


def side_of(index: int, spec: DistanceSpec) -> int:
    """0 right, 1 rear, 2 left for a sensor index in one of the groups."""
    for side, group in enumerate((spec.right, spec.rear, spec.left)):
        if index in group:
            return side
    raise ValueError(f"sensor index {index} is in none of the groups right/rear/left")


def encode_antigen(readings: np.ndarray | tuple[float, ...], spec: DistanceSpec, *, target_seen: bool) -> Antigen:
    """Table 1's antigen for one set of distance readings and the blobfinder's verdict."""
    return antigen_coder(spec).encode(readings, target_seen=target_seen)
