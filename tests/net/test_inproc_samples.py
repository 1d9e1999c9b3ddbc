"""In process the proxies read the drivers' bodies as they are: every getter must give what
it gives on the validated message (value and type), and the messages a user asks for
(``proxy.data``, ``client.latest``, the clock) must be the validated ones."""

from __future__ import annotations

import numpy as np
import pytest

from ais.client import BlobfinderProxy, IrProxy, PlayerClient, Position2dProxy
from ais.client.inproc import open_core
from ais.client.proxies import SonarProxy
from ais.client.transport import BodySample, StepClock
from ais.proto import DecodeError
from ais.proto.codec import from_body
from ais.proto.sim import Clock


def _same(a: object, b: object) -> None:
    assert type(a) is type(b), (a, b)
    if isinstance(a, np.ndarray):
        assert np.array_equal(a, b) and a.dtype == b.dtype and not a.flags.writeable  # type: ignore[union-attr]
    else:
        assert a == b


# seeds whose robot sees a target while it turns (the comparison must cover blobs)
@pytest.mark.parametrize("world,platform,seed,ranger,turn", [("W4", "pioneer", 1, SonarProxy, 0.9),
                                                             ("E", "epuck", 3, IrProxy, 2.0)])
def test_every_getter_reads_what_the_validated_message_holds(world: str, platform: str, seed: int, ranger: type,
                                                             turn: float) -> None:
    client = PlayerClient.in_process(world, [platform], seed=seed)
    try:
        robot = client.world_info().robots[0].name
        pos, rng, bf = Position2dProxy(client, robot), ranger(client, robot), BlobfinderProxy(client, robot)
        assert (pos.x, pos.stall, bf.blobs, bf.width, len(rng.ranges), rng.range_values) == (
            0.0, False, [], 0, 0, ())  # before a read
        seen_blobs = 0
        for step in range(400):
            pos.set_speed(0.01 if step % 100 < 50 else -0.01, turn)  # turn: the camera sweeps the room
            client.read()
            kept = client.kept(pos._key)
            assert isinstance(kept, BodySample)
            d = pos.data
            assert d == from_body(type(d), kept.fields)  # the validated message of the body
            for got, want in [(pos.x, d.px), (pos.y, d.py), (pos.yaw, d.pa), (pos.xspeed, d.vx), (pos.yspeed, d.vy),
                              (pos.yawspeed, d.va), (pos.stall, d.stall)]:
                _same(got, want)
            r = rng.data
            _same(rng.ranges, _frozen(r.ranges))
            _same(rng.range_values, tuple(r.ranges))
            assert all(type(x) is float for x in rng.range_values)
            if isinstance(rng, IrProxy):
                _same(rng.raw, _frozen(r.raw))
                _same(rng.raw_values, tuple(r.raw))
            ts = client.task_state(robot)
            assert client.task_xy(robot) == (ts.pose.x, ts.pose.y)
            assert rng.count == len(r.ranges)
            b = bf.data
            _same(bf.width, b.width)
            _same(bf.height, b.height)
            assert bf.blobs == list(b.blobs) and bf.count == len(b.blobs)
            assert all(type(x).__name__ == "Blob" for x in bf.blobs)
            seen_blobs += bool(b.blobs)
            assert client.latest(bf._key) is b  # made once per sample
        assert seen_blobs > 10  # the comparison covered frames with blobs
    finally:
        client.close()


def _frozen(values: list[float]) -> np.ndarray:
    a = np.asarray(values, dtype=np.float64)
    a.flags.writeable = False
    return a


def test_the_step_clock_is_the_clock_message() -> None:
    core = open_core("W4", ["pioneer", "epuck"], seed=1)
    try:
        out = core.start()
        for step in range(1, 30):
            clock = StepClock(out.time_s, out.seq, out.step_id, out.tasks, out.control, out.refused, out.faults)
            want = from_body(Clock, out.clock_body())
            for name in ("time_s", "seq", "step_id", "control", "refused", "faults", "tasks"):
                _same(getattr(clock, name), getattr(want, name))
            for robot in ("pioneer", "epuck", "nobody"):
                ts = want.tasks.get(robot)
                assert clock.task_done(robot) == (None if ts is None else (ts.complete, ts.complete_time_s))
                assert clock.task_xy(robot) == (None if ts is None else (ts.pose.x, ts.pose.y))
            out = core.step_commands(step, {}, b"") if core.control.holders else core._advance(step)
    finally:
        core.close()


def test_a_bad_driver_body_is_a_decode_error_naming_the_field() -> None:
    from ais.proto.sonar import SonarData

    sample = BodySample(SonarData, {"stamp": {"time_s": 0.0, "seq": 0}, "ranges": ["far"]}, "frame (data of r/sonar/0)")
    with pytest.raises(DecodeError, match=r"frame \(data of r/sonar/0\).*field 'ranges\.0'"):
        sample.message()
