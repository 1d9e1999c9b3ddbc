"""Types shared by every interface: device addresses, poses, stamps, acknowledgements."""

from __future__ import annotations

from enum import Enum
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field, Strict

from ais.proto.codec import register


class Message(BaseModel):
    """Base of every wire message: unknown fields are rejected, values are validated strictly.

    Strict: a number field takes a number (an int where a float is declared, as msgpack packs
    whole floats of other encoders as ints), never a string or a bool; a bool takes a bool; a
    string a string. Enumerations (sent as their string values) and tuples (sent as arrays)
    are the exceptions, marked :data:`Lax` field by field.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


Lax = Strict(False)
"""Annotation for a field whose wire form differs from its Python type (an enum's value, an array)."""

Finite = Annotated[float, Field(allow_inf_nan=False)]
"""A float that must be finite: NaN and infinities are refused at decoding (and construction)."""

Point = Annotated[tuple[float, float], Lax]
"""[m] an (x, y) pair, sent as a two-element array; its numbers stay strict."""

Quad = Annotated[tuple[float, float, float, float], Lax]
"""[m] four numbers sent as an array: a segment (x1, y1, x2, y2) or a rectangle (xmin, ymin, xmax, ymax)."""


class Interface(str, Enum):
    """Device interfaces, named as Player names them."""

    POSITION2D = "position2d"
    SONAR = "sonar"
    IR = "ir"
    BLOBFINDER = "blobfinder"
    CAMERA = "camera"


class DeviceAddr(Message):
    """Where a device lives: robot name, interface, index (Player's devaddr)."""

    robot: str = Field(pattern=r"^[A-Za-z0-9_\-]+$", description="robot name on the keys")
    interface: Annotated[Interface, Lax]
    index: int = Field(ge=0, description="device index within the robot")

    def __str__(self) -> str:
        return f"{self.robot}/{self.interface.value}/{self.index}"

    def __hash__(self) -> int:
        # Addresses key the per-step dicts; pydantic's generic frozen-model hash costs ~10x this.
        return hash((self.robot, self.interface, self.index))

    def __eq__(self, other: object) -> bool:
        # Equal-hash dict lookups call this; pydantic's generic comparison costs ~5x this.
        if other.__class__ is not DeviceAddr:
            return NotImplemented
        return (self.robot == other.robot and self.interface is other.interface  # type: ignore[attr-defined]
                and self.index == other.index)  # type: ignore[attr-defined]


class Pose2d(Message):
    """A planar pose: x [m], y [m], yaw [rad] (counter-clockwise from +x)."""

    x: Finite = Field(description="[m]")
    y: Finite = Field(description="[m]")
    yaw: Finite = Field(description="[rad]")


class Stamp(Message):
    """When a data sample was taken: simulated (or wall) time [s] and world step number."""

    time_s: float = Field(ge=0.0, description="[s] time of the sample on the server's clock")
    seq: int = Field(ge=0, description="world step that produced the sample")


@register("ack")
class Ack(Message):
    """Reply to a request that returns nothing but success or an error text."""

    ok: bool = True
    error: str = ""
