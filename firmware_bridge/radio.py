"""Host side of the team radio protocol (byte by byte in docs/radio.md).

One packet per vision frame carries the five robots' left/right wheel
velocities (int16 mm/s), a 16-bit sequence number and flags, protected by a
CRC-16/CCITT-FALSE, COBS-encoded and framed by a zero byte on each side:

    raw (26 B) = version(1) | seq u16 LE | flags u8 | 10 x int16 LE | crc16 LE
    on the wire (29 B) = 0x00 | COBS(raw) (27 B) | 0x00

29 bytes fit one nRF24 payload (32). The names ``encode``, ``Decoder``,
``RadioPacket.seq/.flags/.wheels`` and ``FLAG_STOP_ALL`` are stable: outside
tools rely on them.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from firmware_bridge.cobs import CobsDecodeError, cobs_decode, cobs_encode
from firmware_bridge.crc import crc16_ccitt_false

VERSION = 1
ROBOTS = 5
FLAG_STOP_ALL = 0x01
KNOWN_FLAGS = FLAG_STOP_ALL
WHEEL_MIN = -32767  # -32768 is never sent, so the range is symmetric
WHEEL_MAX = 32767
SEQ_MODULO = 1 << 16
RAW_LEN = 26
COBS_LEN = RAW_LEN + 1  # one overhead byte: the raw packet is shorter than 254
WIRE_LEN = COBS_LEN + 2  # leading and trailing zero delimiters
NRF24_PAYLOAD = 32

_BODY = struct.Struct("<BHB10h")  # version, seq, flags, wheels
_CRC = struct.Struct("<H")

assert _BODY.size + _CRC.size == RAW_LEN
assert WIRE_LEN <= NRF24_PAYLOAD


@dataclass(frozen=True, eq=False)
class RadioPacket:
    """One decoded packet; ``wheels`` is a read-only (5, 2) int16 array, mm/s."""

    seq: int
    flags: int
    wheels: NDArray[np.int16] = field(repr=True)

    @property
    def stop_all(self) -> bool:
        return bool(self.flags & FLAG_STOP_ALL)

    def robot(self, robot_id: int) -> tuple[int, int]:
        """(left, right) that robot ``robot_id`` applies: zeros when STOP_ALL is set."""
        if not 0 <= robot_id < ROBOTS:
            raise ValueError(f"robot id must be 0..{ROBOTS - 1}, got {robot_id}")
        if self.stop_all:
            return (0, 0)
        return (int(self.wheels[robot_id, 0]), int(self.wheels[robot_id, 1]))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, RadioPacket):
            return NotImplemented
        return (
            self.seq == other.seq
            and self.flags == other.flags
            and bool(np.array_equal(self.wheels, other.wheels))
        )

    def __hash__(self) -> int:
        return hash((self.seq, self.flags, self.wheels.tobytes()))


def _wheel_ints(wheels: ArrayLike) -> NDArray[np.int64]:
    arr = np.asarray(wheels)
    if arr.shape != (ROBOTS, 2):
        raise ValueError(f"wheels must have shape ({ROBOTS}, 2), got {arr.shape}")
    if arr.dtype.kind in "iu":
        ints = arr.astype(np.int64)
    elif arr.dtype.kind == "f":
        if not np.all(np.isfinite(arr)):
            raise ValueError("wheel velocities must be finite (got NaN or inf)")
        ints = np.rint(arr).astype(np.int64)  # nearest mm/s, ties to even
    else:
        raise ValueError(f"wheel velocities must be numbers, got dtype {arr.dtype}")
    if ints.min() < WHEEL_MIN or ints.max() > WHEEL_MAX:
        # Refused, not clamped: a value this far out is a bug upstream, and the
        # frame loop answers an encoding error with a stop packet.
        raise ValueError(
            f"wheel velocities must lie in [{WHEEL_MIN}, {WHEEL_MAX}] mm/s, "
            f"got [{ints.min()}, {ints.max()}]"
        )
    return ints


def encode_raw(wheels: ArrayLike, seq: int, flags: int = 0) -> bytes:
    """The 26-byte raw packet (before COBS framing), CRC included."""
    if not isinstance(seq, int | np.integer) or seq < 0:
        raise ValueError(f"seq must be a non-negative integer, got {seq!r}")
    if not isinstance(flags, int | np.integer) or flags & ~KNOWN_FLAGS or flags < 0:
        raise ValueError(f"flags must be a combination of {KNOWN_FLAGS:#04x}, got {flags!r}")
    ints = _wheel_ints(wheels)
    body = _BODY.pack(VERSION, int(seq) % SEQ_MODULO, int(flags), *ints.reshape(-1).tolist())
    return body + _CRC.pack(crc16_ccitt_false(body))


def encode(wheels: ArrayLike, seq: int, flags: int = 0) -> bytes:
    """The 29 bytes to send for one frame.

    ``wheels`` is a (5, 2) array of mm/s (left, right per robot 0..4); floats are
    rounded to the nearest integer. ``seq`` is sent modulo 65536. ValueError for
    a wrong shape, NaN/inf, a value outside [-32767, 32767], or unknown flags.
    """
    return b"\x00" + cobs_encode(encode_raw(wheels, seq, flags)) + b"\x00"


def encode_stop(seq: int) -> bytes:
    """A STOP_ALL packet with zero wheel fields."""
    return encode(np.zeros((ROBOTS, 2), dtype=np.int16), seq, FLAG_STOP_ALL)


class RadioPacketError(ValueError):
    """A raw packet failed its length, version or CRC check."""


def parse_raw(raw: bytes) -> RadioPacket:
    """Check and unpack one raw (COBS-decoded) packet; RadioPacketError if it is bad."""
    if len(raw) != RAW_LEN:
        raise RadioPacketError(f"raw packet is {len(raw)} bytes, expected {RAW_LEN}")
    if raw[0] != VERSION:
        raise RadioPacketError(f"protocol version {raw[0]}, expected {VERSION}")
    (crc,) = _CRC.unpack_from(raw, RAW_LEN - 2)
    if crc16_ccitt_false(raw[: RAW_LEN - 2]) != crc:
        raise RadioPacketError("CRC-16/CCITT-FALSE mismatch")
    _, seq, flags, *w = _BODY.unpack_from(raw)
    wheels = np.array(w, dtype=np.int16).reshape(ROBOTS, 2)
    wheels.flags.writeable = False
    return RadioPacket(seq=seq, flags=flags, wheels=wheels)


class Decoder:
    """Stream decoder: ``feed`` any chunking of the byte stream, get whole valid packets.

    A zero byte ends a frame. A frame that is too long, not valid COBS, of the
    wrong length or version, or fails its CRC is counted in ``frames_bad`` and
    dropped; decoding resumes at the next zero, so after noise the first intact
    packet is accepted. Mirrors ``radio_decoder_push`` in the firmware exactly.
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self._overflow = False
        self.packets_ok = 0
        self.frames_bad = 0

    def feed(self, data: bytes) -> list[RadioPacket]:
        packets: list[RadioPacket] = []
        pieces = bytes(data).split(b"\x00")
        # Every piece but the last was ended by a zero.
        for piece in pieces[:-1]:
            self._append(piece)
            packet = self._end_frame()
            if packet is not None:
                packets.append(packet)
        self._append(pieces[-1])
        return packets

    def _append(self, piece: bytes) -> None:
        room = COBS_LEN - len(self._buf)
        if len(piece) > room:
            self._buf += piece[:room]
            self._overflow = True
        else:
            self._buf += piece

    def _end_frame(self) -> RadioPacket | None:
        frame, overflow = bytes(self._buf), self._overflow
        self._buf.clear()
        self._overflow = False
        if not frame and not overflow:
            return None  # empty frame between back-to-back packets
        try:
            if overflow:
                raise RadioPacketError("frame longer than a packet")
            packet = parse_raw(cobs_decode(frame))
        except (CobsDecodeError, RadioPacketError):
            self.frames_bad += 1
            return None
        self.packets_ok += 1
        return packet
