"""Device proxies mirroring libplayerc++: a constructor (client, robot, index), a few verbs, and
getters that return the latest cached sample and never block.

Before the first ``client.read()`` the getters return zeros and empty arrays, as Player's do.
Arrays are read-only views of the cached sample; copy them to keep a history.
"""

from __future__ import annotations

import array
import math
from collections.abc import Callable
from typing import Any, Generic, TypeVar

import numpy as np
from pydantic import BaseModel

from ais.client.player import PlayerClient
from ais.proto import Ack, DeviceAddr, Interface, Pose2d
from ais.proto.blobfinder import Blob, BlobfinderData
from ais.proto.camera import BYTES_PER_PIXEL, CameraData
from ais.proto.common import Stamp
from ais.proto.ir import IrData
from ais.proto.position2d import (
    GeomReq,
    MotorPowerReq,
    MotorState,
    Position2dCmd,
    Position2dData,
    Position2dGeom,
    ResetOdomReq,
    SetOdomReq,
)
from ais.proto.ranger import RangerGeom, RangerGeomReq
from ais.proto.sonar import SonarData

D = TypeVar("D", bound=BaseModel)

_EMPTY = np.zeros(0)
_EMPTY.flags.writeable = False


def _frozen(values: list[float]) -> np.ndarray:
    # A float64 array over immutable bytes: read-only by construction, and about a third
    # cheaper than asarray plus clearing the writeable flag (this runs every step).
    return np.frombuffer(array.array("d", values).tobytes(), dtype=np.float64)


def _same_float(a: object, b: float) -> bool:
    """``a`` is the float ``b``, to the sign of zero (a command that can reuse ``b``'s message)."""
    return a.__class__ is float and a == b and (a != 0.0 or math.copysign(1.0, a) == math.copysign(1.0, b))  # type: ignore[arg-type]


class _Proxy(Generic[D]):
    """Common part: the device address, its data subscription and the cached sample."""

    interface: Interface
    data_type: type[BaseModel]

    def __init__(self, client: PlayerClient, robot: str, index: int = 0) -> None:
        self.client = client
        self.addr = DeviceAddr(robot=robot, interface=self.interface, index=index)
        client.check_device(self.addr)
        self._key = client.subscribe(self.addr, self.data_type)

    @property
    def data(self) -> D | None:
        """The whole cached data message of the last read() (None before any)."""
        return self.client.latest(self._key)  # type: ignore[return-value]

    @property
    def stamp(self) -> Stamp | None:
        """When the cached sample was taken (None before the first read)."""
        d = self.data
        return d.stamp if d is not None else None  # type: ignore[attr-defined]

    def _request(self, name: str, msg: BaseModel, expect: type[BaseModel]) -> BaseModel:
        return self.client.request(self.client.keys.req(self.addr, name), msg, expect)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.addr})"


