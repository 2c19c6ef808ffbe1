"""UDP vision packets: the format (docs/vision.md), its checks, a receiver and a sender.

One datagram per camera frame, 148 bytes, little-endian, in the field frame of
the team that receives it (own goal at -x):

    magic "MSVF" | version u16 | seen mask u16 | frame u32 | capture time f64 s
    | ball x, y f32 | ours 5 x (x, y, theta) f32 | theirs 5 x (x, y, theta) f32

Seen mask: bit 0 the ball, bits 1..5 our robots 0..4, bits 6..10 theirs 0..4,
bits 11..15 reserved (must be 0). Coordinates of a seen object are range
checked; those of an unseen object are ignored and reported as 0 (never a
made-up position). ``VisionPacket`` carries the contract's arrays:
``ball (3,) = (seen, x, y)``, ``ours``/``theirs (5, 4) = (seen, x, y, theta)``.
"""

from __future__ import annotations

import math
import socket
import struct
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from urllib.parse import urlsplit

import numpy as np
from numpy.typing import ArrayLike, NDArray

from engine_c import field as fld

MAGIC = b"MSVF"
VERSION = 1
ROBOTS = fld.ROBOTS_PER_TEAM
# Vision may see objects a little beyond the walls (a robot in the goal, camera
# calibration error); anything farther is a corrupt packet.
RANGE_MARGIN_MM = 100.0
X_LIMIT = fld.HALF_LENGTH + fld.GOAL_DEPTH + RANGE_MARGIN_MM
Y_LIMIT = fld.HALF_WIDTH + RANGE_MARGIN_MM
THETA_LIMIT = 2.0 * math.pi  # accepts both (-pi, pi] and [0, 2 pi) conventions
SEEN_BITS = 1 + 2 * ROBOTS
DEFAULT_ADDRESS = "udp://127.0.0.1:10006"
DEFAULT_RESTART_GAP = 600  # frames: a jump back this far means the vision system restarted

_STRUCT = struct.Struct("<4sHHId2f15f15f")
PACKET_SIZE = _STRUCT.size
assert PACKET_SIZE == 148


