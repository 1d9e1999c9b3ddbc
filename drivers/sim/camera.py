"""A simulated forward camera: an RGB image rendered from the scene, and its blobfinder.

Pinhole model with square pixels: focal length f = (W / 2) / tan(fov / 2) [px]; column c
looks along (f, -(c + 0.5 - W / 2)) in the camera frame (x forward, y left), so the left of
the world lands in the left columns. A face at perpendicular depth d spanning heights
[zb, zt] covers the rows whose centres lie between H/2 - f (zt - h) / d and
H/2 - f (zb - h) / d, h the mount height. Faces are painted near to far onto rows not yet
painted; what is left is floor below the horizon and sky above. Nothing beyond
max_range_m is drawn.

The blobfinder's sample needs no image: ``camera_runs`` computes the rows of each column
as the image would show them, and the blobs from those runs, equal to the OpenCV
blobfinder's on the painted image. The image is painted from the runs only when read
(``SimCamera.image``: the camera device, the emulated e-puck's link, tools).
"""

from __future__ import annotations

import math

import numpy as np

from ais.drivers.base import Data
from ais.drivers.blobfinder import BlobFinder
from ais.drivers.description import CameraSpec
from ais.drivers.sim import raycast as rc
from ais.drivers.sim.camera_runs import MAX_CLASSES, RUNS_PER_COLUMN, RunBlobs, column_runs, paint_runs
from ais.proto.bodies import body_maker
from ais.proto.blobfinder import BlobfinderData
from ais.proto.camera import CameraData
from ais.proto.codec import Body
from ais.proto.common import DeviceAddr, Interface

_BLOBFINDER, _CAMERA = body_maker(BlobfinderData), body_maker(CameraData)


class SimCamera:
    """The camera of one robot: its blobs from the runs of its columns, its image when read."""

    def __init__(self, spec: CameraSpec, robot: str, *, skin_m: float = 0.0) -> None:
        self.spec = spec
        self.skin_m = float(skin_m)
        w, h = spec.width_px, spec.height_px
        self.focal_px = 0.5 * w / math.tan(0.5 * spec.fov_rad)
        x = np.arange(w) + 0.5 - 0.5 * w
        norm = np.hypot(self.focal_px, x)
        self.cols = np.stack([self.focal_px / norm, -x / norm], axis=1)
        px, py, yaw_deg = spec.pose_m_deg
        self.cam = np.array([px, py, math.radians(yaw_deg), self.focal_px, spec.mount_height_m, spec.max_range_m])
        self.addr = DeviceAddr(robot=robot, interface=Interface.BLOBFINDER, index=spec.blobfinder.index)
        self.finder = BlobFinder(spec.blobfinder.colors, min_area_px=spec.blobfinder.min_area_px)
        # More classes than one lookup word holds: render and run the OpenCV blobfinder.
        self._run_blobs = RunBlobs(self.finder) if len(self.finder.classes) <= MAX_CLASSES else None
        self._image: np.ndarray | None = np.zeros((h, w, 3), np.uint8)
        self.depth = np.zeros(w)
        below = (np.arange(h) + 0.5) > 0.5 * h  # floor rows, as the background has them
        self._horizon = int(np.count_nonzero(~below))
        self._run_start = np.zeros(w + 1, np.int64)
        n_runs = w * min(h, RUNS_PER_COLUMN)
        self._runs = np.zeros((3, n_runs), np.int64)
        self._sky_floor = (0, 0)
        self._hit_t = np.zeros((w, rc.MAX_HITS))
        self._hit_i = np.zeros((w, rc.MAX_HITS), np.int64)
        self._hit_k = np.zeros((w, rc.MAX_HITS))
        self._n_hit = np.zeros(w, np.int64)
        self._work = np.zeros((4, w))
        self._background: np.ndarray | None = None
        self._bg_scene: object = None

    def _background_for(self, scene) -> np.ndarray:
        """Sky above the horizon, floor below (rows whose centre lies below H/2)."""
        if self._bg_scene is not scene:
            h, w = self.spec.height_px, self.spec.width_px
            bg = np.empty((h, w, 3), np.uint8)
            below = (np.arange(h) + 0.5) > 0.5 * h
            bg[~below] = scene.sky_rgb
            bg[below] = scene.floor_rgb
            self._background, self._bg_scene = bg, scene
            sky, floor = (int(c[0]) << 16 | int(c[1]) << 8 | int(c[2]) for c in (scene.sky_rgb, scene.floor_rgb))
            self._sky_floor = (sky, floor)
        return self._background  # type: ignore[return-value]

    @property
    def image(self) -> np.ndarray:
        """The last image (H, W, 3) uint8: render()'s, or the last sample's painted now."""
        if self._image is None:
            img = np.empty((self.spec.height_px, self.spec.width_px, 3), np.uint8)
            paint_runs(self._run_start, self._runs, img)
            self._image = img
        return self._image

    def render(self, pose: np.ndarray, scene, owner: int) -> np.ndarray:
        """Render a fresh (H, W, 3) uint8 image from the world pose; fills self.depth."""
        img = np.empty((self.spec.height_px, self.spec.width_px, 3), np.uint8)
        depth = np.empty(self.spec.width_px)
        rc.render_camera(pose, self.cam, self.cols, scene.seg, scene.rgb, scene.n_total, float(owner),
                         self.skin_m, scene.zlim, self._background_for(scene), img, depth, self._hit_t, self._hit_i,
                         self._hit_k, self._n_hit, self._work)
        self._image = img
        self.depth = depth
        return img

    def runs(self, pose: np.ndarray, scene, owner: int) -> int:
        """The image's runs from the world pose (camera_runs.column_runs), no image; fills self.depth.

        Returns the number of runs; the image, when read, is painted from them.
        """
        self._background_for(scene)
        sky, floor = self._sky_floor
        depth = np.empty(self.spec.width_px)
        n = column_runs(pose, self.cam, self.cols, scene.seg, scene.rgb, scene.n_total, float(owner), self.skin_m,
                        scene.zlim, self.spec.height_px, self._horizon, sky, floor, self._run_start, self._runs, depth)
        self._image = None
        self.depth = depth
        return n

    def run_blob_bodies(self) -> list[Body]:
        """The blobs of the last runs(), as BlobFinder.find_bodies finds them on its image."""
        assert self._run_blobs is not None
        return self._run_blobs.bodies(self._run_start, self._runs, self.spec.height_px, self.depth)

    def sample(self, pose: np.ndarray, scene, owner: int, stamp: Body) -> Data:
        """The blobs of the image from the world pose: a BlobfinderData body (the image
        itself is painted only if read)."""
        if self._run_blobs is None:
            blobs = self.finder.find_bodies(self.render(pose, scene, owner), self.depth)
        else:
            self.runs(pose, scene, owner)
            blobs = self.run_blob_bodies()
        return BlobfinderData, _BLOBFINDER(stamp=stamp, width=self.spec.width_px, height=self.spec.height_px,
                                           blobs=blobs)


