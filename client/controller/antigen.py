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

    @property
    def index(self) -> int:
        """Column of the paratope matrix and antigen field of the gene file (0-7)."""
        return int(self) - 1

    @property
    def is_collision(self) -> bool:
        """Antigens 6-8."""
        return self >= Antigen.COLLISION_RIGHT

    @property
    def is_obstacle(self) -> bool:
        """Antigens 3-5."""
        return Antigen.OBSTACLE_RIGHT <= self <= Antigen.OBSTACLE_LEFT

    @property
    def danger(self) -> int:
        """0 free (1, 2), 1 obstacle (3-5), 2 collision (6-8): the priority order."""
        return 2 if self.is_collision else 1 if self.is_obstacle else 0


SIDES = ("right", "rear", "left")


def closest_reading(readings: np.ndarray, spec: DistanceSpec) -> tuple[int, float]:
    """Index and value of the closest reading among the grouped sensors (the first of equals,
    in group order; a NaN, no reading, is never the closest)."""
    r = np.asarray(readings, dtype=float)
    if r.ndim != 1 or r.size < spec.count_needed:
        raise ValueError(
            f"distance readings: need at least {spec.count_needed} values for groups"
            f" right={spec.right} rear={spec.rear} left={spec.left}, got shape {r.shape}"
        )
    # Plain Python: on 8 or 16 readings a numpy pipeline costs 4x this loop (once a step).
    values = r.tolist()
    order = spec.right + spec.rear + spec.left
    most = spec.closest == "max"
    none = -math.inf if most else math.inf
    best_i, best = order[0], none
    for i in order:
        v = values[i]
        if v != v:  # NaN
            v = none
        if (v > best) if most else (v < best):
            best_i, best = i, v
    return best_i, float(best)


def side_of(index: int, spec: DistanceSpec) -> int:
    """0 right, 1 rear, 2 left for a sensor index in one of the groups."""
    for side, group in enumerate((spec.right, spec.rear, spec.left)):
        if index in group:
            return side
    raise ValueError(f"sensor index {index} is in none of the groups right/rear/left")


def _passes(value: float, threshold: float, closest: str) -> bool:
    return value >= threshold if closest == "max" else value <= threshold


def encode_antigen(readings: np.ndarray, spec: DistanceSpec, *, target_seen: bool) -> Antigen:
    """Table 1's antigen for one set of distance readings and the blobfinder's verdict."""
    index, value = closest_reading(readings, spec)
    side = side_of(index, spec)
    if _passes(value, spec.collision_threshold, spec.closest):
        return Antigen(Antigen.COLLISION_RIGHT + side)
    if _passes(value, spec.obstacle_threshold, spec.closest):
        return Antigen(Antigen.OBSTACLE_RIGHT + side)
    return Antigen.TARGET_SEEN if target_seen else Antigen.TARGET_UNSEEN
