"""World files: every built-in world loads and builds, bad files give named errors, seeded
layouts are reproducible and keep their clearances."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from ais.drivers.base import messages
from ais.drivers.description import resolve_robot
from ais.proto.common import Interface
from ais.drivers.sim.engine import Engine, RobotSlot
from ais.drivers.sim.layout import SEG_BLOCK, SEG_MARKER, SEG_OBSTACLE, Layout
from ais.drivers.sim.placement import point_segment_distance, segment_distance, segments_intersect
from ais.drivers.sim.layout_builder import BACK_GAP_M, BACK_OVERHANG_M, build_layout
from ais.drivers.sim.world_schema import WorldFileError, builtin_worlds, load_world

BUILTIN = sorted(builtin_worlds())
# Mazes: reach-zone worlds with door signs (T1, the empty floor of the turning tests, has none).
MAZES = [n for n in BUILTIN if load_world(n).task.kind == "reach_zone" and load_world(n).markers]
# Mazes whose door signs are in sight from everywhere (B1); in W1, W2 and E the robot must
# search for them (tests/drivers/test_sim_world_tasks.py).
SIGNPOSTED = ["B1"]
SEEDED = ["W3", "W4", "C1", "C2"]


def test_builtin_names() -> None:
    assert {"W1", "W2", "W3", "W4", "E", "B1", "C1", "C2", "T1"} <= set(BUILTIN)
    assert set(MAZES) == {"W1", "W2", "E", "B1"}
    assert load_world("w2").name == "W2"  # names are case-insensitive
    for name, path in builtin_worlds().items():
        assert path.suffix == ".toml" and path.is_file(), name


@pytest.mark.parametrize("name", BUILTIN)
def test_builtin_world_builds(name: str) -> None:
    world = load_world(name)
    assert world.source_path == builtin_worlds()[name].resolve()
    lay = build_layout(world, seed=0)
    assert isinstance(lay, Layout) and lay.name == world.name
    W, H = lay.size_m
    eps = 1e-9
    assert np.all((lay.segments[:, 0::2] >= -eps) & (lay.segments[:, 0::2] <= W + eps))
    assert np.all((lay.segments[:, 1::2] >= -eps) & (lay.segments[:, 1::2] <= H + eps))
    assert lay.solid.sum() >= 4 and len(lay.starts) >= 1
    assert np.all(lay.z_m[:, 0] < lay.z_m[:, 1])
    assert lay.meta["period_s"] == world.period_s and lay.meta["robot"] == world.robot
    # Each start leaves the robot it is scaled for room to turn on the spot.
    radius = resolve_robot(world.robot).body.bounding_radius_m
    solid = lay.segments[lay.solid]
    for x, y, _ in lay.starts:
        assert 0 < x < W and 0 < y < H
        assert point_segment_distance(np.array([[x, y]]), solid).min() > radius


def _segment_to_rect_distance(p: np.ndarray, rect) -> float:
    x0, y0, x1, y1 = rect
    dx = max(x0 - p[0], 0.0, p[0] - x1)
    dy = max(y0 - p[1], 0.0, p[1] - y1)
    return math.hypot(dx, dy)


def _target_rgb(lay: Layout) -> np.ndarray:
    return np.array([(lay.target_rgb >> 16) & 255, (lay.target_rgb >> 8) & 255, lay.target_rgb & 255])


def _frame(seg: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Middle, unit direction, left (seen-side) normal and length of a segment."""
    d = seg[2:] - seg[:2]
    length = float(np.linalg.norm(d))
    t = d / length
    return (seg[:2] + seg[2:]) / 2, t, np.array([-t[1], t[0]]), length


