"""Build a world's Layout: fixed parts as the file says, the [random] part drawn from the seed.

``build_layout(world, seed)`` turns a validated WorldFile (world_schema.py) into the engine's
Layout (layout.py); ``np.random.default_rng(seed)`` draws every seeded part, so the same
seed gives the same layout.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ais.drivers.sim.floorplan import FloorplanError, FreeSpace, load_mask, mask_walls
from ais.drivers.sim.layout import SEG_BLOCK, SEG_MARKER, SEG_OBSTACLE, SEG_WALL, Layout
from ais.drivers.sim.placement import Box, PlacementError, RandomSpec, draw
from ais.drivers.sim.world_schema import MarkerSpec, Point, WorldFile, WorldFileError, _box


Start = tuple[float, float, float]  # x [m], y [m], yaw [rad]


def _rgb(color: int) -> tuple[int, int, int]:
    return (color >> 16) & 0xFF, (color >> 8) & 0xFF, color & 0xFF


class _Segs:
    """Accumulates segments with their kind, colour and z extent."""

    def __init__(self) -> None:
        self.segs: list[np.ndarray] = []
        self.kinds: list[np.ndarray] = []
        self.rgb: list[np.ndarray] = []
        self.z: list[np.ndarray] = []
        self.sources: list[tuple[str, int, int]] = []  # (world-file entry, first, end) of solid parts
        self._n = 0

    def add(self, segs: np.ndarray, kind: int, color: int, z: tuple[float, float], source: str = "") -> None:
        segs = np.asarray(segs, float).reshape(-1, 4)
        n = len(segs)
        if source and kind != SEG_MARKER:
            self.sources.append((source, self._n, self._n + n))
        self._n += n
        self.segs.append(segs)
        self.kinds.append(np.full(n, kind, np.int8))
        self.rgb.append(np.tile(np.array(_rgb(color), np.uint8), (n, 1)))
        self.z.append(np.tile(np.array(z, float), (n, 1)))

    def solid(self) -> np.ndarray:
        if not self.segs:
            return np.zeros((0, 4))
        segs, kinds = np.vstack(self.segs), np.concatenate(self.kinds)
        return segs[kinds != SEG_MARKER]

    def solid_tops(self) -> np.ndarray:
        """Top height [m] of each segment solid() returns."""
        if not self.segs:
            return np.zeros(0)
        z, kinds = np.vstack(self.z), np.concatenate(self.kinds)
        return z[kinds != SEG_MARKER, 1]

    def arrays(self):
        if not self.segs:
            return np.zeros((0, 4)), np.zeros(0, np.int8), np.zeros((0, 3), np.uint8), np.zeros((0, 2))
        return np.vstack(self.segs), np.concatenate(self.kinds), np.vstack(self.rgb), np.vstack(self.z)


def _polyline(points: list[Point], closed: bool) -> np.ndarray:
    p = np.asarray(points, float)
    if closed and len(p) > 2:
        p = np.vstack([p, p[:1]])
    return np.hstack([p[:-1], p[1:]])


# A one-sided marker's back panel: 2 mm behind is far enough for the camera's depth order
# (its marker bias is 0.1 mm) and close enough that, seen from behind, the front panel can
# only peek past the back panel's ends along rays within atan(gap / overhang) ~ 3 degrees
# of the panel's plane, which a camera inside a robot body never looks along.
BACK_GAP_M = 0.002
BACK_OVERHANG_M = 0.04


def _marker_segment(m: MarkerSpec, offset_m: float = 0.0, extend_m: float = 0.0) -> np.ndarray:
    """The marker's segment moved offset_m + m.offset_m along its left normal, extend_m longer each end."""
    (x1, y1), (x2, y2) = m.points_m
    length = math.hypot(x2 - x1, y2 - y1)
    tx, ty = (x2 - x1) / length, (y2 - y1) / length
    nx, ny = -ty, tx  # left normal
    o = m.offset_m + offset_m
    e = extend_m
    return np.array([[x1 + o * nx - e * tx, y1 + o * ny - e * ty, x2 + o * nx + e * tx, y2 + o * ny + e * ty]])


