"""aisc record and replay: a lockstep trial recorded into MCAP, replayed byte for byte.

Real parts only: an in-process aisd node on loopback, the controller's trial loop with the
hooks ``aisc run --record`` attaches, the ``mcap`` package's reader, jsonschema.
"""

from __future__ import annotations

import json
import math
import threading
import time
import warnings
from collections import defaultdict
from pathlib import Path

import msgpack
import pytest

from ais.client.bus import Bus
from ais.client.trial import TrialSpec, run_trial
from ais.client.errors import RequestFailed, ServerNotFound
from ais.client.player import PlayerClient
from ais.client.proxies import Position2dProxy
from ais.client.tools.mcapfile import KIND_REPLY, RecordingError, RecordingTruncated, RecordingWriter, read_recording
from ais.client.tools.messages import jsonable
from ais.client.tools.replay import Replay
from ais.client.tools.trialhooks import trial_hooks
from ais.proto import decode
from ais.proto.position2d import Position2dData
from ais.proto.sim import Frame, TimeMode, WorldMap
from netutil import free_endpoint, serving

TRIAL_S = 8.0  # [s] simulated: 80 lockstep steps


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, object]:
    """A recorded idiotypic trial in W2 (what ``aisc run idiotypic --record`` writes)."""
    out = tmp_path_factory.mktemp("rec") / "trial.mcap"
    with serving(world="W2") as node, PlayerClient(node.endpoints[0], timeout_s=10) as client:
        with trial_hooks(client, "pioneer", record=out) as on_step:
            result = run_trial(client, TrialSpec(robot="pioneer", controller="idiotypic", max_time_s=TRIAL_S, seed=3), on_step=on_step)
    return out, result


def _samples(path: Path) -> list:
    return [r for r in read_recording(path) if r.kind != KIND_REPLY]


def test_recording_holds_every_key_of_the_trial(recording) -> None:
    path, result = recording
    by_key: dict[str, int] = defaultdict(int)
    for rec in _samples(path):
        by_key[rec.key] += 1
    steps = result.steps
    for key in ("ais/sim/frame", "ais/sim/clock", "ais/sim/step", "ais/pioneer/position2d/0/data",
                "ais/pioneer/sonar/0/data", "ais/pioneer/blobfinder/0/data"):
        assert by_key[key] >= steps, (key, by_key[key], steps)  # the reset's seq-0 frame too
    assert by_key["ais/pioneer/ais/state"] >= result.selections  # one per selection at least
    replies = {r.key for r in read_recording(path) if r.kind == KIND_REPLY}
    assert {"ais/sim/req/info", "ais/sim/req/map", "ais/pioneer/position2d/0/req/geom",
            "ais/pioneer/sonar/0/req/geom"} <= replies
    last = [r for r in _samples(path) if r.key == "ais/sim/frame"][-1]
    assert decode(last.payload, Frame).clock  # the trial's last frame made it into the file


def test_replay_gives_the_same_bytes_key_by_key_in_order(recording) -> None:
    path, _ = recording
    expected: dict[str, list[bytes]] = defaultdict(list)
    for rec in _samples(path):
        if rec.key != "ais/sim/step" and not rec.key.endswith("/cmd"):
            expected[rec.key].append(rec.payload)
    total = sum(len(v) for v in expected.values())
    endpoint = free_endpoint()
    with Bus(None, listen=[endpoint], mode="router") as router:
        replay = Replay(path, router, speed=0)
        with Bus(endpoint) as bus, bus.subscribe("**") as sub:
            assert replay.wait_for_subscriber(10)
            runner = threading.Thread(target=replay.run)
            runner.start()
            got: dict[str, list[bytes]] = defaultdict(list)
            for sample in sub.take(total, timeout_s=10):
                got[sample.key].append(sample.payload)
            runner.join(10)
    assert replay.published == total
    assert sorted(got) == sorted(expected)
    for key in expected:
        assert got[key] == expected[key], key


