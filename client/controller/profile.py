"""Robot profiles: everything robot-specific the main module needs, as data (TOML).

Section 4.1 puts the robot-specific parts in robot and blobfinder modules. Here they are one
profile per robot and driver: which proxy gives distances and whether its maximum or minimum
means closest, the right/rear/left index groups, the two thresholds tau1 (obstacle) and tau2
(collision), zeta and the wheel geometry of equations (7) and (8), and the blobfinder's centre
band. The profile is chosen from what the server reports (platform, driver) and can be
replaced by a file (``--profile``) or have single values overridden.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ais.client.controller.dotted import set_dotted
from ais.proto.tomlfile import first_error, load_model, toml_value

PSI_RAD = 0.00683  # the paper's e-puck speed unit [rad]
EPUCK_WHEEL_RADIUS_M = 0.0205  # r_e (Table 2)
EPUCK_AXLE_M = 0.052  # a_e (Table 2)


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class DistanceSpec(_Spec):
    """How distance readings become an obstacle side and class (antigens 3-8)."""

    interface: Literal["ir", "sonar"] = Field(description="proxy that gives the readings")
    index: int = Field(0, ge=0, description="device index of that proxy")
    reading: Literal["raw", "range_m"] = Field(
        description="'raw': IrProxy.raw (higher = closer); 'range_m': ranges [m] (lower = closer)"
    )
    closest: Literal["max", "min"] = Field(description="which extreme reading is the closest obstacle")
    right: list[int] = Field(min_length=1, description="sensor indices looking right")
    rear: list[int] = Field(min_length=1, description="sensor indices looking to the rear")
    left: list[int] = Field(min_length=1, description="sensor indices looking left")
    obstacle_threshold: float = Field(description="tau1, in the reading's unit (raw or m)")
    collision_threshold: float = Field(description="tau2, in the reading's unit (raw or m)")

    @model_validator(mode="after")
    def _check(self) -> "DistanceSpec":
        groups = self.right + self.rear + self.left
        if any(i < 0 for i in groups):
            raise ValueError(f"sensor indices must be >= 0, got {groups}")
        if len(set(groups)) != len(groups):
            raise ValueError(f"right/rear/left groups overlap: {self.right} {self.rear} {self.left}")
        if self.closest == "max" and not self.collision_threshold > self.obstacle_threshold:
            raise ValueError(
                f"closest='max': collision_threshold {self.collision_threshold} must exceed"
                f" obstacle_threshold {self.obstacle_threshold}"
            )
        if self.closest == "min" and not self.collision_threshold < self.obstacle_threshold:
            raise ValueError(
                f"closest='min': collision_threshold {self.collision_threshold} must be below"
                f" obstacle_threshold {self.obstacle_threshold}"
            )
        return self

    @property
    def count_needed(self) -> int:
        """Smallest sensor count the groups fit in."""
        return max(self.right + self.rear + self.left) + 1


class TransferSpec(_Spec):
    """Equations (7) and (8): wheel speeds [psi/s] to (v [m/s], w [rad/s])."""

    zeta: float = Field(gt=0, description="turn-rate correction of equation (8)")
    wheel_radius_m: float | None = Field(
        None, gt=0, description="r_p, this robot's wheel radius; None takes it from position2d geom"
    )
    epuck_wheel_radius_m: float = Field(EPUCK_WHEEL_RADIUS_M, gt=0, description="r_e")
    epuck_axle_m: float = Field(EPUCK_AXLE_M, gt=0, description="a_e")
    psi_rad: float = Field(PSI_RAD, gt=0, description="the e-puck speed unit")


class BlobSpec(_Spec):
    """The blobfinder module: which device, and what counts as seen and as centred."""

    index: int = Field(0, ge=0)
    min_area_px: int = Field(1, ge=1, description="smaller target blobs count as unseen")
    centre_band_frac: float = Field(
        1.0 / 3.0, gt=0, lt=1, description="width of the centre band as a fraction of the image"
    )


class RobotProfile(_Spec):
    """A robot and driver as the controller sees it."""

    name: str = Field(pattern=r"^[A-Za-z0-9_\-]+$")
    description: str = ""
    platform: str = Field(description="robot platform it fits (WorldInfo robot.platform)")
    drivers: list[str] = Field(min_length=1, description="driver names it fits (robot.driver)")
    distance: DistanceSpec
    transfer: TransferSpec
    blobfinder: BlobSpec = BlobSpec()
    provenance: dict[str, str] = Field(
        default_factory=dict,
        description="dotted field -> where its value comes from (what was measured, the command, the seeds)")

    def with_overrides(self, **values: Any) -> "RobotProfile":
        """A copy with dotted fields replaced, e.g. ``{'transfer.zeta': 1.2}``; validated."""
        data = self.model_dump()
        for key, value in values.items():
            set_dotted(data, key, value, "profile override")
        try:
            return RobotProfile.model_validate(data)
        except ValidationError as exc:
            raise ValueError(f"profile {self.name} with overrides {values}: {first_error(exc)}") from None


def profile_text(profile: RobotProfile, header: str = "") -> str:
    """The profile as a TOML file that ``load_profile`` reads back equal (a provenance table last)."""
    data = profile.model_dump()
    lines = [f"# {h}".rstrip() for h in header.splitlines()]
    for key in ("name", "description", "platform", "drivers"):
        lines.append(f"{key} = {toml_value(data[key])}")
    for section in ("distance", "transfer", "blobfinder"):
        lines += ["", f"[{section}]"]
        lines += [f"{k} = {toml_value(v)}" for k, v in data[section].items() if v is not None]
    if data["provenance"]:
        lines += ["", "[provenance]"]
        lines += [f"{json.dumps(k)} = {json.dumps(v)}" for k, v in sorted(data["provenance"].items())]
    return "\n".join(lines) + "\n"


class ProfileError(ValueError):
    """A profile file that cannot be used, or no profile fits a robot."""


def load_profile(path: str | Path) -> RobotProfile:
    """Read and validate a profile TOML file; ProfileError names the file and field."""
    return load_model(path, RobotProfile, ProfileError, "profile")


def builtin_profiles() -> dict[str, RobotProfile]:
    """Name -> profile for every profile shipped in client/profiles."""
    root = resources.files("ais.client") / "profiles"
    out: dict[str, RobotProfile] = {}
    for entry in sorted(root.iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".toml"):
            prof = load_profile(Path(str(entry)))
            out[prof.name] = prof
    return out


def choose_profile(platform: str, driver: str) -> RobotProfile:
    """The shipped profile for a robot platform and driver (e.g. pioneer + sim -> pioneer-sim).

    Measured profiles (those with a provenance, written by ``aisc calibrate-transfer``) are
    chosen by name only (``--profile``), so adding one never changes a default run.
    """
    profiles = builtin_profiles()
    for prof in profiles.values():
        if prof.platform == platform and driver in prof.drivers and not prof.provenance:
            return prof
    known = ", ".join(f"{p.platform}+{'/'.join(p.drivers)} -> {p.name}" for p in profiles.values())
    raise ProfileError(
        f"no shipped profile fits platform {platform!r} with driver {driver!r} (known: {known});"
        " give one with --profile FILE"
    )


def resolve_profile(name_or_path: str) -> RobotProfile:
    """A shipped profile by name (``epuck``, ``pioneer-sim``, ``pioneer-real``) or a TOML path."""
    profiles = builtin_profiles()
    if name_or_path in profiles:
        return profiles[name_or_path]
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        return load_profile(p)
    raise ProfileError(f"unknown profile {name_or_path!r}: shipped are {', '.join(profiles)}, or give a .toml file")
