"""Host radio protocol: CRC, COBS, encoder, stream decoder, vectors and fault injection."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_bridge import radio
from firmware_bridge.cobs import CobsDecodeError, cobs_decode, cobs_encode
from firmware_bridge.crc import crc16_ccitt_false, crc32_iso_hdlc

# --- Shared helpers (also used by test_firmware_decoder.py) ---------------------

VECTORS = Path(__file__).resolve().parent.parent / "firmware_bridge" / "data" / "radio_vectors.txt"


@dataclass(frozen=True)
class Vector:
    kind: str  # "ok" or "bad"
    wire: bytes
    seq: int = 0
    flags: int = 0
    wheels: tuple[int, ...] = ()
    reason: str = ""


def load_vectors() -> list[Vector]:
    vectors = []
    for line in VECTORS.read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        kind, wire_hex, *rest = line.split()
        wire = bytes.fromhex(wire_hex)
        if kind == "ok":
            fields = dict(item.split("=", 1) for item in rest)
            vectors.append(
                Vector(
                    kind,
                    wire,
                    seq=int(fields["seq"]),
                    flags=int(fields["flags"], 16),
                    wheels=tuple(int(v) for v in fields["wheels"].split(",")),
                )
            )
        elif kind == "bad":
            vectors.append(Vector(kind, wire, reason=rest[0]))
        else:
            raise ValueError(f"unknown vector kind {kind!r} in {VECTORS}")
    return vectors


wheel_values = st.integers(radio.WHEEL_MIN, radio.WHEEL_MAX)
wheel_arrays = st.lists(wheel_values, min_size=10, max_size=10).map(
    lambda v: np.array(v, dtype=np.int64).reshape(5, 2)
)


@st.composite
def packet_streams(draw: st.DrawFn, max_packets: int = 6) -> tuple[bytes, list[radio.RadioPacket]]:
    """A stream of back-to-back packets with distinct seq, and the packets it carries."""
    n = draw(st.integers(1, max_packets))
    first_seq = draw(st.integers(0, 65535))
    stream = b""
    packets = []
    for i in range(n):
        wheels = draw(wheel_arrays)
        flags = draw(st.sampled_from([0, radio.FLAG_STOP_ALL]))
        seq = (first_seq + i) % 65536
        stream += radio.encode(wheels, seq, flags)
        packets.append(radio.RadioPacket(seq, flags, wheels.astype(np.int16)))
    return stream, packets


def chunked(data: bytes, cuts: list[int]) -> list[bytes]:
    """``data`` split at the given cut points (any order, duplicates allowed)."""
    points = sorted({min(max(c, 0), len(data)) for c in cuts})
    bounds = [0, *points, len(data)]
    return [data[a:b] for a, b in zip(bounds, bounds[1:], strict=False)]


# --- CRC ------------------------------------------------------------------


def test_crc16_ccitt_false_check_value() -> None:
    # The catalogue's check value; other "CCITT" variants give other values.
    assert crc16_ccitt_false(b"123456789") == 0x29B1
    assert crc16_ccitt_false(b"123456789", crc=0x0000) == 0x31C3  # CRC-16/XMODEM
    assert crc16_ccitt_false(b"") == 0xFFFF


def test_crc16_incremental_equals_whole() -> None:
    data = bytes(range(200))
    assert crc16_ccitt_false(data[120:], crc16_ccitt_false(data[:120])) == crc16_ccitt_false(data)


def test_crc32_iso_hdlc_check_value() -> None:
    assert crc32_iso_hdlc(b"123456789") == 0xCBF43926


# --- COBS -----------------------------------------------------------------


@given(st.binary(max_size=800))
def test_cobs_round_trip_has_no_zero(data: bytes) -> None:
    # Tried: arbitrary bytes including runs longer than 254 and many zeros.
    encoded = cobs_encode(data)
    assert 0 not in encoded
    assert len(encoded) == len(data) + 1 + len(data) // 254
    assert cobs_decode(encoded) == data


@pytest.mark.parametrize(
    "bad",
    [b"", b"\x05\x01\x02", b"\x02\x00", b"\x03\x11\x00\x22", b"\x00"],
    ids=["empty", "code-past-end", "zero-after-code", "zero-inside-run", "zero-code"],
)
def test_cobs_decode_rejects_invalid(bad: bytes) -> None:
    with pytest.raises(CobsDecodeError):
        cobs_decode(bad)


# --- Encoder --------------------------------------------------------------


@given(wheel_arrays, st.integers(0, 1 << 40), st.sampled_from([0, radio.FLAG_STOP_ALL]))
def test_encode_decode_round_trip_all_ranges(wheels: np.ndarray, seq: int, flags: int) -> None:
    # Tried: every wheel value in [-32767, 32767], seq far beyond 16 bits, both flag values.
    wire = radio.encode(wheels, seq, flags)
    assert len(wire) == radio.WIRE_LEN <= radio.NRF24_PAYLOAD
    assert wire[0] == 0 and wire[-1] == 0 and 0 not in wire[1:-1]
    (packet,) = radio.Decoder().feed(wire)
    assert packet.seq == seq % 65536
    assert packet.flags == flags
    assert np.array_equal(packet.wheels, wheels)
    for robot in range(5):
        expected = (0, 0) if flags else (int(wheels[robot, 0]), int(wheels[robot, 1]))
        assert packet.robot(robot) == expected


def test_encode_rounds_floats_to_nearest() -> None:
    wheels = np.array([[0.4, -0.6], [1.5, 2.5], [-1.5, 100.49], [0, 0], [0, 0]])
    (packet,) = radio.Decoder().feed(radio.encode(wheels, 1))
    assert packet.wheels.tolist() == [[0, -1], [2, 2], [-2, 100], [0, 0], [0, 0]]


@pytest.mark.parametrize(
    "wheels, seq, flags, message",
    [
        (np.zeros((4, 2)), 0, 0, "shape"),
        (np.zeros((5, 2, 1)), 0, 0, "shape"),
        (np.full((5, 2), np.nan), 0, 0, "finite"),
        (np.full((5, 2), np.inf), 0, 0, "finite"),
        (np.full((5, 2), 32768), 0, 0, "lie in"),
        (np.full((5, 2), -32768), 0, 0, "lie in"),
        (np.full((5, 2), 40000.0), 0, 0, "lie in"),
        (np.array([["a", "b"]] * 5), 0, 0, "numbers"),
        (np.zeros((5, 2)), -1, 0, "seq"),
        (np.zeros((5, 2)), 1.5, 0, "seq"),
        (np.zeros((5, 2)), 0, 0x02, "flags"),
        (np.zeros((5, 2)), 0, -1, "flags"),
    ],
)
def test_encode_refuses_bad_input(wheels: np.ndarray, seq: int, flags: int, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        radio.encode(wheels, seq, flags)


def test_encode_stop_sets_stop_all_and_zero_wheels() -> None:
    (packet,) = radio.Decoder().feed(radio.encode_stop(9))
    assert packet.stop_all and packet.seq == 9 and not packet.wheels.any()


def test_robot_id_out_of_range() -> None:
    (packet,) = radio.Decoder().feed(radio.encode(np.zeros((5, 2)), 0))
    with pytest.raises(ValueError, match="robot id"):
        packet.robot(5)


# --- Test vectors -----------------------------------------------------------


def test_vectors_python_side() -> None:
    vectors = load_vectors()
    assert sum(v.kind == "ok" for v in vectors) >= 5 and sum(v.kind == "bad" for v in vectors) >= 5
    for v in vectors:
        decoder = radio.Decoder()
        packets = decoder.feed(v.wire)
        if v.kind == "ok":
            wheels = np.array(v.wheels).reshape(5, 2)
            assert packets == [radio.RadioPacket(v.seq, v.flags, wheels.astype(np.int16))], v
            assert radio.encode(wheels, v.seq, v.flags) == v.wire, v
        else:
            assert packets == [] and decoder.frames_bad == 1, v


# --- Stream decoding and fault injection -------------------------------------


@given(packet_streams(), st.lists(st.integers(0, 200), max_size=12))
def test_any_chunking_gives_the_same_packets(
    stream_and_packets: tuple[bytes, list[radio.RadioPacket]], cuts: list[int]
) -> None:
    # Tried: the stream split at arbitrary points, including inside delimiters and empty chunks.
    stream, packets = stream_and_packets
    decoder = radio.Decoder()
    got = [p for chunk in chunked(stream, cuts) for p in decoder.feed(chunk)]
    assert got == packets
    assert decoder.frames_bad == 0


def _spans(n: int) -> list[range]:
    return [range(i * radio.WIRE_LEN, (i + 1) * radio.WIRE_LEN) for i in range(n)]


def _check_accepted(
    got: list[radio.RadioPacket], packets: list[radio.RadioPacket], touched: set[int]
) -> None:
    # No corrupted packet accepted: everything decoded is a packet that was sent, in order.
    sent = iter(packets)
    for p in got:
        assert any(p == q for q in sent), f"accepted a packet that was never sent: {p}"
    # Resynchronised within one packet: every packet whose own bytes are intact got through.
    for i, p in enumerate(packets):
        if i not in touched:
            assert p in got, f"intact packet {i} lost"


@given(packet_streams(max_packets=8), st.lists(st.integers(0, 10**6), min_size=1, max_size=3))
def test_bit_flips_never_accepted_and_resync(
    stream_and_packets: tuple[bytes, list[radio.RadioPacket]], flips: list[int]
) -> None:
    # Tried: 1 to 3 single-bit flips anywhere in the stream (delimiters, COBS codes, payload, CRC).
    stream, packets = stream_and_packets
    noisy = bytearray(stream)
    touched = set()
    for f in flips:
        pos = (f // 8) % len(stream)
        noisy[pos] ^= 1 << (f % 8)
        touched.add(pos // radio.WIRE_LEN)
    got = radio.Decoder().feed(bytes(noisy))
    _check_accepted(got, packets, touched)


@given(
    packet_streams(max_packets=8),
    st.lists(st.tuples(st.integers(0, 10**6), st.binary(min_size=0, max_size=4)), max_size=3),
    st.lists(st.integers(0, 10**6), max_size=3),
)
def test_dropped_and_inserted_bytes(
    stream_and_packets: tuple[bytes, list[radio.RadioPacket]],
    inserts: list[tuple[int, bytes]],
    drops: list[int],
) -> None:
    # Tried: bytes dropped at random places and random bytes (zeros included) inserted.
    stream, packets = stream_and_packets
    n = len(stream)
    dropped = {d % n for d in drops}
    inserted: dict[int, bytes] = {}
    for pos, junk in inserts:
        inserted[pos % (n + 1)] = inserted.get(pos % (n + 1), b"") + junk
    out = bytearray()
    touched = {d // radio.WIRE_LEN for d in dropped}
    for i in range(n + 1):
        if inserted.get(i):
            out += inserted[i]
            # Junk between two packets' delimiters harms neither; count both sides anyway.
            touched.update({i // radio.WIRE_LEN, (i - 1) // radio.WIRE_LEN})
        if i < n and i not in dropped:
            out.append(stream[i])
    got = radio.Decoder().feed(bytes(out))
    _check_accepted(got, packets, touched)


@settings(max_examples=100)
@given(st.binary(min_size=0, max_size=300), packet_streams(max_packets=2))
def test_noise_then_packets_resync(noise: bytes, stream_and_packets: tuple) -> None:
    # Tried: arbitrary line noise (a receiver switched on mid-stream) before clean packets.
    stream, packets = stream_and_packets
    decoder = radio.Decoder()
    decoder.feed(noise)
    assert decoder.feed(stream) == packets


def test_long_garbage_is_bounded_and_rejected() -> None:
    # Tried: 10 kB without a zero byte; the buffer must not grow and the frame is rejected.
    decoder = radio.Decoder()
    assert decoder.feed(b"\x07" * 10_000) == []
    assert len(decoder._buf) <= radio.COBS_LEN
    assert decoder.feed(b"\x00") == [] and decoder.frames_bad == 1
    assert len(decoder.feed(radio.encode_stop(3))) == 1