def _markers(lay: Layout) -> tuple[np.ndarray, list[int | None]]:
    """Target-colour markers, and per marker the index (into lay) of its back panel or None.

    A back panel is a marker of another colour parallel to it, BACK_GAP_M behind (on its
    right), overhanging it by BACK_OVERHANG_M at each end.
    """
    is_marker = lay.kinds == SEG_MARKER
    is_target = is_marker & np.all(lay.rgb == _target_rgb(lay), axis=1)
    backs: list[int | None] = []
    for seg in lay.segments[is_target]:
        mid, t, n, length = _frame(seg)
        found = None
        for k in np.flatnonzero(is_marker & ~is_target):
            bmid, bt, _, blen = _frame(lay.segments[k])
            if (abs(float(bt @ t) - 1) < 1e-9 and np.allclose(bmid, mid - BACK_GAP_M * n, atol=1e-9)
                    and blen == pytest.approx(length + 2 * BACK_OVERHANG_M)):
                found = int(k)
        backs.append(found)
    return lay.segments[is_target], backs


def _in_sight(points: np.ndarray, seg: np.ndarray, solid: np.ndarray) -> np.ndarray:
    """Per point: some of seg's seen side (five points along it) is in sight past the segments solid."""
    mid, t, n, length = _frame(seg)
    seen = np.zeros(len(points), bool)
    for f in np.linspace(-0.4, 0.4, 5):
        q = mid + f * length * t
        sight = np.hstack([points, np.tile(q, (len(points), 1))])
        seen |= ((points - q) @ n > 0) & ~segments_intersect(sight, solid).any(axis=1)
    return seen


@pytest.mark.parametrize("name", MAZES)
def test_maze_is_followable_but_not_straight(name: str) -> None:
    lay = build_layout(load_world(name), seed=0)
    solid = lay.segments[lay.solid]
    markers, backs = _markers(lay)
    assert len(markers) >= 2
    zx = (lay.zone[0] + lay.zone[2]) / 2  # type: ignore[index]
    zy = (lay.zone[1] + lay.zone[3]) / 2  # type: ignore[index]
    for x, y, _ in lay.starts:
        # A straight drive to the finish hits a wall...
        assert segments_intersect(np.array([[x, y, zx, zy]]), solid).any()
        # ...but, in a signposted maze, the seen side of some marker is in sight from the start.
        if name in SIGNPOSTED:
            assert any(_in_sight(np.array([[x, y]]), m, solid)[0] for m in markers)
    # Every target marker is a door sign (one-sided: a back panel) or hangs just in front of
    # a wall face (its seen side), which hides it from behind.
    for seg, back in zip(markers, backs):
        if back is not None:
            continue
        mid, _, n, _ = _frame(seg)
        probe = np.hstack([mid + 1e-3 * n, mid - 0.05 * n])
        probe_back = np.hstack([mid + 1e-3 * n, mid + 0.05 * n])
        hits = segments_intersect(np.vstack([probe, probe_back]), solid).any(axis=1)
        assert hits[0] and not hits[1], f"marker {seg} is neither one-sided nor just in front of a wall"
    assert any(b is not None for b in backs), "a maze has door signs"
    # A marker marks the finish: one lies at the zone's edge.
    reach = 0.05 * max(lay.size_m)
    assert min(_segment_to_rect_distance(_frame(m)[0], lay.zone) for m in markers) <= reach


@pytest.mark.parametrize("name", MAZES)
def test_door_signs_lead_through_doorways(name: str) -> None:
    world = load_world(name)
    lay = build_layout(world, seed=0)
    solid = lay.segments[lay.solid]
    robot = resolve_robot(world.robot)
    radius = robot.body.bounding_radius_m
    assert robot.camera is not None
    hiding = lay.segments[lay.solid & (lay.z_m[:, 1] > robot.camera.mount_height_m)]
    markers, backs = _markers(lay)
    signs = [m for m, b in zip(markers, backs) if b is not None]
    assert signs
    for seg in signs:
        mid, t, n, length = _frame(seg)
        # The robot fits through the sign's middle and drives straight through it...
        assert point_segment_distance(mid[None], solid).min() > radius, f"sign {seg}: no room to pass"
        crossing = np.hstack([mid + 3 * radius * n, mid - 3 * radius * n])
        assert not segments_intersect(crossing[None], solid).any(), f"sign {seg} does not span a doorway"
        # ...which it fills (each end near a jamb), so its middle is the doorway's middle...
        ends = np.vstack([seg[:2], seg[2:]])
        assert np.all(point_segment_distance(ends, solid).min(axis=1) <= 0.25 * length), f"sign {seg}"
        # ...and, signposted, once through the seen side of another marker is in sight (over
        # low pillars).
        if name in SIGNPOSTED:
            beyond = (mid - 3 * radius * n)[None]
            others = [m for m in markers if not np.array_equal(m, seg)]
            assert any(_in_sight(beyond, m, hiding)[0] for m in others), f"nothing to follow after sign {seg}"


