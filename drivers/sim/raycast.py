"""Numba kernels that cast every ray of one robot against the scene.

The scene is one packed float table ``seg``: static segments first, then the outlines of the
robots. A kernel takes all rays of one robot at once and loops over segments outside, rays
inside: the inner loop has no branches, so LLVM vectorises it, and a segment whose bounding
box lies beyond the rays' reach is skipped with four comparisons. For the worlds of this
project (tens to a few hundred segments) this beats walking a grid per ray by 2-3x, because
a grid walk pays its set-up per ray while this pays per segment. One kernel call per robot
and sensor kind keeps the Python dispatch cost (about 1 us per call) off the hot path.

Skin: a body pushing into a wall overlaps it by up to its speed times the physics step
before the contact is solved, which can put a sensor that sits a few millimetres inside the
body's edge behind the wall line for a step. So hits up to ``skin`` behind a ray's origin
count, at distance 0: the space just behind a sensor is inside its own body, where a wall
can only be by overlap. (Sensors must sit on or inside the body outline.)
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Columns of the packed segment table.
X1, Y1, X2, Y2, ZB, ZT, KIND, OWNER = range(8)
SEG_COLS = 8
MARKER_KIND = 3.0  # SEG_MARKER: camera only
STATIC_OWNER = -1.0

MAX_HITS = 32  # hits kept per camera column (nearest first)
MARKER_BIAS_M = 1e-4  # a marker painted on a wall wins the tie with the wall behind it
NEAR_M = 1e-6  # camera near plane: faces closer than this along the axis are not drawn
INV_SQRT2 = 1.0 / math.sqrt(2.0)
FAR = 1e30  # "no hit" (finite, so the vectorised loops need no inf handling)

# Sensor parameter table columns (one row per sensor) for cast_rangers.
N_PARAMS = 8
P_MODEL, P_MIN, P_MAX, P_CONST, P_PROP, P_TAB0, P_TABN, P_UNI = range(N_PARAMS)
MODEL_SONAR = 0.0
MODEL_IR = 1.0

# Arithmetic may be reordered and contracted; infinities and NaNs keep their meaning.
_FAST = {"nsz", "arcp", "contract", "afn", "reassoc"}


@njit(cache=True, fastmath=_FAST, inline="always")
def _hit(sx, sy, ex, ey, ox, oy, dx, dy, skin):
    """Ray parameter where the ray (o, d) meets segment (s, s + e), FAR if it misses.

    Solves o + t d = s + u e by cross products: t = (w x e) / (d x e), u = (w x d) / (d x e)
    with w = s - o; a hit needs 0 <= u <= 1 and t >= -skin, and t < 0 counts as 0 (see
    SKIN in the module notes).
    """
    den = dx * ey - dy * ex
    wx = sx - ox
    wy = sy - oy
    tn = wx * ey - wy * ex
    un = wx * dy - wy * dx
    sg = 1.0 if den >= 0.0 else -1.0
    ad = den * sg
    tn = tn * sg
    un = un * sg
    ok = (ad > 1e-15) & (tn >= -skin * ad) & (un >= 0.0) & (un <= ad)
    return max(tn / ad, 0.0) if ok else FAR


@njit(cache=True, fastmath=_FAST, inline="always")
def _cast_segment(sx, sy, ex, ey, ox, oy, dx, dy, n, skin, out):
    """out[k] = hit of ray k on segment (s, s + e), FAR if it misses."""
    for k in range(n):
        out[k] = _hit(sx, sy, ex, ey, ox[k], oy[k], dx[k], dy[k], skin)


@njit(cache=True, fastmath=_FAST, inline="always")
def _cast_segment_min(sx, sy, ex, ey, ox, oy, dx, dy, n, skin, best):
    """best[k] = min(best[k], hit of ray k on segment (s, s + e))."""
    for k in range(n):
        best[k] = min(best[k], _hit(sx, sy, ex, ey, ox[k], oy[k], dx[k], dy[k], skin))


@njit(cache=True, inline="always")
def _beyond(seg, i, cx, cy, reach):
    """Is segment i's bounding box farther than reach from (cx, cy) along x or y?"""
    x1 = seg[i, X1]
    x2 = seg[i, X2]
    y1 = seg[i, Y1]
    y2 = seg[i, Y2]
    return (min(x1, x2) > cx + reach or max(x1, x2) < cx - reach
            or min(y1, y2) > cy + reach or max(y1, y2) < cy - reach)


