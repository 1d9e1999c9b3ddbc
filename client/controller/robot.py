"""The robot module (section 4.1): sensors in, velocity out, through proxies and a profile.

Everything that differs between an e-puck and a Pioneer is in the profile: which proxy gives
distances (IrProxy.raw_values or SonarProxy.range_values), the blobfinder device, and the wheel geometry.
The module takes proxy-like objects (anything with the libplayerc++-style attributes), so the
main module can be driven by the real middleware or, in unit tests, by plain objects.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ais.client.controller.blobinfo import BlobInfo, get_blob_info
from ais.client.controller.frozen import filled
from ais.client.controller.profile import RobotProfile


@dataclass(frozen=True)
class Perception:
    """One control period's view of the world (blocks 4 and 5 of the pseudo code)."""

    time_s: float  # [s] server clock
    readings: tuple[float, ...]  # distance readings in the profile's unit (raw or m)
    blob: BlobInfo
    x: float  # [m] odometric pose
    y: float
    yaw: float  # [rad]
    stall: bool


@dataclass(frozen=True)
class DriveLimits:
    """What equations (7) and (8) need from the robot: r_p and the velocity bounds."""

    wheel_radius_m: float
    max_speed_mps: float | None = None
    max_yaw_rate_radps: float | None = None

    @staticmethod
    def from_geom(profile: RobotProfile, geom: Any | None) -> "DriveLimits":
        """r_p from the profile (or the geom if the profile leaves it out); bounds from the geom."""
        r_p = profile.transfer.wheel_radius_m
        if r_p is None:
            if geom is None:
                raise ValueError(f"profile {profile.name}: transfer.wheel_radius_m unset and no position2d geom")
            r_p = float(geom.wheel_radius_m)
        if geom is None:
            return DriveLimits(wheel_radius_m=r_p)
        return DriveLimits(
            wheel_radius_m=r_p,
            max_speed_mps=float(geom.max_speed_mps),
            max_yaw_rate_radps=float(geom.max_yaw_rate_radps),
        )


class RobotModule:
    """Reads the robot's proxies into a Perception and sends (v, w) to its position2d."""

    def __init__(
        self,
        *,
        profile: RobotProfile,
        position: Any,
        ranger: Any,
        blobfinder: Any | None,
        target_color: int,
    ) -> None:
        self.profile = profile
        self.position = position
        self.ranger = ranger
        self.blobfinder = blobfinder
        self.target_color = int(target_color)

    @property
    def profile(self) -> RobotProfile:
        """The robot's profile: which readings, which blobfinder spec."""
        return self._profile

    @profile.setter
    def profile(self, profile: RobotProfile) -> None:
        self._profile = profile
        self._raw = profile.distance.reading == "raw"  # read every period: looked up once
        self._blob_spec = profile.blobfinder

    def readings(self) -> tuple[float, ...]:
        """Distance readings in the profile's unit, as Python floats (the antigen coder works
        on them one by one, where numpy would cost more than it saves)."""
        return self.ranger.raw_values if self._raw else self.ranger.range_values

    def blob(self) -> BlobInfo:
        """GetBlobInfo(): the largest target-coloured blob and its direction."""
        bf = self.blobfinder
        if bf is None:
            return BlobInfo.unseen()
        blobs = bf.blobs  # get_blob_info only iterates over them: no copy of the proxy's list
        if not blobs:  # what get_blob_info gives for none, without asking for the image size
            return BlobInfo.unseen()
        return get_blob_info(blobs, int(bf.width or 0), int(bf.height or 0), self.target_color, self._blob_spec)

    def read(self, time_s: float) -> Perception:
        """ReadSensors() and GetBlobInfo() for this control period."""
        p = self.position
        # Perception(...) without the frozen dataclass's per-field __setattr__ (every period)
        return filled(Perception, {"time_s": float(time_s), "readings": self.readings(), "blob": self.blob(),
                                   "x": float(p.x), "y": float(p.y), "yaw": float(p.yaw), "stall": bool(p.stall)})

    def set_speed(self, v: float, w: float) -> None:
        """Send a velocity set-point [m/s, rad/s]."""
        self.position.set_speed(v, w)

    def stop(self) -> None:
        """Zero velocity."""
        self.position.set_speed(0.0, 0.0)
