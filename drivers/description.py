"""Robot descriptions: a platform as data (TOML), so a new robot is a file and no code.

A description holds the body, the drive, the sensor arrays and the camera, in SI units with
the unit in every key name. Angles a person types (sensor yaw, field of view) are in degrees
where the source (Stage, Webots) gives degrees, and converted once here.
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from ais.proto.tomlfile import load_model


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class BodySpec(_Spec):
    """The rigid body: a circle or a convex polygon in the robot frame (x forward, y left)."""

    shape: Literal["circle", "polygon"]
    radius_m: float | None = Field(None, gt=0)
    polygon_m: list[tuple[float, float]] | None = None
    height_m: float = Field(gt=0)
    mass_kg: float = Field(gt=0)

    @model_validator(mode="after")
    def _shape_fields(self) -> "BodySpec":
        if self.shape == "circle" and self.radius_m is None:
            raise ValueError("shape 'circle' needs radius_m")
        if self.shape == "polygon" and (self.polygon_m is None or len(self.polygon_m) < 3):
            raise ValueError("shape 'polygon' needs polygon_m with at least 3 points")
        return self

    @property
    def bounding_radius_m(self) -> float:
        """[m] radius of the smallest origin-centred circle holding the body."""
        if self.shape == "circle":
            return float(self.radius_m)  # type: ignore[arg-type]
        return max(math.hypot(x, y) for x, y in self.polygon_m or [])

    @property
    def size_m(self) -> tuple[float, float]:
        """[m] (length, width) of the axis-aligned bounding box."""
        if self.shape == "circle":
            d = 2.0 * float(self.radius_m)  # type: ignore[arg-type]
            return d, d
        xs = [p[0] for p in self.polygon_m or []]
        ys = [p[1] for p in self.polygon_m or []]
        return max(xs) - min(xs), max(ys) - min(ys)


class OdometryErrorSpec(_Spec):
    """A constant proportional error of the integrated odometry, drawn per robot when it is built.

    Each factor is uniform in [-E, E]: the odometric distance is the true one times (1 + e_lin),
    the odometric turn the true one times (1 + e_ang); the robot's true motion is unchanged.
    This is MobileSim's ``odom_error`` in its ``random_init`` mode (reedhedges/AMRISim @26e07b9,
    stage/src/model_position.c, ``stg_position_choose_new_random_odom_error`` and the
    ``vel->x * dt * (1.0 + data->integration_error.x)`` integration), in m per m and rad per rad.
    """

    linear: float = Field(0.0, ge=0, lt=1, description="E of the distance factor [m/m]")
    angular: float = Field(0.0, ge=0, lt=1, description="E of the turn factor [rad/rad]")


class DriveSpec(_Spec):
    """Differential drive: wheel geometry and the velocity bounds the driver enforces."""

    kind: Literal["differential"] = "differential"
    wheel_radius_m: float = Field(gt=0)
    axle_m: float = Field(gt=0, description="distance between the wheels")
    max_speed_mps: float = Field(gt=0)
    max_yaw_rate_degps: float = Field(gt=0)
    odometry_error: OdometryErrorSpec = OdometryErrorSpec()

    @property
    def max_yaw_rate_radps(self) -> float:
        """[rad/s] yaw rate bound."""
        return math.radians(self.max_yaw_rate_degps)


class NoiseSpec(_Spec):
    """Ranger noise, added to every reading that has an echo (none at max range).

    Either Stage's Gaussian model (sd of range = const + proportional * range; angular sd of
    each ray's direction) or MobileSim's uniform one: an error drawn uniformly in
    [-range_uniform_m, +range_uniform_m] (MobileRobots' simulator, reedhedges/AMRISim @26e07b9,
    stage/src/model_ranger.c: ``range += STG_RANDOM_IN(-noise, noise)``). One or the other: the
    two range models use the same draw.
    """

    range_const_m: float = Field(0.0, ge=0)
    range_proportional: float = Field(0.0, ge=0)
    range_uniform_m: float = Field(0.0, ge=0, description="[m] half-width of a uniform range error")
    angular_deg: float = Field(0.0, ge=0)

    @model_validator(mode="after")
    def _one_range_model(self) -> "NoiseSpec":
        if self.range_uniform_m > 0 and (self.range_const_m > 0 or self.range_proportional > 0):
            raise ValueError("range_uniform_m is MobileSim's uniform model; it cannot be combined with"
                             " range_const_m / range_proportional (Stage's Gaussian one)")
        return self


class LookupPoint(_Spec):
    """One row of an IR lookup table: at distance_m the sensor reads raw, sd noise_frac*raw."""

    distance_m: float = Field(ge=0)
    raw: float
    noise_frac: float = Field(ge=0)


class RangerSpec(_Spec):
    """An array of range sensors published as one sonar or ir device."""

    interface: Literal["sonar", "ir"]
    index: int = Field(0, ge=0)
    model: Literal["sonar_cone", "ir_table"]
    min_range_m: float = Field(0.0, ge=0)
    max_range_m: float = Field(gt=0)
    fov_deg: float = Field(gt=0, description="full cone (sonar) or aperture (ir) angle")
    rays: int = Field(5, ge=1, le=64, description="rays cast across the cone")
    noise: NoiseSpec = NoiseSpec()
    poses_m_deg: list[tuple[float, float, float]] = Field(
        min_length=1, description="per sensor: x [m], y [m], yaw [deg] in the robot frame"
    )
    lookup: list[LookupPoint] | None = Field(None, description="ir_table: distance -> raw")

    @model_validator(mode="after")
    def _model_fields(self) -> "RangerSpec":
        if self.model == "ir_table":
            if not self.lookup or len(self.lookup) < 2:
                raise ValueError("model 'ir_table' needs a lookup table of at least 2 rows")
            d = [p.distance_m for p in self.lookup]
            if d != sorted(d) or len(set(d)) != len(d):
                raise ValueError("lookup distance_m must be strictly increasing")
        if self.min_range_m >= self.max_range_m:
            raise ValueError(f"min_range_m {self.min_range_m} must be below max_range_m {self.max_range_m}")
        return self

    @property
    def fov_rad(self) -> float:
        """[rad] full cone angle."""
        return math.radians(self.fov_deg)

    @property
    def count(self) -> int:
        """Number of sensors in the array."""
        return len(self.poses_m_deg)


class ColorClass(_Spec):
    """A blobfinder colour class: pixels within tolerance (per RGB channel) of rgb."""

    name: str
    rgb: int = Field(ge=0, le=0xFFFFFF, description="0xRRGGBB")
    tolerance: int = Field(40, ge=0, le=255)


class BlobfinderSpec(_Spec):
    """Blob detection run on the camera image."""

    index: int = Field(0, ge=0)
    min_area_px: int = Field(2, ge=1)
    colors: list[ColorClass] = Field(min_length=1)


class CameraSpec(_Spec):
    """A forward camera rendered from the world (colour columns with height and distance).

    ``index`` is the camera device's index (``<robot>/camera/<index>``), which a server
    offers only when asked for images (``aisd serve --image-hz``); the blobfinder always runs.
    """

    index: int = Field(0, ge=0)
    width_px: int = Field(gt=0, le=4096)
    height_px: int = Field(gt=0, le=4096)
    fov_deg: float = Field(gt=0, lt=180, description="horizontal field of view")
    pose_m_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mount_height_m: float = Field(gt=0)
    max_range_m: float = Field(gt=0)
    blobfinder: BlobfinderSpec

    @property
    def fov_rad(self) -> float:
        """[rad] horizontal field of view."""
        return math.radians(self.fov_deg)


class Ros2RangerTopics(_Spec):
    """The ROS 2 topics of one range array, one ``sensor_msgs/Range`` topic per sensor, in the
    order of that array's ``poses_m_deg``: a list, or a format with ``{i}`` (and ``{robot}``)."""

    interface: Literal["sonar", "ir"]
    index: int = Field(0, ge=0)
    topics: list[str] | None = Field(None, min_length=1, description="one fully qualified topic per sensor")
    topic_format: str | None = Field(None, description="e.g. /{robot}/sonar/range_{i}")

    @model_validator(mode="after")
    def _one_way(self) -> "Ros2RangerTopics":
        if (self.topics is None) == (self.topic_format is None):
            raise ValueError("give topics (a list) or topic_format (with {i}), not both or neither")
        if self.topic_format is not None and "{i}" not in self.topic_format:
            raise ValueError(f"topic_format {self.topic_format!r} needs {{i}}, the sensor's index")
        return self

    def names(self, robot: str, count: int) -> list[str]:
        """The ``count`` topics of robot ``robot``."""
        if self.topics is not None:
            if len(self.topics) != count:
                raise ValueError(f"ros2 {self.interface} {self.index}: {len(self.topics)} topics for {count} sensors")
            return [t.replace("{robot}", robot) for t in self.topics]
        return [self.topic_format.format(robot=robot, i=i) for i in range(count)]  # type: ignore[union-attr]


