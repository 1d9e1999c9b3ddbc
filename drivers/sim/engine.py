"""The world engine: physics at a fixed internal step, sensors once per control period.

One ``pymunk.Space`` holds the solid segments of the layout and every robot body; one
``Scene`` holds what the sensors see. ``step()`` advances one control period in
``period_s / physics_dt_s`` substeps and keeps the task bookkeeping; ``sample()`` returns
every device's data (message type and body), stamped with the step's time and sequence number.

Physics step: the default 0.05 s (2 substeps per 0.1 s period; Stage moves its robots once
per 100 ms) keeps free motion exact (the drive aims each substep along the chord of its arc,
see ``body``) and bounds how far a body can overlap a wall before the contact is solved to
its speed times the step: 2.5 cm for a Pioneer at 0.5 m/s, 6.4 mm for an e-puck, which the
sensors' skin covers (``raycast``), so no sensor ever reads through a wall. Contacts,
sliding and stall behave the same as at 0.01-0.025 s (measured); each halving of the step
costs the physics share of the step time again.

Contacts: a robot is "in contact" during a period when any of its shapes touched a solid
segment or another robot in any substep; a contact is counted when a period in contact
follows one without, so sliding along a wall counts once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pymunk

from ais.drivers.base import Data
from ais.drivers.description import RobotDescription
from ais.drivers.sim.body import COLL_ROBOT, COLL_WORLD
from ais.drivers.sim.robot import SimContext, SimRobot, make_robot
from ais.drivers.sim.scene import Scene
from ais.proto.bodies import body_maker
from ais.proto.codec import Body, from_body
from ais.proto.common import DeviceAddr, Pose2d, Stamp
from ais.proto.keys import check_robot_name
from ais.proto.position2d import Position2dCmd
from ais.proto.sim import TaskState
from ais.drivers.sim.layout import Layout

DEFAULT_PHYSICS_DT_S = 0.05
WALL_RADIUS_M = 0.001  # collision thickness of a wall segment (sensors see the thin line)
WALL_FRICTION = 0.3
COLLISION_SLOP_M = 0.0005
_STAMP, _TASK, _POSE = body_maker(Stamp), body_maker(TaskState), body_maker(Pose2d)


@dataclass
class RobotSlot:
    """One robot the world runs: its name, description and sim options."""

    name: str
    description: RobotDescription
    options: dict[str, Any] = field(default_factory=dict)


@dataclass
class _Task:
    complete: bool = False
    complete_time_s: float | None = None
    contacts: int = 0
    distance_m: float = 0.0
    touching: int = 0  # shapes in contact right now (begin +1, separate -1)
    began: bool = False  # a contact began during this period
    was_in_contact: bool = False
    last_xy: tuple[float, float] = (0.0, 0.0)


class Engine:
    """Steps the world: physics at a fixed internal step, sensors once per control period."""

    def __init__(
        self,
        layout: Layout,
        slots: list[RobotSlot],
        *,
        seed: int,
        period_s: float = 0.1,
        physics_dt_s: float = DEFAULT_PHYSICS_DT_S,
    ) -> None:
        if not isinstance(layout, Layout):
            raise TypeError(f"Engine layout: expected a Layout, got {type(layout).__name__}")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"Engine seed: must be a non-negative integer, got {seed!r}")
        if not (isinstance(period_s, (int, float)) and math.isfinite(period_s) and period_s > 0):
            raise ValueError(f"Engine period_s: must be a positive number, got {period_s!r}")
        if not (isinstance(physics_dt_s, (int, float)) and math.isfinite(physics_dt_s) and physics_dt_s > 0):
            raise ValueError(f"Engine physics_dt_s: must be a positive number, got {physics_dt_s!r}")
        if physics_dt_s > period_s + 1e-12:
            raise ValueError(f"Engine physics_dt_s {physics_dt_s} must not exceed period_s {period_s}")
        if len(slots) > len(layout.starts):
            raise ValueError(
                f"world {layout.name!r} has {len(layout.starts)} start pose(s), {len(slots)} robots asked for")
        names = [s.name for s in slots]
        for n in names:
            check_robot_name(n)
        if len(set(names)) != len(names):
            raise ValueError(f"Engine slots: robot names must be unique, got {names}")
        self.layout = layout
        self.seed = int(seed)
        self.period_s = float(period_s)
        # Whole substeps per period; the step is shortened to fit if it does not divide it.
        self._n_sub = max(1, int(math.ceil(self.period_s / physics_dt_s - 1e-9)))
        self.physics_dt_s = self.period_s / self._n_sub
        self.time_s = 0.0
        self.seq = 0

        self.space = pymunk.Space()
        self.space.gravity = (0.0, 0.0)
        # pymunk's defaults suit pixels; in metres allow 0.5 mm of overlap before correcting.
        self.space.collision_slop = COLLISION_SLOP_M
        self._add_walls(layout)
        self.scene = Scene(segments=layout.segments, kinds=layout.kinds, rgb=layout.rgb, z_m=layout.z_m,
                           floor_rgb=layout.floor_rgb, sky_rgb=layout.sky_rgb)

        children = np.random.SeedSequence(self.seed).spawn(max(1, len(slots)))
        self.robots: dict[str, SimRobot] = {}
        self._tasks: dict[str, _Task] = {}
        self._shape_owner: dict[pymunk.Shape, _Task] = {}
        try:
            for i, slot in enumerate(slots):
                ctx = SimContext(
                    space=self.space, scene=self.scene, rng=np.random.default_rng(children[i]),
                    start=tuple(float(v) for v in layout.starts[i]), physics_dt_s=self.physics_dt_s, period_s=self.period_s,
                    range_noise_scale=layout.range_noise_scale, wheel_slip=layout.wheel_slip,
                )
                robot = make_robot(slot.description, slot.name, ctx, slot.options)
                self.robots[slot.name] = robot
                task = _Task(last_xy=tuple(layout.starts[i][:2]))
                self._tasks[slot.name] = task
                for shape in robot.shapes:
                    self._shape_owner[shape] = task
        except Exception:
            self.close()
            raise
        self._before = [r.before_physics for r in self.robots.values()]
        self._after = [r.after_physics for r in self.robots.values()]
        for other in (COLL_WORLD, COLL_ROBOT):
            self.space.on_collision(COLL_ROBOT, other, begin=self._on_begin, separate=self._on_separate)
        self._sample_seq = -1
        self._sample: dict[DeviceAddr, Data] = {}
        self._update_tasks()

    def _add_walls(self, layout: Layout) -> None:
        body = self.space.static_body
        shapes = []
        for (x1, y1, x2, y2) in layout.segments[layout.solid].tolist():
            s = pymunk.Segment(body, (x1, y1), (x2, y2), WALL_RADIUS_M)
            s.friction = WALL_FRICTION
            s.elasticity = 0.0
            s.collision_type = COLL_WORLD
            shapes.append(s)
        if shapes:
            self.space.add(*shapes)

    # --- contacts ---------------------------------------------------------------------

    def _on_begin(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        for shape in arbiter.shapes:
            t = self._shape_owner.get(shape)
            if t is not None:
                t.touching += 1
                t.began = True

    def _on_separate(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        for shape in arbiter.shapes:
            t = self._shape_owner.get(shape)
            if t is not None and t.touching > 0:
                t.touching -= 1

    # --- API --------------------------------------------------------------------------

    def devices(self) -> list[DeviceAddr]:
        """Every device of every robot, in slot order."""
        return [d for r in self.robots.values() for d in r.devices]

    def command(self, robot: str, cmd: Position2dCmd) -> None:
        """Send a velocity set-point to a robot's base."""
        r = self.robots.get(robot)
        if r is None:
            raise ValueError(f"no robot {robot!r} in world {self.layout.name!r} (robots: {', '.join(self.robots)})")
        r.command(cmd)

    def step(self) -> None:
        """Advance one control period."""
        dt = self.physics_dt_s
        before, after, space_step = self._before, self._after, self.space.step
        for _ in range(self._n_sub):
            for f in before:
                f(dt)
            space_step(dt)
            for f in after:
                f(dt)
        self.seq += 1
        self.time_s = self.seq * self.period_s
        self.scene.refresh()
        self._update_tasks()

    def _update_tasks(self) -> None:
        lay = self.layout
        for name, r in self.robots.items():
            t = self._tasks[name]
            in_contact = t.touching > 0 or t.began
            if in_contact and not t.was_in_contact:
                t.contacts += 1
            t.was_in_contact = in_contact
            t.began = False
            x, y, _ = r.true_pose()
            t.distance_m += math.hypot(x - t.last_xy[0], y - t.last_xy[1])
            t.last_xy = (x, y)
            if not t.complete and self._at_goal(r, x, y):
                t.complete = True
                t.complete_time_s = self.time_s

    def _at_goal(self, robot: SimRobot, x: float, y: float) -> bool:
        lay = self.layout
        if lay.task_kind == "reach_zone":
            x0, y0, x1, y1 = lay.zone  # type: ignore[misc]
            return x0 <= x <= x1 and y0 <= y <= y1
        return self._body_distance(robot, lay.block_center) <= lay.block_reach_m  # type: ignore[arg-type]

    def reset_task(self) -> None:
        """Start every robot's task over from where it stands: not complete, no contacts, no
        path. A contact that lasts through the reset is not counted again; a robot standing in
        its goal has completed it again, now."""
        for name, r in self.robots.items():
            t = self._tasks[name]
            t.contacts, t.distance_m = 0, 0.0
            t.began = False
            t.was_in_contact = t.touching > 0
            x, y, _ = r.true_pose()
            t.last_xy = (x, y)
            t.complete = self._at_goal(r, x, y)
            t.complete_time_s = self.time_s if t.complete else None

    def _body_distance(self, robot: SimRobot, point: tuple[float, float]) -> float:
        return max(0.0, min(s.point_query(point).distance for s in robot.shapes))

    def sample(self, stamp: Body | None = None) -> dict[DeviceAddr, Data]:
        """Data of every device, computed once per step (sampling draws the sensors' noise:
        a second call in the same step gives the first one's data). ``stamp`` is the host's
        dumped Stamp of this step; without one, the engine's own clock stamps it."""
        if self._sample_seq != self.seq:
            if stamp is None:
                stamp = _STAMP(time_s=self.time_s, seq=self.seq)
            out: dict[DeviceAddr, Data] = {}
            for r in self.robots.values():
                out.update(r.sample(stamp))
            self._sample = out
            self._sample_seq = self.seq
        return dict(self._sample)

    def task_bodies(self) -> dict[str, Body]:
        """Per robot: task progress, contacts, path length and true pose, as TaskState bodies."""
        out = {}
        for name, r in self.robots.items():
            t = self._tasks[name]
            x, y, a = r.true_pose()
            out[name] = _TASK(complete=t.complete, complete_time_s=t.complete_time_s, contacts=t.contacts,
                              distance_m=t.distance_m, pose=_POSE(x=x, y=y, yaw=a))
        return out

    def task_states(self) -> dict[str, TaskState]:
        """Per robot: task progress, contacts, path length and true pose."""
        return {name: from_body(TaskState, body) for name, body in self.task_bodies().items()}

    def close(self) -> None:
        """Release every robot and the physics space."""
        for r in list(self.robots.values()):
            try:
                r.close()
            except Exception:
                pass
        self.robots = {}
        self._before = []
        self._after = []
