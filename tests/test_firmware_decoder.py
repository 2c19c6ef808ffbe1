"""Robot-side C decoder (firmware_bridge/firmware/radio_decoder.c) through cffi.

Held to the same test vectors as the host decoder, and required to agree with it
byte for byte on every stream hypothesis generates.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_radio import _check_accepted, chunked, load_vectors, packet_streams

from firmware_bridge import radio

FIRMWARE = Path(__file__).resolve().parent.parent / "firmware_bridge" / "firmware"


def test_compiled_module_imports() -> None:
    # First, so a missing or broken build fails with one clear message.
    try:
        from firmware_bridge.firmware import decoder  # noqa: F401
    except ImportError as err:
        pytest.fail(f"C decoder not importable: {err}")


from firmware_bridge.firmware.decoder import CDecoder, RobotReceiver, ffi, lib  # noqa: E402

REASON_CODES = {
    "crc": lib.RADIO_ERR_CRC,
    "version": lib.RADIO_ERR_VERSION,
    "length": lib.RADIO_ERR_LENGTH,
    "cobs": lib.RADIO_ERR_COBS,
    "too_long": lib.RADIO_ERR_TOO_LONG,
}


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
def test_decoder_compiles_alone_with_strict_warnings(tmp_path: Path) -> None:
    # The firmware file on its own, as a robot build would take it.
    cmd = [
        "gcc", "-std=c99", "-Wall", "-Wextra", "-Wconversion", "-Wpedantic", "-Werror",
        "-O2", "-c", str(FIRMWARE / "radio_decoder.c"), "-o", str(tmp_path / "radio_decoder.o"),
    ]  # fmt: skip
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr


def test_cdef_region_markers_required() -> None:
    from firmware_bridge.firmware.build_decoder import cdef_region

    assert "radio_decoder_push" in cdef_region((FIRMWARE / "radio_decoder.h").read_text())
    with pytest.raises(ValueError, match="cdef-begin"):
        cdef_region("int f(void);")


def test_header_constants_match_python() -> None:
    assert lib.RADIO_VERSION == radio.VERSION
    assert lib.RADIO_ROBOTS == radio.ROBOTS
    assert lib.RADIO_RAW_LEN == radio.RAW_LEN
    assert lib.RADIO_COBS_LEN == radio.COBS_LEN
    assert lib.RADIO_FLAG_STOP_ALL == radio.FLAG_STOP_ALL


def test_c_crc16_check_value() -> None:
    data = b"123456789"
    assert lib.radio_crc16_ccitt_false(data, len(data)) == 0x29B1
    assert lib.radio_crc16_ccitt_false(ffi.NULL, 5) == 0xFFFF


def test_vectors_c_side() -> None:
    for v in load_vectors():
        decoder = CDecoder()
        packets = decoder.feed(v.wire)
        if v.kind == "ok":
            wheels = np.array(v.wheels, dtype=np.int16).reshape(5, 2)
            assert packets == [radio.RadioPacket(v.seq, v.flags, wheels)], v
        else:
            assert packets == [] and decoder.frames_bad == 1, v
            assert decoder.results == [REASON_CODES[v.reason]], v


# --- Agreement with the host decoder -------------------------------------------


def _assert_agree(stream: bytes, cuts: list[int]) -> list[radio.RadioPacket]:
    py, c = radio.Decoder(), CDecoder()
    py_packets = [p for chunk in chunked(stream, cuts) for p in py.feed(chunk)]
    c_packets = [p for chunk in chunked(stream, cuts) for p in c.feed(chunk)]
    assert c_packets == py_packets
    assert (c.packets_ok, c.frames_bad) == (py.packets_ok, py.frames_bad)
    return c_packets


@given(st.binary(max_size=400), st.lists(st.integers(0, 400), max_size=6))
def test_agree_on_arbitrary_bytes(stream: bytes, cuts: list[int]) -> None:
    # Tried: arbitrary byte strings (mostly garbage frames of every length).
    _assert_agree(stream, cuts)


@st.composite
def mixed_streams(draw: st.DrawFn) -> bytes:
    """Valid packets, truncated packets, noise and stray zeros, interleaved."""
    parts = []
    for _ in range(draw(st.integers(1, 8))):
        stream, _ = draw(packet_streams(max_packets=2))
        kind = draw(st.sampled_from(["whole", "cut", "noise", "flip", "zeros"]))
        if kind == "whole":
            parts.append(stream)
        elif kind == "cut":
            parts.append(stream[: draw(st.integers(0, len(stream)))])
        elif kind == "noise":
            parts.append(draw(st.binary(max_size=40)))
        elif kind == "flip":
            noisy = bytearray(stream)
            noisy[draw(st.integers(0, len(noisy) - 1))] ^= 1 << draw(st.integers(0, 7))
            parts.append(bytes(noisy))
        else:
            parts.append(b"\x00" * draw(st.integers(1, 3)))
    return b"".join(parts)


@given(mixed_streams(), st.lists(st.integers(0, 400), max_size=6))
def test_agree_on_mixed_streams(stream: bytes, cuts: list[int]) -> None:
    # Tried: packets mixed with truncations, noise, single bit flips and stray delimiters.
    _assert_agree(stream, cuts)


@given(packet_streams(max_packets=8), st.lists(st.integers(0, 10**6), min_size=1, max_size=3))
def test_c_bit_flips_never_accepted_and_resync(
    stream_and_packets: tuple[bytes, list[radio.RadioPacket]], flips: list[int]
) -> None:
    # Tried: 1 to 3 single-bit flips anywhere in the stream, decoded by the firmware code.
    stream, packets = stream_and_packets
    noisy = bytearray(stream)
    touched = set()
    for f in flips:
        pos = (f // 8) % len(stream)
        noisy[pos] ^= 1 << (f % 8)
        touched.add(pos // radio.WIRE_LEN)
    _check_accepted(CDecoder().feed(bytes(noisy)), packets, touched)


# --- Memory safety: canaries -----------------------------------------------------

CANARY = 0xA5
GUARD = 32


@settings(max_examples=60)
@given(st.binary(min_size=1, max_size=60))
def test_cobs_decode_never_writes_past_capacity(block: bytes) -> None:
    # Tried: every output capacity 0..40 for arbitrary input blocks; bytes after the
    # capacity are a canary that must survive.
    for cap in range(41):
        out = ffi.new("uint8_t[]", cap + GUARD)
        ffi.memmove(out, bytes([CANARY]) * (cap + GUARD), cap + GUARD)
        out_len = ffi.new("size_t *")
        rc = lib.radio_cobs_decode(block, len(block), out, cap, out_len)
        assert bytes(ffi.buffer(out, cap + GUARD))[cap:] == bytes([CANARY]) * GUARD, cap
        if rc == 0:
            assert out_len[0] <= cap


@settings(max_examples=60)
@given(mixed_streams())
def test_robot_state_stays_inside_its_struct(stream: bytes) -> None:
    # Tried: long mixed streams into a radio_robot_t placed between two canary guards.
    size = ffi.sizeof("radio_robot_t")
    raw = ffi.new("uint8_t[]", size + 2 * GUARD)
    ffi.memmove(raw, bytes([CANARY]) * (size + 2 * GUARD), size + 2 * GUARD)
    robot = ffi.cast("radio_robot_t *", raw + GUARD)
    assert lib.radio_robot_init(robot, 2, 100) == 0
    for byte in stream * 3:
        lib.radio_robot_rx_byte(robot, byte)
    lib.radio_robot_tick(robot, 1000)
    memory = bytes(ffi.buffer(raw, size + 2 * GUARD))
    assert memory[:GUARD] == bytes([CANARY]) * GUARD
    assert memory[GUARD + size :] == bytes([CANARY]) * GUARD


def test_null_arguments_are_refused() -> None:
    out_len = ffi.new("size_t *")
    left, right = ffi.new("int16_t *"), ffi.new("int16_t *")
    packet = ffi.new("radio_packet_t *")
    assert lib.radio_cobs_decode(ffi.NULL, 3, ffi.NULL, 0, out_len) == lib.RADIO_ERR_ARG
    assert lib.radio_cobs_decode(b"\x01", 1, ffi.NULL, 4, out_len) == lib.RADIO_ERR_ARG
    assert lib.radio_parse_raw(ffi.NULL, 26, packet) == lib.RADIO_ERR_ARG
    assert lib.radio_decoder_push(ffi.NULL, 1) == lib.RADIO_ERR_ARG
    assert lib.radio_packet_robot(packet, 5, left, right) == lib.RADIO_ERR_ARG
    assert lib.radio_robot_rx_byte(ffi.NULL, 0) == lib.RADIO_ERR_ARG
    lib.radio_robot_tick(ffi.NULL, 10)  # must simply return
    lib.radio_decoder_init(ffi.NULL)


# --- Command extraction and the watchdog ------------------------------------------

WHEELS = np.array([[100, -100], [200, 250], [-300, 300], [400, 0], [-32767, 32767]])


@pytest.mark.parametrize("robot_id", range(5))
def test_each_robot_extracts_its_own_command(robot_id: int) -> None:
    receiver = RobotReceiver(robot_id, timeout_ms=100)
    assert receiver.receive(radio.encode(WHEELS, 1)) == 1
    assert receiver.motors == tuple(int(v) for v in WHEELS[robot_id])
    assert not receiver.timed_out


@pytest.mark.parametrize("robot_id, timeout_ms", [(5, 100), (255, 100), (0, 0), (-1, 10)])
def test_receiver_init_refuses_bad_arguments(robot_id: int, timeout_ms: int) -> None:
    with pytest.raises(ValueError):
        RobotReceiver(robot_id, timeout_ms)


def test_stop_all_zeroes_motors_at_once() -> None:
    receiver = RobotReceiver(1, timeout_ms=100)
    receiver.receive(radio.encode(WHEELS, 1))
    assert receiver.motors == (200, 250)
    receiver.receive(radio.encode(WHEELS, 2, radio.FLAG_STOP_ALL))
    assert receiver.motors == (0, 0) and not receiver.timed_out


def test_watchdog_stops_motors_after_timeout() -> None:
    # Tried: packets, then silence in 10 ms ticks; then bad packets only (they must not
    # feed the watchdog); then a valid packet again.
    receiver = RobotReceiver(3, timeout_ms=100)
    assert receiver.timed_out and receiver.motors == (0, 0)  # still until the first packet
    receiver.tick(500)
    assert receiver.motors == (0, 0)
    receiver.receive(radio.encode(WHEELS, 1))
    assert receiver.motors == (400, 0)
    for _ in range(9):
        receiver.tick(10)
    assert receiver.motors == (400, 0) and not receiver.timed_out  # 90 ms
    receiver.tick(10)
    assert receiver.motors == (0, 0) and receiver.timed_out  # 100 ms
    receiver.receive(radio.encode(WHEELS, 2))
    assert receiver.motors == (400, 0)
    bad = bytearray(radio.encode(WHEELS, 3))
    bad[10] ^= 0x01
    for _ in range(20):
        assert receiver.receive(bytes(bad)) == 0
        receiver.tick(10)
    assert receiver.motors == (0, 0) and receiver.timed_out


def test_watchdog_time_saturates() -> None:
    receiver = RobotReceiver(0, timeout_ms=0xFFFFFFFF)
    receiver.receive(radio.encode(WHEELS, 1))
    receiver.tick(0xFFFFFFF0)
    assert receiver.motors == (100, -100)
    receiver.tick(0xFFFFFFF0)  # would wrap a naive counter back below the timeout
    assert receiver.motors == (0, 0) and receiver.timed_out
    receiver.tick(0xFFFFFFFF)
    assert receiver.motors == (0, 0)
