"""Recordings: the wire bytes of every key in an MCAP file, each described by a JSON Schema,
and beside them the same trial in Foxglove's well-known schemas (``client/tools/foxglove.py``).

Formats (``aisc record --format``): ``both`` (the default: Foxglove opens the file decoded,
``aisc replay`` and ``aisc view`` replay its wire bytes exactly), ``foxglove`` (Foxglove's
channels only: smaller, not replayable) and ``wire`` (the wire bytes only). Every channel of
a file shares one timeline: in lockstep the log times are the world's simulated time (the
wire channels keep the wall-clock time of arrival as their publish time), in real time the
wall-clock times of arrival.

Writing (:class:`RecordingWriter`): one wire channel per key (topic = the full key, message
encoding ``msgpack``), with the JSON Schema of the envelope's message type (schema encoding
``jsonschema``); a key that carries a second type gets a second channel on the same topic.
Samples keep their bytes as received, with ``log_time`` (received) and ``publish_time`` (the
router's timestamp). Replies to requests the recorder made (world info, map, device
geometry) are channels too, topic = the request key, metadata ``kind = reply``, so a replay
can answer those requests. An ``ais`` metadata record holds the prefix and schema version.

Reading (:func:`read_recording`): the wire channels' messages in file order (the order they arrived); a file
cut short (a recorder killed, a disk full) is read up to the last whole chunk before the cut,
with a :class:`RecordingTruncated` warning saying how many messages were read.
"""

from __future__ import annotations

import json
import time
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, BinaryIO

from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from ais.client.tools.messages import envelope_schema, message_types, peek_type
from ais.proto.codec import SCHEMA_VERSION

if TYPE_CHECKING:
    from ais.client.tools.foxglove import FoxgloveChannels

MESSAGE_ENCODING = "msgpack"
FORMATS = ("both", "foxglove", "wire")
SCHEMA_ENCODING = "jsonschema"
KIND_SAMPLE, KIND_REPLY = "sample", "reply"
CHUNK_BYTES = 256 * 1024  # a cut file loses at most about this much (compressed) data


class RecordingTruncated(UserWarning):
    """A recording ended before its end: the messages up to the cut were read."""


class RecordingError(ValueError):
    """A file that is not a recording this tool can read (names the file and why)."""


@dataclass(frozen=True, slots=True)
class Recorded:
    """One recorded message: full key, payload bytes, times [ns], and its channel kind."""

    key: str
    payload: bytes
    log_ns: int
    publish_ns: int
    kind: str  # KIND_SAMPLE or KIND_REPLY
    type: str | None  # wire message type of the channel's schema (None if not an envelope)


class RecordingWriter:
    """Writes an MCAP recording; a context manager that finishes the file."""

    def __init__(self, path: str | Path, *, prefix: str, source: str, chunk_bytes: int = CHUNK_BYTES,
                 format: str = "both") -> None:
        if format not in FORMATS:
            raise ValueError(f"--format {format!r}: choose {', '.join(FORMATS)}")
        self.path = Path(path)
        self.format = format
        try:
            self._file: BinaryIO = open(self.path, "wb")
        except OSError as exc:
            raise OSError(f"--out {self.path}: {exc.strerror or exc}") from None
        self._writer = Writer(self._file, chunk_size=chunk_bytes, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="ais-robotics aisc record")
        self._writer.add_metadata("ais", {
            "prefix": prefix, "schema_version": str(SCHEMA_VERSION), "source": source,
            "started_unix_ns": str(time.time_ns()), "format": format,
        })
        self._wire = format in ("both", "wire")
        self.foxglove: FoxgloveChannels | None = None
        if format in ("both", "foxglove"):
            from ais.client.tools.foxglove import FoxgloveChannels  # foxglove-sdk loads only when used

            self.foxglove = FoxgloveChannels(self._add_foxglove, prefix=prefix)
        self._fox_schemas: dict[str, int] = {}
        self._fox_channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}  # message type -> schema id
        self._channels: dict[tuple[str, str | None, str], int] = {}  # (key, type, kind) -> channel id
        self._seq: dict[int, int] = {}
        self.messages = 0  # every channel's
        self.wire_messages = 0  # of which wire bytes (what a replay publishes)
        self.bytes = 0
        self._finished = False
        self._last_flush = time.monotonic()

    def _schema_id(self, name: str | None) -> int:
        if name is None or name not in message_types():
            return 0  # not an envelope of a known type: kept, described by no schema
        sid = self._schemas.get(name)
        if sid is None:
            data = json.dumps(envelope_schema(name), separators=(",", ":")).encode()
            sid = self._schemas[name] = self._writer.register_schema(name, SCHEMA_ENCODING, data)
        return sid

    def _channel_id(self, key: str, name: str | None, kind: str) -> int:
        cid = self._channels.get((key, name, kind))
        if cid is None:
            cid = self._writer.register_channel(
                key, MESSAGE_ENCODING, self._schema_id(name), {"kind": kind, "type": name or ""}
            )
            self._channels[(key, name, kind)] = cid
        return cid

    def _add_foxglove(self, topic: str, encoding: str, schema_name: str, schema_encoding: str, schema: bytes,
                      data: bytes, log_ns: int) -> None:
        sid = self._fox_schemas.get(schema_name)
        if sid is None:
            sid = self._fox_schemas[schema_name] = self._writer.register_schema(schema_name, schema_encoding, schema)
        cid = self._fox_channels.get(topic)
        if cid is None:
            cid = self._fox_channels[topic] = self._writer.register_channel(topic, encoding, sid, {"kind": "foxglove"})
        seq = self._seq.get(cid, 0)
        self._seq[cid] = seq + 1
        self._writer.add_message(cid, log_time=log_ns, data=data, publish_time=log_ns, sequence=seq)
        self.messages += 1
        self.bytes += len(data)

    def add(self, key: str, payload: bytes, log_ns: int, publish_ns: int | None = None, *, kind: str = KIND_SAMPLE) -> None:
        """Append one message (``log_ns``: when it arrived, wall clock): its wire bytes as
        they are, and its Foxglove form."""
        fox = self.foxglove
        wall_ns = log_ns
        if fox is not None:
            if kind == KIND_REPLY:
                fox.reply(key, payload, wall_ns)
            else:
                fox.sample(key, payload, wall_ns)
            log_ns = fox.log_ns(wall_ns)  # simulated in lockstep: one timeline for every channel
            publish_ns = wall_ns if fox.lockstep else publish_ns
        if not self._wire:
            self._flush_now()
            return
        name = peek_type(payload)
        cid = self._channel_id(key, name if isinstance(name, str) else None, kind)
        seq = self._seq.get(cid, 0)
        self._seq[cid] = seq + 1
        self._writer.add_message(cid, log_time=log_ns, data=payload,
                                 publish_time=publish_ns if publish_ns is not None else log_ns, sequence=seq)
        self.messages += 1
        self.wire_messages += 1
        self.bytes += len(payload)
        self._flush_now()

    def _flush_now(self) -> None:
        now = time.monotonic()
        if now - self._last_flush > 1.0:  # finished chunks reach the disk within a second
            self._file.flush()
            self._last_flush = now

    @property
    def channels(self) -> int:
        """Channels registered so far (wire and Foxglove)."""
        return len(self._channels) + len(self._fox_channels)

    def finish(self) -> None:
        """Write the summary and close the file (idempotent)."""
        if self._finished:
            return
        self._finished = True
        try:
            self._writer.finish()
        finally:
            self._file.close()

    def __enter__(self) -> "RecordingWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.finish()


