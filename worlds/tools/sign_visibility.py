"""Share of a maze's free floor from which each target marker's face is in sight of the camera.

    python worlds/tools/sign_visibility.py WORLD [--step 0.1]

For designing worlds where markers must be searched for: per marker, the share of the grid
points (robot-sized clearance) that see some of its face within the camera's range, over
faces above the camera's mount height.
"""

from __future__ import annotations

import argparse

import numpy as np

from ais.drivers.description import resolve_robot
from ais.drivers.sim.layout import SEG_MARKER
from ais.drivers.sim.placement import point_segment_distance, segments_intersect
from ais.drivers.sim.layout_builder import build_layout
from ais.drivers.sim.world_schema import load_world


def visibility(world_name: str, step: float | None = None, seed: int = 0) -> list[tuple[list[float], float]]:
    """(marker segment, share of the free grid that sees its face) per target marker."""
    world = load_world(world_name)
    lay = build_layout(world, seed)
    robot = resolve_robot(world.robot)
    cam = robot.camera
    solid = lay.segments[lay.solid]
    hiding = lay.segments[lay.solid & (lay.z_m[:, 1] > cam.mount_height_m)]
    W, H = lay.size_m
    step = step or max(W, H) / 60
    grid = np.array([(x, y) for x in np.arange(step / 2, W, step) for y in np.arange(step / 2, H, step)])
    grid = grid[point_segment_distance(grid, solid).min(axis=1) > robot.body.bounding_radius_m]
    target = np.array([(lay.target_rgb >> 16) & 255, (lay.target_rgb >> 8) & 255, lay.target_rgb & 255])
    out = []
    for seg in lay.segments[(lay.kinds == SEG_MARKER) & np.all(lay.rgb == target, axis=1)]:
        d = seg[2:] - seg[:2]
        length = float(np.linalg.norm(d))
        t = d / length
        n = np.array([-t[1], t[0]])
        mid = (seg[:2] + seg[2:]) / 2
        seen = np.zeros(len(grid), bool)
        for f in np.linspace(-0.45, 0.45, 7):
            q = mid + f * length * t
            near = ((grid - q) @ n > 0) & (np.linalg.norm(grid - q, axis=1) < cam.max_range_m)
            sight = np.hstack([grid, np.tile(q, (len(grid), 1))])
            seen |= near & ~segments_intersect(sight, hiding).any(axis=1)
        out.append((seg.round(3).tolist(), float(seen.mean())))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("world")
    ap.add_argument("--step", type=float)
    a = ap.parse_args()
    for seg, share in visibility(a.world, a.step):
        print(f"marker {seg}: seen from {share:.1%} of the free floor")


if __name__ == "__main__":
    main()
