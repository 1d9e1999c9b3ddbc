"""World files: their TOML schema (pydantic), its checks, the loader and the built-in list.

A world file is declarative: a few top-level keys and lists of entities, every length in
metres with the unit in the key name, angles a person types in degrees, colours as 0xRRGGBB
integers. Unknown keys are rejected with a "did you mean" suggestion; every error names the
file and the field. ``layout_builder.build_layout(world, seed)`` turns a validated file into
the engine's ``Layout``.

Top-level keys: name, description, robot, size_m, period_s, floor_color, sky_color, task,
walls, markers, obstacles, block, starts, random, floorplan, noise.
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path
from typing import Annotated, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, PrivateAttr, StrictInt, ValidationError

from ais.proto.tomlfile import first_error, read_toml
from ais.drivers.sim.placement import Box


def _color(v: int) -> int:
    if not 0 <= v <= 0xFFFFFF:
        raise ValueError(f"colour {v:#x} is outside 0x000000..0xFFFFFF")
    return v


Color = Annotated[StrictInt, AfterValidator(_color)]
Point = tuple[float, float]
Range = Annotated[tuple[float, float], AfterValidator(lambda r: _ordered(r))]


def _ordered(r):
    if r[0] > r[1]:
        raise ValueError(f"range {list(r)} must be [low, high]")
    return r


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class TaskSpec(_Spec):
    """What the robots must do, when a trial fails, and what counts as a collision.

    reach_zone: done when the robot's centre is inside zone_m. reach_block: done when the
    robot's centre is within block_reach_m of the block's centre (0.45 m covers a Pioneer
    touching a 0.3 m block from any side). A trial longer than time_limit_s fails.

    Collisions: one collision is the start of a physical contact between a robot's body and
    a solid segment whose kind is in collide_with; a contact that lasts counts once, and a
    contact starting within contact_merge_s of the previous one ending is the same
    collision (a robot scraping along a wall). Touching the target block is the goal, not a
    collision, unless "block" is listed.
    """

    kind: Literal["reach_zone", "reach_block"]
    description: str = ""
    time_limit_s: float = Field(900.0, gt=0)
    target_color: Color = Field(description="0xRRGGBB the controller tracks")
    zone_m: tuple[float, float, float, float] | None = Field(None, description="xmin, ymin, xmax, ymax")
    block_reach_m: float = Field(0.45, gt=0)
    collide_with: list[Literal["wall", "obstacle", "block"]] = ["wall", "obstacle"]
    contact_merge_s: float = Field(0.5, ge=0)
    route_m: list[Point] = Field(
        default_factory=list,
        description="waypoints [m] from the first start through the doors to the goal, for"
        " progress measures of runs that do not finish (empty: none)",
    )


class WallSpec(_Spec):
    """A wall polyline: consecutive points are joined by segments (walls have no thickness)."""

    points_m: list[Point] = Field(min_length=2)
    closed: bool = Field(False, description="join the last point back to the first")
    color: Color = 0xB4B4B4
    height_m: float = Field(0.5, gt=0)


class MarkerSpec(_Spec):
    """A coloured panel seen by the camera only (not solid, not seen by range sensors).

    Drawn from points_m[0] to points_m[1], then moved offset_m along its left normal (left
    of the direction first -> second point), so a marker drawn on a wall line sits just in
    front of the face it is meant to be seen from, and the wall hides it from behind.

    One-sided markers (back_color set) hang in the open, e.g. a door sign spanning a
    doorway that the robot drives through: a second panel of back_color hangs BACK_GAP_M
    behind it (on its right) and BACK_OVERHANG_M wider at each end, so the camera, which
    paints the nearest face over farther ones, sees back_color from behind (the wall colour
    makes the sign look like nothing) and color only from the front. The back panel covers
    the front one from behind when the camera's mount height lies within z_m.
    """

    points_m: tuple[Point, Point]
    offset_m: float = 0.0
    color: Color
    z_m: Range = Field((0.1, 0.6), description="bottom, top height of the panel")
    back_color: Color | None = Field(None, description="one-sided: colour of the panel just behind it")


class ObstacleSpec(_Spec):
    """A box obstacle: four solid edges."""

    center_m: Point
    size_m: tuple[Annotated[float, Field(gt=0)], Annotated[float, Field(gt=0)]]
    yaw_deg: float = 0.0
    color: Color = 0x8C8C8C
    height_m: float = Field(0.5, gt=0)


class BlockSpec(_Spec):
    """The target block: a box of SEG_BLOCK edges; its centre may come from [random]."""

    center_m: Point | None = None
    size_m: tuple[Annotated[float, Field(gt=0)], Annotated[float, Field(gt=0)]] = (0.3, 0.3)
    yaw_deg: float = 0.0
    color: Color = 0xFF0000
    height_m: float = Field(0.3, gt=0)


class StartSpec(_Spec):
    """One robot slot's start pose: x [m], y [m], yaw [deg]."""

    pose_m_deg: tuple[float, float, float]


