"""The camera's runs and their blobs against the painted image and the OpenCV blobfinder.

SimCamera.sample finds blobs from the runs of each column (camera_runs) without an image;
here every figure of every blob, their order and the depth must equal what
BlobFinder.find_bodies (numba classification, cv2.connectedComponentsWithStats) finds on
render()'s image, in every built-in world with both robots' cameras, and on synthetic
runs built to hit the corners: classes matching the floor or sky, runs touching only
diagonally, a blob split in two, min_area_px, colours in two classes, equal blobs.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from camera_cases import PLATFORMS, WORLDS, layout_engine, poses, world_engine
from sim_worlds import SEG_BLOCK, SEG_MARKER, SEG_WALL, box, engine, make_layout, room

from ais.drivers.blobfinder import BlobFinder
from ais.drivers.description import ColorClass, resolve_robot
from ais.drivers.sim.camera import SimCamera
from ais.drivers.sim.camera_runs import RunBlobs

POSES = 300
STAMP = {"time_s": 0.0, "seq": 0}
RED, GREEN, GREY = (255, 0, 0), (0, 255, 0), (150, 150, 150)


def runs_of(img: np.ndarray, split: np.random.Generator | None = None):
    """run_start and the runs table of an image, top to bottom per column; split: cut
    some runs of one colour in two (runs touching within a column, as faces of one colour give)."""
    h, w = img.shape[:2]
    packed = img[..., 0].astype(np.int64) << 16 | img[..., 1].astype(np.int64) << 8 | img[..., 2]
    start, r0, r1, rgb = [0], [], [], []
    for c in range(w):
        r = 0
        while r < h:
            e = r
            while e + 1 < h and packed[e + 1, c] == packed[r, c] and not (split is not None and split.random() < 0.3):
                e += 1
            r0.append(r)
            r1.append(e)
            rgb.append(packed[r, c])
            r = e + 1
        start.append(len(r0))
    return np.array(start, np.int64), np.array([r0, r1, rgb], np.int64).reshape(3, -1)


def run_bodies(finder: BlobFinder, img: np.ndarray, depth: np.ndarray, split=None) -> list:
    return RunBlobs(finder).bodies(*runs_of(img, split), img.shape[0], depth)


def check_camera(cam: SimCamera, pose: np.ndarray, scene, owner: int) -> list:
    """One pose: the runs' depth, blobs and painted image equal render()'s and OpenCV's; the blobs."""
    img = cam.render(pose, scene, owner)
    depth = cam.depth
    want = cam.finder.find_bodies(img, depth)
    n = cam.runs(pose, scene, owner)
    assert np.array_equal(cam.depth, depth)
    assert cam.run_blob_bodies() == want
    # every column tiled top to bottom by its runs
    start, (r0, r1, _) = cam._run_start, cam._runs
    assert start[-1] == n and np.all(r0[start[:-1]] == 0) and np.all(r1[start[1:] - 1] == cam.spec.height_px - 1)
    inner = np.setdiff1d(np.arange(n - 1), start[1:] - 1)
    assert np.all(r0[inner + 1] == r1[inner] + 1)
    assert np.array_equal(cam.image, img)  # painted from the runs on reading
    return want


@pytest.mark.parametrize("platform", PLATFORMS)
@pytest.mark.parametrize("world", WORLDS)
def test_runs_equal_render_and_opencv_in_every_world(world: str, platform: str) -> None:
    eng = world_engine(world, platform)
    try:
        robot = eng.robots["r0"]
        cam = robot.camera
        found = []
        for pose in poses(eng, POSES, seed=11):
            found += check_camera(cam, pose, eng.scene, robot.owner)
        assert found, "no blob in any pose: the comparison proves nothing"
        # the sample (the run path) gives the same bodies as OpenCV on the render
        for pose in poses(eng, 20, seed=12):
            got = cam.sample(pose, eng.scene, robot.owner, STAMP)[1]["blobs"]
            assert got == cam.finder.find_bodies(cam.render(pose, eng.scene, robot.owner), cam.depth)
    finally:
        eng.close()


