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
same order: largest first, then class, centroid column, then OpenCV's label order. Its
default 8-way algorithm is Spaghetti (Bolelli et al. 2019; OpenCV's documentation of
ConnectedComponentsAlgorithmsTypes, CCL_DEFAULT), which labels 2 x 2 blocks, so its labels
are not in row-major order (as the documentation of connectedComponents notes) but in the
order of each component's first block in raster order. tests/drivers/test_camera_runs.py
checks all of it on every built-in world and on synthetic runs.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ais.drivers.blobfinder import BlobFinder
from ais.drivers.sim.raycast import MAX_HITS, face_rows, gather_hits, occludes
from ais.proto.bodies import body_maker
from ais.proto.blobfinder import Blob
from ais.proto.codec import Body

_BLOB = body_maker(Blob)

MAX_CLASSES = 63  # class bits in one int64 lookup word
# Runs in one column at most: a face showing in g gaps between nearer faces is g runs and
# closes all those gaps but the two at its ends, so F faces leave G gaps and at most
# 2F + 1 - G face runs; the gaps are G background runs, one more where the horizon splits
# one. At most 2F + 2, F <= MAX_HITS (and never more than the column's rows).
RUNS_PER_COLUMN = 2 * MAX_HITS + 2
# Rows of the runs table: first row, last row, colour 0xRRGGBB of each run.
RUN_R0, RUN_R1, RUN_RGB = range(3)
# Columns of a blob row from run_blobs.
B_ID, B_AREA, B_X, B_Y, B_LEFT, B_RIGHT, B_TOP, B_BOTTOM, B_LABEL = range(9)
B_COLS = 9


@njit(cache=True, inline="always")
def _background(end, colour, a, b, horizon, sky, floor):
    """Rows a..b of no face: sky above the horizon row, floor from it on."""
    if a < horizon:
        end[a] = min(b, horizon - 1)
        colour[a] = sky
    if b >= horizon:
        end[max(a, horizon)] = b
        colour[max(a, horizon)] = floor


@njit(cache=True)
def column_runs(pose, cam, cols, seg, rgb, n_total, self_owner, skin, zlim, h_img, horizon, sky, floor,
                run_start, runs, depth):
    """The runs of the image render_camera paints, and its depth; returns the number of runs.

    Arguments as render_camera's, without the image and scratch: h_img rows; horizon: the
    first floor row (rows whose centre lies below H/2); sky, floor: 0xRRGGBB. Out: the runs
    of column c are run_start[c]..run_start[c + 1] - 1 of runs (3, W * min(H,
    RUNS_PER_COLUMN)), top to bottom, rows RUN_R0..RUN_R1, colour RUN_RGB.
    """
    w_img = cols.shape[0]
    # scratch made here: the dispatcher unboxes each array argument (~65 ns), more than this costs
    hit_t = np.empty((w_img, MAX_HITS))
    hit_i = np.empty((w_img, MAX_HITS), np.int64)
    hit_k = np.empty((w_img, MAX_HITS))
    n_hit = np.empty(w_img, np.int64)
    work = np.empty((4, w_img))
    gather_hits(pose, cam, cols, seg, n_total, self_owner, skin, w_img, hit_t, hit_i, hit_k, n_hit, work)
    run_r0 = runs[RUN_R0]
    run_r1 = runs[RUN_R1]
    run_rgb = runs[RUN_RGB]
    f = cam[3]
    hcam = cam[4]
    cyp = 0.5 * h_img
    occ_lo = min(zlim[0], hcam)
    occ_hi = max(zlim[1], hcam)
    # The rows already covered by nearer faces: sorted, disjoint, touching ones merged.
    cov_lo = np.empty(h_img + 1, np.int64)
    cov_hi = np.empty(h_img + 1, np.int64)
    # The column's runs by first row (they never share one): last row and colour.
    end = np.empty(h_img, np.int64)
    colour_at = np.empty(h_img, np.int64)
    n = 0
    for col in range(w_img):
        run_start[col] = n
        u = cols[col, 0]
        depth[col] = 0.0
        g = 0
        # Near to far, each face shows on the rows no nearer face covers, up to the first
        # that occludes (render_camera paints far to near from it: the same picture); the
        # nearest face with rows gives the depth.
        for j in range(n_hit[col]):
            i = hit_i[col, j]
            r0, r1 = face_rows(seg, i, hit_t[col, j], u, cyp, f, hcam, h_img)
            if r0 > r1:
                if occludes(seg, i, occ_lo, occ_hi):
                    break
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
                    end[cur] = min(cov_lo[e] - 1, r1)
                    colour_at[cur] = colour
                cur = max(cur, cov_hi[e] + 1)
                e += 1
            if cur <= r1:
                end[cur] = r1
                colour_at[cur] = colour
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
            if occludes(seg, i, occ_lo, occ_hi) or (g == 1 and cov_lo[0] == 0 and cov_hi[0] == h_img - 1):
                break  # nothing farther shows
        cur = 0
        for q in range(g):
            if cov_lo[q] > cur:
                _background(end, colour_at, cur, cov_lo[q] - 1, horizon, sky, floor)
            cur = cov_hi[q] + 1
        if cur <= h_img - 1:
            _background(end, colour_at, cur, h_img - 1, horizon, sky, floor)
        # the runs tile the column: top to bottom from row 0
        r = 0
        while r < h_img:
            run_r0[n] = r
            run_r1[n] = end[r]
            run_rgb[n] = colour_at[r]
            n += 1
            r = end[r] + 1
    run_start[w_img] = n
    return n