@pytest.mark.parametrize("name", SIGNPOSTED)
def test_a_marker_is_in_sight_from_everywhere(name: str) -> None:
    # From every place the robot fits (a grid, 1/60 of the world apart), turning on the
    # spot brings the seen side of some target marker into view within the camera's range:
    # a blind spot would leave a robot that looks for the target where it is. Only faces
    # reaching above the camera hide what is behind them (it looks over low pillars).
    world = load_world(name)
    lay = build_layout(world, seed=0)
    robot = resolve_robot(world.robot)
    cam = robot.camera
    assert cam is not None
    solid = lay.segments[lay.solid]
    hiding = lay.segments[lay.solid & (lay.z_m[:, 1] > cam.mount_height_m)]
    W, H = lay.size_m
    step = max(W, H) / 60
    grid = np.array([(x, y) for x in np.arange(step / 2, W, step) for y in np.arange(step / 2, H, step)])
    grid = grid[point_segment_distance(grid, solid).min(axis=1) > robot.body.bounding_radius_m]
    markers, _ = _markers(lay)
    seen = np.zeros(len(grid), bool)
    for m in markers:
        mid, t, n, length = _frame(m)
        for f in np.linspace(-0.45, 0.45, 10):
            q = mid + f * length * t
            near = ((grid - q) @ n > 0) & (np.linalg.norm(grid - q, axis=1) < cam.max_range_m)
            sight = np.hstack([grid, np.tile(q, (len(grid), 1))])
            seen |= near & ~segments_intersect(sight, hiding).any(axis=1)
    assert seen.all(), f"{(~seen).sum()} of {len(grid)} places see no marker, e.g. {grid[~seen][:3].tolist()}"


def _largest_target_blob(lay: Layout, robot: str, pose: tuple[float, float, float]):
    """The largest target-colour blob the robot's camera sees from pose (None if none)."""
    eng = Engine(dataclasses.replace(lay, starts=[pose]), [RobotSlot("r", resolve_robot(robot))], seed=1)
    try:
        data = next(v for k, v in messages(eng.sample()).items() if k.interface == Interface.BLOBFINDER)
    finally:
        eng.close()
    blobs = [b for b in data.blobs if b.color == lay.target_rgb]
    return (max(blobs, key=lambda b: b.area) if blobs else None), data.width


@pytest.mark.parametrize("name", MAZES)
def test_door_signs_are_seen_from_the_front_only(name: str) -> None:
    # The camera, three robot radii from a sign and facing its middle: from the front the
    # sign is the largest target blob, in the centre third (tracking drives straight at the
    # doorway); from behind, where the back panel hides it, no target blob at all.
    world = load_world(name)
    lay = build_layout(world, seed=0)
    radius = resolve_robot(world.robot).body.bounding_radius_m
    markers, backs = _markers(lay)
    for seg in (m for m, b in zip(markers, backs) if b is not None):
        mid, t, n, _ = _frame(seg)
        for side, angles in ((1.0, (-25, 0, 25)), (-1.0, (-50, -25, 0, 25, 50))):
            for deg in angles:
                a = math.radians(deg)
                p = mid + 3 * radius * side * (math.cos(a) * n + math.sin(a) * t)
                yaw = math.atan2(mid[1] - p[1], mid[0] - p[0])
                blob, width = _largest_target_blob(lay, world.robot, (float(p[0]), float(p[1]), yaw))
                where = f"sign {seg}, {'front' if side > 0 else 'back'} {deg} deg"
                if side > 0:
                    assert blob is not None, where
                    centre = (width - 1) / 2
                    assert abs(blob.x - centre) / centre <= 1 / 3, where
                else:
                    assert blob is None, where


