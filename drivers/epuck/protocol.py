"""The e-puck's serial protocol (BTcom / SerCom): ASCII lines and the binary fast path.

115200 8N1 (Bluetooth RFCOMM channel 1 on a real robot). ASCII: one line per command, the
reply starts with the command's letter in lower case:

    D,l,r  wheel speeds [steps/s], +-1000     -> d
    N      proximity ps0..ps7 [raw]           -> n,p0,...,p7
    E      wheel speeds                       -> e,l,r
    Q      step counters                      -> q,l,r
    S      stop the motors                    -> s
    V      firmware version                   -> v,<text>
    other                                     -> z,Command not found

Binary: a command byte is minus its letter (-ord('N') = 0xB2 as a byte), commands are chained
and the chain ends with 0x00; numbers are int16 little-endian. -'D' takes l, r (4 bytes)
and answers nothing; -'N' answers 16 bytes (8 readings), -'E' and -'Q' 4 bytes, -'I' the
image: mode (1 = RGB565), width, height, then width x height pixels of 2 bytes, high byte
first (RRRRRGGG GGGBBBBB), row by row.

Source: gctronic/e-puck-library program/BTcom/BTcom.c: ``e_init_uart1()`` "115200"; the
binary branch ``if (c<0)`` dispatching on ``-c`` until a 0, its answers sent once the chain
ends; case 'D' reading two little-endian int16; case 'E' answering the commanded
``speedl``/``speedr``; case 'Q' answering ``e_get_steps_left/right()``; the ASCII branch
``else if (c>0)`` upper-casing the letter; the camera defaults (RGB_565_MODE, 40 x 40).
"""

from __future__ import annotations

import math
import struct

import numpy as np

BAUD = 115200
MAX_STEPS_PER_S = 1000
STEPS_PER_REV = 1000  # 0.00628 rad of wheel a step
STEP_RAD = 2.0 * math.pi / STEPS_PER_REV
PROX_COUNT = 8
IMAGE_MODE_RGB565 = 1
DEFAULT_IMAGE_PX = (40, 40)  # width, height
VERSION_TEXT = "Version 1.2.2 August 2008 GCtronic (ais-robotics emulation)"
WELCOME = "\x0c\x07 WELCOME to the SerCom protocol on e-Puck\r\n the EPFL education robot type \"H\" for help\r\n"
NOT_FOUND = "z,Command not found"

# Binary commands: argument bytes and reply bytes (-1: the image, sized by its header).
BIN_ARGS = {"D": 4, "N": 0, "E": 0, "Q": 0, "I": 0, "S": 0}
BIN_REPLY = {"D": 0, "N": 2 * PROX_COUNT, "E": 4, "Q": 4, "I": -1, "S": 0}


def bin_byte(letter: str) -> int:
    """The binary command byte of a letter: -ord(letter) as an unsigned byte."""
    return (-ord(letter)) & 0xFF


def bin_letter(byte: int) -> str:
    """The letter of a binary command byte (0x80..0xFF)."""
    return chr((-(byte - 256)) & 0x7F) if byte >= 0x80 else chr(byte)


def encode_chain(*commands: tuple[str, tuple[int, ...]]) -> bytes:
    """A chain of binary commands ending in 0x00, e.g. ``encode_chain(('D', (100, -100)), ('N', ()))``."""
    out = bytearray()
    for letter, args in commands:
        if letter not in BIN_ARGS:
            raise ValueError(f"e-puck binary command {letter!r}: known are {', '.join(BIN_ARGS)}")
        if 2 * len(args) != BIN_ARGS[letter]:
            raise ValueError(f"e-puck binary -{letter}: takes {BIN_ARGS[letter] // 2} int16 arguments, got {len(args)}")
        out.append(bin_byte(letter))
        out += struct.pack(f"<{len(args)}h", *args)
    out.append(0)
    return bytes(out)


def clamp_steps(v: float) -> int:
    """A wheel speed in steps/s, rounded and bounded to +-1000."""
    return int(max(-MAX_STEPS_PER_S, min(MAX_STEPS_PER_S, round(v))))


def wheel_steps(v_mps: float, w_radps: float, *, wheel_radius_m: float, axle_m: float) -> tuple[int, int]:
    """(left, right) wheel speeds [steps/s] for a body velocity, each bounded to +-1000."""
    per_step = STEP_RAD * wheel_radius_m  # [m] of rim per step
    left = (v_mps - 0.5 * w_radps * axle_m) / per_step
    right = (v_mps + 0.5 * w_radps * axle_m) / per_step
    return clamp_steps(left), clamp_steps(right)


def body_velocity(left: float, right: float, *, wheel_radius_m: float, axle_m: float) -> tuple[float, float]:
    """(v [m/s], w [rad/s]) of wheel speeds in steps/s."""
    per_step = STEP_RAD * wheel_radius_m
    return 0.5 * (left + right) * per_step, (right - left) * per_step / axle_m


def parse_ascii(line: str) -> tuple[str, list[int]]:
    """An ASCII command line: its upper-case letter and integer arguments (ValueError if not)."""
    parts = line.strip().split(",")
    letter = parts[0].strip().upper()
    if len(letter) != 1:
        raise ValueError(f"e-puck command {line.strip()!r}: expected one letter")
    try:
        args = [int(p) for p in parts[1:]]
    except ValueError:
        raise ValueError(f"e-puck command {line.strip()!r}: arguments must be integers") from None
    return letter, args


def parse_reply(line: str, letter: str, count: int) -> list[int]:
    """The integers of a reply line ``<letter>,a,b,...`` (ValueError naming what is wrong)."""
    parts = line.strip().split(",")
    if parts[0] != letter.lower():
        raise ValueError(f"e-puck reply {line.strip()!r}: expected '{letter.lower()},...'")
    if len(parts) - 1 != count:
        raise ValueError(f"e-puck reply {line.strip()!r}: expected {count} values")
    return [int(p) for p in parts[1:]]


def rgb_to_565(img: np.ndarray) -> bytes:
    """An (H, W, 3) uint8 RGB image as RGB565 pixels, high byte first, row by row."""
    r = img[..., 0].astype(np.uint16) >> 3
    g = img[..., 1].astype(np.uint16) >> 2
    b = img[..., 2].astype(np.uint16) >> 3
    return ((r << 11) | (g << 5) | b).astype(">u2").tobytes()


def rgb_from_565(raw: bytes, width: int, height: int) -> np.ndarray:
    """RGB565 pixels (high byte first) as an (H, W, 3) uint8 RGB image, channels scaled to 0-255."""
    if len(raw) != 2 * width * height:
        raise ValueError(f"e-puck image: {len(raw)} bytes for {width} x {height} RGB565 pixels")
    p = np.frombuffer(raw, dtype=">u2").reshape(height, width).astype(np.uint16)
    out = np.empty((height, width, 3), np.uint8)
    r, g, b = p >> 11, (p >> 5) & 0x3F, p & 0x1F
    out[..., 0] = (r << 3) | (r >> 2)  # replicate the top bits so 31 maps to 255
    out[..., 1] = (g << 2) | (g >> 4)
    out[..., 2] = (b << 3) | (b >> 2)
    return out


def image_header(width: int, height: int) -> bytes:
    """The -'I' reply's header: mode, width, height."""
    if not (0 < width < 256 and 0 < height < 256):
        raise ValueError(f"e-puck image {width} x {height}: each side must be 1..255 px")
    return bytes([IMAGE_MODE_RGB565, width, height])