@njit(cache=True)
def cast_rangers(pose, rays, noise, seg, n_total, self_owner, skin, params, table, ranges, raw, work):
    """All range rays of one robot, then each sensor's model; fills ranges and raw.

    rays: (R, 6) local x [m], local y [m], local angle [rad], reach [m], sensor index,
    angular noise sd [rad]; params: (S, N_PARAMS) per sensor (P_* columns); table: (T, 3) IR lookup
    rows distance [m], raw, noise fraction; noise: R + S standard normals (ray directions,
    then readings); work: (5, R) scratch. Markers and the robot's own outline are not seen.
    """
    c = math.cos(pose[2])
    s = math.sin(pose[2])
    n_rays = rays.shape[0]
    n_sens = params.shape[0]
    ox = work[0]
    oy = work[1]
    dx = work[2]
    dy = work[3]
    best = work[4]
    reach = 0.0
    for r in range(n_rays):
        lx = rays[r, 0]
        ly = rays[r, 1]
        ox[r] = pose[0] + c * lx - s * ly
        oy[r] = pose[1] + s * lx + c * ly
        a = pose[2] + rays[r, 2] + rays[r, 5] * noise[r]
        dx[r] = math.cos(a)
        dy[r] = math.sin(a)
        best[r] = rays[r, 3]
        reach = max(reach, math.sqrt(lx * lx + ly * ly) + rays[r, 3] + skin)
    for i in range(n_total):
        if seg[i, KIND] == MARKER_KIND or seg[i, OWNER] == self_owner:
            continue
        if _beyond(seg, i, pose[0], pose[1], reach):
            continue
        _cast_segment_min(seg[i, X1], seg[i, Y1], seg[i, X2] - seg[i, X1], seg[i, Y2] - seg[i, Y1],
                          ox, oy, dx, dy, n_rays, skin, best)
    for k in range(n_sens):
        ranges[k] = FAR
    for r in range(n_rays):
        k = int(rays[r, 4])
        ranges[k] = min(ranges[k], best[r])
    for k in range(n_sens):
        d = ranges[k]
        z = noise[n_rays + k]
        lo = params[k, P_MIN]
        hi = params[k, P_MAX]
        if params[k, P_MODEL] == MODEL_SONAR:
            if d < hi:
                d = d + (params[k, P_CONST] + params[k, P_PROP] * d) * z
                if params[k, P_UNI] > 0.0:
                    # erf(z / sqrt 2) of a standard normal is uniform on (-1, 1): MobileSim's
                    # uniform error from the same draw (NoiseSpec allows one model or the other).
                    d = d + params[k, P_UNI] * math.erf(z * INV_SQRT2)
                ranges[k] = min(max(d, lo), hi)
            else:
                ranges[k] = hi  # no echo
            raw[k] = 0.0
        else:
            t0 = int(params[k, P_TAB0])
            last = t0 + int(params[k, P_TABN]) - 1
            if d >= table[last, 0]:
                v = table[last, 1]
                frac = table[last, 2]
            elif d <= table[t0, 0]:
                v = table[t0, 1]
                frac = table[t0, 2]
            else:
                j = t0
                while table[j + 1, 0] < d:
                    j += 1
                w = (d - table[j, 0]) / (table[j + 1, 0] - table[j, 0])
                v = table[j, 1] + w * (table[j + 1, 1] - table[j, 1])
                frac = table[j, 2] + w * (table[j + 1, 2] - table[j, 2])
            top = 0.0
            for j in range(t0, last + 1):
                top = max(top, table[j, 1])
            raw[k] = min(max(v + frac * v * z, 0.0), top)
            ranges[k] = min(max(d, lo), hi)


