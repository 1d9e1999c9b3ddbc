"""``sim/req/map``: the WorldMap reply, built from the sim world's current layout."""

from __future__ import annotations

from ais.drivers.sim.layout import SEG_BLOCK, SEG_MARKER, SEG_OBSTACLE, SEG_WALL, Layout
from ais.proto.common import Pose2d
from ais.proto.sim import SegmentKind, WorldMap

_KINDS = {SEG_WALL: SegmentKind.WALL, SEG_OBSTACLE: SegmentKind.OBSTACLE,
          SEG_BLOCK: SegmentKind.BLOCK, SEG_MARKER: SegmentKind.MARKER}


def world_map(layout: Layout) -> WorldMap:
    """The geometry of ``layout`` (walls, markers, blocks, goal zone, starts) as a message."""
    rgb = layout.rgb.astype(int)
    return WorldMap(
        world=layout.name,
        size_m=(float(layout.size_m[0]), float(layout.size_m[1])),
        segments_m=[tuple(map(float, s)) for s in layout.segments],
        kinds=[_KINDS[int(k)] for k in layout.kinds],
        colors=[int(c) for c in (rgb[:, 0] << 16) | (rgb[:, 1] << 8) | rgb[:, 2]],
        zone_m=tuple(map(float, layout.zone)) if layout.zone is not None else None,
        block_center_m=tuple(map(float, layout.block_center)) if layout.block_center is not None else None,
        block_reach_m=float(layout.block_reach_m),
        starts=[Pose2d(x=x, y=y, yaw=a) for x, y, a in layout.starts],
        floor_color=int(layout.floor_rgb),
    )
