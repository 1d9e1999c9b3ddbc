"""Seeded placement of boxes and start poses, and the planar geometry it needs.

The geometry works on segment arrays ``(N, 4)`` of x1, y1, x2, y2 [m]. The placement is
rejection sampling: draw, test the gaps against what is already placed, keep or redraw. All
draws go through one ``np.random.Generator`` so a seed fixes the whole layout.

The tests run in the numba kernels of placement_kernels.py, one compiled loop per candidate
(as numpy calls on tiny arrays they cost a reset up to seconds), with numpy's arithmetic
operation by operation: the results, and so the layouts, are bit for bit those of the plain
numpy code they replace (tests/drivers/test_sim_layout_golden.py).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from ais.drivers.sim import placement_kernels as K

_NEXT = np.array([1, 2, 3, 0])  # corner i's edge ends at corner _NEXT[i] (np.roll(p, -1, axis=0))


def _segs(a) -> np.ndarray:
    """a as a C-contiguous float64 (N, 4) table (no copy if it is one)."""
    return np.ascontiguousarray(np.asarray(a, float).reshape(-1, 4))


def _points(a) -> np.ndarray:
    """a as a C-contiguous float64 (K, 2) table (no copy if it is one)."""
    return np.ascontiguousarray(np.asarray(a, float).reshape(-1, 2))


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
        return np.hstack([p, p[_NEXT]])


def point_segment_distance(points: np.ndarray, segs: np.ndarray) -> np.ndarray:
    """(K, N) distance from each of K points (K, 2) to each of N segments (N, 4)."""
    return K.point_segment_matrix(_points(points), _segs(segs))


def segments_intersect(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(M, N) whether each segment of p (M, 4) properly crosses or touches each of q (N, 4)."""
    # Collinear touching cases come out as distance 0 in segment_distance anyway.
    return K.crossing_matrix(_segs(p), _segs(q))


