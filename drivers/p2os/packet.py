"""P2OS/ARCOS packet framing: header FA FB, byte count, data, checksum; and a streaming parser.

A packet is ``FA FB <count> <data...> <chk_hi> <chk_lo>`` where count = len(data) + 2 (the
checksum's bytes). The checksum adds the data bytes as big-endian 16-bit pairs, masked to
16 bits, and XORs a leftover odd byte into the low byte; it is sent high byte first.

Client commands carry a command number, then optionally an argument: 0x3B and a
little-endian int16 for a positive (or zero) integer, 0x1B and the magnitude for a negative
one, or 0x2B, a length byte and the characters for a string.

:class:`PacketParser` takes bytes as they arrive and returns whole, checksum-verified
packets. A bad count or checksum drops only the first header byte and searches again, so a
good packet whose header lay inside a corrupted or truncated one is still found; every
rejection is counted.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

HEADER = b"\xfa\xfb"
MAX_COUNT = 200  # ARCOS packets hold at most 200 bytes after the count byte
MIN_COUNT = 3  # one data byte and the checksum

# Argument types: playerproject/player server/drivers/mixed/p2os/p2os.h (ARGINT, ARGNINT, ARGSTR).
ARG_INT = 0x3B  # positive (or zero) integer argument follows
ARG_NINT = 0x1B  # negative integer: its magnitude follows
ARG_STR = 0x2B  # string argument: length byte, then characters
INT16_MAX = 0x7FFF


class Cmd(IntEnum):
    """Client command numbers (ARCOS): playerproject/player server/drivers/mixed/p2os/p2os.h
    (``#define SYNC0 0`` .. ``VEL2 32``) and, for SETRV and HOSTBAUD, reedhedges/AriaCoda
    include/Aria/ArCommands.h."""

    SYNC0 = 0
    PULSE = 0  # same number as SYNC0: after the handshake a 0 is the keep-alive
    SYNC1 = 1
    OPEN = 1
    SYNC2 = 2
    CLOSE = 2
    ENABLE = 4
    SETV = 6  # maximum translational velocity [mm/s]
    SETO = 7  # reset the odometry to (0, 0, 0)
    SETRV = 10  # maximum rotational velocity [deg/s]
    VEL = 11  # translational velocity [mm/s]
    RVEL = 21  # rotational velocity [deg/s], + = counter-clockwise
    SONAR = 28  # 1 = sonars on, 0 = off
    STOP = 29
    VEL2 = 32  # independent wheel velocities: left int8 high byte, right int8 low byte
    HOSTBAUD = 50  # 0 = 9600, 1 = 19200, 2 = 38400, 3 = 57600, 4 = 115200


HOSTBAUD_RATES = (9600, 19200, 38400, 57600, 115200)  # ArCommands.h HOSTBAUD: 0=9600 .. 4=115200
VEL2_UNIT_MMPS = 20  # one VEL2 step is 20 mm/s per wheel (Vel2Divisor 20 in Player's robot_params.cc)


def checksum(data: bytes | bytearray | memoryview) -> int:
    """The P2OS checksum of a packet's data bytes (count and header excluded): big-endian
    16-bit words summed, an odd last byte XORed in (playerproject/player
    server/drivers/mixed/p2os/packet.cc, ``P2OSPacket::CalcChkSum``)."""
    c = 0
    n = len(data)
    for i in range(0, n - 1, 2):
        c = (c + ((data[i] << 8) | data[i + 1])) & 0xFFFF
    if n % 2:
        c ^= data[n - 1]
    return c


def frame(data: bytes | bytearray) -> bytes:
    """Wrap data bytes into a whole packet: header, count, data, checksum high byte first."""
    n = len(data) + 2
    if not MIN_COUNT <= n <= MAX_COUNT:
        raise ValueError(f"P2OS packet: {len(data)} data bytes, must be 1..{MAX_COUNT - 2}")
    c = checksum(data)
    return HEADER + bytes([n]) + bytes(data) + bytes([c >> 8, c & 0xFF])


def encode_command(cmd: int, arg: int | str | bytes | None = None) -> bytes:
    """A client command packet: no argument, an int16 argument, or a string argument."""
    if not 0 <= int(cmd) <= 255:
        raise ValueError(f"P2OS command number {cmd}: must be 0..255")
    data = bytearray([int(cmd)])
    if arg is None:
        pass
    elif isinstance(arg, (str, bytes)):
        raw = arg.encode("ascii") if isinstance(arg, str) else arg
        if len(raw) > MAX_COUNT - 6:
            raise ValueError(f"P2OS string argument of {len(raw)} bytes is too long")
        data += bytes([ARG_STR, len(raw)]) + raw
    else:
        v = int(arg)
        if abs(v) > INT16_MAX:
            raise ValueError(f"P2OS integer argument {v}: magnitude must be <= {INT16_MAX}")
        mag = abs(v)
        data += bytes([ARG_INT if v >= 0 else ARG_NINT, mag & 0xFF, mag >> 8])
    return frame(data)


@dataclass(frozen=True)
class Command:
    """A decoded client command: number, argument type (0 = none) and value."""

    cmd: int
    arg_type: int = 0
    value: int = 0
    text: bytes = b""

    @property
    def raw16(self) -> int:
        """The integer argument as the unsigned 16 bits it stands for (VEL2 packs two bytes)."""
        return self.value & 0xFFFF


class CommandError(ValueError):
    """A well-framed packet whose contents are not a valid command."""


def decode_command(data: bytes) -> Command:
    """The command in a packet's data bytes (the robot side's view)."""
    if not data:
        raise CommandError("empty command packet")
    cmd = data[0]
    if len(data) == 1:
        return Command(cmd)
    t = data[1]
    if t in (ARG_INT, ARG_NINT):
        if len(data) != 4:
            raise CommandError(f"command {cmd}: integer argument needs 2 bytes, got {len(data) - 2}")
        mag = data[2] | (data[3] << 8)
        return Command(cmd, t, mag if t == ARG_INT else -mag)
    if t == ARG_STR:
        if len(data) < 3 or len(data) != 3 + data[2]:
            raise CommandError(f"command {cmd}: string argument length does not match the packet")
        return Command(cmd, t, 0, bytes(data[3:]))
    raise CommandError(f"command {cmd}: unknown argument type {t:#04x}")


@dataclass
class ParserStats:
    """What a parser has accepted and refused."""

    packets: int = 0  # good packets returned
    bad_checksum: int = 0  # whole packets whose checksum did not match
    bad_count: int = 0  # headers followed by an impossible count byte
    skipped_bytes: int = 0  # bytes dropped while searching for a header

    @property
    def rejected(self) -> int:
        """Packets refused: bad checksum (corrupted or truncated) or bad count."""
        return self.bad_checksum + self.bad_count


class PacketParser:
    """Streams bytes in, whole verified packets' data out; resynchronises after bad bytes."""

    def __init__(self) -> None:
        self._buf = bytearray()
        self.stats = ParserStats()

    def feed(self, chunk: bytes | bytearray) -> list[bytes]:
        """Add received bytes; return the data of every packet completed by them, in order."""
        buf = self._buf
        buf += chunk
        out: list[bytes] = []
        st = self.stats
        while True:
            start = buf.find(HEADER)
            if start < 0:
                # Keep a trailing FA: it may be the first half of the next header.
                keep = 1 if buf[-1:] == HEADER[:1] else 0
                st.skipped_bytes += len(buf) - keep
                del buf[: len(buf) - keep]
                return out
            if start:
                st.skipped_bytes += start
                del buf[:start]
            if len(buf) < 3:
                return out
            n = buf[2]
            if not MIN_COUNT <= n <= MAX_COUNT:
                st.bad_count += 1
                st.skipped_bytes += 1
                del buf[:1]  # search again from the byte after this header's first
                continue
            if len(buf) < 3 + n:
                return out  # wait for the rest
            data = bytes(buf[3: 3 + n - 2])
            got = (buf[1 + n] << 8) | buf[2 + n]
            if got != checksum(data):
                st.bad_checksum += 1
                st.skipped_bytes += 1
                del buf[:1]
                continue
            del buf[: 3 + n]
            st.packets += 1
            out.append(data)

    @property
    def pending(self) -> int:
        """Bytes held while waiting for the rest of a packet."""
        return len(self._buf)

    def reset(self) -> None:
        """Drop whatever partial packet is held (e.g. after a port reopen)."""
        self._buf.clear()