_KIND = {"wall": SEG_WALL, "obstacle": SEG_OBSTACLE, "block": SEG_BLOCK}


def build_layout(world: WorldFile, seed: int) -> Layout:
    """The concrete Layout of a world for a seed: fixed parts as written, [random] drawn."""
    where = str(world.source_path or world.name)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"world {world.name}: seed {seed!r} must be a non-negative integer")
    # The steps add segments in this order (walls, floorplan, obstacles, block, drawn parts,
    # markers): the engine and the map see them in it, so it must not change.
    out = _Segs()
    boxes: list[tuple[str, Box]] = []  # solid boxes by world-file entry (start poses are checked against them)
    _add_walls(out, world)
    free = _add_floorplan(out, world, where)
    block_box = _add_fixed_boxes(out, world, boxes)
    starts = _fixed_starts(world)
    if world.random is not None:
        drawn_block, drawn_starts = _add_random(out, world, seed, where, boxes, block_box, starts, free)
        if drawn_block is not None:
            block_box = drawn_block
        starts = starts + drawn_starts
    _add_markers(out, world)
    return _layout(world, seed, out, starts, block_box, boxes)


def _add_walls(out: _Segs, world: WorldFile) -> None:
    """The file's walls, each a polyline of wall segments."""
    for i, wall in enumerate(world.walls):
        out.add(_polyline(wall.points_m, wall.closed), SEG_WALL, wall.color, (0.0, wall.height_m), f"walls.{i}")


def _add_floorplan(out: _Segs, world: WorldFile, where: str) -> FreeSpace | None:
    """The floorplan's walls, if the file has one, and its free space (None without one)."""
    fp = world.floorplan
    if fp is None:
        return None
    base = world.source_path.parent if world.source_path else Path.cwd()
    size = fp.size_m or world.size_m
    try:
        mask = load_mask(base / fp.image, fp.threshold)
    except FloorplanError as exc:
        raise WorldFileError(f"{where}: field 'floorplan.image': {exc}") from None
    out.add(mask_walls(mask, size, fp.origin_m, fp.epsilon_px), SEG_WALL, fp.color, (0.0, fp.height_m),
            "floorplan")
    return FreeSpace(mask, size, fp.origin_m)


def _add_fixed_boxes(out: _Segs, world: WorldFile, boxes: list[tuple[str, Box]]) -> Box | None:
    """The file's obstacles and its block if placed, recorded in ``boxes``; the block's box."""
    for i, o in enumerate(world.obstacles):
        box = _box(o)
        boxes.append((f"obstacles.{i}", box))
        out.add(box.segments(), SEG_OBSTACLE, o.color, (0.0, o.height_m), f"obstacles.{i}")
    b = world.block
    if b is None or b.center_m is None:
        return None
    block = _box(b)
    boxes.append(("block", block))
    out.add(block.segments(), SEG_BLOCK, b.color, (0.0, b.height_m), "block")
    return block


def _fixed_starts(world: WorldFile) -> list[Start]:
    """The start poses the file writes out, yaw in radians."""
    return [(s.pose_m_deg[0], s.pose_m_deg[1], math.radians(s.pose_m_deg[2])) for s in world.starts]


def _random_spec(world: WorldFile) -> RandomSpec:
    """The file's [random] section as placement's plain values (angles in radians)."""
    r, b = world.random, world.block
    assert r is not None
    return RandomSpec(
        region=r.region_m or (0.0, 0.0, world.size_m[0], world.size_m[1]),
        clearance_m=r.clearance_m,
        obstacle_count=r.obstacles.count,
        obstacle_size_m=r.obstacles.size_m,
        obstacle_yaw_rad=(math.radians(r.obstacles.yaw_deg[0]), math.radians(r.obstacles.yaw_deg[1])),
        obstacle_colors=list(r.obstacles.colors),
        obstacle_height_m=r.obstacles.height_m,
        block_size_m=b.size_m if (r.block and b is not None) else None,
        start_count=r.starts,
        start_clearance_m=r.start_clearance_m,
        min_start_block_m=r.min_start_block_m,
        max_tries=r.max_tries,
        start_region=r.start_region_m,
        start_yaw_rad=(math.radians(r.start_yaw_deg[0]), math.radians(r.start_yaw_deg[1])),
        start_must_turn=r.start_must_turn,
        start_hidden_above_m=r.start_hidden_above_m,
        block_reach_m=world.task.block_reach_m,
    )


def _add_random(out: _Segs, world: WorldFile, seed: int, where: str, boxes: list[tuple[str, Box]],
                fixed_block: Box | None, fixed_starts: list[Start],
                free: FreeSpace | None) -> tuple[Box | None, list[Start]]:
    """Draw the [random] part with the seed around the fixed parts already in ``out``.

    Adds the drawn obstacles and block to ``out`` and ``boxes``; returns the drawn block's box
    (None if the block is not drawn) and the drawn starts.
    """
    fixed_boxes = [box for _, box in boxes]  # every box so far is a fixed one
    try:
        placed = draw(_random_spec(world), np.random.default_rng(seed), out.solid(), fixed_boxes, fixed_block,
                      fixed_starts, free, fixed_tops=out.solid_tops())
    except PlacementError as exc:
        raise WorldFileError(f"{where}: field 'random': seed {seed}: {exc}") from None
    for j, (box, color, height) in enumerate(placed.obstacles):
        name = f"random.obstacles (box {j} drawn with seed {seed})"
        boxes.append((name, box))
        out.add(box.segments(), SEG_OBSTACLE, color, (0.0, height), name)
    if placed.block is not None:
        b = world.block
        boxes.append((f"block (drawn with seed {seed})", placed.block))
        out.add(placed.block.segments(), SEG_BLOCK, b.color, (0.0, b.height_m),  # type: ignore[union-attr]
                f"block (drawn with seed {seed})")
    return placed.block, placed.starts


def _add_markers(out: _Segs, world: WorldFile) -> None:
    """The file's markers, each with its back panel if it has a back colour."""
    for m in world.markers:
        out.add(_marker_segment(m), SEG_MARKER, m.color, m.z_m)
        if m.back_color is not None:
            out.add(_marker_segment(m, -BACK_GAP_M, BACK_OVERHANG_M), SEG_MARKER, m.back_color, m.z_m)


def _layout(world: WorldFile, seed: int, out: _Segs, starts: list[Start], block_box: Box | None,
            boxes: list[tuple[str, Box]]) -> Layout:
    """The Layout of the segments in ``out``, with the file's task, looks and noise."""
    segs, kinds, rgb, z = out.arrays()
    t, b = world.task, world.block
    return Layout(
        name=world.name,
        size_m=(float(world.size_m[0]), float(world.size_m[1])),
        segments=segs,
        kinds=kinds,
        rgb=rgb,
        z_m=z,
        starts=[(float(x), float(y), float(a)) for x, y, a in starts],
        task_kind=t.kind,
        task_description=t.description,
        time_limit_s=t.time_limit_s,
        target_rgb=t.target_color,
        zone=tuple(float(v) for v in t.zone_m) if t.zone_m is not None else None,  # type: ignore[arg-type]
        block_center=(block_box.cx, block_box.cy) if block_box is not None else None,
        block_reach_m=t.block_reach_m,
        route_m=[(float(x), float(y)) for x, y in t.route_m],
        floor_rgb=world.floor_color,
        sky_rgb=world.sky_color,
        range_noise_scale=world.noise.range_noise_scale,
        wheel_slip=world.noise.wheel_slip,
        meta={
            "seed": seed,
            "robot": world.robot,
            "period_s": world.period_s,
            "source": str(world.source_path) if world.source_path else None,
            "collide_with_kinds": sorted(_KIND[k] for k in t.collide_with),
            "contact_merge_s": t.contact_merge_s,
            "block_size_m": tuple(b.size_m) if b is not None else None,
            "block_yaw_rad": block_box.yaw if block_box is not None else None,
            "sources": out.sources,  # which world-file entry each solid segment comes from
            "boxes": boxes,
            "fixed_starts": len(world.starts),
        },
    )
