"""The codec: round trips, and every kind of bad payload gives a DecodeError naming the key."""

from __future__ import annotations

import msgpack
import pytest

from ais.proto import SCHEMA_VERSION, DecodeError, Pose2d, Stamp, decode, encode
from ais.proto.blobfinder import Blob, BlobfinderData
from ais.proto.position2d import MotorState, Position2dCmd, Position2dData
from ais.proto.sim import Clock, TaskInfo, TaskState, WorldInfo


def test_round_trip_keeps_every_field() -> None:
    msg = Position2dData(stamp=Stamp(time_s=1.5, seq=15), px=1.0, py=-2.0, pa=0.5, vx=0.3, va=-0.1, stall=True)
    assert decode(encode(msg), Position2dData) == msg
    blobs = BlobfinderData(
        stamp=Stamp(time_s=0.0, seq=0), width=80, height=60,
        blobs=[Blob(id=2, color=0x0000FF, area=12, x=3, y=4, left=1, right=5, top=2, bottom=6, range=1.25)],
    )
    assert decode(encode(blobs), BlobfinderData) == blobs
    clock = Clock(time_s=0.1, seq=1, step_id=7, tasks={
        "pioneer": TaskState(complete=False, contacts=0, distance_m=0.0, pose=Pose2d(x=1, y=2, yaw=0))})
    assert decode(encode(clock), Clock) == clock


def test_enum_travels_as_its_name() -> None:
    raw = msgpack.unpackb(encode(Position2dCmd(vx=0.1, va=0.0, state=MotorState.OFF)))
    assert raw["b"]["state"] == "off"


@pytest.mark.parametrize(
    "payload, fragment",
    [
        (b"\xc1\xff garbage", "not msgpack"),
        (msgpack.packb([1, 2, 3]), "not an envelope"),
        (msgpack.packb({"v": SCHEMA_VERSION + 1, "t": "position2d.cmd", "b": {}}), "schema version mismatch"),
        (msgpack.packb({"v": SCHEMA_VERSION, "t": "sonar.data", "b": {}}), "expected message type"),
        (msgpack.packb({"v": SCHEMA_VERSION, "t": "position2d.cmd", "b": {"vx": "fast", "va": 0}}), "field 'vx'"),
        (msgpack.packb({"v": SCHEMA_VERSION, "t": "position2d.cmd", "b": {"vx": 0, "va": 0, "x": 1}}), "field 'x'"),
    ],
)
def test_bad_payloads_raise_decode_error_naming_the_key(payload: bytes, fragment: str) -> None:
    with pytest.raises(DecodeError) as err:
        decode(payload, Position2dCmd, key="ais/pioneer/position2d/0/cmd")
    assert "ais/pioneer/position2d/0/cmd" in str(err.value)
    assert fragment in str(err.value)


def test_version_mismatch_reports_the_other_version() -> None:
    payload = msgpack.packb({"v": 99, "t": "position2d.cmd", "b": {}})
    with pytest.raises(DecodeError) as err:
        decode(payload, Position2dCmd)
    assert err.value.version == 99


def test_unregistered_type_cannot_be_encoded() -> None:
    with pytest.raises(TypeError):
        encode(Pose2d(x=0, y=0, yaw=0))


def test_hot_path_packers_give_the_same_bytes_as_encode():
    from ais.proto.sim import Clock, Frame, StepReq, frame_payload, step_payload

    clock = encode(Clock(time_s=0.2, seq=2, step_id=9))
    data = {"pioneer/sonar/0": b"\x01\x02", "pioneer/position2d/0": b"\x03"}
    assert frame_payload(clock, data) == encode(Frame(clock=clock, data=data))
    assert decode(frame_payload(clock, data), Frame) == Frame(clock=clock, data=data)
    cmds = {"pioneer/position2d/0": b"\x04"}
    assert step_payload(9, cmds) == encode(StepReq(step_id=9, commands=cmds))
    assert step_payload(9, {}) == encode(StepReq(step_id=9))


def _cmd(body: dict) -> bytes:
    return msgpack.packb({"v": SCHEMA_VERSION, "t": "position2d.cmd", "b": body})


