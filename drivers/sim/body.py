"""A differential-drive robot body in pymunk: wheel speeds in, contacts resolved, odometry out.

Each physics substep the wheel speeds (each multiplied by 1 + N(0, wheel_slip), drawn per
substep) set the velocity the body is driven at, and pymunk resolves the contacts. Odometry integrates the wheel
encoders, i.e. the wheel speeds without the slip, so it drifts from the true pose as a real
robot's does, and keeps counting when the wheels spin against a wall. A robot may also carry
a constant odometry error (``odometry_error``: distance and turn factors 1 + e, MobileSim's
model, see :class:`~ais.drivers.description.OdometryErrorSpec`).

Stall rule: over a sliding window of ``stall_window_s`` (default 0.1 s, one Stage/Player
control period), the motion the wheels command (path length plus turned angle times the
body's bounding radius, i.e. the distance the rim would travel) is compared with the motion
the body really made. The base is stalled when it was commanded to move at least
``STALL_MIN_CMD_FRAC`` of what full speed would give over the window and moved less than
``STALL_RATIO`` of it.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk

from ais.drivers.description import BodySpec, DriveSpec
from ais.drivers.kinematics import clamp_setpoint, normalize_angle

COLL_ROBOT = 1  # pymunk collision_type of robot shapes
COLL_WORLD = 2  # pymunk collision_type of static world segments

STALL_RATIO = 0.5  # moved less than half of the commanded motion
STALL_MIN_CMD_FRAC = 0.05  # ignore commands below 5 % of full speed
CIRCLE_OUTLINE_SIDES = 16  # polygon standing in for a round body in the sensors' scene

SERVO_ACCEL_MPS2 = 50.0  # wheel servo force bound / mass: reaches 0.5 m/s in 10 ms
SERVO_ANG_ACCEL_RADPS2 = 500.0  # yaw servo torque bound / moment
_SLIP_BATCH = 256  # wheel-slip normals drawn per rng call

# The substep hooks run twice per physics substep per robot: call Chipmunk through
# pymunk's cffi module directly (half the cost of the Body properties), falling back to the
# public properties if a pymunk release moves it.
try:
    from pymunk._chipmunk_cffi import lib as _cp

    def _handle(body: pymunk.Body):
        return body._body

    _get_pos, _get_angle, _get_avel = _cp.cpBodyGetPosition, _cp.cpBodyGetAngle, _cp.cpBodyGetAngularVelocity
    _set_vel, _set_avel = _cp.cpBodySetVelocity, _cp.cpBodySetAngularVelocity
    pymunk.Body(1.0, 1.0)._body  # noqa: B018 - probe the private attribute once
except (ImportError, AttributeError):  # pragma: no cover - depends on the pymunk release
    def _handle(body: pymunk.Body):
        return body

    def _get_pos(b):
        return b.position

    def _get_angle(b):
        return b.angle

    def _get_avel(b):
        return b.angular_velocity

    def _set_vel(b, v):
        b.velocity = v

    def _set_avel(b, w):
        b.angular_velocity = w


def outline_of(body: BodySpec) -> np.ndarray:
    """(K, 2) outline vertices [m] in the robot frame (a circle as a 16-gon)."""
    if body.shape == "circle":
        r = float(body.radius_m)  # type: ignore[arg-type]
        a = np.linspace(0.0, 2.0 * math.pi, CIRCLE_OUTLINE_SIDES, endpoint=False)
        return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
    return np.asarray(body.polygon_m, dtype=np.float64)


class DiffDriveBody:
    """One robot's rigid body, wheel model, odometry and stall detector.

    The wheels act through a velocity servo, as in pymunk's top-down "tank" recipe: a
    kinematic control body carries the wheel velocity and two constraints (a pivot for the
    linear velocity, which also forbids sideways sliding, and a gear for the yaw rate) drag
    the robot body towards it with bounded force. Contacts are solved together with the
    servo, so a wall stops the body instead of being pushed into. Chipmunk integrates
    positions with the velocities solved in the previous substep, so the velocity set before
    substep k moves the body in substep k + 1; odometry integrates the wheel speeds of the
    substep that moved the body, and the heading of each chord is predicted for that substep.
    """

    def __init__(
        self,
        *,
        spec: BodySpec,
        drive: DriveSpec,
        space: pymunk.Space,
        start: tuple[float, float, float],
        rng: np.random.Generator,
        wheel_slip: float,
        physics_dt_s: float,
        stall_window_s: float = 0.1,
        friction: float = 0.3,
        odometry_error: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        if wheel_slip < 0:
            raise ValueError(f"wheel_slip: must be >= 0, got {wheel_slip}")
        if not physics_dt_s > 0:
            raise ValueError(f"physics_dt_s: must be > 0, got {physics_dt_s}")
        self.spec = spec
        self.drive = drive
        self._half_axle = 0.5 * drive.axle_m
        self._axle = drive.axle_m
        self._max_v = drive.max_speed_mps
        self._max_w = drive.max_yaw_rate_radps
        self._rim = spec.bounding_radius_m
        if spec.shape == "circle":
            r = float(spec.radius_m)  # type: ignore[arg-type]
            moment = pymunk.moment_for_circle(spec.mass_kg, 0.0, r)
            self.body = pymunk.Body(spec.mass_kg, moment)
            self.shape: pymunk.Shape = pymunk.Circle(self.body, r)
        else:
            verts = [tuple(p) for p in spec.polygon_m or []]
            moment = pymunk.moment_for_poly(spec.mass_kg, verts)
            self.body = pymunk.Body(spec.mass_kg, moment)
            self.shape = pymunk.Poly(self.body, verts)
        # The body turns about the robot frame's origin (the wheel axle centre).
        self.body.center_of_gravity = (0.0, 0.0)
        self.shape.friction = friction
        self.shape.elasticity = 0.0
        self.shape.collision_type = COLL_ROBOT
        self.body.position = (start[0], start[1])
        self.body.angle = start[2]
        self.control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.control.position = (start[0], start[1])
        self.control.angle = start[2]
        pivot = pymunk.PivotJoint(self.control, self.body, (0.0, 0.0), (0.0, 0.0))
        pivot.max_bias = 0.0  # match velocities only, never pull positions together
        pivot.max_force = spec.mass_kg * SERVO_ACCEL_MPS2
        gear = pymunk.GearJoint(self.control, self.body, 0.0, 1.0)
        gear.max_bias = 0.0
        gear.max_force = moment * SERVO_ANG_ACCEL_RADPS2
        self.constraints = [pivot, gear]
        space.add(self.body, self.shape, self.control, pivot, gear)
        self._body_ptr, self._ctrl_ptr = _handle(self.body), _handle(self.control)
        self._ctrl_moving = True
        self._space = space
        self._rng = rng
        self._slip = float(wheel_slip)
        self._slip_buf: list[list[float]] = []
        self._slip_i = 0
        # odometry's scale of the encoders' distance and turn (1 + e; exactly 1.0 without error)
        self._odo_v = 1.0 + float(odometry_error[0])
        self._odo_w = 1.0 + float(odometry_error[1])
        # set-point and motors
        self.motors_on = True
        self.cmd_v = 0.0
        self.cmd_w = 0.0
        # encoder speeds: set for the next substep (pending) and moving the body now (enc)
        self._pend_v = 0.0
        self._pend_w = 0.0
        self.enc_v = 0.0
        self.enc_w = 0.0
        # odometry
        self.odom_x = 0.0
        self.odom_y = 0.0
        self.odom_a = 0.0
        # true pose at the start of the substep (for the stall window)
        self._x, self._y, self._a = float(start[0]), float(start[1]), float(start[2])
        n = max(1, int(round(stall_window_s / physics_dt_s)))
        self._win_cmd = [0.0] * n
        self._win_act = [0.0] * n
        self._win_i = 0
        self._win_n = n
        self._sum_cmd = 0.0
        self._sum_act = 0.0
        self._stall_min = STALL_MIN_CMD_FRAC * self._max_v * n * physics_dt_s
        self.stall = False

    # --- commands ---------------------------------------------------------------------

    def set_command(self, vx: float, va: float) -> None:
        """Clamp and store a velocity set-point [m/s, rad/s] (ValueError if not finite)."""
        self.cmd_v, self.cmd_w = clamp_setpoint(vx, va, self._max_v, self._max_w, who="sim")

    def set_motors(self, on: bool) -> None:
        """Power the motors; turning them off also clears the set-point."""
        self.motors_on = bool(on)
        if not on:
            self.cmd_v = 0.0
            self.cmd_w = 0.0

    def set_odometry(self, x: float, y: float, yaw: float) -> None:
        """Overwrite the odometric pose."""
        self.odom_x, self.odom_y, self.odom_a = float(x), float(y), normalize_angle(float(yaw))

    # --- physics hooks ----------------------------------------------------------------

    def _noise_pair(self) -> list[float]:
        if self._slip_i >= len(self._slip_buf):
            self._slip_buf = self._rng.standard_normal((_SLIP_BATCH, 2)).tolist()
            self._slip_i = 0
        e = self._slip_buf[self._slip_i]
        self._slip_i += 1
        return e

    def before_physics(self, dt: float) -> None:
        """Set the servo velocity from the (slipping) wheel speeds."""
        if self.motors_on:
            v, w = self.cmd_v, self.cmd_w
        else:
            v = w = 0.0
        self._pend_v, self._pend_w = v, w
        if v == 0.0 and w == 0.0:
            if self._ctrl_moving:
                _set_vel(self._ctrl_ptr, (0.0, 0.0))
                _set_avel(self._ctrl_ptr, 0.0)
                self._ctrl_moving = False
            return
        if self._slip > 0.0:
            el, er = self._noise_pair()
            vl = (v - w * self._half_axle) * (1.0 + self._slip * el)
            vr = (v + w * self._half_axle) * (1.0 + self._slip * er)
            v = 0.5 * (vl + vr)
            w = (vr - vl) / self._axle
        # This velocity moves the body in the next substep, which starts at the heading this
        # substep ends at; aim along that substep's mid heading (the chord of its arc).
        am = self._a + (_get_avel(self._body_ptr) + 0.5 * w) * dt
        _set_vel(self._ctrl_ptr, (v * math.cos(am), v * math.sin(am)))
        _set_avel(self._ctrl_ptr, w)
        self._ctrl_moving = True

    def after_physics(self, dt: float) -> None:
        """Integrate odometry from the encoders and update the stall window."""
        v, w = self.enc_v, self.enc_w
        p = _get_pos(self._body_ptr)
        x, y = p.x, p.y
        a = _get_angle(self._body_ptr)
        act = math.hypot(x - self._x, y - self._y) + abs(a - self._a) * self._rim
        self._x, self._y, self._a = x, y, a
        if v != 0.0 or w != 0.0:
            cmd = (abs(v) + abs(w) * self._rim) * dt
            v *= self._odo_v
            w *= self._odo_w
            am = self.odom_a + 0.5 * w * dt
            self.odom_x += v * dt * math.cos(am)
            self.odom_y += v * dt * math.sin(am)
            self.odom_a = normalize_angle(self.odom_a + w * dt)
        else:
            cmd = 0.0
        i = self._win_i
        self._sum_cmd += cmd - self._win_cmd[i]
        self._sum_act += act - self._win_act[i]
        self._win_cmd[i] = cmd
        self._win_act[i] = act
        self._win_i = i + 1 if i + 1 < self._win_n else 0
        self.stall = self._sum_cmd > self._stall_min and self._sum_act < STALL_RATIO * self._sum_cmd
        self.enc_v, self.enc_w = self._pend_v, self._pend_w

    # --- state ------------------------------------------------------------------------

    @property
    def pose_raw(self) -> tuple[float, float, float]:
        """x [m], y [m] and the unwrapped yaw [rad] after the last substep."""
        return self._x, self._y, self._a

    def true_pose(self) -> tuple[float, float, float]:
        """Ground-truth pose x [m], y [m], yaw [rad] in (-pi, pi] (as of the last substep)."""
        return self._x, self._y, normalize_angle(self._a)

    def remove(self) -> None:
        """Take the body, its servo and its shape out of the physics space."""
        if self.body.space is not None:
            self._space.remove(self.body, self.shape, self.control, *self.constraints)
