"""Numba kernels of placement's planar geometry, one scalar pair at a time.

placement.py tests each drawn candidate against tens of segments. Written as numpy calls on
tiny arrays that costs numpy's per-call overhead tens of thousands of times per layout; here
each test is one compiled loop. The arithmetic is the numpy code's, operation by operation,
so every result is bit for bit the same (and with it every seeded layout,
tests/drivers/test_sim_layout_golden.py):

- no ``fastmath``: LLVM then neither reorders nor fuses a multiply and an add into an FMA,
  and numpy's elementwise ufuncs do neither either;
- a two-term dot product (numpy's ``einsum`` over a last axis of 2) is ``x0 * y0 + x1 * y1``,
  ``np.linalg.norm(v, axis=-1)`` of 2-vectors is ``sqrt(x * x + y * y)`` (not hypot);
- ``np.clip`` and ``np.sign`` keep NaN, as below; comparisons are the numpy code's own
  (``<`` vs ``<=``), and minima keep the first index of a tie, as ``np.argmin``.

Segments are rows x1, y1, x2, y2 [m] of a C-contiguous float64 table; ``n`` says how many of
its rows are in use (the placement fills a preallocated table). Box corners are (4, 2)
counter-clockwise, from ``Box.corners`` (numpy's matmul, kept as it is: its BLAS may fuse).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

INSIDE_TOL = 1e-12  # inside_convex: a point this close outside an edge (cross product) is in
RAY_DEN_MIN = 1e-12  # a ray this close to parallel to a segment misses it
RAY_U_TOL = 1e-12  # a ray hits a segment up to this far past either end (fraction of its length)


@njit(cache=True, inline="always")
def _sign(v: float) -> float:
    """np.sign: -1, 0 or 1; NaN stays NaN."""
    if v > 0.0:
        return 1.0
    if v < 0.0:
        return -1.0
    return v


@njit(cache=True, inline="always")
def _minimum(a: float, b: float) -> float:
    """np.minimum: the smaller, NaN if either is."""
    if a < b or a != a:
        return a
    return b


@njit(cache=True, inline="always")
def psd(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    """Distance from point p to segment a-b (a zero-length segment: to its point)."""
    abx = bx - ax
    aby = by - ay
    apx = px - ax
    apy = py - ay
    den = abx * abx + aby * aby
    if not den > 0.0:
        den = 1.0
    t = (apx * abx + apy * aby) / den
    if t < 0.0:  # np.clip(t, 0, 1), NaN kept
        t = 0.0
    elif t > 1.0:
        t = 1.0
    cx = ax + t * abx
    cy = ay + t * aby
    dx = px - cx
    dy = py - cy
    return math.sqrt(dx * dx + dy * dy)


@njit(cache=True)
def point_segment_distance_one(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    """psd callable from Python."""
    return psd(px, py, ax, ay, bx, by)


@njit(cache=True, inline="always")
def _orient(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> float:
    """Sign of the cross product (b - a) x (c - a)."""
    return _sign((bx - ax) * (cy - ay) - (by - ay) * (cx - ax))


@njit(cache=True, inline="always")
def crosses(p1x: float, p1y: float, p2x: float, p2y: float, q1x: float, q1y: float, q2x: float, q2y: float) -> bool:
    """Whether segment p properly crosses or touches segment q (not when all four are collinear)."""
    d1 = _orient(q1x, q1y, q2x, q2y, p1x, p1y)
    d2 = _orient(q1x, q1y, q2x, q2y, p2x, p2y)
    d3 = _orient(p1x, p1y, p2x, p2y, q1x, q1y)
    d4 = _orient(p1x, p1y, p2x, p2y, q2x, q2y)
    return (d1 * d2 <= 0.0) and (d3 * d4 <= 0.0) and not (d1 == 0.0 and d2 == 0.0 and d3 == 0.0 and d4 == 0.0)


@njit(cache=True, inline="always")
def _seg_seg(p1x: float, p1y: float, p2x: float, p2y: float, q1x: float, q1y: float, q2x: float, q2y: float) -> float:
    """Shortest distance between segments p and q: 0 if they cross, else the least endpoint distance."""
    d = _minimum(_minimum(_minimum(psd(p1x, p1y, q1x, q1y, q2x, q2y), psd(p2x, p2y, q1x, q1y, q2x, q2y)),
                          psd(q1x, q1y, p1x, p1y, p2x, p2y)), psd(q2x, q2y, p1x, p1y, p2x, p2y))
    if crosses(p1x, p1y, p2x, p2y, q1x, q1y, q2x, q2y):
        return 0.0
    return d


@njit(cache=True, inline="always")
def _inside(px: float, py: float, poly: np.ndarray) -> bool:
    """Whether p lies inside (or on) the counter-clockwise convex polygon poly (P, 2)."""
    m = poly.shape[0]
    for i in range(m):
        j = i + 1 if i + 1 < m else 0
        ax = poly[i, 0]
        ay = poly[i, 1]
        cross = (poly[j, 0] - ax) * (py - ay) - (poly[j, 1] - ay) * (px - ax)
        if not cross >= -INSIDE_TOL:
            return False
    return True


# ---------------------------------------------------------------- the public functions' matrices

@njit(cache=True)
def point_segment_matrix(points: np.ndarray, segs: np.ndarray) -> np.ndarray:
    """(K, N) distance of each point (K, 2) to each segment (N, 4)."""
    k, n = points.shape[0], segs.shape[0]
    out = np.empty((k, n))
    for i in range(k):
        for j in range(n):
            out[i, j] = psd(points[i, 0], points[i, 1], segs[j, 0], segs[j, 1], segs[j, 2], segs[j, 3])
    return out


@njit(cache=True)
def crossing_matrix(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(M, N) whether segment i of p crosses or touches segment j of q."""
    m, n = p.shape[0], q.shape[0]
    out = np.empty((m, n), np.bool_)
    for i in range(m):
        for j in range(n):
            out[i, j] = crosses(p[i, 0], p[i, 1], p[i, 2], p[i, 3], q[j, 0], q[j, 1], q[j, 2], q[j, 3])
    return out