@njit(cache=True, inline="always")
def gather_hits(pose, cam, cols, seg, n_total, self_owner, skin, w_img, hit_t, hit_i, hit_k, n_hit, work):
    """Every face along every camera column within range, nearest first (see render_camera).

    Fills hit_t (ray distance [m]), hit_i (segment row) and hit_k (sort key: markers a hair
    nearer, so a marker painted on a wall wins the tie) per column, n_hit per column; each
    segment is tested only on the columns its ends project to (clipped to the space in front).
    Inlined into each camera kernel: one definition of which faces a column holds.
    """
    c = math.cos(pose[2])
    s = math.sin(pose[2])
    ox = pose[0] + c * cam[0] - s * cam[1]
    oy = pose[1] + s * cam[0] + c * cam[1]
    yaw = pose[2] + cam[2]
    cyaw = math.cos(yaw)
    syaw = math.sin(yaw)
    f = cam[3]
    tmax = cam[5]
    oxs = work[0]
    oys = work[1]
    dxs = work[2]
    dys = work[3]
    tcol = np.empty(w_img)
    for col in range(w_img):
        u = cols[col, 0]
        v = cols[col, 1]
        oxs[col] = ox
        oys[col] = oy
        dxs[col] = cyaw * u - syaw * v
        dys[col] = syaw * u + cyaw * v
        n_hit[col] = 0
    half_w = 0.5 * w_img
    for i in range(n_total):
        if seg[i, OWNER] == self_owner or _beyond(seg, i, ox, oy, tmax + skin):
            continue
        # ends in the camera frame: a forward, b to the left
        px = seg[i, X1] - ox
        py = seg[i, Y1] - oy
        qx = seg[i, X2] - ox
        qy = seg[i, Y2] - oy
        a1 = cyaw * px + syaw * py
        b1 = -syaw * px + cyaw * py
        a2 = cyaw * qx + syaw * qy
        b2 = -syaw * qx + cyaw * qy
        if a1 < -skin and a2 < -skin:
            continue
        if min(a1, a2) < 0.0:
            # reaches behind the lens (within the skin): test every column
            lo = 0
            hi = w_img - 1
        else:
            if a1 < NEAR_M:
                w = (NEAR_M - a1) / (a2 - a1)
                a1 = NEAR_M
                b1 = b1 + w * (b2 - b1)
            elif a2 < NEAR_M:
                w = (NEAR_M - a2) / (a1 - a2)
                a2 = NEAR_M
                b2 = b2 + w * (b1 - b2)
            # column of a point: centre c + 0.5 = W/2 - f * b / a
            c1 = half_w - f * b1 / a1 - 0.5
            c2 = half_w - f * b2 / a2 - 0.5
            lo = int(max(0.0, math.floor(min(c1, c2)) - 1.0))
            hi = int(min(w_img - 1.0, math.ceil(max(c1, c2)) + 1.0))
        if lo > hi:
            continue
        n_c = hi - lo + 1
        _cast_segment(seg[i, X1], seg[i, Y1], seg[i, X2] - seg[i, X1], seg[i, Y2] - seg[i, Y1],
                      oxs[lo:hi + 1], oys[lo:hi + 1], dxs[lo:hi + 1], dys[lo:hi + 1], n_c, skin, tcol)
        bias = MARKER_BIAS_M if seg[i, KIND] == MARKER_KIND else 0.0
        for k in range(n_c):
            t = tcol[k]
            if t >= tmax:
                continue
            col = lo + k
            key = t - bias
            nh = n_hit[col]
            if nh == MAX_HITS:
                if key >= hit_k[col, nh - 1]:
                    continue
                nh -= 1
            j = nh
            while j > 0 and hit_k[col, j - 1] > key:
                hit_t[col, j] = hit_t[col, j - 1]
                hit_i[col, j] = hit_i[col, j - 1]
                hit_k[col, j] = hit_k[col, j - 1]
                j -= 1
            hit_t[col, j] = t
            hit_i[col, j] = i
            hit_k[col, j] = key
            n_hit[col] = nh + 1


@njit(cache=True, inline="always")
def occludes(seg, i, occ_lo, occ_hi):
    """Does face i hide everything behind it: does it span every height in the scene and the
    eye (occ_lo..occ_hi)?"""
    return seg[i, ZB] <= occ_lo and seg[i, ZT] >= occ_hi


