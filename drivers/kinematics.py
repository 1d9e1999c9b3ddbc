"""Planar-base arithmetic every driver shares: a set-point bounded by the drive, a yaw wrapped.

:func:`clamp_setpoint` is the driver side of the contract ``Position2dCmd`` states: a driver
clamps ``vx`` and ``va`` to the bounds of the robot file's ``[drive]`` and applies the
command. A non-finite set-point never reaches it over the wire (the message's ``Finite``
fields refuse it when it is decoded); one made in this process without validation
(``model_construct``, a tool calling a link directly) is refused here, the one other place
that checks, so no NaN ever reaches a motor or the physics.
"""

from __future__ import annotations

import math


def clamp_setpoint(v_mps: float, w_radps: float, max_v_mps: float = math.inf, max_w_radps: float = math.inf,
                   *, who: str) -> tuple[float, float]:
    """(v, w) bounded to +-``max_v_mps`` and +-``max_w_radps``; ValueError naming ``who`` (the
    driver or the device) if either is not finite. Without bounds it only checks."""
    if not (math.isfinite(v_mps) and math.isfinite(w_radps)):
        raise ValueError(f"{who} set-point ({v_mps}, {w_radps}): must be finite")
    return min(max(float(v_mps), -max_v_mps), max_v_mps), min(max(float(w_radps), -max_w_radps), max_w_radps)


def normalize_angle(a: float) -> float:
    """Wrap an angle [rad] into (-pi, pi]."""
    a = math.fmod(a + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi
