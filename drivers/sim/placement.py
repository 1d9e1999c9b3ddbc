"""Seeded placement of boxes and start poses, and the planar geometry it needs.

Everything here is plain numpy on segment arrays ``(N, 4)`` of x1, y1, x2, y2 [m]. The
placement is rejection sampling: draw, test the gaps against what is already placed, keep or
redraw. All draws go through one ``np.random.Generator`` so a seed fixes the whole layout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Box:
    """A rectangle: centre [m], side lengths [m], yaw [rad]."""

    cx: float
    cy: float
    sx: float
    sy: float
    yaw: float

    def corners(self) -> np.ndarray:
        """(4, 2) corners, counter-clockwise."""
        hx, hy = self.sx / 2.0, self.sy / 2.0
        local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        rot = np.array([[c, -s], [s, c]])
        return local @ rot.T + np.array([self.cx, self.cy])

    def segments(self) -> np.ndarray:
        """(4, 4) edges of the box."""
        p = self.corners()
        return np.hstack([p, np.roll(p, -1, axis=0)])


def point_segment_distance(points: np.ndarray, segs: np.ndarray) -> np.ndarray:
    """(K, N) distance from each of K points (K, 2) to each of N segments (N, 4)."""
    points = np.asarray(points, float).reshape(-1, 2)
    segs = np.asarray(segs, float).reshape(-1, 4)
    a, b = segs[:, :2], segs[:, 2:]
    ab = b - a  # (N, 2)
    ap = points[:, None, :] - a[None, :, :]  # (K, N, 2)
    den = np.einsum("ij,ij->i", ab, ab)
    den = np.where(den > 0, den, 1.0)  # zero-length segment: t = 0, distance to its point
    t = np.clip(np.einsum("knj,nj->kn", ap, ab) / den, 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points[:, None, :] - closest, axis=2)


def segments_intersect(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(M, N) whether each segment of p (M, 4) properly crosses or touches each of q (N, 4)."""
    p = np.asarray(p, float).reshape(-1, 4)
    q = np.asarray(q, float).reshape(-1, 4)

    def orient(ax, ay, bx, by, cx, cy):  # sign of the cross product (b - a) x (c - a)
        return np.sign((bx - ax) * (cy - ay) - (by - ay) * (cx - ax))

    p1x, p1y, p2x, p2y = (p[:, i][:, None] for i in range(4))
    q1x, q1y, q2x, q2y = (q[:, i][None, :] for i in range(4))
    d1 = orient(q1x, q1y, q2x, q2y, p1x, p1y)
    d2 = orient(q1x, q1y, q2x, q2y, p2x, p2y)
    d3 = orient(p1x, p1y, p2x, p2y, q1x, q1y)
    d4 = orient(p1x, p1y, p2x, p2y, q2x, q2y)
    # Collinear touching cases come out as distance 0 in segment_distance anyway.
    return (d1 * d2 <= 0) & (d3 * d4 <= 0) & ~((d1 == 0) & (d2 == 0) & (d3 == 0) & (d4 == 0))


def segment_distance(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(M, N) shortest distance between each segment of p (M, 4) and each of q (N, 4)."""
    p = np.asarray(p, float).reshape(-1, 4)
    q = np.asarray(q, float).reshape(-1, 4)
    if len(p) == 0 or len(q) == 0:
        return np.full((len(p), len(q)), np.inf)
    d = np.minimum.reduce([
        point_segment_distance(p[:, :2], q),
        point_segment_distance(p[:, 2:], q),
        point_segment_distance(q[:, :2], p).T,
        point_segment_distance(q[:, 2:], p).T,
    ])
    return np.where(segments_intersect(p, q), 0.0, d)


def inside_convex(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """(K,) whether each point lies inside (or on) the counter-clockwise convex polygon (P, 2)."""
    points = np.asarray(points, float).reshape(-1, 2)
    a = poly
    b = np.roll(poly, -1, axis=0)
    cross = (b[:, 0] - a[:, 0])[None] * (points[:, 1:2] - a[:, 1][None]) - (b[:, 1] - a[:, 1])[
        None
    ] * (points[:, 0:1] - a[:, 0][None])
    return np.all(cross >= -1e-12, axis=1)


def _near(corners: np.ndarray, segs: np.ndarray, within: float) -> np.ndarray:
    """The rows of segs whose bounding box lies within ``within`` of the corners' bounding box.

    The gap between bounding boxes never exceeds the gap between what they bound, so every
    segment closer than ``within`` is kept (and some farther ones: harmless).
    """
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    sx0, sx1 = np.minimum(segs[:, 0], segs[:, 2]), np.maximum(segs[:, 0], segs[:, 2])
    sy0, sy1 = np.minimum(segs[:, 1], segs[:, 3]), np.maximum(segs[:, 1], segs[:, 3])
    dx = np.maximum(0.0, np.maximum(sx0 - hi[0], lo[0] - sx1))
    dy = np.maximum(0.0, np.maximum(sy0 - hi[1], lo[1] - sy1))
    return segs[dx * dx + dy * dy <= within * within * (1.0 + 1e-9) + 1e-12]


def box_gap(box: Box, segs: np.ndarray, boxes: list[Box], within: float = math.inf) -> float:
    """[m] the smallest gap between a box and segments (0 if it lies inside one of the boxes).

    segs must hold the edges of the boxes too; boxes are only tested for containment.
    ``within``: the caller only asks whether the gap is below this; a gap that is not comes
    back as some value >= ``within`` (inf), and one that is comes back exact. Segments whose
    bounding box is farther than that are skipped: the distances of the others are computed
    element by element as before, so the answer is the same, at a fraction of the cost.
    """
    mine = box.corners()
    if len(segs) and math.isfinite(within):
        segs = _near(mine, np.asarray(segs, float).reshape(-1, 4), within)
    gap = float(segment_distance(box.segments(), segs).min()) if len(segs) else math.inf
    if gap == 0.0:
        return 0.0
    r = math.hypot(box.sx, box.sy) / 2.0
    for other in boxes:
        if math.hypot(other.cx - box.cx, other.cy - box.cy) > r + math.hypot(other.sx, other.sy) / 2.0:
            continue  # bounding circles apart: neither can hold the other
        # One box wholly inside the other has no crossing edges but overlaps all the same.
        if inside_convex(mine[:1], other.corners())[0] or inside_convex(other.corners()[:1], mine)[0]:
            return 0.0
    return gap


def point_clearance(point: tuple[float, float], segs: np.ndarray, boxes: list[Box]) -> float:
    """[m] distance from a point to the nearest segment; 0 if it lies inside one of the boxes."""
    if any(inside_convex(np.array([point]), b.corners())[0] for b in boxes):
        return 0.0
    if len(segs) == 0:
        return math.inf
    return float(point_segment_distance(np.array([point]), segs).min())


RESTARTS = 100  # whole-layout redraws before giving up


class PlacementError(ValueError):
    """The seeded draw could not fit everything with the clearances asked for."""


@dataclass
class RandomSpec:
    """What to draw (plain values from the world file's [random] section)."""

    region: tuple[float, float, float, float]  # xmin, ymin, xmax, ymax [m]
    clearance_m: float
    obstacle_count: tuple[int, int]
    obstacle_size_m: tuple[float, float]
    obstacle_yaw_rad: tuple[float, float]
    obstacle_colors: list[int]
    obstacle_height_m: tuple[float, float]
    block_size_m: tuple[float, float] | None  # None: the block is not drawn
    start_count: int  # 0: starts are not drawn
    start_clearance_m: float
    min_start_block_m: float
    max_tries: int
    start_region: tuple[float, float, float, float] | None = None  # None: region
    start_yaw_rad: tuple[float, float] = (-math.pi, math.pi)
    start_must_turn: bool = False  # no start whose straight path reaches the block
    start_hidden_above_m: float = 0.0  # > 0: the block is hidden from each start by a face above this
    block_reach_m: float = 0.45


@dataclass
class Placed:
    """Result of one draw."""

    obstacles: list[tuple[Box, int, float]]  # box, colour, height [m]
    block: Box | None
    starts: list[tuple[float, float, float]]  # x, y [m], yaw [rad]


def draw(
    spec: RandomSpec,
    rng: np.random.Generator,
    fixed_segs: np.ndarray,
    fixed_boxes: list[Box],
    fixed_block: Box | None,
    fixed_starts: list[tuple[float, float, float]],
    is_free=None,
    fixed_tops: np.ndarray | None = None,
) -> Placed:
    """Draw obstacles, then the block, then the starts; every gap at least its clearance.

    fixed_segs are the solid segments already in the world (walls, fixed obstacles and the
    fixed block); fixed_boxes are the closed shapes among them (so nothing lands inside one).
    is_free, if given, maps (K, 2) points to (K,) bool: False where a floorplan is solid.
    fixed_tops holds the top height [m] of each fixed segment (for start_hidden_above_m).
    Each item gets max_tries draws; if one cannot be placed the whole draw starts over (with
    the same generator, so the result still depends on the seed alone), up to RESTARTS times.
    """
    for _ in range(RESTARTS):
        placed = _draw_once(spec, rng, fixed_segs, fixed_boxes, fixed_block, fixed_starts, is_free, fixed_tops)
        if placed is not None:
            return placed
    raise PlacementError(
        f"could not place everything in region {spec.region} with clearance_m "
        f"{spec.clearance_m} after {RESTARTS} attempts of {spec.max_tries} tries an item: "
        "make the region larger, the clearances or obstacle count smaller"
    )


def _uniform_point(rng: np.random.Generator, region, margin: float) -> tuple[float, float]:
    x0, y0, x1, y1 = region
    return float(rng.uniform(x0 + margin, x1 - margin)), float(rng.uniform(y0 + margin, y1 - margin))


def _box_in_region(box: Box, region, is_free) -> bool:
    c = box.corners()
    x0, y0, x1, y1 = region
    if not (np.all(c[:, 0] >= x0) and np.all(c[:, 0] <= x1) and np.all(c[:, 1] >= y0) and np.all(c[:, 1] <= y1)):
        return False
    return is_free is None or bool(np.all(is_free(np.vstack([c, [[box.cx, box.cy]]]))))


# A body this wide (the Pioneer's 0.38 m plus margin) sweeps the straight path of a start.
_SWEEP_HALF_WIDTH_M = 0.25


def first_hit(x: float, y: float, yaw: float, segs: np.ndarray, max_m: float = 100.0) -> tuple[float, int]:
    """([m] distance, index into segs) of the first segment a ray from (x, y) along yaw meets; (max_m, -1) if none."""
    segs = np.asarray(segs, float).reshape(-1, 4)
    if len(segs) == 0:
        return max_m, -1
    dx, dy = math.cos(yaw), math.sin(yaw)
    ax, ay = segs[:, 0] - x, segs[:, 1] - y
    ex, ey = segs[:, 2] - segs[:, 0], segs[:, 3] - segs[:, 1]
    den = dx * ey - dy * ex
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (ax * ey - ay * ex) / den
        u = (ax * dy - ay * dx) / den
    ok = (np.abs(den) > 1e-12) & (t >= 0) & (u >= -1e-12) & (u <= 1 + 1e-12)
    if not ok.any():
        return max_m, -1
    i = int(np.flatnonzero(ok)[np.argmin(t[ok])])
    return float(min(max_m, t[i])), i


# A start "faces squarely" when the ray straight ahead meets a flat face within this angle of
# its normal, and rays either side of the body meet the same face: driving straight, the
# robot then stops against it instead of sliding along it (which can carry it to the goal).
SQUARE_DEG = 10.0


def faces_squarely(pose: tuple[float, float, float], segs: np.ndarray, avoid: set[int] = frozenset()) -> bool:
    """Whether driving straight ahead from pose ends head-on against one face (not one in avoid)."""
    x, y, yaw = pose
    t, i = first_hit(x, y, yaw, segs)
    if i < 0 or i in avoid:
        return False
    seg = np.asarray(segs, float).reshape(-1, 4)[i]
    ex, ey = seg[2] - seg[0], seg[3] - seg[1]
    cos_incidence = abs(math.cos(yaw) * ey - math.sin(yaw) * ex) / math.hypot(ex, ey)  # |heading . normal|
    if cos_incidence < math.cos(math.radians(SQUARE_DEG)):
        return False
    nx, ny = -math.sin(yaw), math.cos(yaw)
    for k in (-_SWEEP_HALF_WIDTH_M, _SWEEP_HALF_WIDTH_M):
        _, j = first_hit(x + k * nx, y + k * ny, yaw, segs)
        if j != i:
            return False
    return True


def straight_path_end(x: float, y: float, yaw: float, segs: np.ndarray, max_m: float = 100.0) -> float:
    """[m] how far a point can go along yaw from (x, y) before it meets one of segs (max_m if none)."""
    segs = np.asarray(segs, float).reshape(-1, 4)
    if len(segs) == 0:
        return max_m
    dx, dy = math.cos(yaw), math.sin(yaw)
    ax, ay = segs[:, 0] - x, segs[:, 1] - y
    ex, ey = segs[:, 2] - segs[:, 0], segs[:, 3] - segs[:, 1]
    den = dx * ey - dy * ex  # cross(d, e): 0 for a segment parallel to the ray
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (ax * ey - ay * ex) / den  # distance along the ray
        u = (ax * dy - ay * dx) / den  # position along the segment, 0..1
    ok = (np.abs(den) > 1e-12) & (t >= 0) & (u >= -1e-12) & (u <= 1 + 1e-12)
    return float(min(max_m, t[ok].min())) if ok.any() else max_m




def reaches_straight(pose: tuple[float, float, float], segs: np.ndarray, target: tuple[float, float],
                     reach_m: float) -> bool:
    """Whether driving straight ahead from pose (x, y, yaw) would bring a body within reach_m of target.

    Three parallel lines (the centre and either side of a robot-wide sweep) each run until
    they cross a segment of segs; the target counts as reached if it lies within reach_m plus
    the sweep's half-width of the centre line's free stretch.
    """
    x, y, yaw = pose
    nx, ny = -math.sin(yaw), math.cos(yaw)
    free = min(straight_path_end(x + k * nx, y + k * ny, yaw, segs)
               for k in (-_SWEEP_HALF_WIDTH_M, 0.0, _SWEEP_HALF_WIDTH_M))
    path = np.array([[x, y, x + free * math.cos(yaw), y + free * math.sin(yaw)]])
    return float(point_segment_distance(np.array([target]), path)[0, 0]) <= reach_m + _SWEEP_HALF_WIDTH_M


def _draw_once(spec, rng, fixed_segs, fixed_boxes, fixed_block, fixed_starts, is_free, fixed_tops=None) -> Placed | None:
    c = spec.clearance_m
    boxes = list(fixed_boxes)
    segs = [np.asarray(fixed_segs, float).reshape(-1, 4)]
    tops = [np.asarray(fixed_tops if fixed_tops is not None else np.full(len(segs[0]), np.inf), float)]
    obstacles: list[tuple[Box, int, float]] = []

    def all_segs() -> np.ndarray:
        return np.vstack(segs)

    def start_ok(box: Box) -> bool:  # keep fixed starts clear of what is drawn
        return all(
            point_clearance((x, y), box.segments(), [box]) >= spec.start_clearance_m
            for x, y, _ in fixed_starts
        )

    n_obst = int(rng.integers(spec.obstacle_count[0], spec.obstacle_count[1] + 1))
    lo, hi = spec.obstacle_size_m
    for _ in range(n_obst):
        for _ in range(spec.max_tries):
            sx, sy = (float(v) for v in rng.uniform(lo, hi, size=2))
            yaw = float(rng.uniform(*spec.obstacle_yaw_rad))
            cx, cy = _uniform_point(rng, spec.region, 0.0)
            box = Box(cx, cy, sx, sy, yaw)
            if not _box_in_region(box, spec.region, is_free):
                continue
            if box_gap(box, all_segs(), boxes, within=c) < c or not start_ok(box):
                continue
            color = int(spec.obstacle_colors[int(rng.integers(len(spec.obstacle_colors)))])
            height = float(rng.uniform(*spec.obstacle_height_m))
            obstacles.append((box, color, height))
            boxes.append(box)
            segs.append(box.segments())
            tops.append(np.full(4, height))
            break
        else:
            return None

    block = fixed_block
    if spec.block_size_m is not None:
        for _ in range(spec.max_tries):
            cx, cy = _uniform_point(rng, spec.region, 0.0)
            yaw = float(rng.uniform(0.0, math.pi / 2))
            cand = Box(cx, cy, spec.block_size_m[0], spec.block_size_m[1], yaw)
            if not _box_in_region(cand, spec.region, is_free):
                continue
            if box_gap(cand, all_segs(), boxes, within=c) < c or not start_ok(cand):
                continue
            if any(math.hypot(x - cx, y - cy) < spec.min_start_block_m for x, y, _ in fixed_starts):
                continue
            block = cand
            boxes.append(cand)
            segs.append(cand.segments())
            tops.append(np.zeros(4))  # the block hides nothing behind it from the test below
            break
        else:
            return None

    starts: list[tuple[float, float, float]] = []
    region = spec.start_region or spec.region
    all_tops = np.concatenate(tops)
    for _ in range(spec.start_count):
        for _ in range(spec.max_tries):
            x, y = _uniform_point(rng, region, spec.start_clearance_m)
            yaw = float(rng.uniform(*spec.start_yaw_rad))
            if is_free is not None and not bool(is_free(np.array([[x, y]]))[0]):
                continue
            if point_clearance((x, y), all_segs(), boxes) < spec.start_clearance_m:
                continue
            if block is not None and math.hypot(x - block.cx, y - block.cy) < spec.min_start_block_m:
                continue
            others = starts + list(fixed_starts)
            if any(math.hypot(x - ox, y - oy) < 2 * spec.start_clearance_m for ox, oy, _ in others):
                continue
            if spec.start_must_turn:
                # Ahead of the start, a face met squarely (never the block): driving straight
                # ends against it, so every way to the goal begins with a turn.
                segs_now = all_segs()
                block_edges = set(range(len(segs_now) - 4, len(segs_now))) if (
                    block is not None and spec.block_size_m is not None) else set()
                if not faces_squarely((x, y, yaw), segs_now, block_edges):
                    continue
            if block is not None and spec.block_size_m is not None:
                target = (block.cx, block.cy)
                if spec.start_must_turn and reaches_straight((x, y, yaw), all_segs(), target, spec.block_reach_m):
                    continue
                if spec.start_hidden_above_m > 0:
                    sight = np.array([[x, y, block.cx, block.cy]])
                    crossed = segments_intersect(sight, all_segs())[0] & (all_tops > spec.start_hidden_above_m)
                    if not crossed.any():
                        continue
            starts.append((x, y, yaw))
            break
        else:
            return None
    return Placed(obstacles=obstacles, block=block if spec.block_size_m is not None else None, starts=starts)