class Ros2Spec(_Spec):
    """A robot on the ROS 2 graph, as the ``ros2`` driver reaches it (``{robot}``: its name)."""

    domain_id: int = Field(0, ge=0, le=232, description="ROS_DOMAIN_ID (aisd serve --ros-domain overrides it)")
    odom_topic: str = Field("/{robot}/odom", description="nav_msgs/msg/Odometry in")
    cmd_vel_topic: str = Field("/{robot}/cmd_vel", description="geometry_msgs/msg/Twist out")
    period_s: float = Field(0.1, gt=0, description="[s] how often the host samples the newest data")
    stale_s: float = Field(1.0, gt=0, description="[s] no odometry or ranges this long: the device is failed")
    rangers: list[Ros2RangerTopics] = Field(default_factory=list)


class RobotDescription(_Spec):
    """A platform: body, drive, sensor arrays and camera, and the drivers that can run it."""

    platform: str = Field(pattern=r"^[A-Za-z0-9_\-]+$")
    description: str = ""
    drivers: list[str] = Field(default_factory=lambda: ["sim"])
    body: BodySpec
    drive: DriveSpec
    rangers: list[RangerSpec] = Field(default_factory=list)
    camera: CameraSpec | None = None
    ros2: Ros2Spec | None = None
    world_noise: bool = Field(True, description="a world's [noise] scales this robot's ranger noise and slips its wheels")

    @model_validator(mode="after")
    def _ros2_rangers(self) -> "RobotDescription":
        if self.ros2 is not None:
            have = {(r.interface, r.index): r.count for r in self.rangers}
            for t in self.ros2.rangers:
                if (t.interface, t.index) not in have:
                    raise ValueError(f"ros2 rangers: no [[rangers]] {t.interface} {t.index} to give the poses")
                t.names(self.platform, have[(t.interface, t.index)])
        return self


class RobotFileError(ValueError):
    """A robot file that cannot be used: names the file and the field."""


def load_robot(path: str | Path) -> RobotDescription:
    """Read and validate a robot description TOML file."""
    return load_model(path, RobotDescription, RobotFileError, "robot")


def builtin_robots() -> dict[str, Path]:
    """Platform name -> path of each robot file shipped with the package."""
    root = resources.files("ais.drivers.robots")
    return {p.name[: -len(".toml")]: Path(str(p)) for p in root.iterdir() if p.name.endswith(".toml")}


def resolve_robot(name_or_path: str) -> RobotDescription:
    """A built-in platform by name (``pioneer``, ``epuck``) or a robot file path."""
    robots = builtin_robots()
    if name_or_path in robots:
        return load_robot(robots[name_or_path])
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        return load_robot(p)
    raise RobotFileError(
        f"unknown robot {name_or_path!r}: built-in platforms are {', '.join(sorted(robots))},"
        " or give a robot .toml file"
    )
