"""A real camera (or a video file or stream) feeding the simulator's blobfinder, and the
camera device's images (:meth:`CameraBlobs.camera_body`, ``aisd serve --image-hz``).

``--camera SRC`` is anything OpenCV's ``VideoCapture`` opens: a device index (``0`` for
/dev/video0), a file path or a URL (``rtsp://...``, ``http://.../mjpg``). Each frame is
converted to RGB, resized to the robot description's camera size (80 x 60 for the Pioneer,
so a profile's pixel areas mean the same on the real robot as in simulation) and given to
:class:`ais.drivers.blobfinder.BlobFinder`, the code the simulated camera uses.

Colour classes come from a TOML file (``--colors FILE``, or a shipped name: ``paper``)::

    min_area_px = 4          # smaller blobs are dropped (default 2)

    [[colors]]
    name = "door-marker"     # for people
    color = 0x0000FF         # what blobs of this class report: the world's target colour
    rgb = 0x2848A0           # the class's centre as this camera sees it, 0xRRGGBB
    tolerance = 50           # per channel: a pixel is in when |R-r|, |G-g|, |B-b| <= tolerance

``color`` is what the controller matches (WorldInfo's target colour, 0x0000FF for the
paper's door markers, 0xFF0000 for its block); ``rgb`` and ``tolerance`` are the box in RGB
space the camera's pixels of that object fall in, which under real light is never the pure
colour. Find it with ``python -m ais.drivers.camera_source --camera 0 --probe``, which
prints the mean colour of the image's centre and the blobs the file finds.
"""

from __future__ import annotations

import argparse
import logging
import threading
import time
from importlib import resources
from pathlib import Path

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ais.drivers.blobfinder import BlobFinder
from ais.drivers.description import ColorClass
from ais.proto.blobfinder import BlobfinderData
from ais.proto.bodies import body_maker
from ais.proto.camera import CameraData
from ais.proto.codec import Body
from ais.proto.tomlfile import load_model

_BLOBFINDER, _CAMERA = body_maker(BlobfinderData), body_maker(CameraData)

log = logging.getLogger("ais.drivers.camera")


class ColorEntry(BaseModel):
    """One colour class of a colours file."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(min_length=1)
    color: int = Field(ge=0, le=0xFFFFFF, description="0xRRGGBB the blobs report (the target colour)")
    rgb: int = Field(ge=0, le=0xFFFFFF, description="0xRRGGBB centre of the class as the camera sees it")
    tolerance: int = Field(40, ge=0, le=255, description="per-channel half width of the box")


class ColorFile(BaseModel):
    """A colours file: the blobfinder's classes for a real camera."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    min_area_px: int = Field(2, ge=1)
    colors: list[ColorEntry] = Field(min_length=1)

    @model_validator(mode="after")
    def _unique(self) -> "ColorFile":
        names = [c.name for c in self.colors]
        if len(set(names)) != len(names):
            raise ValueError(f"colour names must be unique, got {names}")
        return self


class ColorFileError(ValueError):
    """A colours file that cannot be used: names the file and the field."""


def builtin_color_files() -> dict[str, Path]:
    """Name -> path of each colours file shipped in ais.drivers.colors."""
    root = resources.files("ais.drivers.colors")
    return {p.name[:-5]: Path(str(p)) for p in root.iterdir() if p.name.endswith(".toml")}


def load_colors(name_or_path: str | Path) -> ColorFile:
    """A shipped colours file by name (``paper``) or a TOML file path."""
    shipped = builtin_color_files()
    key = str(name_or_path)
    path = shipped[key] if key in shipped else Path(key)
    return load_model(path, ColorFile, ColorFileError, "colours")


class CameraError(OSError):
    """The camera source cannot be opened or stopped delivering frames; names the source."""


def open_capture(source: str | int) -> cv2.VideoCapture:
    """``cv2.VideoCapture`` of a device index, file or URL, or CameraError naming it."""
    src: str | int = int(source) if isinstance(source, str) and source.strip().isdigit() else source
    if isinstance(src, str) and "://" not in src and not Path(src).exists():
        raise CameraError(f"camera {src!r}: no such file (give a device index such as 0, a video file or a URL)")
    cap = cv2.VideoCapture(src)
    if not cap.isOpened():
        cap.release()
        raise CameraError(f"camera {source!r}: OpenCV cannot open it as a device, file or stream")
    return cap