class CameraImages:
    """The camera device of one robot: its image every ``every`` steps, as CameraData bodies.

    At the description's size the image is the one the blobfinder's camera saw this step,
    painted from its runs (nothing is cast twice); at another size a camera of that size
    renders it anew, on the steps that publish one only.
    """

    def __init__(self, spec: CameraSpec, robot: str, blob_camera: SimCamera, *, skin_m: float, rate_hz: float,
                 period_s: float, width_px: int | None = None, height_px: int | None = None) -> None:
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"camera of {robot!r}: image_hz={rate_hz!r} must be > 0")
        self.every = max(1, round(1.0 / (rate_hz * period_s)))  # steps between images
        self.rate_hz = 1.0 / (self.every * period_s)  # what the robot really publishes
        w, h = int(width_px or spec.width_px), int(height_px or spec.height_px)
        self.addr = DeviceAddr(robot=robot, interface=Interface.CAMERA, index=spec.index)
        self.fov_rad = spec.fov_rad
        self._blob_camera = blob_camera
        self._own = None if (w, h) == (spec.width_px, spec.height_px) else SimCamera(
            spec.model_copy(update={"width_px": w, "height_px": h}), robot, skin_m=skin_m)
        self.width_px, self.height_px = w, h

    def sample(self, pose: np.ndarray, scene, owner: int, stamp: Body) -> Data:
        """A CameraData body of this step's image (call after the blobfinder's sample)."""
        img = self._blob_camera.image if self._own is None else self._own.render(pose, scene, owner)
        return CameraData, _CAMERA(stamp=stamp, width=self.width_px, height=self.height_px, format="rgb8",
                                   fov=self.fov_rad, image=np.ascontiguousarray(img).tobytes())
