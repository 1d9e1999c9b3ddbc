"""The camera source: a video file written with cv2.VideoWriter, read back through OpenCV's
VideoCapture and the simulator's BlobFinder, with the shipped colours file."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from ais.drivers.blobfinder import BlobFinder
from ais.drivers.camera_source import CameraBlobs, CameraError, ColorFileError, load_colors, main
from ais.drivers.description import resolve_robot

PAPER = load_colors("paper")
CAM = resolve_robot("pioneer").camera
SIZE = (CAM.width_px, CAM.height_px)  # 80 x 60


def _bgr(rgb: int) -> tuple[int, int, int]:
    return rgb & 0xFF, (rgb >> 8) & 0xFF, (rgb >> 16) & 0xFF


def write_video(path: Path, frames: int = 12) -> list[tuple[int, int, int, int]]:
    """640 x 480 grey frames with a camera-blue marker moving right; returns each frame's box."""
    blue = next(c for c in PAPER.colors if c.color == 0x0000FF).rgb
    red = next(c for c in PAPER.colors if c.color == 0xFF0000).rgb
    out = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, (640, 480))
    assert out.isOpened()
    boxes = []
    for k in range(frames):
        img = np.full((480, 640, 3), 110, np.uint8)
        x0 = 40 + 32 * k
        cv2.rectangle(img, (x0, 160), (x0 + 119, 319), _bgr(blue), thickness=-1)  # 120 x 160 px
        cv2.rectangle(img, (560, 400), (599, 439), _bgr(red), thickness=-1)  # a small red block
        out.write(img)
        boxes.append((x0, 160, x0 + 119, 319))
    out.release()
    return boxes


def test_blobs_of_a_video_file_are_found_and_reported_in_target_colours(tmp_path: Path) -> None:
    video = tmp_path / "marker.avi"
    boxes = write_video(video)
    cam = CameraBlobs(str(video), PAPER, size_px=SIZE, loop=False)
    try:
        got = []
        while (blobs := cam.grab()) is not None:
            got.append(blobs)
        assert len(got) == len(boxes)
        for blobs, (x0, y0, x1, y1) in zip(got, boxes):
            blue = [b for b in blobs if b["color"] == 0x0000FF]
            red = [b for b in blobs if b["color"] == 0xFF0000]
            assert len(blue) == 1 and len(red) == 1
            b = blue[0]
            # 640 -> 80: 8 source px a pixel; the box edges land within a pixel after JPEG and area resize
            assert abs(b["left"] - x0 / 8) <= 1 and abs(b["right"] - x1 / 8) <= 1
            assert abs(b["top"] - y0 / 8) <= 1 and abs(b["bottom"] - y1 / 8) <= 1
            assert abs(b["area"] - 15 * 20) <= 40 and b["range"] == 0.0
            assert blobs[0] is b  # largest first
        assert got[-1][0]["x"] > got[0][0]["x"] + 30  # it moved right across the image
    finally:
        cam.close()


def test_the_camera_uses_the_simulators_blobfinder(tmp_path: Path) -> None:
    video = tmp_path / "marker.avi"
    write_video(video, frames=2)
    cam = CameraBlobs(str(video), PAPER, size_px=SIZE, loop=False)
    try:
        img = cam.read()
        assert isinstance(cam.finder, BlobFinder) and img.shape == (60, 80, 3)
        direct = BlobFinder(cam.finder.classes, min_area_px=PAPER.min_area_px).find_bodies(img)
        for b in direct:
            b["color"] = PAPER.colors[b["id"]].color
        assert cam.find(img) == direct
    finally:
        cam.close()


def test_background_reader_keeps_the_newest_blobs(tmp_path: Path) -> None:
    video = tmp_path / "marker.avi"
    write_video(video, frames=4)
    cam = CameraBlobs(str(video), PAPER, size_px=SIZE, loop=True).start()
    try:
        assert cam.wait_frames(6, 10.0) and cam.error is None  # past the end of 4: it loops
        body = cam.blobfinder_body({"time_s": 0.0, "seq": 0})
        assert (body["width"], body["height"]) == SIZE and body["blobs"]
    finally:
        cam.close()


def test_bad_sources_and_colour_files_are_named(tmp_path: Path) -> None:
    with pytest.raises(CameraError, match="no such file"):
        CameraBlobs(str(tmp_path / "none.avi"), PAPER)
    junk = tmp_path / "junk.avi"
    junk.write_bytes(b"not a video")
    with pytest.raises(CameraError, match="cannot open"):
        CameraBlobs(str(junk), PAPER)
    bad = tmp_path / "c.toml"
    bad.write_text("[[colors]]\nname = 'x'\ncolor = 0x1000000\nrgb = 0\n")
    with pytest.raises(ColorFileError, match=r"c.toml: field 'colors.0.color'"):
        load_colors(bad)
    with pytest.raises(ColorFileError, match="no such colours file"):
        load_colors(tmp_path / "missing.toml")


def test_probe_prints_the_centre_colour(tmp_path: Path, capsys) -> None:
    video = tmp_path / "marker.avi"
    write_video(video, frames=8)
    assert main(["--camera", str(video), "--frames", "8", "--probe"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 8 and all(ln.startswith("centre mean rgb = 0x") for ln in lines)
    assert "blue-door-marker" in lines[3]