@njit(cache=True)
def paint_runs(run_start, runs, img):
    """Paint the runs into img (H, W, 3) uint8: the image render_camera paints."""
    for col in range(run_start.shape[0] - 1):
        for q in range(run_start[col], run_start[col + 1]):
            p = runs[RUN_RGB, q]
            r = np.uint8((p >> 16) & 0xFF)
            g = np.uint8((p >> 8) & 0xFF)
            b = np.uint8(p & 0xFF)
            for row in range(runs[RUN_R0, q], runs[RUN_R1, q] + 1):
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
def run_blobs(run_start, runs, h_img, lut, n_classes, min_area, out):
    """The blobs of the runs into out (M, B_COLS) int64, in find_bodies' order; returns their number.

    lut: (3, 256) int64, bit k of lut[ch, v] set when value v of channel ch lies within class
    k's tolerance (BlobFinder's lookup tables). Per row: class, area, centroid column and row
    (rounded as BlobFinder does), left, right, top, bottom, and the OpenCV label order key.
    More blobs than out has rows: the count only (call again with a larger out).
    """
    w_img = run_start.shape[0] - 1
    n_runs = run_start[w_img]
    run_r0 = runs[RUN_R0]
    run_r1 = runs[RUN_R1]
    run_rgb = runs[RUN_RGB]
    anyb = 0
    for q in range(n_runs):
        p = run_rgb[q]
        anyb |= lut[0, (p >> 16) & 0xFF] & lut[1, (p >> 8) & 0xFF] & lut[2, p & 0xFF]
    if anyb == 0:
        return 0  # most images: no run of any class
    # One block of scratch: class bits per run; per run of one class its column and rows and
    # union-find parent; per component (at its root run) area, sums, box and label key.
    scratch = np.empty((14, n_runs + w_img + 1), np.int64)
    bits = scratch[0]
    for q in range(n_runs):
        p = run_rgb[q]
        bits[q] = lut[0, (p >> 16) & 0xFF] & lut[1, (p >> 8) & 0xFF] & lut[2, p & 0xFF]
    cr_col = scratch[1]
    cr_r0 = scratch[2]
    cr_r1 = scratch[3]
    parent = scratch[4]
    col_first = scratch[5]
    area = scratch[6]
    sum_x = scratch[7]
    sum_y = scratch[8]
    b_left = scratch[9]
    b_right = scratch[10]
    b_top = scratch[11]
    b_bottom = scratch[12]
    label = scratch[13]
    row = np.empty(B_COLS, np.int64)
    nb = 0
    for k in range(n_classes):
        if not (anyb >> k) & 1:
            continue
        m = 0
        count = 0
        top = h_img
        left = w_img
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
                    left = min(left, c)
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
                b_left[q] = w_img
                b_right[q] = -1
                b_top[q] = h_img
                b_bottom[q] = -1
                label[q] = h_img * w_img
        for q in range(m):
            r = _root(parent, q)
            c = cr_col[q]
            a = cr_r0[q]
            b = cr_r1[q]
            ln = b - a + 1
            # OpenCV sums pixel coordinates within the box it labels (the class's bounding box)
            area[r] += ln
            sum_x[r] += (c - left) * ln
            sum_y[r] += (a - top + b - top) * ln // 2
            b_left[r] = min(b_left[r], c)
            b_right[r] = max(b_right[r], c)
            b_top[r] = min(b_top[r], a)
            b_bottom[r] = max(b_bottom[r], b)
            label[r] = min(label[r], ((a - top) // 2) * w_img + (c - left) // 2)
        for q in range(m):
            if parent[q] != q or area[q] < min_area:
                continue
            if nb >= out.shape[0]:
                nb += 1  # out is full: count only
                continue
            # the centroid as OpenCV's (sum / area in the box) rounded as BlobFinder._add
            x = int(sum_x[q] / area[q] + left + 0.5)
            y = int(sum_y[q] / area[q] + top + 0.5)
            out[nb, B_ID] = k
            out[nb, B_AREA] = area[q]
            out[nb, B_X] = min(max(x, 0), w_img - 1)
            out[nb, B_Y] = min(max(y, 0), h_img - 1)
            out[nb, B_LEFT] = b_left[q]
            out[nb, B_RIGHT] = b_right[q]
            out[nb, B_TOP] = b_top[q]
            out[nb, B_BOTTOM] = b_bottom[q]
            out[nb, B_LABEL] = label[q]
            # insertion into the sorted rows
            j = nb
            while j > 0 and _before(out, nb, j - 1):
                j -= 1
            if j < nb:
                for t in range(B_COLS):
                    row[t] = out[nb, t]
                for t in range(nb, j, -1):
                    out[t] = out[t - 1]
                out[j] = row
            nb += 1
    return nb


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
        self._out = np.empty((16, B_COLS), np.int64)  # grown when an image has more blobs

    def bodies(self, run_start: np.ndarray, runs: np.ndarray, h_img: int, depth: np.ndarray) -> list[Body]:
        """The blobs of column_runs' runs as find_bodies gives them on the image (dumped Blob
        bodies, largest first); depth: per column [m], a blob's range at its centroid column."""
        n = run_blobs(run_start, runs, h_img, self.lut, self.n_classes, self.min_area_px, self._out)
        if n == 0:
            return []
        if n > len(self._out):
            self._out = np.empty((2 * n, B_COLS), np.int64)
            n = run_blobs(run_start, runs, h_img, self.lut, self.n_classes, self.min_area_px, self._out)
        rows = self._out[:n].tolist()
        colors = self.colors
        blobs: list[Body] = []
        for cls, area, x, y, left, right, top, bottom, _ in rows:
            rng = float(depth[x])
            blobs.append(_BLOB(id=cls, color=colors[cls], area=area, x=x, y=y, left=left, right=right, top=top,
                               bottom=bottom, range=rng if rng > 0.0 else 0.0))
        return blobs


__all__ = ["MAX_CLASSES", "RUNS_PER_COLUMN", "RUN_R0", "RUN_R1", "RUN_RGB", "RunBlobs", "column_runs", "paint_runs", "run_blobs"]
