"""Bitmap floorplans: images drawn with OpenCV come back as walls at the right metres."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from ais.drivers.sim.floorplan import FloorplanError, FreeSpace, load_mask, walls_from_image
from ais.drivers.sim.world_schema import builtin_worlds


def _canon(segs: np.ndarray) -> set[tuple[float, ...]]:
    """Segments as direction-free rounded tuples."""
    out = set()
    for x1, y1, x2, y2 in np.round(segs, 6):
        a, b = (x1, y1), (x2, y2)
        out.add(tuple(min(a, b) + max(a, b)))
    return out


def _save(tmp_path: Path, img: np.ndarray, name: str = "plan.png") -> Path:
    path = tmp_path / name
    assert cv2.imwrite(str(path), img)
    return path


def test_rectangle_at_expected_metres(tmp_path: Path) -> None:
    # 200 x 100 px over 4 x 2 m: 2 cm a pixel. Pixels x 50..89, rows 20..59 are dark.
    img = np.full((100, 200), 255, np.uint8)
    cv2.rectangle(img, (50, 20), (89, 59), 0, thickness=-1)
    segs = walls_from_image(_save(tmp_path, img), (4.0, 2.0))
    # x from 50 to 90 px = 1.0 to 1.8 m; rows 20 to 60 px from the top = y 1.6 down to 0.8 m.
    expect = {(1.0, 0.8, 1.0, 1.6), (1.0, 0.8, 1.8, 0.8), (1.0, 1.6, 1.8, 1.6), (1.8, 0.8, 1.8, 1.6)}
    assert _canon(segs) == expect


def test_origin_and_two_rectangles(tmp_path: Path) -> None:
    img = np.full((50, 100), 255, np.uint8)
    cv2.rectangle(img, (0, 0), (9, 9), 0, thickness=-1)  # top-left corner, touching the border
    cv2.rectangle(img, (90, 40), (99, 49), 0, thickness=-1)  # bottom-right corner
    segs = walls_from_image(_save(tmp_path, img), (10.0, 5.0), origin_m=(2.0, 1.0))
    got = _canon(segs)
    assert len(got) == 8
    assert (2.0, 5.0, 3.0, 5.0) in got and (2.0, 5.0, 2.0, 6.0) in got  # top-left box: y 5..6
    assert (11.0, 1.0, 12.0, 1.0) in got and (12.0, 1.0, 12.0, 2.0) in got  # bottom-right box


def test_room_inside_frame_gives_both_faces(tmp_path: Path) -> None:
    img = np.full((40, 40), 255, np.uint8)
    cv2.rectangle(img, (0, 0), (39, 39), 0, thickness=-1)
    img[4:36, 4:36] = 255  # a 32 x 32 px room inside a 4 px thick frame
    segs = walls_from_image(_save(tmp_path, img), (4.0, 4.0))
    got = _canon(segs)
    assert len(got) == 8
    for s in [(0.0, 0.0, 4.0, 0.0), (0.4, 0.4, 3.6, 0.4), (0.4, 0.4, 0.4, 3.6), (3.6, 0.4, 3.6, 3.6)]:
        assert s in got


def test_one_pixel_line_is_a_thin_box(tmp_path: Path) -> None:
    img = np.full((20, 20), 255, np.uint8)
    img[10, 5:15] = 0
    segs = walls_from_image(_save(tmp_path, img), (2.0, 2.0))
    assert _canon(segs) == {
        (0.5, 0.9, 1.5, 0.9), (0.5, 1.0, 1.5, 1.0), (0.5, 0.9, 0.5, 1.0), (1.5, 0.9, 1.5, 1.0)
    }


def test_threshold_and_blank_image(tmp_path: Path) -> None:
    img = np.full((10, 10), 255, np.uint8)
    img[2:5, 2:5] = 100
    path = _save(tmp_path, img)
    assert len(walls_from_image(path, (1.0, 1.0), threshold=128)) == 4
    assert len(walls_from_image(path, (1.0, 1.0), threshold=50)) == 0


def test_diagonal_wall_is_simplified(tmp_path: Path) -> None:
    img = np.full((200, 200), 255, np.uint8)
    cv2.line(img, (20, 20), (180, 180), 0, thickness=6)
    segs = walls_from_image(_save(tmp_path, img), (2.0, 2.0))
    assert len(segs) < 20  # a staircase of ~300 pixel steps comes back as a few lines
    lengths = np.hypot(segs[:, 2] - segs[:, 0], segs[:, 3] - segs[:, 1])
    assert lengths.max() > 1.5  # the two long faces, each ~1.6 * sqrt(2) m
    # Every vertex lies within a few pixels of the drawn line y = 2 - x (image y down).
    pts = np.vstack([segs[:, :2], segs[:, 2:]])
    assert np.all(np.abs(pts[:, 0] + pts[:, 1] - 2.0) / np.sqrt(2) < 0.05)


def test_unreadable_and_missing_files_are_named(tmp_path: Path) -> None:
    bad = tmp_path / "notimage.png"
    bad.write_text("this is not a png")
    with pytest.raises(FloorplanError, match=r"notimage\.png: cannot be read"):
        walls_from_image(bad, (1.0, 1.0))
    with pytest.raises(FloorplanError, match=r"absent\.png: no such floorplan image"):
        walls_from_image(tmp_path / "absent.png", (1.0, 1.0))


def test_free_space_lookup(tmp_path: Path) -> None:
    img = np.full((10, 20), 255, np.uint8)
    img[0:5, 10:20] = 0  # top-right quarter dark
    mask = load_mask(_save(tmp_path, img))
    free = FreeSpace(mask, (2.0, 1.0), (0.0, 0.0))
    pts = np.array([[1.5, 0.75], [0.5, 0.75], [1.5, 0.25], [5.0, 5.0]])
    assert free(pts).tolist() == [False, True, True, True]


def test_shipped_b1_floorplan() -> None:
    png = builtin_worlds()["B1"].parent / "b1.png"
    segs = walls_from_image(png, (10.0, 6.0))
    got = _canon(segs)
    # Both inner walls' faces (x 3.25, 3.35 and 6.65, 6.75) and the frame's inner south face.
    vertical = [s for s in got if abs(s[0] - s[2]) < 1e-6 and s[3] - s[1] > 4.0]
    xs = sorted(round(s[0], 4) for s in vertical)
    assert 3.25 in xs and 3.35 in xs and 6.65 in xs and 6.75 in xs
    assert any(abs(s[1] - 0.1) < 1e-6 and abs(s[3] - 0.1) < 1e-6 and s[2] - s[0] > 6 for s in got)