def test_one_sided_marker(tmp_path: Path) -> None:
    (tmp_path / "m.toml").write_text(
        'name = "m"\nsize_m = [4.0, 4.0]\n'
        '[task]\nkind = "reach_zone"\ntarget_color = 0x0000FF\nzone_m = [3.0, 3.0, 3.9, 3.9]\n'
        "[[markers]]\npoints_m = [[2.0, 1.0], [2.0, 3.0]]\noffset_m = 0.5\ncolor = 0x0000FF\n"
        "back_color = 0x102030\nz_m = [0.1, 0.5]\n"
        "[[starts]]\npose_m_deg = [0.5, 0.5, 0.0]\n"
    )
    lay = build_layout(load_world(str(tmp_path / "m.toml")), 0)
    assert np.all(lay.kinds == SEG_MARKER) and len(lay.kinds) == 2
    # Run +y: the seen side is west (offset 0.5 m that way); the back panel is east of it.
    assert np.allclose(lay.segments[0], [1.5, 1.0, 1.5, 3.0])
    e, g = BACK_OVERHANG_M, BACK_GAP_M
    assert np.allclose(lay.segments[1], [1.5 + g, 1.0 - e, 1.5 + g, 3.0 + e])
    assert lay.rgb.tolist() == [[0, 0, 255], [0x10, 0x20, 0x30]]
    assert np.allclose(lay.z_m, [[0.1, 0.5], [0.1, 0.5]])


# ---------------------------------------------------------------- seeded layouts


def _boxes(lay: Layout, kind: int) -> list[np.ndarray]:
    segs = lay.segments[lay.kinds == kind]
    assert len(segs) % 4 == 0
    return [segs[i : i + 4] for i in range(0, len(segs), 4)]


@pytest.mark.parametrize("name", SEEDED)
def test_same_seed_same_layout(name: str) -> None:
    world = load_world(name)
    a, b, c = build_layout(world, 7), build_layout(world, 7), build_layout(world, 8)
    for field in ("segments", "kinds", "rgb", "z_m"):
        assert np.array_equal(getattr(a, field), getattr(b, field))
    assert a.starts == b.starts and a.block_center == b.block_center
    assert a.starts != c.starts and a.block_center != c.block_center
    assert not (a.segments.shape == c.segments.shape and np.allclose(a.segments, c.segments))


# Six seeds of the experiment worlds, two of the calibration worlds (whose dense placement
# costs seconds a layout).
@pytest.mark.parametrize("name, seed", [(w, s) for w in ("W3", "W4") for s in range(6)]
                         + [(w, s) for w in ("C1", "C2") for s in range(2)])
def test_seeded_layout_keeps_clearances(name: str, seed: int) -> None:
    world = load_world(name)
    r = world.random
    assert r is not None
    lay = build_layout(world, seed)
    walls = lay.segments[lay.kinds == 0]
    obst = _boxes(lay, SEG_OBSTACLE)
    blocks = _boxes(lay, SEG_BLOCK)
    assert r.obstacles.count[0] <= len(obst) <= r.obstacles.count[1] and len(blocks) == 1
    boxes = obst + blocks
    tol = 1e-9
    for i, a in enumerate(boxes):
        assert segment_distance(a, walls).min() >= r.clearance_m - tol
        for b in boxes[i + 1 :]:
            assert segment_distance(a, b).min() >= r.clearance_m - tol
            # Edges far apart could still mean one box inside the other: test a corner.
            assert cv2.pointPolygonTest(b[:, :2].astype(np.float32), tuple(map(float, a[0, :2])), False) < 0
    bx, by = lay.block_center  # type: ignore[misc]
    assert np.allclose(blocks[0][:, :2].mean(axis=0), (bx, by))
    assert len(lay.starts) == r.starts
    for i, (x, y, yaw) in enumerate(lay.starts):
        assert -math.pi <= yaw <= math.pi
        assert point_segment_distance(np.array([[x, y]]), lay.segments[lay.solid]).min() >= r.start_clearance_m
        for b in boxes:
            assert cv2.pointPolygonTest(b[:, :2].astype(np.float32), (x, y), False) < 0
        assert math.hypot(x - bx, y - by) >= r.min_start_block_m
        for x2, y2, _ in lay.starts[i + 1 :]:
            assert math.hypot(x - x2, y - y2) >= 2 * r.start_clearance_m