@dataclass
class RecordingInfo:
    """What a recording's ``ais`` metadata says."""

    prefix: str = "ais"
    schema_version: int | None = None
    source: str = ""
    extra: dict[str, str] = field(default_factory=dict)


def _open(path: str | Path) -> BinaryIO:
    try:
        return open(path, "rb")
    except OSError as exc:
        raise RecordingError(f"recording {path}: {exc.strerror or exc}") from None


def read_recording(path: str | Path, *, info: RecordingInfo | None = None) -> Iterator[Recorded]:
    """The messages of the recording at ``path`` in file order (arrival order).

    ``info`` (if given) is filled from the file's ``ais`` metadata as it is read. A file cut
    short yields what precedes the cut and warns with RecordingTruncated; a file that is not
    MCAP raises RecordingError.
    """
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    count = foxglove = 0
    with _open(path) as f:
        try:
            records = StreamReader(f, skip_magic=False).records
            for record in records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Metadata) and record.name == "ais" and info is not None:
                    meta = dict(record.metadata)
                    info.prefix = meta.pop("prefix", info.prefix)
                    version = meta.pop("schema_version", None)
                    info.schema_version = int(version) if version and version.isdigit() else None
                    info.source = meta.pop("source", "")
                    info.extra = meta
                elif isinstance(record, Message):
                    ch = channels.get(record.channel_id)
                    if ch is None:
                        raise RecordingError(f"recording {path}: message on unknown channel {record.channel_id}")
                    if ch.message_encoding != MESSAGE_ENCODING:
                        foxglove += 1
                        continue  # Foxglove's view of the same samples: not wire bytes
                    count += 1
                    yield Recorded(
                        key=ch.topic,
                        payload=bytes(record.data),
                        log_ns=record.log_time,
                        publish_ns=record.publish_time,
                        kind=ch.metadata.get("kind", KIND_SAMPLE),
                        type=ch.metadata.get("type") or None,
                    )
            if count == 0 and foxglove:
                raise RecordingError(f"recording {path} holds Foxglove channels only (aisc record --format foxglove):"
                                     " replaying needs the wire bytes, recorded with --format both or wire")
        except RecordingError:
            raise
        except Exception as exc:  # a cut lands anywhere: mcap, struct, zstd and EOF errors
            if count == 0 and not channels:
                raise RecordingError(f"recording {path}: not a readable MCAP file ({type(exc).__name__}: {exc})") from None
            warnings.warn(
                RecordingTruncated(
                    f"recording {path} is cut short ({type(exc).__name__}: {exc or 'end of file'}):"
                    f" read the {count} messages before the cut"
                ),
                stacklevel=2,
            )
