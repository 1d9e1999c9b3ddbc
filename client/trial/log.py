"""A trial's bookkeeping: steps, the subsampled trajectory and the path length.

The pose is the world's ground truth when the server has a world (its frame carries task
state), else the robot's odometry.
"""

from __future__ import annotations

import math

from ais.client.trial.spec import TRAJECTORY_EVERY_S


class TrialLog:
    """Counts steps, keeps one trajectory point every ``every_s`` and sums the path."""

    def __init__(self, every_s: float = TRAJECTORY_EVERY_S) -> None:
        self.every_s = float(every_s)
        self.steps = 0
        self.trajectory: list[tuple[float, float, float]] = []
        self.odometry_m = 0.0
        self._last: tuple[float, float] | None = None
        self._next_point = 0.0
        self.t = 0.0

    def step(self, t: float, x: float, y: float) -> None:
        """Record the step at trial time ``t`` [s] with the robot at (x, y) [m]."""
        self.steps += 1
        self.t = t
        if self._last is not None:
            self.odometry_m += math.hypot(x - self._last[0], y - self._last[1])
        self._last = (x, y)
        if t + 1e-9 >= self._next_point:
            self.trajectory.append((round(t, 6), float(x), float(y)))
            self._next_point += self.every_s

    def due(self, t: float) -> bool:
        """Whether the step at ``t`` [s] records a trajectory point (its pose is needed)."""
        return t + 1e-9 >= self._next_point

    def tick(self, t: float) -> None:
        """Record a step at ``t`` [s] that is not :meth:`due`, where the path is the server's
        (ground truth) so no pose is needed: the odometry sum is then not kept."""
        self.steps += 1
        self.t = t

    def close(self, t: float, last: tuple[float, float] | None = None) -> None:
        """End the trajectory at the trial's end time ``t`` [s]; ``last``: the robot's (x, y)
        [m] at the last step, if it was not recorded by :meth:`step`."""
        if last is not None:
            self._last = last
        if self.trajectory and self._last is not None and self.trajectory[-1][0] < round(t, 6):
            self.trajectory.append((round(t, 6), float(self._last[0]), float(self._last[1])))