def test_the_mcap_reader_opens_it_and_its_schemas_validate_its_messages(recording) -> None:
    jsonschema = pytest.importorskip("jsonschema")
    from mcap.reader import make_reader

    path, _ = recording
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count > 0
        validators: dict[int, object] = {}
        checked: dict[str, int] = defaultdict(int)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if channel.metadata.get("kind") == "foxglove":
                continue  # Foxglove's channels: test_foxglove_reads_every_message_of_the_trial
            assert channel.message_encoding == "msgpack"
            assert schema is not None and schema.encoding == "jsonschema", channel.topic
            if schema.id not in validators:
                spec = json.loads(schema.data)
                jsonschema.Draft202012Validator.check_schema(spec)
                validators[schema.id] = jsonschema.Draft202012Validator(spec)
            validators[schema.id].validate(jsonable(msgpack.unpackb(message.data)))
            checked[schema.name] += 1
    assert {"sim.frame", "sim.clock", "sim.step", "sim.info", "sim.map", "sonar.data", "position2d.data",
            "blobfinder.data", "position2d.geom", "ranger.geom", "controller.state"} <= set(checked)
    # The schemas are strict enough to refuse a wrong body.
    sonar = next(r for r in _samples(path) if r.key.endswith("sonar/0/data"))
    bad = msgpack.unpackb(sonar.payload)
    bad["b"]["ranges"] = "far"
    sid = next(i for i, v in validators.items() if v.schema["title"] == "sonar.data")  # type: ignore[attr-defined]
    with pytest.raises(jsonschema.ValidationError):
        validators[sid].validate(bad)


def test_a_truncated_recording_is_read_up_to_the_cut_with_a_warning(recording, tmp_path: Path) -> None:
    path, _ = recording
    full = list(read_recording(path))
    small = tmp_path / "small-chunks.mcap"
    with RecordingWriter(small, prefix="ais", source="test", chunk_bytes=4096) as w:
        for rec in full:
            w.add(rec.key, rec.payload, rec.log_ns, rec.publish_ns, kind=rec.kind)
    data = small.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 6 // 10])
    with pytest.warns(RecordingTruncated, match="cut short"):
        got = list(read_recording(cut))
    assert 0 < len(got) < len(full)
    assert [(r.key, r.payload) for r in got] == [(r.key, r.payload) for r in full[: len(got)]]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the whole file reads without a warning
        assert len(list(read_recording(small))) == len(full)


def test_a_player_client_connects_to_a_replay_as_to_a_server(recording) -> None:
    path, _ = recording
    px_by_seq = {}
    for rec in _samples(path):
        if rec.key == "ais/pioneer/position2d/0/data":
            d = decode(rec.payload, Position2dData)
            px_by_seq[d.stamp.seq] = (d.px, d.py)
    endpoint = free_endpoint()
    with Bus(None, listen=[endpoint], mode="router") as router:
        replay = Replay(path, router, speed=20)
        runner = threading.Thread(target=lambda: replay.wait_for_subscriber(10) and replay.run())
        runner.start()
        try:
            with PlayerClient(endpoint, timeout_s=10) as client:
                assert client.world_info().mode is TimeMode.REALTIME
                assert client.world_info().world == "W2"
                pos = Position2dProxy(client, robot="pioneer")
                assert pos.request_geom().size_x == pytest.approx(0.44)
                assert isinstance(client.request("ais/sim/req/map", _map_req(), WorldMap), WorldMap)
                with pytest.raises(RequestFailed, match="replay"):
                    client.reset(1)
                seen = 0
                for _ in range(10):
                    client.read()
                    assert (pos.x, pos.y) == px_by_seq[pos.data.stamp.seq]
                    seen += 1
                assert seen == 10
        finally:
            replay.stop()
            runner.join(10)


def _map_req():
    from ais.proto.sim import MapReq

    return MapReq()


