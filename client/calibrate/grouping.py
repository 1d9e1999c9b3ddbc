"""Which of a target robot's range sensors count as right, rear and left: the paper's or by position.

Section 4 of the paper groups the e-puck's IR sensors 0-2 right, 3-4 rear, 5-7 left, and the
Pioneer's sonars 4-9 right, 10-13 rear, 0-3 and 14-15 left. On the round e-puck a sensor's
group is where it sits on the body (and where it looks). The paper's Pioneer grouping puts the
rear-flank sonars 8-9 and 14-15, which sit behind the axle, into right and left, so an obstacle
behind the robot's flank presents "obstacle right/left", which the genes (evolved on the
e-puck, where right and left lie ahead of the rear pair) often answer by reversing.

``group_by_position`` is the named alternative: every target sensor joins the group of the
source sensor whose position, seen from the robot's centre of rotation, has the nearest
bearing. For the Pioneer it gives right 4-7, rear 8-15, left 0-3. The paper's grouping stays the
default everywhere; this one is chosen by name (``aisc calibrate-transfer --grouping position``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from ais.proto.common import Pose2d

GROUPINGS = ("paper", "position")


def _bearing(p: Pose2d) -> float:
    """Bearing of a sensor's position from the centre [rad]; its heading if it sits at the centre."""
    if math.hypot(p.x, p.y) < 1e-6:
        return p.yaw
    return math.atan2(p.y, p.x)


def _gap(a: float, b: float) -> float:
    return abs(math.atan2(math.sin(a - b), math.cos(a - b)))


def group_by_position(source_poses: Sequence[Pose2d], source_groups: dict[str, Sequence[int]],
                      target_poses: Sequence[Pose2d]) -> dict[str, list[int]]:
    """{'right', 'rear', 'left'} -> target sensor indices, by nearest source position bearing.

    ``source_groups``: the source profile's groups (indices into ``source_poses``). Raises
    ValueError when a source group is empty or names a sensor the source does not have, or
    when the result leaves a group empty (the profile needs all three).
    """
    label: dict[int, str] = {}
    for name in ("right", "rear", "left"):
        idx = list(source_groups[name])
        if not idx:
            raise ValueError(f"source group {name!r} is empty")
        for i in idx:
            if not 0 <= i < len(source_poses):
                raise ValueError(f"source group {name!r}: sensor {i} not among the source's {len(source_poses)}")
            label[i] = name
    out: dict[str, list[int]] = {"right": [], "rear": [], "left": []}
    src = [(i, _bearing(source_poses[i])) for i in sorted(label)]
    for j, pose in enumerate(target_poses):
        b = _bearing(pose)
        nearest = min(src, key=lambda s: (_gap(b, s[1]), s[0]))[0]
        out[label[nearest]].append(j)
    empty = [k for k, v in out.items() if not v]
    if empty:
        raise ValueError(f"grouping by position leaves {', '.join(empty)} without a sensor")
    return out
