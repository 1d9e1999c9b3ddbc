"""P2OS framing: checksum vectors (Player's packet.cc CalcChkSum, worked by hand), command encoding, and the streaming parser
resynchronising after corrupted, truncated and garbage bytes."""

from __future__ import annotations

import pytest

from ais.drivers.p2os.packet import (
    ARG_INT,
    ARG_NINT,
    ARG_STR,
    Cmd,
    CommandError,
    PacketParser,
    checksum,
    decode_command,
    encode_command,
    frame,
)

VECTORS = [  # header FA FB, count, data, checksum high byte first (p2os packet.cc)
    ((Cmd.SYNC0, None), "FA FB 03 00 00 00"),
    ((Cmd.SYNC1, None), "FA FB 03 01 00 01"),
    ((Cmd.SYNC2, None), "FA FB 03 02 00 02"),
    ((Cmd.ENABLE, 1), "FA FB 06 04 3B 01 00 05 3B"),
    ((Cmd.VEL, 200), "FA FB 06 0B 3B C8 00 D3 3B"),
    ((Cmd.RVEL, -30), "FA FB 06 15 1B 1E 00 33 1B"),
]


@pytest.mark.parametrize(("cmd", "hexbytes"), VECTORS)
def test_facts_vectors_encode_exactly(cmd: tuple[int, int | None], hexbytes: str) -> None:
    assert encode_command(*cmd) == bytes.fromhex(hexbytes)


@pytest.mark.parametrize(("cmd", "hexbytes"), VECTORS)
def test_facts_vectors_parse_back(cmd: tuple[int, int | None], hexbytes: str) -> None:
    p = PacketParser()
    (data,) = p.feed(bytes.fromhex(hexbytes))
    c = decode_command(data)
    assert (c.cmd, c.value) == (cmd[0], cmd[1] or 0)
    assert p.stats.rejected == 0 and p.pending == 0


def test_checksum_pairs_big_endian_and_xors_an_odd_byte() -> None:
    assert checksum(bytes([0x12, 0x34, 0x56, 0x78])) == 0x12 * 256 + 0x34 + 0x56 * 256 + 0x78
    assert checksum(bytes([0x12, 0x34, 0x56])) == (0x1234 ^ 0x56)
    assert checksum(bytes([0xFF, 0xFF, 0xFF, 0xFF])) == 0xFFFE  # masked to 16 bits


def test_argument_types_and_limits() -> None:
    assert encode_command(Cmd.VEL, 0)[4] == ARG_INT
    assert encode_command(Cmd.VEL, -1)[4] == ARG_NINT
    s = encode_command(Cmd.SETV, "ab")
    assert s[4:7] == bytes([ARG_STR, 2]) + b"a" and s[2] == len(s) - 3
    assert decode_command(s[3:-2]).text == b"ab"
    for bad in (32768, -32768):
        with pytest.raises(ValueError, match="magnitude"):
            encode_command(Cmd.VEL, bad)
    with pytest.raises(CommandError, match="argument type"):
        decode_command(bytes([Cmd.VEL, 0x99, 0, 0]))
    with pytest.raises(CommandError, match="2 bytes"):
        decode_command(bytes([Cmd.VEL, ARG_INT, 1]))


def test_parser_takes_bytes_one_at_a_time() -> None:
    stream = b"".join(bytes.fromhex(h) for _, h in VECTORS)
    p = PacketParser()
    got = []
    for b in stream:
        got += p.feed(bytes([b]))
    assert [decode_command(d).cmd for d in got] == [c[0] for c, _ in VECTORS]


def test_corrupted_packet_rejected_counted_and_next_packet_found() -> None:
    vel = bytearray(encode_command(Cmd.VEL, 200))
    vel[5] ^= 0x40  # one bit of the speed flipped on the line
    p = PacketParser()
    got = p.feed(bytes(vel) + encode_command(Cmd.RVEL, -30))
    assert [decode_command(d).value for d in got] == [-30]
    assert p.stats.bad_checksum == 1 and p.stats.rejected == 1


def test_truncated_packet_rejected_and_the_packet_inside_it_recovered() -> None:
    vel = encode_command(Cmd.VEL, 200)
    # The line dropped the last three bytes of VEL; the next packet follows at once.
    p = PacketParser()
    got = p.feed(vel[:-3] + encode_command(Cmd.ENABLE, 1) + encode_command(Cmd.RVEL, -30))
    assert [decode_command(d).cmd for d in got] == [Cmd.ENABLE, Cmd.RVEL]
    assert p.stats.rejected == 1 and p.stats.packets == 2


def test_garbage_and_impossible_counts_are_skipped() -> None:
    p = PacketParser()
    got = p.feed(b"\x00\x13\xfa\xfa\xfb\x01junk\xfa\xfb\xff" + encode_command(Cmd.STOP) + b"\xfa")
    assert [decode_command(d).cmd for d in got] == [Cmd.STOP]
    assert p.stats.bad_count == 2  # counts 1 and 255 cannot be
    assert p.pending == 1  # a trailing FA may begin the next header
    assert p.feed(b"\xfb\x03\x00\x00\x00") == [b"\x00"]


def test_frame_refuses_empty_and_oversized_data() -> None:
    with pytest.raises(ValueError):
        frame(b"")
    with pytest.raises(ValueError):
        frame(bytes(199))
    assert len(frame(bytes(198))) == 203