def test_foxglove_reads_every_message_of_the_trial_and_its_poses_are_the_trials(recording) -> None:
    """An independent reader (mcap + mcap-protobuf-support's decoder with the file's own
    descriptor sets, jsonschema) decodes every Foxglove message of the recorded trial."""
    jsonschema = pytest.importorskip("jsonschema")
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    path, result = recording
    protobuf = DecoderFactory()
    decoders: dict[int, object] = {}
    validators: dict[int, object] = {}
    by_topic: dict[str, list] = defaultdict(list)
    schemas: dict[str, str] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        stats = reader.get_summary().statistics
        wire = 0
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if channel.message_encoding == "msgpack":
                wire += 1
                continue
            schemas[channel.topic] = schema.name
            if channel.message_encoding == "protobuf":
                assert schema.encoding == "protobuf" and schema.name.startswith("foxglove."), channel.topic
                if schema.id not in decoders:
                    decoders[schema.id] = protobuf.decoder_for("protobuf", schema)
                msg = decoders[schema.id](message.data)
            else:
                assert (channel.message_encoding, schema.encoding) == ("json", "jsonschema"), channel.topic
                if schema.id not in validators:
                    spec = json.loads(schema.data)
                    jsonschema.Draft202012Validator.check_schema(spec)
                    assert "$ref" not in schema.data.decode()  # inlined: Foxglove lists every field
                    validators[schema.id] = jsonschema.Draft202012Validator(spec)
                msg = json.loads(message.data)
                validators[schema.id].validate(msg)
            by_topic[channel.topic].append((message.log_time, msg))
    assert sum(len(v) for v in by_topic.values()) + wire == stats.message_count
    assert {
        "/tf": "foxglove.FrameTransform", "/pioneer/pose": "foxglove.PoseInFrame", "/pioneer/odom": "foxglove.PoseInFrame",
        "/world": "foxglove.SceneUpdate", "/pioneer/sonar/0": "foxglove.SceneUpdate",
        "/pioneer/blobfinder/0/annotations": "foxglove.ImageAnnotations", "/pioneer/ais/state": "controller.state",
        "/pioneer/position2d/0/data": "position2d.data", "/pioneer/sonar/0/data": "sonar.data",
        "/pioneer/task": "TaskState", "/pioneer/position2d/0/cmd": "position2d.cmd",
    }.items() <= schemas.items()
    # Lockstep: one simulated timeline from 0 to the trial's end, for every channel.
    assert stats.message_start_time == 0
    assert stats.message_end_time == pytest.approx(result.time_s * 1e9, abs=0.11e9)
    # The poses Foxglove shows are the trial's (its trajectory: ground truth every TRAJECTORY_EVERY_S).
    poses = {round(t / 1e9, 6): (m.pose.position.x, m.pose.position.y, m.timestamp.seconds + m.timestamp.nanos / 1e9)
             for t, m in by_topic["/pioneer/pose"]}
    assert len(result.trajectory) >= 5
    for t, x, y in result.trajectory:
        px, py, stamp = poses[round(t, 6)]
        assert (px, py) == (x, y) and stamp == pytest.approx(t)
    tf = by_topic["/tf"][-1][1]
    assert (tf.parent_frame_id, tf.child_frame_id) == ("world", "pioneer")
    assert math.isclose(tf.rotation.z ** 2 + tf.rotation.w ** 2, 1.0)
    # The sonar cones have one triangle per transducer, in the robot's frame.
    cone = by_topic["/pioneer/sonar/0"][-1][1].entities[0]
    assert cone.frame_id == "pioneer" and len(cone.triangles[0].points) == 16 * 3
    world = by_topic["/world"][0][1].entities[0]
    assert world.frame_id == "world" and sum(len(line.points) for line in world.lines) >= 8
    states = [m for _, m in by_topic["/pioneer/ais/state"]]
    assert len(states) >= result.selections and states[-1]["selections"] == result.selections


def test_record_format_wire_or_foxglove_only(recording, tmp_path: Path) -> None:
    path, _ = recording
    full = list(read_recording(path, ))
    for fmt, wire, fox in (("wire", True, False), ("foxglove", False, True)):
        out = tmp_path / f"{fmt}.mcap"
        with RecordingWriter(out, prefix="ais", source="test", format=fmt) as w:
            for rec in full:
                w.add(rec.key, rec.payload, rec.log_ns, rec.publish_ns, kind=rec.kind)
        from mcap.reader import make_reader

        with open(out, "rb") as f:
            encodings = {c.message_encoding for c in make_reader(f).get_summary().channels.values()}
        assert ("msgpack" in encodings) is wire and ("protobuf" in encodings) is fox
        if fox:
            with pytest.raises(RecordingError, match="Foxglove channels only"):
                list(read_recording(out))
    with pytest.raises(ValueError, match="--format 'ros': choose both, foxglove, wire"):
        RecordingWriter(tmp_path / "x.mcap", prefix="ais", source="test", format="ros")


def _replayed(path: Path, n: int, **options) -> tuple[list, Replay]:
    """The first ``n`` samples a subscriber gets from a replay of ``path`` with ``options``."""
    endpoint = free_endpoint()
    with Bus(None, listen=[endpoint], mode="router") as router:
        replay = Replay(path, router, speed=0, **options)
        with Bus(endpoint) as bus, bus.subscribe("**") as sub:
            assert replay.wait_for_subscriber(10)
            runner = threading.Thread(target=replay.run)
            runner.start()
            try:
                got = list(sub.take(n, timeout_s=5))
            finally:
                replay.stop()
                runner.join(10)
    return got, replay