class Position2dProxy(_Proxy[Position2dData]):
    """A planar mobile base: velocity commands, odometry, motor power, geometry."""

    interface = Interface.POSITION2D
    data_type = Position2dData

    def __init__(self, client: PlayerClient, robot: str, index: int = 0) -> None:
        super().__init__(client, robot, index)
        self._cmd_key = client.keys.cmd(self.addr)
        client.prepare_command(self._cmd_key)
        self._state = MotorState.ON
        self._last_cmd: Position2dCmd | None = None  # the last set_speed's message

    def set_speed(self, xspeed: float, yawspeed: float) -> None:
        """Command a forward speed [m/s] and a yaw rate [rad/s] (the driver clamps them)."""
        # A controller repeats its set-point for most periods (5 in 6 in the main job): the
        # last message, frozen, is that command again without validating a new one.
        last = self._last_cmd
        if (last is None or last.state is not self._state or not _same_float(xspeed, last.vx)
                or not _same_float(yawspeed, last.va)):
            last = self._last_cmd = Position2dCmd(vx=xspeed, va=yawspeed, state=self._state)
        self.client.command(self._cmd_key, last)

    def set_velocity(self, vx: float, vy: float, va: float) -> None:
        """Command all three velocity components [m/s, m/s, rad/s] (vy: holonomic bases)."""
        self.client.command(self._cmd_key, Position2dCmd(vx=vx, vy=vy, va=va, state=self._state))

    def set_motor_enable(self, on: bool = True) -> None:
        """Turn the motors on or off; later set_speed commands carry this state."""
        state = MotorState.ON if on else MotorState.OFF
        self._request("motor_power", MotorPowerReq(state=state), Ack)
        self._state = state

    def set_odometry(self, x: float, y: float, yaw: float) -> None:
        """Set the odometric pose to (x [m], y [m], yaw [rad])."""
        self._request("set_odom", SetOdomReq(pose=Pose2d(x=x, y=y, yaw=yaw)), Ack)

    def reset_odometry(self) -> None:
        """Set the odometric pose to (0, 0, 0)."""
        self._request("reset_odom", ResetOdomReq(), Ack)

    def take_control(self) -> None:
        """Take control of the base now (a first command takes it too); ControlHeld if another
        client holds it."""
        self.client.take_control(self.addr)

    def release_control(self) -> None:
        """Give control of the base up (the server stops it); other clients may then take it."""
        self.client.release_control(self.addr)

    def request_geom(self) -> Position2dGeom:
        """The base's pose in the robot frame, its size and its drive limits."""
        return self._request("geom", GeomReq(), Position2dGeom)  # type: ignore[return-value]

    @property
    def x(self) -> float:
        """[m] odometric x."""
        f = self.client.fields(self._key)
        return float(f["px"]) if f is not None else 0.0

    @property
    def y(self) -> float:
        """[m] odometric y."""
        f = self.client.fields(self._key)
        return float(f["py"]) if f is not None else 0.0

    @property
    def yaw(self) -> float:
        """[rad] odometric yaw."""
        f = self.client.fields(self._key)
        return float(f["pa"]) if f is not None else 0.0

    @property
    def xspeed(self) -> float:
        """[m/s] forward speed."""
        f = self.client.fields(self._key)
        return float(f["vx"]) if f is not None else 0.0

    @property
    def yspeed(self) -> float:
        """[m/s] sideways speed."""
        f = self.client.fields(self._key)
        return float(f["vy"]) if f is not None else 0.0

    @property
    def yawspeed(self) -> float:
        """[rad/s] yaw rate."""
        f = self.client.fields(self._key)
        return float(f["va"]) if f is not None else 0.0

    @property
    def stall(self) -> bool:
        """True when the motors push but the base is blocked."""
        f = self.client.fields(self._key)
        return bool(f["stall"]) if f is not None else False


class _RangerProxy(_Proxy[D]):
    """Sonar and IR arrays: ranges as a numpy array (or a tuple of floats), poses from the
    geometry."""

    def __init__(self, client: PlayerClient, robot: str, index: int = 0) -> None:
        super().__init__(client, robot, index)
        self._kept: object = None  # the client's sample the cached values were made from
        self._made: dict[str, Any] = {}  # what was made from it, by getter
        self.geom = self.request_geom()

    def request_geom(self) -> RangerGeom:
        """Transducer poses and range limits (also refreshes ``poses``)."""
        self.geom = self._request("geom", RangerGeomReq(), RangerGeom)  # type: ignore[assignment]
        return self.geom  # type: ignore[return-value]

    @property
    def poses(self) -> list[Pose2d]:
        """[m, m, rad] each transducer's pose in the robot frame, in index order."""
        return list(self.geom.poses)

    def _from_sample(self, name: str, field: str, make: Callable[[list[float]], Any], empty: Any) -> Any:
        """``make(field of the cached sample)``, made once per sample (``empty`` before any)."""
        kept = self.client.kept(self._key)
        if kept is not self._kept:
            self._kept = kept
            self._made = {}
        got = self._made.get(name)
        if got is None:
            f = self.client.fields(self._key)
            got = self._made[name] = make(f[field]) if f is not None else empty
        return got

    @property
    def ranges(self) -> np.ndarray:
        """[m] one range per transducer (read-only)."""
        return self._from_sample("ranges", "ranges", _frozen, _EMPTY)

    @property
    def range_values(self) -> tuple[float, ...]:
        """[m] :attr:`ranges` as a tuple of Python floats: no array is made, which is what a
        loop over a few readings in Python wants (numpy costs more than it saves there)."""
        return self._from_sample("range_values", "ranges", tuple, ())

    @property
    def count(self) -> int:
        """Number of readings in the cached sample (the geometry's count before any)."""
        values = self.range_values
        return len(values) if self._kept is not None else len(self.geom.poses)

    def __len__(self) -> int:
        return self.count

    def __getitem__(self, i: int) -> float:
        return float(self.ranges[i])