def segment_distance(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(M, N) shortest distance between each segment of p (M, 4) and each of q (N, 4)."""
    p, q = _segs(p), _segs(q)
    if len(p) == 0 or len(q) == 0:
        return np.full((len(p), len(q)), np.inf)
    return K.segment_matrix(p, q)


def inside_convex(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """(K,) whether each point lies inside (or on) the counter-clockwise convex polygon (P, 2)."""
    return K.inside_many(_points(points), _points(poly))


def _near_sq(within: float) -> float:
    """box_segment_gap's near_sq for ``within`` (-1: no segment is skipped).

    A segment is skipped when the gap between its bounding box and the box's is larger than
    ``within``. That gap never exceeds the gap between what they bound, so every segment
    closer than ``within`` is tested (and some farther ones: harmless).
    """
    return within * within * (1.0 + 1e-9) + 1e-12 if math.isfinite(within) else -1.0


def box_gap(box: Box, segs: np.ndarray, boxes: list[Box], within: float = math.inf) -> float:
    """[m] the smallest gap between a box and segments (0 if it lies inside one of the boxes).

    segs must hold the edges of the boxes too; boxes are only tested for containment.
    ``within``: the caller only asks whether the gap is below this; a gap that is not comes
    back as some value >= ``within`` (inf), and one that is comes back exact. Segments whose
    bounding box is farther than that are skipped: the distances of the others are computed
    element by element as before, so the answer is the same, at a fraction of the cost.
    """
    mine = box.corners()
    segs = _segs(segs)
    gap = K.box_segment_gap(mine, segs, len(segs), _near_sq(within), -math.inf)
    if gap == 0.0:
        return 0.0
    return 0.0 if _contained(box, mine, boxes, (b.corners() for b in boxes)) else gap


def _contained(box: Box, mine: np.ndarray, boxes: list[Box], corners: Iterable[np.ndarray]) -> bool:
    """Whether the box (corners ``mine``) lies inside one of boxes or one of them inside it."""
    r = math.hypot(box.sx, box.sy) / 2.0
    for other, theirs in zip(boxes, corners):
        if math.hypot(other.cx - box.cx, other.cy - box.cy) > r + math.hypot(other.sx, other.sy) / 2.0:
            continue  # bounding circles apart: neither can hold the other
        # One box wholly inside the other has no crossing edges but overlaps all the same.
        if K.inside_one(mine[0, 0], mine[0, 1], theirs) or K.inside_one(theirs[0, 0], theirs[0, 1], mine):
            return True
    return False


def point_clearance(point: tuple[float, float], segs: np.ndarray, boxes: list[Box]) -> float:
    """[m] distance from a point to the nearest segment; 0 if it lies inside one of the boxes."""
    segs = _segs(segs)
    corners = np.array([b.corners() for b in boxes]).reshape(-1, 4, 2)
    return float(K.point_clearance(float(point[0]), float(point[1]), segs, len(segs), corners, len(corners)))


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


def _box_in_region(box: Box, corners: np.ndarray, region, is_free) -> bool:
    """Whether the box (corners ``corners``) lies in region, and is_free holds at its corners and centre."""
    x0, y0, x1, y1 = region
    if not K.box_in_region(corners, float(x0), float(y0), float(x1), float(y1)):
        return False
    return is_free is None or bool(np.all(is_free(np.vstack([corners, [[box.cx, box.cy]]]))))


# A body this wide (the Pioneer's 0.38 m plus margin) sweeps the straight path of a start.
_SWEEP_HALF_WIDTH_M = 0.25


def first_hit(x: float, y: float, yaw: float, segs: np.ndarray, max_m: float = 100.0) -> tuple[float, int]:
    """([m] distance, index into segs) of the first segment a ray from (x, y) along yaw meets; (max_m, -1) if none."""
    segs = _segs(segs)
    t, i = K.first_hit(float(x), float(y), math.cos(yaw), math.sin(yaw), segs, len(segs))
    if i < 0:
        return max_m, -1
    return float(min(max_m, t)), int(i)


# A start "faces squarely" when the ray straight ahead meets a flat face within this angle of
# its normal, and rays either side of the body meet the same face: driving straight, the
# robot then stops against it instead of sliding along it (which can carry it to the goal).
SQUARE_DEG = 10.0


def faces_squarely(pose: tuple[float, float, float], segs: np.ndarray, avoid: set[int] = frozenset()) -> bool:
    """Whether driving straight ahead from pose ends head-on against one face (not one in avoid)."""
    x, y, yaw = pose
    segs = _segs(segs)
    t, i = first_hit(x, y, yaw, segs)
    if i < 0 or i in avoid:
        return False
    seg = segs[i]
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
    return first_hit(x, y, yaw, segs, max_m)[0]


def reaches_straight(pose: tuple[float, float, float], segs: np.ndarray, target: tuple[float, float],
                     reach_m: float) -> bool:
    """Whether driving straight ahead from pose (x, y, yaw) would bring a body within reach_m of target.

    Three parallel lines (the centre and either side of a robot-wide sweep) each run until
    they cross a segment of segs; the target counts as reached if it lies within reach_m plus
    the sweep's half-width of the centre line's free stretch.
    """
    x, y, yaw = pose
    segs = _segs(segs)
    nx, ny = -math.sin(yaw), math.cos(yaw)
    free = min(straight_path_end(x + k * nx, y + k * ny, yaw, segs)
               for k in (-_SWEEP_HALF_WIDTH_M, 0.0, _SWEEP_HALF_WIDTH_M))
    ex, ey = x + free * math.cos(yaw), y + free * math.sin(yaw)
    d = K.point_segment_distance_one(float(target[0]), float(target[1]), float(x), float(y), float(ex), float(ey))
    return float(d) <= reach_m + _SWEEP_HALF_WIDTH_M


class _Placing:
    """What one draw has placed so far: every solid segment in one preallocated table (fixed
    ones first, then each drawn box's four edges) with its top height, and every box with its
    corners, so a candidate is tested with one kernel call and no array is built for it."""

    def __init__(self, fixed_segs, fixed_tops, fixed_boxes: list[Box], more_boxes: int) -> None:
        fixed = _segs(fixed_segs)
        self.n = self.n_fixed = len(fixed)
        self.segs = np.empty((self.n + 4 * more_boxes, 4))
        self.segs[:self.n] = fixed
        self.tops = [np.asarray(fixed_tops if fixed_tops is not None else np.full(self.n, np.inf), float)]
        self.boxes = list(fixed_boxes)
        self.corner_list = [b.corners() for b in self.boxes]
        self.corners = np.empty((len(self.boxes) + more_boxes, 4, 2))
        for k, c in enumerate(self.corner_list):
            self.corners[k] = c

    def add(self, box: Box, corners: np.ndarray, top: float) -> None:
        """Place a box: its edges (as Box.segments) with top height ``top``, and its corners."""
        self.segs[self.n:self.n + 4, :2] = corners
        self.segs[self.n:self.n + 4, 2:] = corners[_NEXT]
        self.n += 4
        self.tops.append(np.full(4, top))
        self.corners[len(self.boxes)] = corners
        self.boxes.append(box)
        self.corner_list.append(corners)

    def box_fits(self, box: Box, corners: np.ndarray, c: float) -> bool:
        """``box_gap(box, segments, boxes, within=c) >= c``, the kernel's way: the containment
        test (Python's hypot) only for a box whose edges are clear."""
        gap = K.box_segment_gap(corners, self.segs, self.n, _near_sq(c), c)
        if gap < c:
            return False
        # gap >= c: box_gap's answer is 0 if the box is contained (below c only if c > 0), else gap.
        return not (c > 0 and _contained(box, corners, self.boxes, self.corner_list))

    def clearance(self, x: float, y: float) -> float:
        """point_clearance((x, y), segments, boxes)."""
        return float(K.point_clearance(x, y, self.segs, self.n, self.corners, len(self.boxes)))


def _draw_once(spec, rng, fixed_segs, fixed_boxes, fixed_block, fixed_starts, is_free, fixed_tops=None) -> Placed | None:
    # The generator's calls (which, in what order, with what arguments) are those of the
    # numpy code this replaces: any change there moves every seeded layout.
    c = spec.clearance_m
    obstacles: list[tuple[Box, int, float]] = []

    def start_ok(corners: np.ndarray) -> bool:  # keep fixed starts clear of what is drawn
        return all(float(K.point_box_clearance(float(x), float(y), corners)) >= spec.start_clearance_m
                   for x, y, _ in fixed_starts)

    n_obst = int(rng.integers(spec.obstacle_count[0], spec.obstacle_count[1] + 1))
    placing = _Placing(fixed_segs, fixed_tops, fixed_boxes, n_obst + 1)
    lo, hi = spec.obstacle_size_m
    for _ in range(n_obst):
        for _ in range(spec.max_tries):
            sx, sy = rng.uniform(lo, hi, size=2).tolist()  # Python floats, as float() of each
            yaw = float(rng.uniform(*spec.obstacle_yaw_rad))
            cx, cy = _uniform_point(rng, spec.region, 0.0)
            box = Box(cx, cy, sx, sy, yaw)
            corners = box.corners()
            if not _box_in_region(box, corners, spec.region, is_free):
                continue
            if not placing.box_fits(box, corners, c) or not start_ok(corners):
                continue
            color = int(spec.obstacle_colors[int(rng.integers(len(spec.obstacle_colors)))])
            height = float(rng.uniform(*spec.obstacle_height_m))
            obstacles.append((box, color, height))
            placing.add(box, corners, height)
            break
        else:
            return None

    block = fixed_block
    if spec.block_size_m is not None:
        for _ in range(spec.max_tries):
            cx, cy = _uniform_point(rng, spec.region, 0.0)
            yaw = float(rng.uniform(0.0, math.pi / 2))
            cand = Box(cx, cy, spec.block_size_m[0], spec.block_size_m[1], yaw)
            corners = cand.corners()
            if not _box_in_region(cand, corners, spec.region, is_free):
                continue
            if not placing.box_fits(cand, corners, c) or not start_ok(corners):
                continue
            if any(math.hypot(x - cx, y - cy) < spec.min_start_block_m for x, y, _ in fixed_starts):
                continue
            block = cand
            placing.add(cand, corners, 0.0)  # the block hides nothing behind it from the test below
            break
        else:
            return None

    starts: list[tuple[float, float, float]] = []
    region = spec.start_region or spec.region
    all_tops = np.concatenate(placing.tops)
    n = placing.n
    segs = placing.segs[:n]
    if len(all_tops) != n:  # the kernel below reads one top per segment
        raise ValueError(f"fixed_tops holds {len(placing.tops[0])} heights for {placing.n_fixed} fixed segments")
    drawn_block = block is not None and spec.block_size_m is not None
    block_edges = set(range(n - 4, n)) if drawn_block else set()
    for _ in range(spec.start_count):
        for _ in range(spec.max_tries):
            x, y = _uniform_point(rng, region, spec.start_clearance_m)
            yaw = float(rng.uniform(*spec.start_yaw_rad))
            if is_free is not None and not bool(is_free(np.array([[x, y]]))[0]):
                continue
            if placing.clearance(x, y) < spec.start_clearance_m:
                continue
            if block is not None and math.hypot(x - block.cx, y - block.cy) < spec.min_start_block_m:
                continue
            others = starts + list(fixed_starts)
            if any(math.hypot(x - ox, y - oy) < 2 * spec.start_clearance_m for ox, oy, _ in others):
                continue
            if spec.start_must_turn:
                # Ahead of the start, a face met squarely (never the block): driving straight
                # ends against it, so every way to the goal begins with a turn.
                if not faces_squarely((x, y, yaw), segs, block_edges):
                    continue
            if drawn_block:
                target = (block.cx, block.cy)
                if spec.start_must_turn and reaches_straight((x, y, yaw), segs, target, spec.block_reach_m):
                    continue
                if spec.start_hidden_above_m > 0 and not K.crossed_above(
                        x, y, block.cx, block.cy, segs, n, all_tops, float(spec.start_hidden_above_m)):
                    continue
            starts.append((x, y, yaw))
            break
        else:
            return None
    return Placed(obstacles=obstacles, block=block if spec.block_size_m is not None else None, starts=starts)