@pytest.mark.slow
def test_replay_start_topics_and_loop(recording) -> None:
    path, _ = recording
    frames = [r for r in _samples(path) if r.key == "ais/sim/frame"]
    times = [decode(decode(f.payload, Frame).clock, _clock()).time_s for f in frames]
    # --start: the first frame published is the first at or after 5 s of play time.
    got, _ = _replayed(path, 3, start_s=5.0, topics=["sim/frame"])
    first = decode(decode(got[0].payload, Frame).clock, _clock()).time_s
    assert first == min(t for t in times if t >= 5.0 - 1e-9)
    # --topics: only the matching keys, every one of their samples.
    sonar = [r.payload for r in _samples(path) if r.key == "ais/pioneer/sonar/0/data"]
    got, replay = _replayed(path, len(sonar) + 5, topics=["pioneer/sonar/0"])
    assert {s.key for s in got} == {"ais/pioneer/sonar/0/data"} and [s.payload for s in got] == sonar
    assert replay.published == len(sonar)
    # --loop: the clock comes round again from the start.
    got, replay = _replayed(path, len(frames) + 10, topics=["sim/frame"], loop=True)
    seqs = [decode(decode(s.payload, Frame).clock, _clock()).seq for s in got]
    assert len(seqs) == len(frames) + 10 and seqs[len(frames):] == [decode(decode(f.payload, Frame).clock, _clock()).seq
                                                                    for f in frames[:10]]
    with Bus(None, listen=[free_endpoint()], mode="router") as router:
        with pytest.raises(ValueError, match="--start 1000: the recording plays"):
            Replay(path, router, start_s=1000)


def _clock():
    from ais.proto.sim import Clock

    return Clock


def test_aisc_replay_command_takes_start_topics_and_loop(recording) -> None:
    from typer.testing import CliRunner

    from ais.client.cli import app

    path, _ = recording
    endpoint = free_endpoint()
    result: list = []
    args = ["replay", str(path), "--listen", endpoint, "--speed", "0", "--start", "5", "--topics",
            "sim/frame,pioneer/ais/state", "--json"]
    cmd = threading.Thread(target=lambda: result.append(CliRunner().invoke(app, args)))
    cmd.start()
    bus = None
    for _ in range(100):  # until the replay listens
        try:
            bus = Bus(endpoint)
            break
        except ServerNotFound:
            time.sleep(0.1)
    assert bus is not None
    with bus, bus.subscribe("**") as sub:
        got = list(sub.take(None, timeout_s=3))
    cmd.join(20)
    res = result[0]
    assert res.exit_code == 0, res.output
    summary = json.loads(res.output.strip().splitlines()[-1])
    assert summary["passes"] == 1 and summary["published"] == len(got) > 0
    assert {s.key for s in got} == {"ais/sim/frame", "ais/pioneer/ais/state"}
    assert "from 5 s, only sim/frame, pioneer/ais/state" in res.output
    res = CliRunner().invoke(app, ["replay", str(path), "--start", "-1", "--no-wait"])
    assert res.exit_code == 2 and "--start -1.0: must be >= 0" in res.output


def test_foxglove_conversion_skips_forged_payloads_and_keeps_the_rest(recording) -> None:
    from ais.client.tools.foxglove import FoxgloveChannels

    path, _ = recording
    out: list[tuple[str, bytes]] = []
    fox = FoxgloveChannels(lambda topic, enc, sname, senc, sdata, data, log_ns: out.append((topic, data)))
    recs = list(read_recording(path))
    for r in recs[:40]:
        (fox.reply if r.kind == KIND_REPLY else fox.sample)(r.key, r.payload, r.log_ns)
    good = len(out)
    frame = next(r for r in recs if r.key == "ais/sim/frame")
    env = msgpack.unpackb(frame.payload)
    sonar = msgpack.unpackb(env["b"]["data"]["pioneer/sonar/0"])
    sonar["b"]["ranges"] = "far"
    env["b"]["data"]["pioneer/sonar/0"] = msgpack.packb(sonar)
    bad_version = dict(env, v=99)
    for payload in (b"\x00not msgpack", msgpack.packb(bad_version), msgpack.packb(env)):
        fox.sample("ais/sim/frame", payload, 0)
    assert fox.skipped == 3  # the whole frame twice, the forged sonar once
    after = [t for t, _ in out[good:]]
    assert "/pioneer/sonar/0" not in after and "/pioneer/sonar/0/data" not in after and "/pioneer/pose" in after and "/pioneer/position2d/0/data" in after