class RandomObstacles(_Spec):
    """Box obstacles drawn from the seed: count and side lengths uniform in their ranges."""

    count: tuple[Annotated[int, Field(ge=0)], Annotated[int, Field(ge=0)]] = (0, 0)
    size_m: Range = (0.3, 1.0)
    yaw_deg: Range = (0.0, 90.0)
    height_m: Range = (0.5, 0.5)
    colors: list[Color] = Field([0x8C8C8C], min_length=1)


class RandomSpecFile(_Spec):
    """Parts of the layout drawn from the seed, all gaps at least clearance_m.

    Obstacles are drawn first, then the block (if block = true; size and colour from
    [block]), then `starts` start poses (replacing [[starts]]) in start_region_m with a yaw in
    start_yaw_deg; each start is at least start_clearance_m from every solid edge and
    min_start_block_m from the block. With start_must_turn, a start faces a wall or an
    obstacle squarely (the ray ahead meets one face within 10 degrees of its normal, and so do
    rays either side of the body), never the block, so that driving straight ahead ends
    against that face: every way to the goal begins with a turn. If start_hidden_above_m > 0,
    a start is also redrawn if the block is in sight from it: the sight line must cross a solid
    face whose top is above that height (the camera's mount height), so the robot has to search.
    """

    region_m: tuple[float, float, float, float] | None = Field(None, description="defaults to the world")
    clearance_m: float = Field(0.6, ge=0, description="min gap between drawn things and walls")
    obstacles: RandomObstacles = RandomObstacles()
    block: bool = False
    starts: int = Field(0, ge=0)
    start_region_m: tuple[float, float, float, float] | None = Field(None, description="where starts are"
                                                                     " drawn; defaults to region_m")
    start_yaw_deg: Range = Field((-180.0, 180.0), description="range of the start heading [deg]")
    start_clearance_m: float = Field(0.5, ge=0)
    min_start_block_m: float = Field(0.0, ge=0)
    start_must_turn: bool = Field(True, description="every start faces a wall or obstacle squarely, never the block")
    start_hidden_above_m: float = Field(0.0, ge=0, description="> 0: the block is hidden from every start by"
                                        " a face reaching above this height")
    max_tries: int = Field(300, ge=1, description="draws per item before the layout is redrawn")


class FloorplanSpec(_Spec):
    """A bitmap floorplan: dark pixels are walls (Stage's bitmap model)."""

    image: str = Field(description="PNG path relative to the world file")
    size_m: Point | None = Field(None, description="extent the image covers; defaults to the world")
    origin_m: Point = (0.0, 0.0)
    threshold: int = Field(128, ge=0, le=255, description="gray below this is wall")
    epsilon_px: float = Field(0.5, ge=0, description="outline simplification tolerance [px]")
    color: Color = 0xB4B4B4
    height_m: float = Field(0.5, gt=0)


