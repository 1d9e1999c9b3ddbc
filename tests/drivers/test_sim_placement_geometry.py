"""placement's geometry, now numba kernels, gives bit for bit what its plain numpy code gave.

The numpy code it replaced is kept below as the reference. Inputs are random segments and
points, some on a coarse grid so that exact zeros, collinear and touching cases, shared
endpoints and zero-length segments come up often; every result must have the same bytes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ais.drivers.sim import placement as P
from ais.drivers.sim.placement import Box


# ---------------------------------------------------------------- the numpy reference

def ref_corners(b: Box) -> np.ndarray:
    hx, hy = b.sx / 2.0, b.sy / 2.0
    local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    c, s = math.cos(b.yaw), math.sin(b.yaw)
    rot = np.array([[c, -s], [s, c]])
    return local @ rot.T + np.array([b.cx, b.cy])


def ref_box_segments(b: Box) -> np.ndarray:
    p = ref_corners(b)
    return np.hstack([p, np.roll(p, -1, axis=0)])


def ref_psd(points, segs):
    points = np.asarray(points, float).reshape(-1, 2)
    segs = np.asarray(segs, float).reshape(-1, 4)
    a, b = segs[:, :2], segs[:, 2:]
    ab = b - a
    ap = points[:, None, :] - a[None, :, :]
    den = np.einsum("ij,ij->i", ab, ab)
    den = np.where(den > 0, den, 1.0)
    t = np.clip(np.einsum("knj,nj->kn", ap, ab) / den, 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points[:, None, :] - closest, axis=2)


def ref_intersect(p, q):
    p = np.asarray(p, float).reshape(-1, 4)
    q = np.asarray(q, float).reshape(-1, 4)

    def orient(ax, ay, bx, by, cx, cy):
        return np.sign((bx - ax) * (cy - ay) - (by - ay) * (cx - ax))

    p1x, p1y, p2x, p2y = (p[:, i][:, None] for i in range(4))
    q1x, q1y, q2x, q2y = (q[:, i][None, :] for i in range(4))
    d1 = orient(q1x, q1y, q2x, q2y, p1x, p1y)
    d2 = orient(q1x, q1y, q2x, q2y, p2x, p2y)
    d3 = orient(p1x, p1y, p2x, p2y, q1x, q1y)
    d4 = orient(p1x, p1y, p2x, p2y, q2x, q2y)
    return (d1 * d2 <= 0) & (d3 * d4 <= 0) & ~((d1 == 0) & (d2 == 0) & (d3 == 0) & (d4 == 0))


def ref_segdist(p, q):
    p = np.asarray(p, float).reshape(-1, 4)
    q = np.asarray(q, float).reshape(-1, 4)
    if len(p) == 0 or len(q) == 0:
        return np.full((len(p), len(q)), np.inf)
    d = np.minimum.reduce([ref_psd(p[:, :2], q), ref_psd(p[:, 2:], q), ref_psd(q[:, :2], p).T,
                           ref_psd(q[:, 2:], p).T])
    return np.where(ref_intersect(p, q), 0.0, d)


def ref_inside(points, poly):
    points = np.asarray(points, float).reshape(-1, 2)
    a = poly
    b = np.roll(poly, -1, axis=0)
    cross = (b[:, 0] - a[:, 0])[None] * (points[:, 1:2] - a[:, 1][None]) - (b[:, 1] - a[:, 1])[
        None
    ] * (points[:, 0:1] - a[:, 0][None])
    return np.all(cross >= -1e-12, axis=1)


def ref_near(corners, segs, within):
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    sx0, sx1 = np.minimum(segs[:, 0], segs[:, 2]), np.maximum(segs[:, 0], segs[:, 2])
    sy0, sy1 = np.minimum(segs[:, 1], segs[:, 3]), np.maximum(segs[:, 1], segs[:, 3])
    dx = np.maximum(0.0, np.maximum(sx0 - hi[0], lo[0] - sx1))
    dy = np.maximum(0.0, np.maximum(sy0 - hi[1], lo[1] - sy1))
    return segs[dx * dx + dy * dy <= within * within * (1.0 + 1e-9) + 1e-12]


def ref_box_gap(box, segs, boxes, within=math.inf):
    mine = ref_corners(box)
    if len(segs) and math.isfinite(within):
        segs = ref_near(mine, np.asarray(segs, float).reshape(-1, 4), within)
    gap = float(ref_segdist(ref_box_segments(box), segs).min()) if len(segs) else math.inf
    if gap == 0.0:
        return 0.0
    r = math.hypot(box.sx, box.sy) / 2.0
    for other in boxes:
        if math.hypot(other.cx - box.cx, other.cy - box.cy) > r + math.hypot(other.sx, other.sy) / 2.0:
            continue
        if ref_inside(mine[:1], ref_corners(other))[0] or ref_inside(ref_corners(other)[:1], mine)[0]:
            return 0.0
    return gap


def ref_point_clearance(point, segs, boxes):
    if any(ref_inside(np.array([point]), ref_corners(b))[0] for b in boxes):
        return 0.0
    if len(segs) == 0:
        return math.inf
    return float(ref_psd(np.array([point]), segs).min())


def ref_first_hit(x, y, yaw, segs, max_m=100.0):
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


def ref_faces_squarely(pose, segs, avoid=frozenset()):
    x, y, yaw = pose
    t, i = ref_first_hit(x, y, yaw, segs)
    if i < 0 or i in avoid:
        return False
    seg = np.asarray(segs, float).reshape(-1, 4)[i]
    ex, ey = seg[2] - seg[0], seg[3] - seg[1]
    cos_incidence = abs(math.cos(yaw) * ey - math.sin(yaw) * ex) / math.hypot(ex, ey)
    if cos_incidence < math.cos(math.radians(P.SQUARE_DEG)):
        return False
    nx, ny = -math.sin(yaw), math.cos(yaw)
    for k in (-P._SWEEP_HALF_WIDTH_M, P._SWEEP_HALF_WIDTH_M):
        _, j = ref_first_hit(x + k * nx, y + k * ny, yaw, segs)
        if j != i:
            return False
    return True


def ref_straight_path_end(x, y, yaw, segs, max_m=100.0):
    # The old code wrote first_hit's crossing test out again here and took the nearest t: the
    # same value as first_hit's distance (t >= 0 keeps NaN out, so min and argmin agree).
    return ref_first_hit(x, y, yaw, segs, max_m)[0]


def ref_reaches_straight(pose, segs, target, reach_m):
    x, y, yaw = pose
    nx, ny = -math.sin(yaw), math.cos(yaw)
    w = P._SWEEP_HALF_WIDTH_M
    free = min(ref_straight_path_end(x + k * nx, y + k * ny, yaw, segs) for k in (-w, 0.0, w))
    path = np.array([[x, y, x + free * math.cos(yaw), y + free * math.sin(yaw)]])
    return float(ref_psd(np.array([target]), path)[0, 0]) <= reach_m + w


# ---------------------------------------------------------------- inputs

def _same(a, b) -> bool:
    """Same shape, dtype and bytes (so -0.0 vs 0.0 or one ulp would fail)."""
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def _segments(rng: np.random.Generator, n: int, grid: bool) -> np.ndarray:
    """Random segments; on a grid of 0.25 m (many collinear, touching or zero-length ones) or not."""
    if grid:
        return rng.integers(0, 9, size=(n, 4)) * 0.25
    s = rng.uniform(0.0, 4.0, size=(n, 4))
    s[:, 2:] = s[:, :2] + rng.normal(0.0, 0.8, size=(n, 2))
    return s


def _box(rng: np.random.Generator, grid: bool) -> Box:
    if grid:
        return Box(float(rng.integers(0, 9) * 0.25), float(rng.integers(0, 9) * 0.25),
                   float(rng.integers(1, 6) * 0.25), float(rng.integers(1, 6) * 0.25),
                   float(rng.choice([0.0, math.pi / 2, math.pi / 4, rng.uniform(0, math.pi / 2)])))
    return Box(*(float(v) for v in rng.uniform(0.0, 4.0, 2)), *(float(v) for v in rng.uniform(0.2, 1.5, 2)),
               float(rng.uniform(-math.pi, math.pi)))


CASES = [(seed, grid) for seed in range(6) for grid in (False, True)]


@pytest.mark.parametrize("seed,grid", CASES)
def test_matrices_bit_for_bit(seed: int, grid: bool) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(40):
        p = _segments(rng, int(rng.integers(0, 12)), grid)
        q = _segments(rng, int(rng.integers(0, 12)), grid)
        pts = p[:, :2] + (0.0 if grid else rng.normal(0, 0.5, size=(len(p), 2)))
        assert _same(P.point_segment_distance(pts, q), ref_psd(pts, q))
        assert _same(P.segments_intersect(p, q), ref_intersect(p, q))
        assert _same(P.segment_distance(p, q), ref_segdist(p, q))
        b = _box(rng, grid)
        assert _same(b.corners(), ref_corners(b)) and _same(b.segments(), ref_box_segments(b))
        assert _same(P.inside_convex(pts, b.corners()), ref_inside(pts, b.corners()))


@pytest.mark.parametrize("seed,grid", CASES)
def test_placement_tests_bit_for_bit(seed: int, grid: bool) -> None:
    rng = np.random.default_rng(100 + seed)
    for _ in range(60):
        boxes = [_box(rng, grid) for _ in range(int(rng.integers(0, 5)))]
        segs = np.vstack([_segments(rng, int(rng.integers(0, 10)), grid)] + [b.segments() for b in boxes])
        box = _box(rng, grid)
        for within in (math.inf, 0.3, 0.7, 0.0):
            assert _same(P.box_gap(box, segs, boxes, within=within), ref_box_gap(box, segs, boxes, within=within))
        pt = (float(rng.uniform(0, 4)), float(rng.uniform(0, 4)))
        assert _same(P.point_clearance(pt, segs, boxes), ref_point_clearance(pt, segs, boxes))
        yaw = float(rng.choice([0.0, math.pi / 2, rng.uniform(-math.pi, math.pi)]))
        assert P.first_hit(*pt, yaw, segs) == ref_first_hit(*pt, yaw, segs)
        assert _same(P.straight_path_end(*pt, yaw, segs), ref_straight_path_end(*pt, yaw, segs))
        avoid = set(range(len(segs) - 4, len(segs)))
        assert P.faces_squarely((*pt, yaw), segs, avoid) == ref_faces_squarely((*pt, yaw), segs, avoid)
        assert P.faces_squarely((*pt, yaw), segs) == ref_faces_squarely((*pt, yaw), segs)
        target = (float(rng.uniform(0, 4)), float(rng.uniform(0, 4)))
        assert P.reaches_straight((*pt, yaw), segs, target, 0.45) == ref_reaches_straight((*pt, yaw), segs, target,
                                                                                          0.45)


def test_draw_rejects_tops_of_the_wrong_length() -> None:
    """The start test reads one top height per segment: a short fixed_tops is an error, not a misread."""
    spec = P.RandomSpec(region=(0.0, 0.0, 5.0, 5.0), clearance_m=0.3, obstacle_count=(1, 1),
                        obstacle_size_m=(0.3, 0.4), obstacle_yaw_rad=(0.0, 0.0), obstacle_colors=[1],
                        obstacle_height_m=(0.5, 0.5), block_size_m=(0.3, 0.3), start_count=1,
                        start_clearance_m=0.3, min_start_block_m=0.5, max_tries=200, start_must_turn=False,
                        start_hidden_above_m=0.3)
    walls = np.array([[0, 0, 5, 0], [5, 0, 5, 5], [5, 5, 0, 5], [0, 5, 0, 0]], float)
    with pytest.raises(ValueError, match="fixed_tops"):
        P.draw(spec, np.random.default_rng(0), walls, [], None, [], fixed_tops=np.zeros(3))