def test_classes_matching_the_floor_and_the_sky() -> None:
    """Background rows are runs too: a floor and a sky within a class's tolerance make blobs."""
    walls = room(10.0) + box(6.0, 5.0, 0.3) + [(9.99, 4.0, 9.99, 6.0)]
    n = len(walls)
    lay = make_layout(walls, kinds=[SEG_WALL] * 8 + [SEG_MARKER], rgb=[GREY] * 4 + [RED] * 4 + [(0, 0, 250)],
                      z=[(0.0, 0.5)] * 4 + [(0.0, 0.4)] * 4 + [(0.1, 0.3)])
    assert len(lay.segments) == n
    lay = dataclasses.replace(lay, floor_rgb=0x30D030, sky_rgb=0xE03010)  # green and red classes
    for platform in PLATFORMS:
        eng = layout_engine(lay, platform)
        robot = eng.robots["r0"]
        largest: dict[int, int] = {}
        for pose in poses(eng, 150, seed=3):
            for b in check_camera(robot.camera, pose, eng.scene, robot.owner):
                largest[b["id"]] = max(largest.get(b["id"], 0), b["area"])
        eng.close()
        size = robot.camera.spec.width_px * robot.camera.spec.height_px
        assert largest[0] > size / 4 and largest[1] > size / 4 and 2 in largest  # red sky, green floor, marker


def test_a_marker_split_by_a_pillar_is_two_blobs() -> None:
    lay = make_layout([(8.0, 0.0, 8.0, 10.0), (7.99, 4.4, 7.99, 5.6), *box(7.0, 5.0, 0.08)],
                      kinds=[SEG_WALL, SEG_MARKER] + [SEG_BLOCK] * 4, rgb=[GREY, RED] + [GREY] * 4,
                      z=[(0.0, 0.5), (0.1, 0.45)] + [(0.0, 1.0)] * 4)
    eng = engine(lay)
    robot = eng.robots["r0"]
    blobs = check_camera(robot.camera, np.array([5.0, 5.0, 0.0]), eng.scene, robot.owner)
    eng.close()
    assert [b["id"] for b in blobs] == [0, 0]
    left, right = sorted(blobs, key=lambda b: b["x"])
    assert left["right"] < 40 < right["left"]


CLASSES = [ColorClass(name="red", rgb=0xFF0000, tolerance=60), ColorClass(name="orange", rgb=0xFF6000, tolerance=60),
           ColorClass(name="blue", rgb=0x0000FF, tolerance=60)]
# red; red and orange (in both classes); orange; blue; grey; light grey
PALETTE = np.array([RED, (255, 48, 0), (255, 96, 0), (0, 0, 255), (100, 100, 100), (208, 208, 208)], np.uint8)