def test_impossible_random_section_is_named(tmp_path: Path) -> None:
    # Too many boxes for the pen's area: refused when the file is read.
    path = _variant(tmp_path, "W4", "count = [6, 8]", "count = [60, 60]")
    with pytest.raises(WorldFileError, match=r"W4\.toml: field 'random\.obstacles\.count': 60 boxes"):
        load_world(str(path))
    # Fits by area but not with one try an item: refused when the seed is drawn.
    path = _variant(tmp_path, "W4", "count = [6, 8]", "count = [14, 14]", name="W4b.toml")
    path.write_text(path.read_text().replace("[random]\n", "[random]\nmax_tries = 1\n"))
    with pytest.raises(WorldFileError, match=r"W4b\.toml: field 'random': seed 3: could not place"):
        build_layout(load_world(str(path)), 3)


def test_random_starts_avoid_floorplan_walls(tmp_path: Path) -> None:
    # A solid dark square much wider than twice the start clearance: its outline alone
    # would not keep starts out of its inside; the free-space lookup must.
    img = np.full((100, 100), 255, np.uint8)
    cv2.rectangle(img, (10, 10), (89, 89), 0, thickness=-1)
    cv2.imwrite(str(tmp_path / "plan.png"), img)
    (tmp_path / "fp.toml").write_text(
        'name = "fp"\nsize_m = [10.0, 10.0]\n'
        '[task]\nkind = "reach_zone"\ntarget_color = 0x0000FF\nzone_m = [0.1, 0.1, 0.9, 0.9]\n'
        '[floorplan]\nimage = "plan.png"\n'
        "[random]\nstarts = 4\nstart_clearance_m = 0.3\n"
    )
    world = load_world(str(tmp_path / "fp.toml"))
    for seed in range(5):
        for x, y, _ in build_layout(world, seed).starts:
            assert not (1.0 <= x <= 9.0 and 1.0 <= y <= 9.0)


# ---------------------------------------------------------------- bad files


def _variant(tmp_path: Path, base: str, old: str, new: str, name: str | None = None) -> Path:
    text = builtin_worlds()[base].read_text()
    assert old in text
    path = tmp_path / (name or f"{base}.toml")
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize(
    "old, new, expect",
    [
        ("size_m = [12.0, 4.5]", 'size_m = "big"', r"W2\.toml: field 'size_m'"),
        ("[[walls]]\n", "[[wals]]\n", r"W2\.toml: unknown key 'wals' \(did you mean 'walls'\?\)"),
        ('kind = "reach_zone"', 'kindd = "reach_zone"', r"unknown key 'task\.kindd' \(did you mean 'kind'\?\)"),
        (
            "points_m = [[4.0, 0.0], [4.0, 0.4]]\nheight_m",
            "points_m = [[4.0, 0.0], [4.0, 0.4]]\nheigth_m",
            r"unknown key 'walls\.2\.heigth_m' \(did you mean 'height_m'\?\)",
        ),
        ("target_color = 0x0000FF", "target_color = 0x1000000", r"field 'task\.target_color': colour 0x1000000 is outside"),
        ("target_color = 0x0000FF", "target_color = 1.5", r"field 'task\.target_color'"),
        (
            "points_m = [[4.0, 0.0], [4.0, 0.4]]",
            "points_m = [[4.0, 0.0], [4.0, 12.8]]",
            r"W2\.toml: field 'walls\.2\.points_m': point \[4\.0, 12\.8\] is outside the world",
        ),
        ("zone_m = [10.4, 0.2, 11.8, 1.8]", "zone_m = [10.4, 0.2, 13.8, 1.8]", r"field 'task\.zone_m'"),
        ("zone_m = [10.4, 0.2, 11.8, 1.8]", "", r"field 'task\.zone_m': kind 'reach_zone' needs zone_m"),
        ("start_region_m = [0.3, 2.5, 2.1, 4.2]", "start_region_m = [0.3, 2.5, 12.1, 4.2]",
         r"W2\.toml: field 'random\.start_region_m'"),
        ("z_m = [0.1, 0.5]", "z_m = [0.5, 0.1]", r"field 'markers\.0\.z_m'"),
        ("back_color = 0xB4B4B4", "back_color = 0x0000FF",
         r"W2\.toml: field 'markers\.0\.back_color': 0x0000ff is the marker's own colour"),
        ("back_color = 0xB4B4B4", "back_color = 0x1000000", r"field 'markers\.0\.back_color': colour 0x1000000"),
        ("[task]", "[task\n", r"W2\.toml: not valid TOML"),
    ],
)
def test_bad_world_file_names_file_and_field(tmp_path: Path, old: str, new: str, expect: str) -> None:
    path = _variant(tmp_path, "W2", old, new)
    with pytest.raises(WorldFileError, match=expect):
        load_world(str(path))


