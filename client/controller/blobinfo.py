"""The blobfinder module (section 4.1): is the target colour seen, and where is its largest blob.

Both platforms collect the same information: whether a blob of the target colour is visible
and the direction (left, centre, right) of the largest one from the centre of the image.
Image columns count from the left edge, so a centroid left of the centre band is to the
robot's left.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum
from typing import Any

from ais.client.controller.frozen import filled
from ais.client.controller.profile import BlobSpec


class Direction(str, Enum):
    """Where the largest target blob is in the image."""

    LEFT = "left"
    CENTRE = "centre"
    RIGHT = "right"


@dataclass(frozen=True)
class BlobInfo:
    """What the behaviour and reward modules need from the camera."""

    seen: bool
    direction: Direction | None = None  # None when not seen
    area_frac: float = 0.0  # blob area / image area, 0 when not seen
    offset: float = 0.0  # centroid column from the centre, -1 (left edge) .. +1 (right edge)

    @staticmethod
    def unseen() -> "BlobInfo":
        """No target blob."""
        return _UNSEEN


_UNSEEN = BlobInfo(seen=False)  # frozen, so one instance serves every period without a blob


def get_blob_info(blobs: Sequence[Any], width: int, height: int, target_color: int, spec: BlobSpec) -> BlobInfo:
    """The largest blob of ``target_color`` (0xRRGGBB) and its direction; blobs need color, area, x."""
    if width <= 0 or height <= 0:
        return _UNSEEN
    best = None
    target, min_area = int(target_color), spec.min_area_px
    for b in blobs:
        if int(b.color) == target and b.area >= min_area and (best is None or b.area > best.area):
            best = b
    if best is None:
        return _UNSEEN
    centre = (width - 1) / 2.0
    offset = (float(best.x) - centre) / max(centre, 1e-9)
    # A band frac of the image wide around the centre is |offset| <= frac (offset is in half-widths).
    band = spec.centre_band_frac
    if offset < -band:
        direction = Direction.LEFT
    elif offset > band:
        direction = Direction.RIGHT
    else:
        direction = Direction.CENTRE
    return filled(BlobInfo, {"seen": True, "direction": direction,  # BlobInfo(...), a fifth of the periods
                             "area_frac": float(best.area) / float(width * height),
                             "offset": max(-1.0, min(1.0, offset))})