def test_random_run_images_equal_opencv() -> None:
    """Columns of random runs: touching, diagonal, split, in two classes, many equal blobs."""
    rng = np.random.default_rng(0)
    ties = crowded = 0
    for it in range(1500):
        h, w = int(rng.integers(1, 20)), int(rng.integers(1, 24))
        img = PALETTE[rng.choice(len(PALETTE), size=(h, w), p=[0.15, 0.05, 0.05, 0.1, 0.4, 0.25])]
        if it % 2 and h >= 3:
            img = np.repeat(img[: h // 3 + 1], 3, axis=0)[:h]  # taller runs
        img = np.ascontiguousarray(img)
        finder = BlobFinder(CLASSES, min_area_px=int(rng.integers(1, 4)))
        depth = rng.uniform(0.0, 5.0, w) * (rng.random(w) < 0.8)
        want = finder.find_bodies(img, depth)
        assert run_bodies(finder, img, depth, rng if it % 3 else None) == want
        keys = [(b["area"], b["id"], b["x"]) for b in want]
        ties += len(keys) - len(set(keys))
        crowded += len(want) > 16
    assert ties > 100  # the order among equal blobs was exercised
    assert crowded > 10  # and more blobs than RunBlobs' first table holds


def test_diagonal_runs_join_and_a_gap_separates() -> None:
    img = np.full((30, 20, 3), 100, np.uint8)
    img[10:13, 3] = RED
    img[13:16, 4] = RED  # diagonal below: one blob of 6
    img[10:13, 7] = RED
    img[14:17, 8] = RED  # a row apart: two blobs of 3
    img[10:13, 11] = RED
    img[7:10, 12] = RED  # diagonal above
    img[9:12, 13] = RED  # overlapping: one blob of 9
    img[2:5, 16:18] = (0, 0, 255)
    img[5:7, 16] = (255, 48, 0)  # in the red and the orange class: a blob of each
    finder = BlobFinder(CLASSES, min_area_px=1)
    depth = np.linspace(1.0, 3.0, 20)
    want = finder.find_bodies(img, depth)
    assert [(b["id"], b["area"]) for b in want] == [(0, 9), (0, 6), (2, 6), (0, 3), (0, 3), (0, 2), (1, 2)]
    assert run_bodies(finder, img, depth) == want
    assert run_bodies(finder, img, depth, np.random.default_rng(1)) == want


def test_min_area_filters_blobs_and_classes() -> None:
    img = np.full((12, 40, 3), 100, np.uint8)
    for k in range(1, 7):  # red blobs of 1 to 6 pixels
        img[0:k, 6 * k] = RED
    img[5, 2] = (0, 0, 255)  # one blue pixel: its class is below min_area
    depth = np.ones(40)
    for min_area in (1, 2, 4, 6, 7):
        finder = BlobFinder(CLASSES, min_area_px=min_area)
        want = finder.find_bodies(img, depth)
        assert [b["area"] for b in want if b["id"] == 0] == list(range(6, min_area - 1, -1))
        assert run_bodies(finder, img, depth) == want


def test_equal_blobs_come_in_opencvs_label_order() -> None:
    """Two red blobs of 13 px, centroid column 5: OpenCV labels by 2 x 2 blocks in raster order,
    so A (first pixel at row 1, column 0) comes before B (row 0, column 2)."""
    img = np.full((16, 30, 3), 100, np.uint8)
    top, left = 4, 10
    a = [(1, 0), (2, 0), (3, 1)] + [(4, c) for c in range(2, 12)]
    b = [(r, c) for r in (0, 1) for c in range(2, 8)] + [(0, 8)]
    for r, c in a + b:
        img[top + r, left + c] = RED
    finder = BlobFinder(CLASSES[:1], min_area_px=1)
    depth = np.ones(30)
    want = finder.find_bodies(img, depth)
    assert [(w["area"], w["x"]) for w in want] == [(13, left + 5)] * 2
    assert want[0]["y"] > want[1]["y"]  # A, the lower one, first
    assert run_bodies(finder, img, depth) == want


def test_more_classes_than_a_lookup_word_use_the_image() -> None:
    pioneer = resolve_robot("pioneer")
    colors = [ColorClass(name=f"c{k}", rgb=(4 * k) << 16, tolerance=1) for k in range(63)] + list(CLASSES)
    spec = pioneer.camera.model_copy(update={"blobfinder": pioneer.camera.blobfinder.model_copy(
        update={"colors": colors})})
    lay = make_layout([(8.0, 0.0, 8.0, 10.0), (7.99, 4.8, 7.99, 5.2)], kinds=[SEG_WALL, SEG_MARKER], rgb=[GREY, RED],
                      z=[(0.0, 0.5), (0.1, 0.45)])
    eng = engine(lay)
    cam = SimCamera(spec, "r0")
    assert cam._run_blobs is None
    pose = np.array([5.0, 5.0, 0.0])
    blobs = cam.sample(pose, eng.scene, 0, STAMP)[1]["blobs"]
    eng.close()
    assert [b["id"] for b in blobs] == [63] and blobs[0]["range"] == pytest.approx(2.9, abs=0.05)


def test_runs_fit_a_tall_camera_with_many_faces() -> None:
    """Column capacity: more faces than a column keeps hits, each its own run between gaps."""
    pioneer = resolve_robot("pioneer")
    spec = pioneer.camera.model_copy(update={"width_px": 9, "height_px": 400, "fov_deg": 2.0})
    walls = [(6.0 + 0.1 * k, 4.0, 6.0 + 0.1 * k, 6.0) for k in range(40)]
    z = [(0.03 * k, 0.03 * k + 0.02) for k in range(40)]  # farther ones higher: all show
    lay = make_layout(walls, rgb=[RED if k % 2 else GREY for k in range(40)], z=z)
    eng = engine(lay)
    cam = SimCamera(spec, "r0")
    blobs = check_camera(cam, np.array([5.0, 5.0, 0.0]), eng.scene, 0)
    eng.close()
    runs = np.diff(cam._run_start)
    assert runs.min() > 40  # 32 faces (MAX_HITS) and gaps between them
    assert len(blobs) == 16 and blobs[0]["range"] == pytest.approx(0.9)  # the 16 red ones of the nearest 32