class NoiseSpec(_Spec):
    """World-wide noise: ranger noise multiplier and wheel slip."""

    range_noise_scale: float = Field(1.0, ge=0)
    wheel_slip: float = Field(0.0, ge=0, le=1, description="sd of multiplicative wheel noise")


class WorldFile(_Spec):
    """A whole world file."""

    name: str = Field(min_length=1)
    description: str = ""
    robot: str = Field("pioneer", description="platform the world is scaled for")
    size_m: tuple[Annotated[float, Field(gt=0)], Annotated[float, Field(gt=0)]]
    period_s: float = Field(0.1, gt=0)
    floor_color: Color = 0x606060
    sky_color: Color = 0xD0D0D0
    task: TaskSpec
    walls: list[WallSpec] = []
    markers: list[MarkerSpec] = []
    obstacles: list[ObstacleSpec] = []
    block: BlockSpec | None = None
    starts: list[StartSpec] = []
    random: RandomSpecFile | None = None
    floorplan: FloorplanSpec | None = None
    noise: NoiseSpec = NoiseSpec()

    _source: Path | None = PrivateAttr(None)

    @property
    def source_path(self) -> Path | None:
        """The file this world was loaded from (floorplan images are relative to it)."""
        return self._source


class WorldFileError(ValueError):
    """A world file that cannot be used: the message names the file and the field."""


# ---------------------------------------------------------------- loading and checks


def _explain(exc: ValidationError, where: str) -> WorldFileError:
    return WorldFileError(f"{where}: {first_error(exc, WorldFile)}")


def _check(world: WorldFile) -> list[tuple[str, str]]:
    """Cross-field checks pydantic cannot do per field: (field, problem) pairs."""
    W, H = world.size_m
    eps = 1e-9
    bad: list[tuple[str, str]] = []

    def inside(p, field: str) -> None:
        if not (-eps <= p[0] <= W + eps and -eps <= p[1] <= H + eps):
            bad.append((field, f"point {list(p)} is outside the world 0..{W} x 0..{H} m"))

    def rect(r, field: str) -> None:
        if r[0] >= r[2] or r[1] >= r[3]:
            bad.append((field, f"rect {list(r)} needs xmin < xmax and ymin < ymax"))
        inside(r[:2], field)
        inside(r[2:], field)

    for i, wall in enumerate(world.walls):
        for p in wall.points_m:
            inside(p, f"walls.{i}.points_m")
    for i, m in enumerate(world.markers):
        for p in m.points_m:
            inside(p, f"markers.{i}.points_m")
        if m.points_m[0] == m.points_m[1]:
            bad.append((f"markers.{i}.points_m", "the two points are the same"))
        if m.back_color is not None and m.back_color == m.color:
            bad.append((f"markers.{i}.back_color", f"{m.back_color:#08x} is the marker's own colour: "
                        "it would be seen from both sides"))
    for i, o in enumerate(world.obstacles):
        for p in _box(o).corners():
            inside(p, f"obstacles.{i}")
    for i, s in enumerate(world.starts):
        inside(s.pose_m_deg[:2], f"starts.{i}.pose_m_deg")
    t = world.task
    if len(t.route_m) == 1:
        bad.append(("task.route_m", "a route needs at least two waypoints"))
    for i, p in enumerate(t.route_m):
        inside(p, f"task.route_m.{i}")
    if t.kind == "reach_zone":
        if t.zone_m is None:
            bad.append(("task.zone_m", "kind 'reach_zone' needs zone_m"))
        else:
            rect(t.zone_m, "task.zone_m")
    if t.kind == "reach_block":
        drawn = world.random is not None and world.random.block
        if world.block is None:
            bad.append(("block", "task kind 'reach_block' needs a [block]"))
        elif world.block.center_m is None and not drawn:
            bad.append(("block.center_m", "give center_m or set random.block = true"))
    if world.block is not None and world.block.center_m is not None:
        if world.random is not None and world.random.block:
            bad.append(("block.center_m", "random.block = true draws the centre: leave center_m out"))
        else:
            for p in _box(world.block).corners():
                inside(p, "block")
    r = world.random
    if r is not None:
        if r.region_m is not None:
            rect(r.region_m, "random.region_m")
        if r.start_region_m is not None:
            rect(r.start_region_m, "random.start_region_m")
        if r.obstacles.count[0] > r.obstacles.count[1]:
            bad.append(("random.obstacles.count", f"range {list(r.obstacles.count)} must be [low, high]"))
        x0, y0, x1, y1 = r.region_m or (0.0, 0.0, W, H)
        need = r.obstacles.count[0] * (r.obstacles.size_m[0] + r.clearance_m) ** 2
        if need > (x1 - x0) * (y1 - y0):
            bad.append((
                "random.obstacles.count",
                f"{r.obstacles.count[0]} boxes of at least {r.obstacles.size_m[0]} m with clearance_m "
                f"{r.clearance_m} need {need:.1f} m^2, more than the region's {(x1 - x0) * (y1 - y0):.1f} m^2",
            ))
        if r.block and world.block is None:
            bad.append(("random.block", "random.block = true needs a [block] for size and colour"))
        if r.starts and world.starts:
            bad.append(("random.starts", "give either [[starts]] or random.starts, not both"))
    if not world.starts and (r is None or r.starts == 0):
        bad.append(("starts", "no start pose: give [[starts]] or random.starts"))
    fp = world.floorplan
    if fp is not None:
        size = fp.size_m or world.size_m
        inside(fp.origin_m, "floorplan.origin_m")
        inside((fp.origin_m[0] + size[0], fp.origin_m[1] + size[1]), "floorplan.size_m")
    return bad


