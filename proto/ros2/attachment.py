"""The attachment of every rmw_zenoh put: sequence number, source timestamp, source GID.

Layout (ros2/rmw_zenoh docs/design.md "Publishers" at 2feea92b2e423b74ae2a4c0171c56ac851db45af;
rmw_zenoh_cpp/src/detail/attachment_helpers.cpp at 534747dca92adf15e1b1b975123037ca278db5ba,
which writes it with zenoh-cpp's ext::Serializer): 8 bytes int64 little-endian sequence
number, 8 bytes int64 little-endian time in ns since the UNIX epoch, 1 byte the GID's length
(16, the serializer's LEB128 length prefix), the 16 GID bytes: 33 bytes in all.
Jazzy's rmw_zenoh_cpp uses this positional layout since 0.2.4 (ros2/rmw_zenoh#605); 0.2.3
and earlier wrote a key/value form with the field names, which this does not read.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from ais.proto.ros2.names import GID_BYTES

_HEAD = struct.Struct("<qqB")
ATTACHMENT_BYTES = _HEAD.size + GID_BYTES  # 33


class AttachmentError(ValueError):
    """An attachment that is not rmw_zenoh's (its length or GID length is wrong)."""


@dataclass(frozen=True, slots=True)
class Attachment:
    """One put's attachment: publisher sequence number (from 1), time [ns since epoch], GID."""

    sequence_number: int
    source_timestamp_ns: int
    source_gid: bytes

    def encode(self) -> bytes:
        """The 33 wire bytes."""
        if len(self.source_gid) != GID_BYTES:
            raise AttachmentError(f"source GID of {len(self.source_gid)} bytes: rmw_zenoh's is {GID_BYTES}")
        return _HEAD.pack(self.sequence_number, self.source_timestamp_ns, GID_BYTES) + bytes(self.source_gid)

    @classmethod
    def decode(cls, raw: bytes | None) -> "Attachment":
        """Parse wire bytes; AttachmentError naming what is wrong."""
        if raw is None:
            raise AttachmentError("no attachment (rmw_zenoh puts always carry one)")
        if len(raw) != ATTACHMENT_BYTES:
            raise AttachmentError(f"attachment of {len(raw)} bytes, expected {ATTACHMENT_BYTES}"
                                  " (int64 sequence number, int64 timestamp, 1-byte GID length, 16-byte GID)")
        seq, ts, n = _HEAD.unpack_from(raw)
        if n != GID_BYTES:
            raise AttachmentError(f"attachment GID length {n}, expected {GID_BYTES}")
        return cls(seq, ts, bytes(raw[_HEAD.size:]))