@njit(cache=True)
def segment_matrix(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(M, N) shortest distance between segment i of p and segment j of q."""
    m, n = p.shape[0], q.shape[0]
    out = np.empty((m, n))
    for i in range(m):
        for j in range(n):
            out[i, j] = _seg_seg(p[i, 0], p[i, 1], p[i, 2], p[i, 3], q[j, 0], q[j, 1], q[j, 2], q[j, 3])
    return out


@njit(cache=True)
def inside_many(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """(K,) whether each point lies inside (or on) the convex polygon."""
    out = np.empty(points.shape[0], np.bool_)
    for i in range(points.shape[0]):
        out[i] = _inside(points[i, 0], points[i, 1], poly)
    return out


@njit(cache=True)
def inside_one(px: float, py: float, poly: np.ndarray) -> bool:
    """_inside callable from Python."""
    return _inside(px, py, poly)


# ---------------------------------------------------------------- the placement's tests

@njit(cache=True)
def box_in_region(corners: np.ndarray, x0: float, y0: float, x1: float, y1: float) -> bool:
    """Whether every corner lies in the rectangle (edges included)."""
    for i in range(4):
        x = corners[i, 0]
        y = corners[i, 1]
        if not (x >= x0 and x <= x1 and y >= y0 and y <= y1):
            return False
    return True


@njit(cache=True)
def box_segment_gap(corners: np.ndarray, segs: np.ndarray, n: int, near_sq: float, stop: float) -> float:
    """[m] least distance from the box's edges to the first n segments (inf without any).

    near_sq >= 0: segments whose bounding box is farther than sqrt(near_sq) from the
    corners' bounding box are skipped (placement._near_sq); < 0: none is. Once a distance
    below ``stop`` is found it is returned at once: a result below ``stop`` says only that
    the gap is, one at or above it is the gap.
    """
    lox = min(min(corners[0, 0], corners[1, 0]), min(corners[2, 0], corners[3, 0]))
    hix = max(max(corners[0, 0], corners[1, 0]), max(corners[2, 0], corners[3, 0]))
    loy = min(min(corners[0, 1], corners[1, 1]), min(corners[2, 1], corners[3, 1]))
    hiy = max(max(corners[0, 1], corners[1, 1]), max(corners[2, 1], corners[3, 1]))
    gap = np.inf
    for j in range(n):
        q1x, q1y, q2x, q2y = segs[j, 0], segs[j, 1], segs[j, 2], segs[j, 3]
        if near_sq >= 0.0:
            sx0, sx1 = (q1x, q2x) if q1x < q2x else (q2x, q1x)
            sy0, sy1 = (q1y, q2y) if q1y < q2y else (q2y, q1y)
            dx = max(0.0, max(sx0 - hix, lox - sx1))
            dy = max(0.0, max(sy0 - hiy, loy - sy1))
            if not dx * dx + dy * dy <= near_sq:
                continue
        for i in range(4):
            k = i + 1 if i < 3 else 0
            d = _seg_seg(corners[i, 0], corners[i, 1], corners[k, 0], corners[k, 1], q1x, q1y, q2x, q2y)
            gap = _minimum(gap, d)
            if gap < stop or gap == 0.0:
                return gap
    return gap


@njit(cache=True)
def point_clearance(px: float, py: float, segs: np.ndarray, n: int, corners: np.ndarray, nb: int) -> float:
    """[m] distance from p to the nearest of the first n segments; 0 inside one of the first
    nb boxes (corners (B, 4, 2)); inf without segments."""
    for b in range(nb):
        if _inside(px, py, corners[b]):
            return 0.0
    if n == 0:
        return np.inf
    best = np.inf
    for j in range(n):
        best = _minimum(best, psd(px, py, segs[j, 0], segs[j, 1], segs[j, 2], segs[j, 3]))
    return best


@njit(cache=True)
def point_box_clearance(px: float, py: float, corners: np.ndarray) -> float:
    """[m] distance from p to a box's edges; 0 inside it."""
    if _inside(px, py, corners):
        return 0.0
    best = np.inf
    for i in range(4):
        k = i + 1 if i < 3 else 0
        best = _minimum(best, psd(px, py, corners[i, 0], corners[i, 1], corners[k, 0], corners[k, 1]))
    return best


@njit(cache=True)
def first_hit(x: float, y: float, dx: float, dy: float, segs: np.ndarray, n: int) -> tuple[float, int]:
    """(distance along the ray, index) of the first of the first n segments that the ray
    from (x, y) along the unit vector (dx, dy) meets; (inf, -1) if none."""
    best = np.inf
    hit = -1
    for j in range(n):
        ex = segs[j, 2] - segs[j, 0]
        ey = segs[j, 3] - segs[j, 1]
        den = dx * ey - dy * ex
        if not abs(den) > RAY_DEN_MIN:
            continue
        ax = segs[j, 0] - x
        ay = segs[j, 1] - y
        t = (ax * ey - ay * ex) / den
        u = (ax * dy - ay * dx) / den
        if t >= 0.0 and u >= -RAY_U_TOL and u <= 1 + RAY_U_TOL and (hit < 0 or t < best):
            best = t
            hit = j
    return best, hit


@njit(cache=True)
def crossed_above(x1: float, y1: float, x2: float, y2: float, segs: np.ndarray, n: int, tops: np.ndarray,
                  above: float) -> bool:
    """Whether segment (x1, y1)-(x2, y2) crosses one of the first n segments whose top is above ``above``."""
    for j in range(n):
        if tops[j] > above and crosses(x1, y1, x2, y2, segs[j, 0], segs[j, 1], segs[j, 2], segs[j, 3]):
            return True
    return False