@pytest.mark.parametrize(
    "body, fragment",
    [
        ({"vx": "0.3", "va": 0.0}, "field 'vx': Input should be a valid number"),
        ({"vx": True, "va": 0.0}, "field 'vx': Input should be a valid number"),
        ({"vx": 0.3, "va": None}, "field 'va'"),
        ({"vx": float("nan"), "va": 0.0}, "field 'vx': Input should be a finite number"),
        ({"vx": 0.0, "va": float("inf")}, "field 'va': Input should be a finite number"),
        ({"vx": 0.0, "va": 0.0, "state": "sideways"}, "field 'state'"),
        ({"vx": 0.0, "va": 0.0, "state": 1}, "field 'state'"),
    ],
)
def test_strict_decoding_refuses_coercion_and_non_finite_numbers(body: dict, fragment: str) -> None:
    with pytest.raises(DecodeError, match=fragment) as err:
        decode(_cmd(body), Position2dCmd, key="ais/r/position2d/0/cmd")
    assert err.value.kind.startswith("field '")


def _info(task: dict) -> bytes:
    return msgpack.packb({"v": SCHEMA_VERSION, "t": "sim.info", "b": {
        "world": "W", "mode": "lockstep", "period_s": 0.1, "speed": 1, "seed": 0, "time_s": 0, "robots": [],
        "task": task}})


def test_strict_decoding_takes_ints_for_floats_enum_values_and_arrays_for_tuples() -> None:
    # msgpack packs 1.0 from some encoders as the int 1: a float field takes it
    assert decode(_cmd({"vx": 1, "va": 0, "state": "off"}), Position2dCmd) == Position2dCmd(
        vx=1.0, va=0.0, state=MotorState.OFF)
    task = {"kind": "reach_zone", "description": "", "time_limit_s": 10, "target_color": 0, "route_m": [[1, 2.5]]}
    assert decode(_info(task), WorldInfo).task == TaskInfo(**{**task, "route_m": [(1.0, 2.5)]})
    with pytest.raises(DecodeError, match="field 'task.route_m.0.0'"):
        decode(_info({**task, "route_m": [["1", 2.5]]}), WorldInfo)


def test_decode_errors_name_their_kind_without_values() -> None:
    kinds = set()
    for payload in (b"\xc1", msgpack.packb([1]), _cmd({"vx": "a", "va": 0}), _cmd({"vx": "b", "va": 0}),
                    msgpack.packb({"v": 99, "t": "position2d.cmd", "b": {}})):
        with pytest.raises(DecodeError) as err:
            decode(payload, Position2dCmd)
        kinds.add(err.value.kind)
    assert kinds == {"not msgpack", "not an envelope", "field 'vx'", "schema version"}


def _lax_problems(schema, where: str, out: list[str]) -> None:
    """Enum and tuple nodes of a strict model's core schema that are not marked Lax."""
    if isinstance(schema, dict):
        if schema.get("type") in ("enum", "tuple") and schema.get("strict") is not False:
            out.append(where)
        for k, v in schema.items():
            _lax_problems(v, f"{where}.{k}" if k not in ("schema", "items_schema", "fields") else where, out)
    elif isinstance(schema, list):
        for v in schema:
            _lax_problems(v, where, out)


def test_every_enum_and_tuple_of_every_wire_message_decodes_from_msgpack() -> None:
    """Strict models refuse a string for an enum and an array for a tuple unless the field is
    Lax (ais.proto.common): msgpack sends exactly those. A new message must mark them."""
    import ais.proto.blobfinder, ais.proto.control, ais.proto.ir, ais.proto.position2d  # noqa: E401, F401
    import ais.proto.ranger, ais.proto.sim, ais.proto.sonar  # noqa: E401, F401
    from ais.proto.codec import _REGISTRY

    bad: list[str] = []
    for name, cls in sorted(_REGISTRY.items()):
        found: list[str] = []
        _lax_problems(cls.__pydantic_core_schema__, name, found)
        bad += found
    assert not bad, f"enum or tuple fields not marked Lax: {sorted(set(bad))}"