@njit(cache=True, inline="always")
def last_face(seg, hit_i, col, nh, occ_lo, occ_hi):
    """Index of the farthest hit of column col that can show: the first that occludes."""
    for j in range(nh):
        if occludes(seg, hit_i[col, j], occ_lo, occ_hi):
            return j
    return nh - 1


@njit(cache=True, inline="always")
def face_rows(seg, i, t, u, cyp, f, hcam, h_img):
    """First and last image row of face i hit at ray distance t in a column of forward
    component u (rows whose centres lie within the face's heights; r0 > r1: none)."""
    d = max(t * u, NEAR_M)  # perpendicular depth along the optical axis
    r0 = max(0, int(math.ceil(cyp - f * (seg[i, ZT] - hcam) / d - 0.5)))
    r1 = min(h_img - 1, int(math.floor(cyp - f * (seg[i, ZB] - hcam) / d - 0.5)))
    return r0, r1


@njit(cache=True)
def render_camera(pose, cam, cols, seg, rgb, n_total, self_owner, skin, zlim, background, img, depth,
                  hit_t, hit_i, hit_k, n_hit, work):
    """Render an RGB image by one ray per column, painting faces near to far.

    cam: local x, local y, local yaw [rad], focal length [px], mount height [m], max range [m];
    cols: (W, 2) per column the unit direction in the camera frame (forward, left);
    zlim: lowest bottom and highest top [m] of anything in the scene; background: (H, W, 3)
    sky above the horizon, floor below; depth[c]: distance [m] to the nearest face painted
    in column c, 0 when none. hit_t/hit_i/hit_k (W, MAX_HITS), n_hit (W,), work (4, W):
    scratch. The robot's own outline is not seen.
    """
    h_img = img.shape[0]
    w_img = img.shape[1]
    gather_hits(pose, cam, cols, seg, n_total, self_owner, skin, w_img, hit_t, hit_i, hit_k, n_hit, work)
    f = cam[3]
    hcam = cam[4]
    cyp = 0.5 * h_img
    # A flat loop: numba's broadcasting img[:] = background costs 25x more.
    flat = img.reshape(-1)
    src = background.reshape(-1)
    for k in range(flat.shape[0]):
        flat[k] = src[k]
    # A face hides everything behind it when it spans every height in the scene and the eye.
    occ_lo = min(zlim[0], hcam)
    occ_hi = max(zlim[1], hcam)
    for col in range(w_img):
        u = cols[col, 0]
        depth[col] = 0.0
        last = last_face(seg, hit_i, col, n_hit[col], occ_lo, occ_hi)
        # Painter's order, far to near: the same picture as painting near to far onto rows
        # still empty; the nearest face that covers a row gives the column's depth.
        for j in range(last, -1, -1):
            i = hit_i[col, j]
            r0, r1 = face_rows(seg, i, hit_t[col, j], u, cyp, f, hcam, h_img)
            if r0 > r1:
                continue
            depth[col] = hit_t[col, j]
            for r in range(r0, r1 + 1):
                img[r, col, 0] = rgb[i, 0]
                img[r, col, 1] = rgb[i, 1]
                img[r, col, 2] = rgb[i, 2]


@njit(cache=True)
def place_outlines(poses, local, owner_of, out, first):
    """Write each body's outline (local (K, 2) ring per body) into out rows from first on.

    poses: (B, 3) world pose per body; owner_of: (B,) owner id per body; local: (B, K, 2)
    with K outline vertices, unused vertices repeated. Columns other than x, y are kept.
    """
    row = first
    for b in range(poses.shape[0]):
        c = math.cos(poses[b, 2])
        s = math.sin(poses[b, 2])
        k_n = local.shape[1]
        for k in range(k_n):
            ax = local[b, k, 0]
            ay = local[b, k, 1]
            bx = local[b, (k + 1) % k_n, 0]
            by = local[b, (k + 1) % k_n, 1]
            out[row, X1] = poses[b, 0] + c * ax - s * ay
            out[row, Y1] = poses[b, 1] + s * ax + c * ay
            out[row, X2] = poses[b, 0] + c * bx - s * by
            out[row, Y2] = poses[b, 1] + s * bx + c * by
            out[row, OWNER] = owner_of[b]
            row += 1
    return row