def _box(spec: ObstacleSpec | BlockSpec, center: Point | None = None) -> Box:
    c = center if center is not None else spec.center_m
    return Box(c[0], c[1], spec.size_m[0], spec.size_m[1], math.radians(spec.yaw_deg))


def parse_world(data: dict, where: str = "<world>") -> WorldFile:
    """Validate a world given as a dict (what TOML parses to); where names it in errors."""
    try:
        world = WorldFile.model_validate(data)
    except ValidationError as exc:
        raise _explain(exc, where) from None
    problems = _check(world)
    if problems:
        field, msg = problems[0]
        raise WorldFileError(f"{where}: field '{field}': {msg}")
    return world


def load_world_file(path: str | Path) -> WorldFile:
    """Read and validate one world TOML file."""
    path = Path(path)
    data = read_toml(path, WorldFileError, "world")
    world = parse_world(data, str(path))
    world._source = path.resolve()
    if world.floorplan is not None:
        image = path.resolve().parent / world.floorplan.image
        if not image.is_file():
            raise WorldFileError(f"{path}: field 'floorplan.image': no such file {image}")
    return world


def builtin_worlds() -> dict[str, Path]:
    """World name -> path of each world file shipped in ais.worlds."""
    root = resources.files("ais.worlds")
    return {
        p.name[: -len(".toml")]: Path(str(p))
        for p in sorted(root.iterdir(), key=lambda p: p.name)
        if p.name.endswith(".toml")
    }


def load_world(name_or_path: str) -> WorldFile:
    """A built-in world by name ("W1".."W4", "E", "B1"; any case) or a world .toml path."""
    worlds = builtin_worlds()
    by_lower = {k.lower(): v for k, v in worlds.items()}
    if str(name_or_path).lower() in by_lower:
        return load_world_file(by_lower[str(name_or_path).lower()])
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        return load_world_file(p)
    raise WorldFileError(
        f"unknown world {name_or_path!r}: built-in worlds are {', '.join(worlds)}, or give a .toml file"
    )


# ---------------------------------------------------------------- layout