class SonarProxy(_RangerProxy[SonarData]):
    """An array of sonar transducers (libplayerc++ SonarProxy)."""

    interface = Interface.SONAR
    data_type = SonarData


class IrProxy(_RangerProxy[IrData]):
    """An array of infra-red proximity sensors: ranges [m] and raw readings."""

    interface = Interface.IR
    data_type = IrData

    @property
    def raw(self) -> np.ndarray:
        """Raw readings as the hardware reports them (e-puck: 0-4095, higher = closer)."""
        return self._from_sample("raw", "raw", _frozen, _EMPTY)

    @property
    def raw_values(self) -> tuple[float, ...]:
        """:attr:`raw` as a tuple of Python floats (as :attr:`range_values` is of the ranges)."""
        return self._from_sample("raw_values", "raw", tuple, ())


class _ImageSize:
    """``width`` and ``height`` of the image a device's data describes."""

    client: PlayerClient
    _key: str

    @property
    def width(self) -> int:
        """[px] image width (0 before the first image)."""
        f = self.client.fields(self._key)
        return int(f["width"]) if f is not None else 0

    @property
    def height(self) -> int:
        """[px] image height (0 before the first image)."""
        f = self.client.fields(self._key)
        return int(f["height"]) if f is not None else 0


class BlobfinderProxy(_ImageSize, _Proxy[BlobfinderData]):
    """Coloured blobs in the camera image, largest first."""

    interface = Interface.BLOBFINDER
    data_type = BlobfinderData

    @property
    def blobs(self) -> list[Blob]:
        """The blobs of the cached sample, largest first."""
        f = self.client.fields(self._key)
        if f is None or not f["blobs"]:
            return []  # most steps see none: no message to make
        return list(self.data.blobs)  # type: ignore[union-attr]

    @property
    def count(self) -> int:
        """Number of blobs."""
        f = self.client.fields(self._key)
        return len(f["blobs"]) if f is not None else 0

    def __len__(self) -> int:
        return self.count

    def __getitem__(self, i: int) -> Blob:
        d = self.data
        if d is None:
            raise IndexError(f"{self.addr}: no blobs before the first read()")
        return d.blobs[i]


class CameraProxy(_ImageSize, _Proxy[CameraData]):
    """A camera's images (libplayerc++ CameraProxy): width, height, format and the pixels.

    The server offers a camera device only when asked for images (``aisd serve --image-hz``);
    a frame without an image keeps the last one, so ``image`` is the newest image received.
    """

    interface = Interface.CAMERA
    data_type = CameraData

    def __init__(self, client: PlayerClient, robot: str, index: int = 0) -> None:
        super().__init__(client, robot, index)
        self._msg: CameraData | None = None
        self._image = np.zeros((0, 0, 3), np.uint8)
        self._image.flags.writeable = False

    @property
    def image(self) -> np.ndarray:
        """The newest image as a read-only (height, width, 3) uint8 array for ``rgb8``,
        (height, width) for ``mono8``; empty before the first image."""
        d = self.data
        if d is not self._msg and d is not None:
            shape = (d.height, d.width, 3) if BYTES_PER_PIXEL[d.format] == 3 else (d.height, d.width)
            self._image = np.frombuffer(d.image, np.uint8).reshape(shape)  # bytes are immutable: read-only
            self._msg = d
        return self._image

    @property
    def format(self) -> str:
        """Pixel format, ``rgb8`` or ``mono8`` ("" before the first image)."""
        d = self.data
        return d.format if d is not None else ""

    def save(self, path: str) -> None:
        """Write the newest image to a PNG (or any format OpenCV writes, by the suffix)."""
        import cv2

        img = self.image
        if img.size == 0:
            raise ValueError(f"{self.addr}: no image yet to save (call client.read() first)")
        out = cv2.cvtColor(img, cv2.COLOR_RGB2BGR) if img.ndim == 3 else img
        if not cv2.imwrite(str(path), out):
            raise OSError(f"{self.addr}: cannot write the image to {path}")
