"""Body makers: every one gives exactly the model's dump, so packing its body is encoding the model."""

from __future__ import annotations

import inspect

import pytest
from pydantic import BaseModel

import ais.proto.blobfinder, ais.proto.camera, ais.proto.control, ais.proto.ir  # noqa: E401, F401
import ais.proto.position2d, ais.proto.ranger, ais.proto.sim  # noqa: E401, F401
from ais.proto import Pose2d, Stamp, encode
from ais.proto.blobfinder import Blob, BlobfinderData
from ais.proto.bodies import body_maker
from ais.proto.camera import CameraData
from ais.proto.codec import dump, pack, registered
from ais.proto.ir import IrData
from ais.proto.position2d import MotorState, Position2dCmd, Position2dData
from ais.proto.sim import Clock, StepReq, TaskState
from ais.proto.sonar import SonarData

STAMP = Stamp(time_s=2.5, seq=25)
BLOB = Blob(id=1, color=0xFF0000, area=40, x=3, y=4, left=1, right=6, top=2, bottom=7, range=1.5)
# One message of each kind a driver samples, and a few with defaults of every sort.
SAMPLES: list[BaseModel] = [
    STAMP,
    Pose2d(x=1.0, y=-2.0, yaw=0.5),
    Position2dData(stamp=STAMP, px=1.0, py=2.0, pa=-3.0, vx=0.25, va=-0.5, stall=True),
    Position2dData(stamp=STAMP, px=1.0, py=2.0, pa=-3.0, vx=0.25, vy=0.125, va=-0.5, stall=False),
    SonarData(stamp=STAMP, ranges=[0.5, 5.0, 1.25]),
    IrData(stamp=STAMP, ranges=[0.05, 0.1], raw=[3000.0, 15.5]),
    BLOB,
    BlobfinderData(stamp=STAMP, width=80, height=60, blobs=[BLOB, BLOB]),
    CameraData(stamp=STAMP, width=2, height=1, format="rgb8", fov=1.0, image=bytes(6)),
    CameraData(stamp=STAMP, width=1, height=1, format="mono8", image=b"\x07"),
    TaskState(complete=False, contacts=3, distance_m=1.5, pose=Pose2d(x=0.0, y=1.0, yaw=2.0)),
    TaskState(complete=True, complete_time_s=12.5, contacts=0, distance_m=0.0, pose=Pose2d(x=0.0, y=1.0, yaw=2.0)),
    Position2dCmd(vx=0.1, va=0.0),
    Position2dCmd(vx=0.1, va=0.0, state=MotorState.OFF),
    StepReq(step_id=3),
    Clock(time_s=0.1, seq=1, step_id=1),
]


def _given(msg: BaseModel) -> dict:
    """The dumped values of the fields set when ``msg`` was made (the rest are defaults)."""
    body = dump(msg) if type(msg) in registered().values() else msg.model_dump(mode="json")
    return {k: body[k] for k in msg.model_fields_set}


@pytest.mark.parametrize("msg", SAMPLES, ids=lambda m: type(m).__name__)
def test_a_maker_gives_the_model_dump_in_field_order(msg: BaseModel) -> None:
    cls = type(msg)
    body = body_maker(cls)(**_given(msg))
    want = dump(msg) if cls in registered().values() else msg.model_dump(mode="json")
    assert body == want and list(body) == list(want)  # same keys, values and order
    if cls in registered().values():
        assert pack(cls, body) == encode(msg)


def test_every_registered_message_has_a_maker_with_its_fields_as_keywords() -> None:
    for name, cls in registered().items():
        params = inspect.signature(body_maker(cls)).parameters
        assert list(params) == list(cls.model_fields), name
        assert all(p.kind is inspect.Parameter.KEYWORD_ONLY for p in params.values()), name
        required = [n for n, p in params.items() if p.default is inspect.Parameter.empty]
        assert required == [n for n, f in cls.model_fields.items() if f.is_required()], name


def test_a_missing_or_unknown_field_fails_at_the_call() -> None:
    make = body_maker(Position2dData)
    with pytest.raises(TypeError, match="stall"):
        make(stamp={}, px=0.0, py=0.0, pa=0.0, vx=0.0, va=0.0)
    with pytest.raises(TypeError, match="pz"):
        make(stamp={}, px=0.0, py=0.0, pa=0.0, vx=0.0, va=0.0, stall=False, pz=1.0)
    assert body_maker(Position2dData) is make  # generated once per type


def test_a_default_factory_gives_a_fresh_value_per_body() -> None:
    make = body_maker(StepReq)
    a, b = make(step_id=1), make(step_id=2)
    assert a["commands"] == {} and a["commands"] is not b["commands"]