class VisionPacketError(ValueError):
    """A datagram that is not a valid vision packet; ``reason`` names the failed check."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


@dataclass(frozen=True, eq=False)
class VisionPacket:
    frame: int
    capture_time: float
    ball: NDArray[np.float64]  # (3,) seen, x, y
    ours: NDArray[np.float64]  # (5, 4) seen, x, y, theta
    theirs: NDArray[np.float64]
    raw: bytes = field(default=b"", repr=False)  # the datagram it came from, for the match log

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, VisionPacket):
            return NotImplemented
        return (
            self.frame == other.frame
            and self.capture_time == other.capture_time
            and bool(np.array_equal(self.ball, other.ball))
            and bool(np.array_equal(self.ours, other.ours))
            and bool(np.array_equal(self.theirs, other.theirs))
        )

    __hash__ = None  # type: ignore[assignment]


def _check_object(name: str, x: float, y: float, theta: float | None = None) -> None:
    values = (x, y) if theta is None else (x, y, theta)
    if not all(math.isfinite(v) for v in values):
        raise VisionPacketError("nan", f"{name}: non-finite coordinate {values}")
    if abs(x) > X_LIMIT or abs(y) > Y_LIMIT:
        raise VisionPacketError(
            "range", f"{name}: ({x:.1f}, {y:.1f}) mm outside |x|<={X_LIMIT}, |y|<={Y_LIMIT}"
        )
    if theta is not None and abs(theta) > THETA_LIMIT:
        raise VisionPacketError("range", f"{name}: theta {theta} outside [-2pi, 2pi]")


def _as_array(name: str, value: ArrayLike, shape: tuple[int, ...]) -> NDArray[np.float64]:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise VisionPacketError("type", f"{name}: not numeric ({err})") from err
    if arr.shape != shape:
        raise VisionPacketError("shape", f"{name}: shape {arr.shape}, expected {shape}")
    # Check what will be sent: the float32 values (2 pi itself rounds up in float32).
    with np.errstate(over="ignore"):
        return arr.astype(np.float32).astype(np.float64)


def pack_vision(
    frame: int, capture_time: float, ball: ArrayLike, ours: ArrayLike, theirs: ArrayLike
) -> bytes:
    """The 148-byte datagram; VisionPacketError (a ValueError) for anything unsendable."""
    if not isinstance(frame, int | np.integer) or not 0 <= frame <= 0xFFFFFFFF:
        raise VisionPacketError("range", f"frame number {frame!r} is not a u32")
    if not (math.isfinite(capture_time) and capture_time >= 0.0):
        raise VisionPacketError("range", f"capture time {capture_time!r} must be finite, >= 0")
    b = _as_array("ball", ball, (3,))
    rows = {"ours": _as_array("ours", ours, (ROBOTS, 4)),
            "theirs": _as_array("theirs", theirs, (ROBOTS, 4))}  # fmt: skip
    mask = 0
    coords: list[float] = []
    if b[0]:
        _check_object("ball", b[1], b[2])
        mask |= 1
        coords += [b[1], b[2]]
    else:
        coords += [0.0, 0.0]
    for t, (team, arr) in enumerate(rows.items()):
        for i in range(ROBOTS):
            seen, x, y, theta = arr[i]
            if seen:
                _check_object(f"{team}[{i}]", x, y, theta)
                mask |= 1 << (1 + t * ROBOTS + i)
                coords += [x, y, theta]
            else:
                coords += [0.0, 0.0, 0.0]
    return _STRUCT.pack(MAGIC, VERSION, mask, int(frame), float(capture_time), *coords)


def unpack_vision(data: bytes) -> VisionPacket:
    """Check and decode one datagram; VisionPacketError names the first failed check."""
    peek_frame(data)  # size, magic, version, reserved bits
    _, _, mask, frame, capture_time, *values = _STRUCT.unpack(data)
    if not (math.isfinite(capture_time) and capture_time >= 0.0):
        raise VisionPacketError("range", f"capture time {capture_time!r} must be finite, >= 0")
    ball = np.zeros(3)
    if mask & 1:
        _check_object("ball", values[0], values[1])
        ball[:] = (1.0, values[0], values[1])
    teams = []
    for t, team in enumerate(("ours", "theirs")):
        rows = np.zeros((ROBOTS, 4))
        for i in range(ROBOTS):
            if mask & (1 << (1 + t * ROBOTS + i)):
                x, y, theta = values[2 + 3 * (t * ROBOTS + i) : 5 + 3 * (t * ROBOTS + i)]
                _check_object(f"{team}[{i}]", x, y, theta)
                rows[i] = (1.0, x, y, theta)
        teams.append(rows)
    return VisionPacket(frame, capture_time, ball, teams[0], teams[1], raw=bytes(data))


_HEADER = struct.Struct("<4sHHI")  # magic, version, seen mask, frame


def peek_frame(data: bytes) -> int:
    """The frame number of a datagram after the header checks only (size, magic, version,
    reserved bits; VisionPacketError as ``unpack_vision``): what a receiver needs to pick
    the newest of a flood without decoding the others."""
    if len(data) != PACKET_SIZE:
        raise VisionPacketError("size", f"vision packet is {len(data)} bytes, expected 148")
    magic, version, mask, frame = _HEADER.unpack_from(data)
    if magic != MAGIC:
        raise VisionPacketError("magic", f"bad magic {magic!r}, expected {MAGIC!r}")
    if version != VERSION:
        raise VisionPacketError("version", f"vision format version {version}, expected {VERSION}")
    if mask >> SEEN_BITS:
        raise VisionPacketError("reserved", f"reserved seen-mask bits set: {mask:#06x}")
    return int(frame)


def _wrap_angle(theta: NDArray[np.float64]) -> NDArray[np.float64]:
    """Into [-pi, pi]; math.remainder is exact, so mirroring twice is the identity."""
    return np.array([math.remainder(float(t), 2.0 * math.pi) for t in theta])


def mirrored(packet: VisionPacket) -> VisionPacket:
    """The packet seen from the other side: rotation by pi (x -> -x, y -> -y, theta + pi).

    The match computer applies it when the team defends +x, so the engine always
    sees its own goal at -x. Unseen objects stay all-zero.
    """
    ball = packet.ball.copy()
    if ball[0]:
        ball[1:] = -ball[1:]
    teams = []
    for rows in (packet.ours, packet.theirs):
        out = rows.copy()
        seen = out[:, 0] != 0
        out[seen, 1:3] *= -1.0
        out[seen, 3] = _wrap_angle(out[seen, 3] + math.pi)
        out[~seen, 1:] = 0.0
        teams.append(out)
    return VisionPacket(packet.frame, packet.capture_time, ball, teams[0], teams[1],
                        raw=packet.raw)  # fmt: skip


def parse_udp_address(address: str) -> tuple[str, int]:
    """``udp://HOST:PORT`` -> (host, port); ValueError for anything else."""
    parts = urlsplit(address)
    if parts.scheme != "udp" or not parts.hostname or parts.path not in ("", "/"):
        raise ValueError(f"expected udp://HOST:PORT, got {address!r}")
    try:
        port = parts.port
    except ValueError as err:
        raise ValueError(f"bad port in {address!r}: {err}") from err
    if port is None:
        raise ValueError(f"no port in {address!r}")
    return parts.hostname, port