def test_bad_world_name_and_missing_files(tmp_path: Path) -> None:
    with pytest.raises(WorldFileError, match=r"unknown world 'W9'.*W1"):
        load_world("W9")
    with pytest.raises(WorldFileError, match=r"no such world file"):
        load_world(str(tmp_path / "nope.toml"))
    path = _variant(tmp_path, "B1", 'image = "b1.png"', 'image = "missing.png"')
    with pytest.raises(WorldFileError, match=r"B1\.toml: field 'floorplan\.image': no such file"):
        load_world(str(path))
    path = _variant(tmp_path, "W3", "block = true\n", "block = false\n", name="W3b.toml")
    with pytest.raises(WorldFileError, match=r"W3b\.toml: field 'block\.center_m'"):
        load_world(str(path))


def test_floorplan_relative_to_world_file(tmp_path: Path) -> None:
    # A copy of B1 next to its own image loads that image, not the shipped one.
    img = np.full((60, 80), 255, np.uint8)
    cv2.rectangle(img, (0, 0), (79, 59), 0, thickness=2)
    cv2.imwrite(str(tmp_path / "b1.png"), img)
    path = _variant(tmp_path, "B1", "[[starts]]\npose_m_deg = [1.3, 2.5, 45.0]\n", "")
    lay = build_layout(load_world(str(path)), 0)
    walls = lay.segments[lay.kinds == 0]
    assert len(walls) == 8  # the frame's outer and inner outline, not b1's maze


def test_e_route_is_world_data_from_its_start_to_its_finish() -> None:
    """The GA's progress measure reads the route from the world, not from client code."""
    world = load_world("E")
    lay = build_layout(world, 0)
    assert len(lay.route_m) == 4
    # The route starts in the middle of the start region (the start is drawn from the seed).
    x0, y0, x1, y1 = world.random.start_region_m  # type: ignore[union-attr]
    assert lay.route_m[0] == pytest.approx(((x0 + x1) / 2, (y0 + y1) / 2), abs=0.01)
    x0, y0, x1, y1 = lay.zone
    assert x0 - 0.1 <= lay.route_m[-1][0] <= x1 + 0.1 and y0 <= lay.route_m[-1][1] <= y1


def test_a_one_point_route_is_rejected(tmp_path) -> None:
    text = builtin_worlds()["E"].read_text()
    bad = tmp_path / "e_bad.toml"
    old = "route_m = [[0.33, 0.86], [0.667, 0.19], [1.333, 1.01], [1.87, 0.17]]"
    assert old in text
    bad.write_text(text.replace(old, "route_m = [[0.33, 0.86]]"))
    with pytest.raises(WorldFileError, match=r"e_bad.toml: field 'task.route_m'"):
        load_world(str(bad))
