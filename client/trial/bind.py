"""Bind a trial spec to a server: find the robot, choose its profile, make its proxies.

Everything a trial learns from the server before its first step is here: the robot (by name
or platform), the profile for its platform and driver, the devices that profile reads, the
drive limits from the base's geometry, the time limit and the target colour.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ais.client.controller.main import ControllerParams
from ais.client.controller.profile import RobotProfile, choose_profile, resolve_profile
from ais.client.controller.robot import DriveLimits, RobotModule
from ais.client.proxies import BlobfinderProxy, IrProxy, Position2dProxy, SonarProxy
from ais.client.trial.spec import DEFAULT_TIME_LIMIT_S, TrialSpec
from ais.proto.common import Interface
from ais.proto.sim import RobotInfo, WorldInfo


@dataclass
class Bound:
    """A spec bound to one robot of a connected server."""

    info: WorldInfo
    robot: RobotInfo
    profile: RobotProfile
    position: Position2dProxy
    io: RobotModule
    limits: DriveLimits
    params: ControllerParams
    time_limit_s: float


def pick_robot(info: WorldInfo, robot: str) -> RobotInfo:
    """The server's robot by name, or the only robot of that platform.

    ``robot`` may also name the robot description the server was started with (a ``.toml``
    file, or a built-in variant named after its platform, ``pioneer-real``): a server with one
    robot of that platform serves it under the platform's name.
    """
    by_name = [r for r in info.robots if r.name == robot]
    if by_name:
        return by_name[0]
    by_platform = [r for r in info.robots if r.platform == robot]
    if len(by_platform) == 1:
        return by_platform[0]
    if len(info.robots) == 1 and (robot.endswith(".toml") or robot.startswith(f"{info.robots[0].platform}-")):
        return info.robots[0]
    names = ", ".join(f"{r.name} ({r.platform}, {r.driver})" for r in info.robots) or "none"
    where = f"world {info.world}" if info.world is not None else "the server"
    raise ValueError(f"robot {robot!r}: {where} has robots {names}")


def _profile(spec: TrialSpec, rinfo: RobotInfo) -> RobotProfile:
    if spec.profile is None:
        prof = choose_profile(rinfo.platform, rinfo.driver)
    elif isinstance(spec.profile, RobotProfile):
        prof = spec.profile
    else:
        prof = resolve_profile(str(spec.profile))
    return prof.with_overrides(**spec.profile_overrides) if spec.profile_overrides else prof


def bind(client: Any, spec: TrialSpec) -> Bound:
    """Look the spec's robot up on ``client``'s server and make what the trial drives it with."""
    info = client.world_info()
    rinfo = pick_robot(info, spec.robot)
    prof = _profile(spec, rinfo)
    if spec.max_time_s is not None:
        limit = float(spec.max_time_s)
    else:
        limit = float(info.task.time_limit_s) if info.task is not None else DEFAULT_TIME_LIMIT_S
    if spec.target_color is not None:
        target = spec.target_color
    elif info.task is not None:
        target = info.task.target_color
    else:
        raise ValueError(
            f"the server hosts no world, so no task names the colour robot {rinfo.name} must track:"
            " give a target colour (aisc run --target-color 0x0000FF)"
        )
    name = rinfo.name
    iface = {"ir": Interface.IR, "sonar": Interface.SONAR}[prof.distance.interface]
    offered = {(d.interface, d.index) for d in rinfo.devices}
    if (iface, prof.distance.index) not in offered:
        raise ValueError(
            f"profile {prof.name} reads {iface.value}:{prof.distance.index}, which robot {name} does not offer"
            f" (it has {', '.join(f'{i.value}:{k}' for i, k in sorted(offered, key=str))})"
        )
    position = Position2dProxy(client, robot=name)
    ranger = (IrProxy if iface is Interface.IR else SonarProxy)(client, robot=name, index=prof.distance.index)
    has_blob = (Interface.BLOBFINDER, prof.blobfinder.index) in offered
    blob = BlobfinderProxy(client, robot=name, index=prof.blobfinder.index) if has_blob else None
    limits = DriveLimits.from_geom(prof, position.request_geom())
    params = spec.params or ControllerParams()
    if abs(params.period_s - info.period_s) > 1e-12:
        # The server's period wins; model_copy keeps every other field, present and future.
        params = params.model_copy(update={"period_s": info.period_s})
    io = RobotModule(profile=prof, position=position, ranger=ranger, blobfinder=blob, target_color=target)
    return Bound(info=info, robot=rinfo, profile=prof, position=position, io=io, limits=limits, params=params,
                 time_limit_s=limit)
