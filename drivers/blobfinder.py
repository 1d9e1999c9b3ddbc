"""Colour blob detection on an RGB image, for any camera (simulated or real).

A pixel belongs to colour class k when every channel lies within ``tolerance`` of the class
colour: the box test of ``cv2.inRange(img, rgb - tol, rgb + tol)``. All classes are tested
in one pass (a numba kernel over per-channel lookup bits, equal to inRange per class and
about four times cheaper for four classes); each class found in at least ``min_area_px``
pixels goes to ``cv2.connectedComponentsWithStats`` (8-connected) for its blobs.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np
from numba import njit

from ais.drivers.description import ColorClass
from ais.proto.blobfinder import Blob
from ais.proto.bodies import body_maker
from ais.proto.codec import Body, from_body

_BLOB = body_maker(Blob)

_GROUP = 8  # classes per uint8 bit image


@njit(cache=True)
def _classify(flat, l0, l1, l2, w, bits, counts, box):
    """bits[i] = bitmask of the classes pixel i falls in; per class bit its count and box.

    flat: the image as one uint8 run (R, G, B per pixel); box[k] = row min, row max,
    column min, column max of class k's pixels. Returns the union of all bits.
    """
    n = bits.shape[0]
    k_n = counts.shape[0]
    for k in range(k_n):
        counts[k] = 0
        box[k, 0] = n
        box[k, 1] = -1
        box[k, 2] = n
        box[k, 3] = -1
    anyb = 0
    for i in range(n):
        b = l0[flat[3 * i]] & l1[flat[3 * i + 1]] & l2[flat[3 * i + 2]]
        bits[i] = b
        anyb |= b
    if anyb:
        for i in range(n):
            b = bits[i]
            if b:
                r = i // w
                c = i - r * w
                for k in range(k_n):
                    if b & (1 << k):
                        counts[k] += 1
                        box[k, 0] = min(box[k, 0], r)
                        box[k, 1] = max(box[k, 1], r)
                        box[k, 2] = min(box[k, 2], c)
                        box[k, 3] = max(box[k, 3], c)
    return anyb


class BlobFinder:
    """Finds blobs of fixed colour classes; reuse one per camera (the tables are built once)."""

    def __init__(self, classes: Sequence[ColorClass], *, min_area_px: int = 1) -> None:
        if not classes:
            raise ValueError("BlobFinder classes: need at least one colour class")
        if min_area_px < 1:
            raise ValueError(f"BlobFinder min_area_px: must be >= 1, got {min_area_px}")
        self.classes = list(classes)
        self.min_area_px = int(min_area_px)
        self._luts: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        for g in range(0, len(self.classes), _GROUP):
            lut = np.zeros((3, 256), np.uint8)
            for j, cc in enumerate(self.classes[g:g + _GROUP]):
                rgb = ((cc.rgb >> 16) & 0xFF, (cc.rgb >> 8) & 0xFF, cc.rgb & 0xFF)
                for ch in range(3):
                    lo = max(0, rgb[ch] - cc.tolerance)
                    hi = min(255, rgb[ch] + cc.tolerance)
                    lut[ch, lo:hi + 1] |= np.uint8(1 << j)
            self._luts.append((lut[0].copy(), lut[1].copy(), lut[2].copy()))
        self._shape: tuple[int, int] = (0, 0)

    def _buffers(self, h: int, w: int) -> None:
        self._shape = (h, w)
        self._bits = np.empty(h * w, np.uint8)
        self._bits2d = self._bits.reshape(h, w)
        self._mask = np.empty((h, w), np.uint8)
        self._counts = np.zeros(_GROUP, np.int64)
        self._box = np.zeros((_GROUP, 4), np.int64)
        self._ltype = cv2.CV_16U if h * w < 65535 else cv2.CV_32S

    def find(self, image_rgb: np.ndarray, depth_per_column: np.ndarray | None = None) -> list[Blob]:
        """Blobs in an (H, W, 3) uint8 RGB image, largest first.

        depth_per_column: optional (W,) distance [m] per column; a blob's range is the value
        at its centroid column (0 = unknown), else 0.
        """
        return [from_body(Blob, b) for b in self.find_bodies(image_rgb, depth_per_column)]

    def find_bodies(self, image_rgb: np.ndarray, depth_per_column: np.ndarray | None = None) -> list[Body]:
        """:meth:`find`'s blobs as dumped ``Blob`` bodies (what a BlobfinderData body holds)."""
        if not isinstance(image_rgb, np.ndarray) or image_rgb.dtype != np.uint8:
            raise TypeError(f"find_blobs image: expected a uint8 numpy array, got {type(image_rgb).__name__}"
                            f" {getattr(image_rgb, 'dtype', '')}")
        if image_rgb.ndim != 3 or image_rgb.shape[2] != 3:
            raise ValueError(f"find_blobs image: expected shape (H, W, 3), got {image_rgb.shape}")
        h, w = image_rgb.shape[:2]
        if depth_per_column is not None and len(depth_per_column) != w:
            raise ValueError(f"find_blobs depth_per_column: expected {w} values, got {len(depth_per_column)}")
        if (h, w) != self._shape:
            self._buffers(h, w)
        flat = image_rgb.reshape(-1)  # a view when the image is contiguous
        blobs: list[Body] = []
        for g, (l0, l1, l2) in enumerate(self._luts):
            if not _classify(flat, l0, l1, l2, w, self._bits, self._counts, self._box):
                continue
            counts = self._counts.tolist()
            box = self._box.tolist()
            for j in range(min(_GROUP, len(self.classes) - g * _GROUP)):
                if counts[j] < self.min_area_px:
                    continue
                # Label only the class's bounding box: the cost of labelling scales with it.
                r0, r1, c0, c1 = box[j]
                mask = self._mask[r0:r1 + 1, c0:c1 + 1]
                np.bitwise_and(self._bits2d[r0:r1 + 1, c0:c1 + 1], np.uint8(1 << j), out=mask)
                n, _, stats, cents = cv2.connectedComponentsWithStats(mask, connectivity=8, ltype=self._ltype)
                self._add(blobs, g * _GROUP + j, n, stats, cents, c0, r0, w, h, depth_per_column)
        blobs.sort(key=lambda b: (-b["area"], b["id"], b["x"]))
        return blobs

    def _add(self, blobs: list[Body], cls_id: int, n: int, stats: np.ndarray, cents: np.ndarray,
             c0: int, r0: int, w: int, h: int, depth: np.ndarray | None) -> None:
        color = self.classes[cls_id].rgb
        st = stats.tolist()
        ce = cents.tolist()
        for i in range(1, n):
            left, top, bw, bh, area = st[i]
            if area < self.min_area_px:
                continue
            left += c0
            top += r0
            # centroid to the nearest pixel, halves up (not Python's round-half-to-even)
            x = min(max(int(ce[i][0] + c0 + 0.5), 0), w - 1)
            y = min(max(int(ce[i][1] + r0 + 0.5), 0), h - 1)
            rng = float(depth[x]) if depth is not None else 0.0
            blobs.append(_BLOB(id=cls_id, color=color, area=area, x=x, y=y, left=left, right=left + bw - 1,
                               top=top, bottom=top + bh - 1, range=rng if rng > 0.0 else 0.0))


_CACHE: dict[tuple[tuple[ColorClass, ...], int], BlobFinder] = {}


def find_blobs(
    image_rgb: np.ndarray,
    classes: Sequence[ColorClass],
    *,
    min_area_px: int,
    depth_per_column: np.ndarray | None = None,
) -> list[Blob]:
    """Blobs of each colour class in an RGB uint8 (H, W, 3) image, largest first.

    Blob.id is the class index, Blob.color its rgb; range comes from depth_per_column at the
    centroid column, or 0.
    """
    key = (tuple(classes), int(min_area_px))
    finder = _CACHE.get(key)
    if finder is None:
        if len(_CACHE) > 64:
            _CACHE.clear()
        finder = _CACHE[key] = BlobFinder(classes, min_area_px=min_area_px)
    return finder.find(image_rgb, depth_per_column)