def bind_udp(address: str) -> socket.socket:
    """A non-blocking UDP socket bound to ``udp://HOST:PORT`` (closed again if bind fails)."""
    host, port = parse_udp_address(address)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind((host, port))
    except OSError:
        sock.close()
        raise
    sock.setblocking(False)
    return sock


def udp_address(sock: socket.socket) -> str:
    """The ``udp://HOST:PORT`` a bound socket listens on (the real port when bound to 0)."""
    host, port = sock.getsockname()[:2]
    return f"udp://{host}:{port}"


@dataclass
class VisionStats:
    received: int = 0
    delivered: int = 0
    stale: int = 0  # older than what was already delivered, or superseded in the same drain
    decoded: int = 0  # datagrams fully decoded (one per call, unless the newest was bad)
    bad: Counter[str] = field(default_factory=Counter)  # by failed check

    @property
    def bad_total(self) -> int:
        return sum(self.bad.values())


class VisionReceiver:
    """A non-blocking UDP socket bound to ``address``; ``latest()`` gives the newest frame.

    Everything waiting is drained at each call; bad datagrams are counted by reason
    and dropped; of the good ones only the newest by frame number is returned,
    and never one older than a frame already returned (unless it is older by
    ``restart_gap`` frames or more, which means the vision system restarted).

    A flood (the camera at ten times the frame rate, a replayed capture) costs one
    full decode per call: every waiting datagram gets the header checks only
    (``peek_frame``), the newest is picked on its frame number and only it is
    decoded and range checked; should it fail, the next newest is. The others are
    counted stale without being decoded (``stats.decoded`` counts full decodes).
    """

    MAX_DATAGRAM = 65536  # read whole datagrams so oversized ones are seen as such
    MAX_DRAIN = 1000  # per call, so a flood cannot hold the frame loop

    def __init__(
        self,
        address: str = DEFAULT_ADDRESS,
        *,
        restart_gap: int = DEFAULT_RESTART_GAP,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._sock = bind_udp(address)
        self.restart_gap = restart_gap
        self._clock = clock
        self.stats = VisionStats()
        self._last_frame: int | None = None
        self.last_fresh_at: float | None = None

    @property
    def address(self) -> str:
        return udp_address(self._sock)

    def fileno(self) -> int:
        """The socket's descriptor, for select() in a frame loop."""
        return self._sock.fileno()

    def _is_fresh(self, frame: int, reference: int | None) -> bool:
        return reference is None or frame > reference or reference - frame >= self.restart_gap

    def _newest(self, waiting: list[tuple[int, bytes]]) -> int | None:
        """Index of the datagram the old one-by-one rule would keep (None: none fresh)."""
        best, reference = None, self._last_frame
        for i, (frame, _) in enumerate(waiting):
            if self._is_fresh(frame, reference):
                best, reference = i, frame
        return best

    def latest(self) -> VisionPacket | None:
        """The newest valid frame that arrived since the last call, or None."""
        waiting: list[tuple[int, bytes]] = []  # (frame, datagram) past the header checks
        for _ in range(self.MAX_DRAIN):
            try:
                data = self._sock.recv(self.MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                break
            except OSError as err:  # e.g. ICMP errors surfacing on a UDP socket
                self.stats.bad[f"socket:{err.errno}"] += 1
                continue
            self.stats.received += 1
            try:
                waiting.append((peek_frame(data), data))
            except VisionPacketError as err:
                self.stats.bad[err.reason] += 1
        best: VisionPacket | None = None
        while waiting and best is None:
            index = self._newest(waiting)
            if index is None:
                break
            _, data = waiting.pop(index)
            self.stats.decoded += 1
            try:
                best = unpack_vision(data)
            except VisionPacketError as err:  # e.g. a coordinate out of range
                self.stats.bad[err.reason] += 1
        self.stats.stale += len(waiting)  # superseded or older: never decoded
        if best is not None:
            self._last_frame = best.frame
            self.last_fresh_at = self._clock()
            self.stats.delivered += 1
        return best

    def seconds_since_fresh(self) -> float:
        """For the watchdog: time since a fresh frame was returned (inf if never)."""
        if self.last_fresh_at is None:
            return math.inf
        return self._clock() - self.last_fresh_at

    def close(self) -> None:
        self._sock.close()

    def __enter__(self) -> VisionReceiver:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class VisionSender:
    """Sends datagrams to ``address`` (the simulator or a test as the vision source)."""

    def __init__(self, address: str = DEFAULT_ADDRESS) -> None:
        self._target = parse_udp_address(address)
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def send(self, datagram: bytes) -> None:
        self._sock.sendto(datagram, self._target)

    def close(self) -> None:
        self._sock.close()

    def __enter__(self) -> VisionSender:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
