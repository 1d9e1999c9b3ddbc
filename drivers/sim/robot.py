"""One simulated robot: a robot description turned into a pymunk body and sensors.

Devices: position2d 0; one sonar or ir device per ranger array (its index); a blobfinder
(camera.blobfinder.index) when the robot has a camera, and the camera itself
(camera.index) only when images are asked for (``image_hz`` > 0): an image is 14 kB a step
for a Pioneer, which a lockstep experiment that reads only blobs should not pay. The robot's randomness comes from
``context.rng``, split once into a physics stream (wheel slip) and a sensing stream, so how
often the sensors are read never changes the trajectory.

Options (``options`` dict): ``body_rgb`` (0xRRGGBB the other robots' cameras see, default
0x303030), ``stall_window_s`` (default 0.1), ``friction`` (body against walls, default 0.3),
``image_hz`` (camera images per simulated second, default 0: no camera device; the images
go out on the steps whose number is a multiple of round(1 / (image_hz * period))),
``image_width_px`` and ``image_height_px`` (the images' size, default the description's;
another size is rendered anew on the steps that publish an image).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from pydantic import BaseModel

from ais.drivers.base import Data
from ais.drivers.description import RobotDescription
from ais.drivers.sim.body import DiffDriveBody, outline_of
from ais.drivers.sim.camera import CameraImages, SimCamera
from ais.drivers.sim.rangers import RangerSet
from ais.proto.bodies import body_maker
from ais.proto.codec import Body
from ais.proto.common import DeviceAddr, Interface, Pose2d
from ais.proto.position2d import MotorState, Position2dCmd, Position2dData, Position2dGeom

if TYPE_CHECKING:
    import pymunk

    from ais.drivers.sim.scene import Scene

SKIN_FRACTION = 0.5  # sensor skin: half the body's bounding radius ...
SKIN_MAX_M = 0.03  # ... at most 3 cm (raycast module notes)
DEFAULT_BODY_RGB = 0x303030  # dark grey: matches none of the usual blob colours
_POSITION2D = body_maker(Position2dData)
_OPTIONS = {"body_rgb": int, "stall_window_s": float, "friction": float, "image_hz": float,
            "image_width_px": int, "image_height_px": int}


def check_options(name: str, options: dict[str, Any] | None) -> dict[str, Any]:
    """The sim options of robot ``name``, checked: unknown keys and bad values name the key."""
    opts = dict(options or {})
    for key, val in opts.items():
        if key not in _OPTIONS:
            raise ValueError(f"sim driver options for {name!r}: unknown key {key!r} (known: {', '.join(_OPTIONS)})")
        typ = _OPTIONS[key]
        if isinstance(val, bool) or not isinstance(val, (int, float)) or (typ is int and not isinstance(val, int)):
            raise TypeError(f"sim driver options for {name!r}: {key}={val!r} must be {typ.__name__}")
    if "body_rgb" in opts and not 0 <= opts["body_rgb"] <= 0xFFFFFF:
        raise ValueError(f"sim driver options for {name!r}: body_rgb={opts['body_rgb']:#x} must be 0..0xFFFFFF")
    for key in ("stall_window_s", "friction", "image_hz"):
        if key in opts and not (math.isfinite(opts[key]) and opts[key] >= 0):
            raise ValueError(f"sim driver options for {name!r}: {key}={opts[key]!r} must be a finite number >= 0")
    for key in ("image_width_px", "image_height_px"):
        if key in opts and not 1 <= opts[key] <= 4096:
            raise ValueError(f"sim driver options for {name!r}: {key}={opts[key]!r} must be 1..4096")
    return opts


@dataclass
class SimContext:
    """What a simulated robot gets from its world."""

    space: "pymunk.Space"  # the shared physics space (the engine steps it)
    scene: "Scene"  # geometry the sensors see
    rng: np.random.Generator  # all the robot's randomness goes through this
    start: tuple[float, float, float]  # x [m], y [m], yaw [rad] in the world frame
    physics_dt_s: float  # [s] internal physics step
    period_s: float = 0.1  # [s] control period: one sample per period
    range_noise_scale: float = 1.0
    wheel_slip: float = 0.0


class SimRobot:
    """One simulated robot: body, drive, range arrays and camera."""

    def __init__(self, robot: RobotDescription, name: str, context: SimContext, options: dict[str, Any]) -> None:
        self.name = name
        self.description = robot
        self._context = context
        # spawn(3)'s first two children are spawn(2)'s: the third leaves the others' streams as they were.
        phys_rng, self._sense_rng, odo_rng = context.rng.spawn(3)
        odo = robot.drive.odometry_error
        odometry_error = (0.0, 0.0)
        if odo.linear > 0 or odo.angular > 0:
            u = odo_rng.uniform(-1.0, 1.0, 2)
            odometry_error = (odo.linear * float(u[0]), odo.angular * float(u[1]))
        # A robot whose file models the real robot's noise (world_noise = false) is not given
        # the world's stand-in for it on top.
        noise_scale = context.range_noise_scale if robot.world_noise else 1.0
        wheel_slip = context.wheel_slip if robot.world_noise else 0.0
        self.odometry_error = odometry_error
        self.body = DiffDriveBody(
            spec=robot.body, drive=robot.drive, space=context.space, start=context.start, rng=phys_rng,
            wheel_slip=wheel_slip, physics_dt_s=context.physics_dt_s,
            stall_window_s=float(options.get("stall_window_s", 0.1)),
            friction=float(options.get("friction", 0.3)), odometry_error=odometry_error,
        )
        self.shapes = [self.body.shape]
        self._scene = context.scene
        self.owner = context.scene.add_body(
            self.body.body, outline_of(robot.body), int(options.get("body_rgb", DEFAULT_BODY_RGB)),
            (0.0, robot.body.height_m),
        )
        # Sensors may find themselves just behind a wall the body overlaps (see raycast).
        skin = min(SKIN_FRACTION * robot.body.bounding_radius_m, SKIN_MAX_M)
        self.rangers = RangerSet(list(robot.rangers), name, noise_scale=noise_scale, skin_m=skin)
        self.camera = SimCamera(robot.camera, name, skin_m=skin) if robot.camera is not None else None
        self.image: CameraImages | None = None
        if robot.camera is not None and float(options.get("image_hz", 0.0)) > 0:
            self.image = CameraImages(robot.camera, name, self.camera, skin_m=skin,  # type: ignore[arg-type]
                                      rate_hz=float(options["image_hz"]), period_s=context.period_s,
                                      width_px=options.get("image_width_px"), height_px=options.get("image_height_px"))
        elif "image_width_px" in options or "image_height_px" in options:
            raise ValueError(f"sim robot {name!r}: image_width_px/image_height_px need image_hz > 0"
                             + ("" if robot.camera is not None else f" and a camera (platform {robot.platform!r} has none)"))
        elif "image_hz" in options and robot.camera is None:
            raise ValueError(f"sim robot {name!r}: image_hz given, but platform {robot.platform!r} has no camera")
        self.pos_addr = DeviceAddr(robot=name, interface=Interface.POSITION2D, index=0)
        devs = [self.pos_addr] + [a.addr for a in self.rangers.arrays]
        if self.camera is not None:
            devs.append(self.camera.addr)
        if self.image is not None:
            devs.append(self.image.addr)
        if len(set(devs)) != len(devs):
            dup = [str(d) for d in devs if devs.count(d) > 1]
            raise ValueError(f"robot {robot.platform!r}: two devices share the address {dup[0]}")
        self._devices = devs
        size_x, size_y = robot.body.size_m
        outline = outline_of(robot.body)
        # Player's geom pose: the centre of the base's bounding box in the robot frame.
        cx = 0.5 * float(outline[:, 0].min() + outline[:, 0].max())
        cy = 0.5 * float(outline[:, 1].min() + outline[:, 1].max())
        self._geoms: dict[DeviceAddr, BaseModel] = {
            self.pos_addr: Position2dGeom(
                pose=Pose2d(x=cx, y=cy, yaw=0.0), size_x=size_x, size_y=size_y, size_z=robot.body.height_m,
                wheel_radius_m=robot.drive.wheel_radius_m, axle_m=robot.drive.axle_m,
                max_speed_mps=robot.drive.max_speed_mps, max_yaw_rate_radps=robot.drive.max_yaw_rate_radps,
            )
        }
        for a in self.rangers.arrays:
            self._geoms[a.addr] = a.geom
        self._pose = np.zeros(3)
        # The engine calls these once per physics substep: bind them straight to the body.
        self.before_physics = self.body.before_physics  # type: ignore[method-assign]
        self.after_physics = self.body.after_physics  # type: ignore[method-assign]

    @property
    def devices(self) -> list[DeviceAddr]:
        """position2d, then the range arrays, then the blobfinder, then the camera (if asked for)."""
        return list(self._devices)

    def geom(self, addr: DeviceAddr) -> BaseModel:
        """Position2dGeom or RangerGeom of one of this robot's devices."""
        try:
            return self._geoms[addr]
        except KeyError:
            if addr in self._devices:
                raise ValueError(f"device {addr} has no geometry request") from None
            raise ValueError(f"robot {self.name!r} has no device {addr}") from None

    def command(self, cmd: Position2dCmd) -> None:
        """Apply a set-point (clamped) and the motor state it carries."""
        if cmd.state == MotorState.OFF:
            self.body.set_motors(False)
            return
        self.body.set_motors(True)
        self.body.set_command(cmd.vx, cmd.va)

    def set_motor_power(self, on: bool) -> None:
        """Enable or disable the motors (disabling clears the set-point)."""
        self.body.set_motors(on)

    def set_odometry(self, pose: Pose2d) -> None:
        """Set the odometric pose."""
        self.body.set_odometry(pose.x, pose.y, pose.yaw)

    def true_pose(self) -> tuple[float, float, float]:
        """Ground-truth pose in the world frame."""
        return self.body.true_pose()

    @property
    def camera_image(self) -> np.ndarray | None:
        """The last rendered camera image (H, W, 3) RGB uint8, None without a camera."""
        return None if self.camera is None else self.camera.image

    @property
    def camera_depth(self) -> np.ndarray | None:
        """Per column distance [m] to the nearest painted face of the last image (0 = none)."""
        return None if self.camera is None else self.camera.depth

    def sample(self, stamp: Body) -> dict[DeviceAddr, Data]:
        """Odometry, range arrays, blobs and (on its steps) the image now, stamped ``stamp``."""
        b = self.body
        pose = self._pose
        pose[0], pose[1], pose[2] = b.pose_raw  # after the last substep
        out: dict[DeviceAddr, Data] = {
            self.pos_addr: (Position2dData, _POSITION2D(stamp=stamp, px=b.odom_x, py=b.odom_y, pa=b.odom_a,
                                                        vx=b.enc_v, va=b.enc_w, stall=b.stall))
        }
        out.update(self.rangers.sample(pose, self._scene, self._sense_rng, self.owner, stamp))
        if self.camera is not None:
            out[self.camera.addr] = self.camera.sample(pose, self._scene, self.owner, stamp)
        if self.image is not None and stamp["seq"] % self.image.every == 0:
            out[self.image.addr] = self.image.sample(pose, self._scene, self.owner, stamp)
        return out

    def close(self) -> None:
        """Remove the body from the physics space."""
        self.body.remove()


def make_robot(
    robot: RobotDescription, name: str, context: SimContext, options: dict[str, Any] | None = None
) -> SimRobot:
    """One simulated robot called ``name`` in ``context``'s space and scene, its inputs checked."""
    if "sim" not in robot.drivers:
        raise ValueError(f"robot {robot.platform!r} does not list the 'sim' driver (drivers: {robot.drivers})")
    start = context.start
    if len(start) != 3 or not all(math.isfinite(v) for v in start):
        raise ValueError(f"sim robot {name!r}: start pose {start!r} must be three finite numbers")
    return SimRobot(robot, name, context, check_options(name, options))