class CameraBlobs:
    """Frames from a source, run through the blobfinder with a colours file's classes."""

    def __init__(self, source: str | int, colors: ColorFile, *, size_px: tuple[int, int] | None = None,
                 loop: bool = True) -> None:
        self.source = source
        self.colors = colors
        self.size_px = size_px  # (width, height) frames are resized to; None keeps the camera's
        self.loop = bool(loop)
        # The finder matches the camera-side colours; blobs are then reported in the class's
        # target colour (the id is the class index, so the swap is a lookup).
        self.finder = BlobFinder([ColorClass(name=c.name, rgb=c.rgb, tolerance=c.tolerance) for c in colors.colors],
                                 min_area_px=colors.min_area_px)
        self._report = [c.color for c in colors.colors]
        self._cap = open_capture(source)
        self._is_file = isinstance(source, str) and not source.strip().isdigit() and "://" not in source
        fps = float(self._cap.get(cv2.CAP_PROP_FPS) or 0.0)
        self._frame_s = 1.0 / fps if self._is_file and 0.5 < fps < 1000 else 0.0  # files play in real time
        self._lock = threading.Condition()
        self._image: np.ndarray | None = None
        self._blobs: list[Body] = []
        self.frames = 0
        self.error: str | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def width(self) -> int:
        """[px] width of the images the blobs are in."""
        return self.size_px[0] if self.size_px else int(self._cap.get(cv2.CAP_PROP_FRAME_WIDTH))

    @property
    def height(self) -> int:
        """[px] height of the images the blobs are in."""
        return self.size_px[1] if self.size_px else int(self._cap.get(cv2.CAP_PROP_FRAME_HEIGHT))

    def read(self) -> np.ndarray | None:
        """The next frame as (H, W, 3) RGB, resized; None at the end of a file that does not loop."""
        ok, bgr = self._cap.read()
        if not ok and self._is_file and self.loop:
            self._cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
            ok, bgr = self._cap.read()
        if not ok:
            return None
        rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
        if self.size_px and (rgb.shape[1], rgb.shape[0]) != tuple(self.size_px):
            rgb = cv2.resize(rgb, self.size_px, interpolation=cv2.INTER_AREA)
        return rgb

    def find(self, image_rgb: np.ndarray) -> list[Body]:
        """Blob bodies of one image, largest first, reported in each class's target colour."""
        blobs = self.finder.find_bodies(np.ascontiguousarray(image_rgb))
        for b in blobs:
            b["color"] = self._report[b["id"]]
        return blobs

    def grab(self) -> list[Body] | None:
        """Read one frame and find its blobs (None when the source has ended)."""
        img = self.read()
        if img is None:
            return None
        blobs = self.find(img)
        with self._lock:
            self._image, self._blobs = img, blobs
            self.frames += 1
            self._lock.notify_all()
        return blobs

    def wait_frames(self, n: int, timeout_s: float) -> bool:
        """Block until at least n frames have been read (or the timeout)."""
        with self._lock:
            return self._lock.wait_for(lambda: self.frames >= n, timeout=timeout_s)

    # ---- a background reader: the newest frame's blobs at any time --------------------------

    def start(self) -> "CameraBlobs":
        """Read frames on a thread, keeping the newest frame's blobs."""
        self._thread = threading.Thread(target=self._run, name="camera", daemon=True)
        self._thread.start()
        return self

    def _run(self) -> None:
        while not self._stop.is_set():
            t0 = time.monotonic()
            if self.grab() is None:
                self.error = f"camera {self.source!r}: no more frames"
                log.error("%s", self.error)
                return
            if self._frame_s:
                self._stop.wait(max(0.0, self._frame_s - (time.monotonic() - t0)))

    def latest(self) -> tuple[np.ndarray | None, list[Body]]:
        """The newest frame and its blob bodies (copies of the list, not of the image)."""
        with self._lock:
            return self._image, [dict(b) for b in self._blobs]

    def blobfinder_body(self, stamp: Body) -> Body:
        """A BlobfinderData body of the newest frame (range 0: a camera alone knows no distance)."""
        _, blobs = self.latest()
        return _BLOBFINDER(stamp=stamp, width=self.width, height=self.height, blobs=blobs)

    def camera_body(self, stamp: Body, size_px: tuple[int, int] | None = None) -> Body | None:
        """A CameraData body of the newest frame (resized to ``size_px`` if given), or None
        before the first frame."""
        img, _ = self.latest()
        if img is None:
            return None
        if size_px is not None and (img.shape[1], img.shape[0]) != tuple(size_px):
            img = cv2.resize(img, size_px, interpolation=cv2.INTER_AREA)
        h, w = img.shape[:2]
        # A camera alone does not know its field of view: fov keeps its default, 0 (unknown).
        return _CAMERA(stamp=stamp, width=w, height=h, format="rgb8", image=np.ascontiguousarray(img).tobytes())

    def close(self) -> None:
        """Stop the reader and release the source."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=5.0)
        self._cap.release()


def main(argv: list[str] | None = None) -> int:
    """``python -m ais.drivers.camera_source``: look at a camera through a colours file."""
    ap = argparse.ArgumentParser(prog="python -m ais.drivers.camera_source", description=main.__doc__)
    ap.add_argument("--camera", required=True, help="device index, video file or URL")
    ap.add_argument("--colors", default="paper", help="colours file or shipped name (default paper)")
    ap.add_argument("--size", default="80x60", help="WxH the frames are resized to (default 80x60)")
    ap.add_argument("--frames", type=int, default=20, help="frames to look at")
    ap.add_argument("--probe", action="store_true", help="print the mean colour of the centre of each frame")
    a = ap.parse_args(argv)
    try:
        w, h = (int(v) for v in a.size.lower().split("x"))
        cam = CameraBlobs(a.camera, load_colors(a.colors), size_px=(w, h), loop=False)
    except (ValueError, OSError) as exc:
        print(f"camera_source: error: {' '.join(str(exc).split())}")
        return 2
    try:
        for _ in range(a.frames):
            img = cam.read()
            if img is None:
                break
            line = ", ".join(f"{cam.colors.colors[b['id']].name} {b['area']} px at ({b['x']}, {b['y']})"
                             for b in cam.find(img)) or "no blobs"
            if a.probe:
                hh, ww = img.shape[:2]
                c = img[hh // 3: 2 * hh // 3, ww // 3: 2 * ww // 3].reshape(-1, 3).mean(axis=0)
                line = f"centre mean rgb = 0x{int(c[0]):02X}{int(c[1]):02X}{int(c[2]):02X}; {line}"
            print(line)
    finally:
        cam.close()
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
