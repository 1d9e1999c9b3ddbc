"""sim: the world's clock, lockstep stepping, reset and description.

clock        Clock           one per world step, published after that step's device data
frame        Frame           one per world step, last: its Clock and every device's data, the
                             same bytes as on their own keys (what PlayerClient reads)
step         StepReq         lockstep only: advance the world one control period, after
                             applying the commands it carries (no reply; the answer is the
                             Frame whose clock has the same step_id)
req/info     InfoReq -> WorldInfo     world, mode, period, robots and their devices, task
req/reset    ResetReq -> Ack          rebuild the world from its file with a seed
req/reset_task ResetTaskReq -> WorldInfo  start the task over where the robots stand (the world
                             stays: poses, layout, seed, time); answered with the info after it
req/stats    StatsReq -> ServerStats  what the server has done and refused since it started
req/map      MapReq -> WorldMap       the world's geometry: walls, markers, blocks, goal zone
"""

from __future__ import annotations

from enum import Enum
from typing import Annotated

from pydantic import Field

from ais.proto.bodies import body_maker
from ais.proto.codec import Body, pack, register
from ais.proto.common import DeviceAddr, Lax, Message, Point, Pose2d, Quad


class TimeMode(str, Enum):
    """How the server's clock advances."""

    REALTIME = "realtime"  # period / speed of wall time per step
    LOCKSTEP = "lockstep"  # one period per StepReq


class TaskState(Message):
    """Progress of one robot on the world's task."""

    complete: bool = Field(description="the robot has reached its goal")
    complete_time_s: float | None = Field(None, description="[s] when the goal was reached")
    contacts: int = Field(ge=0, description="physical collisions with walls or obstacles so far")
    distance_m: float = Field(ge=0, description="[m] path length travelled so far")
    pose: Pose2d = Field(description="[m, m, rad] ground-truth pose in the world frame")


@register("sim.clock")
class Clock(Message):
    """A world step has finished and its data is published."""

    time_s: float = Field(ge=0, description="[s] simulated time after the step")
    seq: int = Field(ge=0, description="step number; 0 after a reset")
    step_id: int = Field(0, ge=0, description="id of the StepReq this answers (lockstep), else 0")
    tasks: dict[str, TaskState] = Field(
        default_factory=dict, description="per robot name; empty when the server hosts no world (no ground truth)")
    control: dict[str, str] = Field(
        default_factory=dict, description="device path -> public id of the client holding control (held devices only)")
    refused: str = Field(
        "", description="non-empty: the step request ``step_id`` was refused (why); the world did not advance")
    faults: dict[str, str] = Field(
        default_factory=dict,
        description="device path -> why it is failed now (its link stalled or dropped; its data is left out)")


@register("sim.step", binary=True)
class StepReq(Message):
    """Advance the world one control period (lockstep).

    ``commands`` are the client's commands held since its last step, newest per device: each
    is applied (validated, refused or counted) exactly as if it had been put on that
    device's cmd key just before this request. One message per step instead of one per
    device keeps a lockstep step at one round trip.
    """

    step_id: int = Field(ge=1, description="client-chosen id echoed in the Clock tick")
    commands: dict[str, bytes] = Field(
        default_factory=dict,
        description="device path '<robot>/<interface>/<index>' -> the payload for its cmd key",
    )


@register("sim.frame", binary=True)
class Frame(Message):
    """One world step whole: its Clock tick and the data of every device, in one sample.

    The payloads are byte for byte those published on ``sim/clock`` and on each device's
    data key that step, so a frame decodes through the same path as they do and a recorded
    frame replays them exactly.
    """

    clock: bytes = Field(description="the step's Clock payload")
    data: dict[str, bytes] = Field(
        default_factory=dict,
        description="device path '<robot>/<interface>/<index>' -> its data payload of this step",
    )


_CLOCK, _FRAME, _STEP = body_maker(Clock), body_maker(Frame), body_maker(StepReq)


def frame_payload(clock: bytes, data: dict[str, bytes]) -> bytes:
    """``encode(Frame(clock=clock, data=data))``, without the model round trip (once a step)."""
    return pack(Frame, _FRAME(clock=clock, data=data))


def clock_body(
    time_s: float, seq: int, step_id: int, tasks: dict[str, Body], control: dict[str, str], refused: str = "",
    faults: dict[str, str] | None = None,
) -> Body:
    """A Clock body from TaskState bodies, without the model round trip (once a step)."""
    return _CLOCK(time_s=time_s, seq=seq, step_id=step_id, tasks=tasks, control=control, refused=refused,
                  faults=faults or {})


def clock_payload(
    time_s: float, seq: int, step_id: int, tasks: dict[str, Body], control: dict[str, str], refused: str = "",
    faults: dict[str, str] | None = None,
) -> bytes:
    """``encode(Clock(...))`` from TaskState bodies (:func:`clock_body`, packed)."""
    return pack(Clock, clock_body(time_s, seq, step_id, tasks, control, refused, faults))


def step_payload(step_id: int, commands: dict[str, bytes]) -> bytes:
    """``encode(StepReq(step_id=step_id, commands=commands))`` for a step_id >= 1 (once a step)."""
    return pack(StepReq, _STEP(step_id=step_id, commands=commands))


@register("sim.info_req")
class InfoReq(Message):
    """Ask for the world's description."""


class RobotInfo(Message):
    """One robot in the world."""

    name: str
    platform: str = Field(description="robot description name, e.g. 'pioneer'")
    driver: str = Field(description="driver name, e.g. 'sim'")
    devices: list[DeviceAddr]


