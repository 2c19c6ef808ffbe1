"""UDP vision packets: round trip, every check, mirroring, and the receiver's fault handling.

Only loopback addresses.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Iterator

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from waits import wait_readable

from firmware_bridge import vision_udp as vu

f32 = {"width": 32, "allow_nan": False, "allow_infinity": False}
xs = st.floats(-vu.X_LIMIT, vu.X_LIMIT, **f32)
ys = st.floats(-vu.Y_LIMIT, vu.Y_LIMIT, **f32)
THETA_F32 = float(np.float32(6.283185))
thetas = st.floats(-THETA_F32, THETA_F32, **f32)
robot_rows = st.tuples(st.booleans(), xs, ys, thetas)


@st.composite
def frames(draw: st.DrawFn) -> dict:
    ball = draw(st.tuples(st.booleans(), xs, ys))
    ours = [draw(robot_rows) for _ in range(5)]
    theirs = [draw(robot_rows) for _ in range(5)]
    return {
        "frame": draw(st.integers(0, 0xFFFFFFFF)),
        "capture_time": draw(st.floats(0, 1e9, allow_nan=False)),
        "ball": np.array(ball, dtype=float),
        "ours": np.array(ours, dtype=float),
        "theirs": np.array(theirs, dtype=float),
    }


def _expected(arr: np.ndarray) -> np.ndarray:
    out = arr.copy()
    out[..., 1:] *= arr[..., :1] != 0  # unseen objects come back all-zero
    return out


def good_frame(frame: int = 1) -> dict:
    ours = np.array([[1, -1000.0, 0.0, 0.0], [1, -300, 200, 1.0], [0, 0, 0, 0],
                     [1, 100, -400, -2.0], [1, 500, 500, 3.0]])  # fmt: skip
    theirs = np.array([[1, 1000.0, 0.0, math.pi], [0, 0, 0, 0], [1, 200, 100, 0.5],
                       [1, -100, 300, -0.5], [1, 700, -700, 2.5]])  # fmt: skip
    return {"frame": frame, "capture_time": 12.5, "ball": np.array([1.0, 10.0, -20.0]),
            "ours": ours, "theirs": theirs}  # fmt: skip


@given(frames())
def test_round_trip(f: dict) -> None:
    # Tried: every coordinate range the format accepts, random seen flags, any frame number.
    data = vu.pack_vision(**f)
    assert len(data) == vu.PACKET_SIZE == 148
    p = vu.unpack_vision(data)
    assert p.frame == f["frame"] and p.capture_time == f["capture_time"]
    assert np.array_equal(p.ball, _expected(f["ball"]))
    assert np.array_equal(p.ours, _expected(f["ours"]))
    assert np.array_equal(p.theirs, _expected(f["theirs"]))
    assert p.raw == data


def test_layout_byte_by_byte() -> None:
    data = vu.pack_vision(**good_frame(7))
    assert data[:4] == b"MSVF"
    assert struct.unpack_from("<HHId", data, 4) == (1, 0b111_0111_0111, 7, 12.5)
    assert struct.unpack_from("<2f", data, 20) == (10.0, -20.0)
    assert struct.unpack_from("<3f", data, 28) == (-1000.0, 0.0, 0.0)
    assert struct.unpack_from("<3f", data, 28 + 12 * 2) == (0.0, 0.0, 0.0)  # ours[2] unseen
    assert struct.unpack_from("<2f", data, 88) == (1000.0, 0.0)


def _corrupt(data: bytes, offset: int, fmt: str, value: object) -> bytes:
    buf = bytearray(data)
    struct.pack_into(fmt, buf, offset, value)
    return bytes(buf)


GOOD = vu.pack_vision(**good_frame())
BAD_PACKETS = {
    "empty": (b"", "size"),
    "truncated": (GOOD[:-1], "size"),
    "half": (GOOD[:74], "size"),
    "oversized": (GOOD + b"\x00", "size"),
    "huge": (GOOD * 20, "size"),
    "magic": (b"XSVF" + GOOD[4:], "magic"),
    "version": (_corrupt(GOOD, 4, "<H", 2), "version"),
    "reserved-bit": (_corrupt(GOOD, 6, "<H", 0x0800 | 0x7FF), "reserved"),
    "negative-time": (_corrupt(GOOD, 12, "<d", -1.0), "range"),
    "nan-time": (_corrupt(GOOD, 12, "<d", math.nan), "range"),
    "nan-ball": (_corrupt(GOOD, 20, "<f", math.nan), "nan"),
    "inf-robot": (_corrupt(GOOD, 32, "<f", math.inf), "nan"),
    "nan-theta": (_corrupt(GOOD, 36, "<f", math.nan), "nan"),
    "x-out": (_corrupt(GOOD, 28, "<f", -vu.X_LIMIT - 1), "range"),
    "y-out": (_corrupt(GOOD, 24, "<f", vu.Y_LIMIT + 1), "range"),
    "theta-out": (_corrupt(GOOD, 88 + 8, "<f", 7.0), "range"),
    "their-x-absurd": (_corrupt(GOOD, 88 + 12 * 4, "<f", 1e30), "range"),
}


@pytest.mark.parametrize("name", BAD_PACKETS)
def test_unpack_rejects_with_reason(name: str) -> None:
    data, reason = BAD_PACKETS[name]
    with pytest.raises(vu.VisionPacketError) as err:
        vu.unpack_vision(data)
    assert err.value.reason == reason


def test_unseen_fields_are_ignored() -> None:
    # Some vision systems write NaN for "not found": harmless when the seen bit is clear.
    data = _corrupt(GOOD, 28 + 12 * 2, "<f", math.nan)  # ours[2] is unseen
    assert vu.unpack_vision(data).ours[2].tolist() == [0.0, 0.0, 0.0, 0.0]


@pytest.mark.parametrize(
    "change, reason",
    [
        ({"frame": -1}, "range"),
        ({"frame": 1 << 32}, "range"),
        ({"capture_time": math.inf}, "range"),
        ({"ball": np.array([1.0, math.nan, 0.0])}, "nan"),
        ({"ball": np.zeros(2)}, "shape"),
        ({"ours": np.zeros((4, 4))}, "shape"),
        ({"ours": [["a"] * 4] * 5}, "type"),
        ({"theirs": np.tile([1.0, 5000.0, 0.0, 0.0], (5, 1))}, "range"),
        ({"theirs": np.tile([1.0, 0.0, 0.0, 2 * math.pi], (5, 1))}, "range"),  # rounds up in f32
    ],
)
def test_pack_refuses_unsendable(change: dict, reason: str) -> None:
    with pytest.raises(vu.VisionPacketError) as err:
        vu.pack_vision(**{**good_frame(), **change})
    assert err.value.reason == reason


def test_mirroring_rotates_by_pi() -> None:
    p = vu.unpack_vision(GOOD)
    m = vu.mirrored(p)
    assert m.ball.tolist() == [1.0, -10.0, 20.0]
    assert m.ours[0, :3].tolist() == [1.0, 1000.0, 0.0]  # x -> -x, y -> -y
    assert m.ours[0, 3] == pytest.approx(math.pi) or m.ours[0, 3] == pytest.approx(-math.pi)
    assert m.ours[1].tolist() == pytest.approx([1.0, 300, -200, 1.0 - math.pi])
    assert m.theirs[0, 3] == pytest.approx(0.0, abs=1e-6)  # pi was sent as float32
    assert m.ours[2].tolist() == [0.0, 0.0, 0.0, 0.0]  # unseen stays unseen, no position
    assert np.all(np.abs(m.ours[:, 3]) <= math.pi) and np.all(np.abs(m.theirs[:, 3]) <= math.pi)


@given(frames())
def test_mirroring_twice_is_identity(f: dict) -> None:
    p = vu.unpack_vision(vu.pack_vision(**f))
    back = vu.mirrored(vu.mirrored(p))
    assert np.array_equal(back.ball, p.ball)
    assert np.array_equal(back.ours[:, :3], p.ours[:, :3])
    d = back.ours[:, 3] - p.ours[:, 3]
    assert np.allclose(np.remainder(d + math.pi, 2 * math.pi) - math.pi, 0.0, atol=1e-9)


@pytest.mark.parametrize(
    "address", ["tcp://127.0.0.1:1", "udp://127.0.0.1", "udp://:10006", "127.0.0.1:10006",
                "udp://127.0.0.1:99999", "udp://127.0.0.1:10006/x"],
)  # fmt: skip
def test_bad_addresses_refused(address: str) -> None:
    with pytest.raises(ValueError):
        vu.VisionReceiver(address)


@pytest.fixture
def receiver() -> Iterator[vu.VisionReceiver]:
    now = [0.0]
    rx = vu.VisionReceiver("udp://127.0.0.1:0", clock=lambda: now[0])
    rx.now = now  # type: ignore[attr-defined]
    yield rx
    rx.close()


def _send_all(rx: vu.VisionReceiver, datagrams: list[bytes]) -> vu.VisionPacket | None:
    with vu.VisionSender(rx.address) as tx:
        for d in datagrams:
            tx.send(d)
    assert wait_readable(rx), "the datagrams reached the receiver"
    return rx.latest()  # all of them are queued (tests/waits.py): one drain takes them all


def test_receiver_returns_only_newest(receiver: vu.VisionReceiver) -> None:
    # Tried: five frames queued between two loop iterations; only the newest is wanted.
    assert receiver.latest() is None and receiver.seconds_since_fresh() == math.inf
    got = _send_all(receiver, [vu.pack_vision(**good_frame(n)) for n in (1, 2, 5, 3, 4)])
    assert got is not None and got.frame == 5
    assert receiver.stats.stale == 4 and receiver.stats.delivered == 1
    assert receiver.latest() is None  # nothing new
    # An older frame arriving late is stale, never delivered.
    assert _send_all(receiver, [vu.pack_vision(**good_frame(4))]) is None
    assert receiver.stats.stale == 5
    # The vision system restarted: frame numbers start again from 0.
    receiver.now[0] = 1.0  # type: ignore[attr-defined]
    _send_all(receiver, [vu.pack_vision(**good_frame(10_000))])
    got = _send_all(receiver, [vu.pack_vision(**good_frame(0))])
    assert got is not None and got.frame == 0
    receiver.now[0] = 1.25  # type: ignore[attr-defined]
    assert receiver.seconds_since_fresh() == pytest.approx(0.25)


HEADER_REASONS = {"size", "magic", "version", "reserved"}


def test_receiver_counts_and_drops_bad_packets(receiver: vu.VisionReceiver) -> None:
    # Tried: every malformed, truncated, oversized and out-of-range packet of BAD_PACKETS
    # interleaved with good ones; the loop must never raise and must get the good frame.
    # Header failures are always counted bad; a datagram that fails only the range checks
    # is counted bad when it is decoded (as frame 9 here, newer than the good frame 3), and
    # stale when a newer frame superseded it undecoded (as frame 1).
    bad = [data for data, _ in BAD_PACKETS.values()]
    newer = [_corrupt(data, 8, "<I", 9) for data, reason in BAD_PACKETS.values()
             if reason not in HEADER_REASONS]  # the same range failures, as frame 9
    got = _send_all(receiver, [*bad[:8], vu.pack_vision(**good_frame(3)), *bad[8:], *newer])
    assert got is not None and got.frame == 3
    expected: dict[str, int] = {}
    for _, reason in BAD_PACKETS.values():
        expected[reason] = expected.get(reason, 0) + 1  # header ones, and the frame-9 copies
    assert dict(receiver.stats.bad) == expected
    old_range_failures = sum(r not in HEADER_REASONS for _, r in BAD_PACKETS.values())
    assert receiver.stats.stale == old_range_failures
    assert receiver.stats.decoded == len(newer) + 1  # each frame-9 one, then frame 3
    assert receiver.latest() is None


def test_flood_decodes_only_the_newest(receiver: vu.VisionReceiver,
                                       monkeypatch: pytest.MonkeyPatch) -> None:
    """Tried: ten times the frame rate, 10 datagrams (in shuffled order) waiting at each
    of 30 loop iterations: each call returns that round's newest and decodes it alone;
    the other 9 get the header checks only and are counted stale."""
    decoded: list[int] = []
    real = vu.unpack_vision
    monkeypatch.setattr(vu, "unpack_vision", lambda d: decoded.append(1) or real(d))
    rng = np.random.default_rng(4)
    for k in range(30):
        order = rng.permutation(10) + 10 * k + 1
        got = _send_all(receiver, [vu.pack_vision(**good_frame(int(n))) for n in order])
        assert got is not None and got.frame == 10 * k + 10
        assert len(decoded) == k + 1 == receiver.stats.decoded
    assert receiver.stats.received == 300 and receiver.stats.stale == 270
    assert receiver.stats.delivered == 30 and receiver.stats.bad_total == 0
