"""The simulated camera's image as vertical runs, and the blobfinder's answer from the runs.

The renderer (``raycast.render_camera``) paints each column as a few row intervals of one
face colour each, floor and sky elsewhere. ``column_runs`` computes those intervals as the
final image shows them, a nearer face hiding a farther one's rows, without an image: per
column the rows [r0, r1] and the colour of each run, top to bottom, covering every row
(sky and floor are runs too), and the column's depth. ``run_blobs`` finds the blobs in
them: each run's colour is classified once by the blobfinder's lookup table, and the
8-connected components of a class are unions of its runs (runs in adjacent columns whose
rows overlap or touch diagonally; runs of the class touching within a column are one).
Stage's blobfinder works the same way, one ray per column and blobs from the hit colours,
no image (rtv/Stage, libstage/model_blobfinder.cc, ModelBlobfinder::Update).

Every figure equals what ``BlobFinder.find_bodies`` computes on the painted image with
``cv2.connectedComponentsWithStats``: area, bounding box, the centroid as OpenCV's sum over
pixels / area in the coordinates of the class's bounding box, the same rounding, and the
same order (largest first, then class, centroid column, then OpenCV's label order: labels
in order of each component's first 2 x 2 block in raster order, OpenCV's block-based
labelling). tests/drivers/test_camera_runs.py checks this on every built-in world.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ais.drivers.blobfinder import BlobFinder
from ais.drivers.sim.raycast import face_rows, gather_hits, last_face
from ais.proto.bodies import body_maker
from ais.proto.blobfinder import Blob
from ais.proto.codec import Body

_BLOB = body_maker(Blob)

MAX_CLASSES = 63  # class bits in one int64 lookup word
# Columns of a blob row from run_blobs.
B_ID, B_AREA, B_X, B_Y, B_LEFT, B_RIGHT, B_TOP, B_BOTTOM, B_LABEL = range(9)
B_COLS = 9


@njit(cache=True, inline="always")
def _emit(run_r0, run_r1, run_rgb, n, a, b, rgb):
    run_r0[n] = a
    run_r1[n] = b
    run_rgb[n] = rgb
    return n + 1


@njit(cache=True, inline="always")
def _emit_background(run_r0, run_r1, run_rgb, n, a, b, horizon, sky, floor):
    """Rows a..b of no face: sky above the horizon row, floor from it on."""
    if a < horizon:
        n = _emit(run_r0, run_r1, run_rgb, n, a, min(b, horizon - 1), sky)
    if b >= horizon:
        n = _emit(run_r0, run_r1, run_rgb, n, max(a, horizon), b, floor)
    return n


@njit(cache=True)
def column_runs(pose, cam, cols, seg, rgb, n_total, self_owner, skin, zlim, h_img, horizon, sky, floor,
                run_start, run_r0, run_r1, run_rgb, depth, hit_t, hit_i, hit_k, n_hit, work):
    """The runs of the image render_camera paints, and its depth; returns the number of runs.

    Arguments as render_camera's, without the image: h_img rows; horizon: the first floor
    row (rows whose centre lies below H/2); sky, floor: 0xRRGGBB. Out: the runs of column c
    are run_start[c]..run_start[c + 1] - 1, top to bottom, rows run_r0..run_r1, colour
    run_rgb (0xRRGGBB); run_* hold W * H (no column has more runs than rows).
    """
    w_img = cols.shape[0]
    gather_hits(pose, cam, cols, seg, n_total, self_owner, skin, w_img, hit_t, hit_i, hit_k, n_hit, work)
    f = cam[3]
    hcam = cam[4]
    cyp = 0.5 * h_img
    occ_lo = min(zlim[0], hcam)
    occ_hi = max(zlim[1], hcam)
    # The rows already covered by nearer faces: sorted, disjoint, touching ones merged.
    cov_lo = np.empty(h_img + 1, np.int64)
    cov_hi = np.empty(h_img + 1, np.int64)
    n = 0
    for col in range(w_img):
        run_start[col] = n
        u = cols[col, 0]
        depth[col] = 0.0
        last = last_face(seg, hit_i, col, n_hit[col], occ_lo, occ_hi)
        g = 0
        # Near to far, each face shows on the rows no nearer face covers (render_camera
        # paints far to near: the same picture); the nearest face with rows gives the depth.
        for j in range(last + 1):
            i = hit_i[col, j]
            r0, r1 = face_rows(seg, i, hit_t[col, j], u, cyp, f, hcam, h_img)
            if r0 > r1:
                continue
            if g == 0:
                depth[col] = hit_t[col, j]
            colour = (np.int64(rgb[i, 0]) << 16) | (np.int64(rgb[i, 1]) << 8) | np.int64(rgb[i, 2])
            a = 0
            while a < g and cov_hi[a] < r0 - 1:
                a += 1
            e = a
            cur = r0
            while e < g and cov_lo[e] <= r1 + 1:
                if cov_lo[e] > cur and cur <= r1:
                    n = _emit(run_r0, run_r1, run_rgb, n, cur, min(cov_lo[e] - 1, r1), colour)
                cur = max(cur, cov_hi[e] + 1)
                e += 1
            if cur <= r1:
                n = _emit(run_r0, run_r1, run_rgb, n, cur, r1, colour)
            # covered intervals a..e-1 merge with [r0, r1] into one
            if e == a:
                for q in range(g, a, -1):
                    cov_lo[q] = cov_lo[q - 1]
                    cov_hi[q] = cov_hi[q - 1]
                cov_lo[a] = r0
                cov_hi[a] = r1
                g += 1
            else:
                lo = min(r0, cov_lo[a])
                hi = max(r1, cov_hi[e - 1])
                cov_lo[a] = lo
                cov_hi[a] = hi
                shift = e - a - 1
                if shift:
                    for q in range(a + 1, g - shift):
                        cov_lo[q] = cov_lo[q + shift]
                        cov_hi[q] = cov_hi[q + shift]
                    g -= shift
            if g == 1 and cov_lo[0] == 0 and cov_hi[0] == h_img - 1:
                break  # the column is full: nothing farther shows
        cur = 0
        for q in range(g):
            if cov_lo[q] > cur:
                n = _emit_background(run_r0, run_r1, run_rgb, n, cur, cov_lo[q] - 1, horizon, sky, floor)
            cur = cov_hi[q] + 1
        if cur <= h_img - 1:
            n = _emit_background(run_r0, run_r1, run_rgb, n, cur, h_img - 1, horizon, sky, floor)
        # top to bottom (faces came near to far)
        first = run_start[col]
        for q in range(first + 1, n):
            a0 = run_r0[q]
            a1 = run_r1[q]
            ac = run_rgb[q]
            k = q
            while k > first and run_r0[k - 1] > a0:
                run_r0[k] = run_r0[k - 1]
                run_r1[k] = run_r1[k - 1]
                run_rgb[k] = run_rgb[k - 1]
                k -= 1
            run_r0[k] = a0
            run_r1[k] = a1
            run_rgb[k] = ac
    run_start[w_img] = n
    return n


@njit(cache=True)
def paint_runs(run_start, run_r0, run_r1, run_rgb, img):
    """Paint the runs into img (H, W, 3) uint8: the image render_camera paints."""
    for col in range(run_start.shape[0] - 1):
        for q in range(run_start[col], run_start[col + 1]):
            p = run_rgb[q]
            r = np.uint8((p >> 16) & 0xFF)
            g = np.uint8((p >> 8) & 0xFF)
            b = np.uint8(p & 0xFF)
            for row in range(run_r0[q], run_r1[q] + 1):
                img[row, col, 0] = r
                img[row, col, 1] = g
                img[row, col, 2] = b


@njit(cache=True, inline="always")
def _root(parent, q):
    while parent[q] != q:
        parent[q] = parent[parent[q]]
        q = parent[q]
    return q


@njit(cache=True, inline="always")
def _before(out, p, q):
    """Does blob row p sort before q: larger area, then class, centroid column, label order?"""
    if out[p, B_AREA] != out[q, B_AREA]:
        return out[p, B_AREA] > out[q, B_AREA]
    if out[p, B_ID] != out[q, B_ID]:
        return out[p, B_ID] < out[q, B_ID]
    if out[p, B_X] != out[q, B_X]:
        return out[p, B_X] < out[q, B_X]
    return out[p, B_LABEL] < out[q, B_LABEL]


@njit(cache=True)
def run_blobs(run_start, run_r0, run_r1, run_rgb, h_img, lut, n_classes, min_area):
    """The blobs of the runs: an (N, B_COLS) int64 table, one row per blob, in find_bodies' order.

    lut: (3, 256) int64, bit k of lut[ch, v] set when value v of channel ch lies within class
    k's tolerance (BlobFinder's lookup tables). Per row: class, area, centroid column and row
    (rounded as BlobFinder does), left, right, top, bottom, and the OpenCV label order key.
    """
    w_img = run_start.shape[0] - 1
    n_runs = run_start[w_img]
    bits = np.empty(n_runs, np.int64)
    anyb = 0
    for q in range(n_runs):
        p = run_rgb[q]
        b = lut[0, (p >> 16) & 0xFF] & lut[1, (p >> 8) & 0xFF] & lut[2, p & 0xFF]
        bits[q] = b
        anyb |= b
    out = np.empty((0, B_COLS), np.int64)
    if anyb == 0:
        return out
    # per class run of one class: column, rows; union-find parent; component sums at the root
    cr_col = np.empty(n_runs, np.int64)
    cr_r0 = np.empty(n_runs, np.int64)
    cr_r1 = np.empty(n_runs, np.int64)
    parent = np.empty(n_runs, np.int64)
    col_first = np.empty(w_img + 1, np.int64)
    area = np.empty(n_runs, np.int64)
    sum_x = np.empty(n_runs, np.int64)
    sum_y = np.empty(n_runs, np.int64)
    box = np.empty((n_runs, 4), np.int64)
    label = np.empty(n_runs, np.int64)
    out = np.empty((n_runs * n_classes, B_COLS), np.int64)
    nb = 0
    for k in range(n_classes):
        if not (anyb >> k) & 1:
            continue
        m = 0
        count = 0
        top = h_img
        bottom = -1
        left = w_img
        right = -1
        for c in range(w_img):
            col_first[c] = m
            for q in range(run_start[c], run_start[c + 1]):
                if (bits[q] >> k) & 1:
                    a = run_r0[q]
                    b = run_r1[q]
                    if m > col_first[c] and cr_r1[m - 1] == a - 1:
                        cr_r1[m - 1] = b  # touches the run above: one run of the class
                    else:
                        cr_col[m] = c
                        cr_r0[m] = a
                        cr_r1[m] = b
                        m += 1
                    count += b - a + 1
                    top = min(top, a)
                    bottom = max(bottom, b)
                    left = min(left, c)
                    right = max(right, c)
        col_first[w_img] = m
        if count < min_area:
            continue  # as find_bodies: a class with fewer pixels has no blob
        for q in range(m):
            parent[q] = q
        for c in range(w_img - 1):
            p = col_first[c]
            pe = col_first[c + 1]
            q = pe
            qe = col_first[c + 2]
            while p < pe and q < qe:
                if cr_r0[p] <= cr_r1[q] + 1 and cr_r0[q] <= cr_r1[p] + 1:
                    rp = _root(parent, p)
                    rq = _root(parent, q)
                    if rp < rq:
                        parent[rq] = rp
                    elif rq < rp:
                        parent[rp] = rq
                # the run that ends higher can touch nothing further down the other column
                if cr_r1[p] < cr_r1[q]:
                    p += 1
                else:
                    q += 1
        for q in range(m):
            if parent[q] == q:
                area[q] = 0
                sum_x[q] = 0
                sum_y[q] = 0
                box[q, 0] = w_img
                box[q, 1] = -1
                box[q, 2] = h_img
                box[q, 3] = -1
                label[q] = h_img * w_img
        for q in range(m):
            r = _root(parent, q)
            c = cr_col[q]
            a = cr_r0[q]
            b = cr_r1[q]
            ln = b - a + 1
            # OpenCV sums pixel coordinates within the labelled box (the class's bounding box)
            area[r] += ln
            sum_x[r] += (c - left) * ln
            sum_y[r] += (a - top + b - top) * ln // 2
            box[r, 0] = min(box[r, 0], c)
            box[r, 1] = max(box[r, 1], c)
            box[r, 2] = min(box[r, 2], a)
            box[r, 3] = max(box[r, 3], b)
            label[r] = min(label[r], ((a - top) // 2) * w_img + (c - left) // 2)
        for q in range(m):
            if parent[q] != q or area[q] < min_area:
                continue
            x = int(sum_x[q] / area[q] + left + 0.5)
            y = int(sum_y[q] / area[q] + top + 0.5)
            out[nb, B_ID] = k
            out[nb, B_AREA] = area[q]
            out[nb, B_X] = min(max(x, 0), w_img - 1)
            out[nb, B_Y] = min(max(y, 0), h_img - 1)
            out[nb, B_LEFT] = box[q, 0]
            out[nb, B_RIGHT] = box[q, 1]
            out[nb, B_TOP] = box[q, 2]
            out[nb, B_BOTTOM] = box[q, 3]
            out[nb, B_LABEL] = label[q]
            # insertion into the sorted rows
            j = nb
            while j > 0 and _before(out, nb, j - 1):
                j -= 1
            if j < nb:
                row = out[nb].copy()
                for t in range(nb, j, -1):
                    out[t] = out[t - 1]
                out[j] = row
            nb += 1
    return out[:nb]


class RunBlobs:
    """A BlobFinder's answer from the runs of column_runs; one per camera (the table is built once)."""

    def __init__(self, finder: BlobFinder) -> None:
        if len(finder.classes) > MAX_CLASSES:
            raise ValueError(f"RunBlobs: at most {MAX_CLASSES} colour classes, got {len(finder.classes)}")
        # The finder's own tables, 8 classes per byte, as one word per channel value.
        lut = np.zeros((3, 256), np.int64)
        for g, group in enumerate(finder._luts):
            for ch in range(3):
                lut[ch] |= group[ch].astype(np.int64) << (8 * g)
        self.lut = lut
        self.n_classes = len(finder.classes)
        self.min_area_px = finder.min_area_px
        self.colors = [cc.rgb for cc in finder.classes]

    def bodies(self, run_start: np.ndarray, run_r0: np.ndarray, run_r1: np.ndarray, run_rgb: np.ndarray,
               h_img: int, depth: np.ndarray) -> list[Body]:
        """The blobs as find_bodies gives them (dumped Blob bodies, largest first)."""
        rows = run_blobs(run_start, run_r0, run_r1, run_rgb, h_img, self.lut, self.n_classes,
                         self.min_area_px).tolist()
        colors = self.colors
        blobs: list[Body] = []
        for cls, area, x, y, left, right, top, bottom, _ in rows:
            rng = float(depth[x])
            blobs.append(_BLOB(id=cls, color=colors[cls], area=area, x=x, y=y, left=left, right=right, top=top,
                               bottom=bottom, range=rng if rng > 0.0 else 0.0))
        return blobs


__all__ = ["MAX_CLASSES", "RunBlobs", "column_runs", "paint_runs", "run_blobs"]