class TaskInfo(Message):
    """What the world asks of its robots."""

    kind: str = Field(description="'reach_zone' or 'reach_block'")
    description: str
    time_limit_s: float = Field(gt=0, description="[s] a trial longer than this fails")
    target_color: int = Field(ge=0, le=0xFFFFFF, description="0x00RRGGBB the robot tracks")
    route_m: list[Point] = Field(
        default_factory=list,
        description="[m] waypoints from the first start through the doors to the goal (may be empty)",
    )


@register("sim.info")
class WorldInfo(Message):
    """What a server hosts: its world (None when its drivers drive real robots), robots, task.

    Without a world there is no task and no ground truth: ``world``, ``seed`` and ``task``
    are None and every Clock's ``tasks`` is empty. ``tasks`` and ``seq`` are the state now,
    as the next Clock will carry it: a finished task shows here (``complete``).
    """

    world: str | None = Field(description="the world's name; None: no world (real robots)")
    mode: Annotated[TimeMode, Lax]
    period_s: float = Field(gt=0, description="[s] time per step")
    speed: float = Field(gt=0, description="real-time multiple (REALTIME mode)")
    seed: int | None = Field(description="the seed the world was built with; None without a world")
    time_s: float = Field(ge=0, description="[s] server time now (simulated with a world)")
    robots: list[RobotInfo]
    task: TaskInfo | None = Field(description="the world's task; None without a world")
    tasks: dict[str, TaskState] = Field(default_factory=dict, description="per robot name: its task progress now")
    seq: int = Field(0, ge=0, description="the world's step now (the last Clock's seq)")
    control: dict[str, str] = Field(
        default_factory=dict, description="device path -> public id of the client holding control (held devices)")
    control_labels: dict[str, str] = Field(
        default_factory=dict, description="public id -> label of each client holding control")
    faults: dict[str, str] = Field(
        default_factory=dict, description="device path -> why it is failed now (a link that stalled or dropped)")


@register("sim.reset_req")
class ResetReq(Message):
    """Rebuild the world from its file; a new seed redraws seeded layouts."""

    seed: int | None = Field(None, description="None keeps the current seed")


@register("sim.reset_task_req")
class ResetTaskReq(Message):
    """Start the world's task over for every robot where it stands: not complete, no contacts,
    no path; the world itself (poses, layout, seed, time) stays as it is."""


@register("sim.stats_req")
class StatsReq(Message):
    """Ask for the server's counters."""


@register("sim.stats")
class ServerStats(Message):
    """What the server has done and refused since it started (across resets)."""

    steps: int = Field(ge=0, description="world steps taken")
    commands: int = Field(ge=0, description="velocity commands applied")
    queries: int = Field(ge=0, description="requests answered (this one not counted)")
    decode_errors: int = Field(ge=0, description="incoming payloads that failed to decode")
    bad_commands: int = Field(ge=0, description="decoded commands refused (non-finite, unknown device)")
    ignored_steps: int = Field(ge=0, description="step requests received in real time")
    step_busy_s: float = Field(ge=0, description="[s] wall time spent stepping and publishing")
    step_engine_s: float = Field(ge=0, description="[s] of which in the engine (physics, sensors, task)")
    refused_commands: dict[str, int] = Field(
        default_factory=dict, description="per device path: commands refused because another client holds control")
    refused_steps: int = Field(0, ge=0, description="lockstep step requests refused (no holder's grant)")
    refused_requests: int = Field(0, ge=0, description="releases and state-changing requests refused (no holder's grant)")
    refused_takes: int = Field(0, ge=0, description="takes refused (held by another, no live token, bad proof)")
    watchdog_stops: int = Field(0, ge=0, description="times the command watchdog stopped a base")
    cmd_timeout_s: float = Field(0.0, ge=0, description="[s] the command watchdog's timeout; 0: off")
    ros2: dict[str, int] = Field(
        default_factory=dict, description="the ROS 2 bridge's counters (aisd serve --ros2; docs/ros2.md); empty when off")


@register("sim.map_req")
class MapReq(Message):
    """Ask for the world's geometry (for a viewer; the robots never need it)."""


class SegmentKind(str, Enum):
    """What a map segment is."""

    WALL = "wall"  # solid; seen by rangers and the camera
    OBSTACLE = "obstacle"  # solid edge of a box or obstacle
    BLOCK = "block"  # solid edge of the target block
    MARKER = "marker"  # coloured panel on a wall: camera only, not solid


@register("sim.map")
class WorldMap(Message):
    """The geometry of the world now running (after its seed), world frame, SI units."""

    world: str
    size_m: Point = Field(description="[m] extent of the world (x, y) from the origin")
    segments_m: list[Quad] = Field(description="[m] x1, y1, x2, y2 per segment")
    kinds: list[Annotated[SegmentKind, Lax]] = Field(description="one per segment")
    colors: list[int] = Field(description="0x00RRGGBB per segment, as the camera sees it")
    zone_m: Quad | None = Field(
        None, description="[m] goal zone xmin, ymin, xmax, ymax (reach_zone tasks)"
    )
    block_center_m: Point | None = Field(None, description="[m] target block (reach_block tasks)")
    block_reach_m: float = Field(0.0, ge=0, description="[m] reach_block: done within this distance of the block")
    starts: list[Pose2d] = Field(default_factory=list, description="[m, m, rad] start pose per robot slot")
    floor_color: int = Field(0x606060, ge=0, le=0xFFFFFF, description="0x00RRGGBB of the floor")
