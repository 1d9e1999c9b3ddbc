"""Start poses a robot can stand on: not inside an obstacle, not closer to anything solid than
the robot's radius. Checked when a world is built for its robots (the radius is the robot's),
so the error names the world file, its ``starts`` entry and what is in the way.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ais.drivers.sim.layout import Layout
from ais.drivers.sim.placement import inside_convex, point_segment_distance
from ais.drivers.sim.world_schema import WorldFileError

TOUCH_TOLERANCE_M = 1e-6  # a body drawn exactly touching a wall is not "closer than its radius"


def check_starts(layout: Layout, robots: Sequence[tuple[str, float]]) -> None:
    """Raise WorldFileError if robot i's start pose (``layout.starts[i]``) is inside a box or
    nearer than its radius to a solid segment. ``robots``: (name, radius [m]) per slot."""
    where = str(layout.meta.get("source") or layout.name)
    fixed = int(layout.meta.get("fixed_starts", len(layout.starts)))
    seed = layout.meta.get("seed")
    segs = layout.segments
    sources: list[tuple[str, int, int]] = list(layout.meta.get("sources", []))  # type: ignore[arg-type]
    boxes = layout.meta.get("boxes", [])
    for i, (name, radius) in enumerate(robots):
        if i >= len(layout.starts):
            return  # the engine says how many starts there are
        x, y, _ = layout.starts[i]
        entry = f"starts.{i}" if i < fixed else f"random.starts (start {i - fixed} drawn with seed {seed})"
        pose = f"pose ({x:g}, {y:g})"
        for src, box in boxes:  # type: ignore[union-attr]
            if inside_convex(np.array([[x, y]]), box.corners())[0]:
                raise WorldFileError(f"{where}: {entry}: {pose} is inside {src}")
        if not sources:
            continue
        d = point_segment_distance(np.array([[x, y]]), segs)[0]
        src, i0, i1 = min(sources, key=lambda s: float(d[s[1]:s[2]].min()) if s[2] > s[1] else np.inf)
        nearest = float(d[i0:i1].min())
        if nearest < radius - TOUCH_TOLERANCE_M:
            raise WorldFileError(
                f"{where}: {entry}: {pose} is {nearest:.3f} m from {src}, closer than the radius of"
                f" robot {name!r} ({radius:.3f} m)"
            )
