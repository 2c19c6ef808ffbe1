"""The on-site frame loop: newest vision frame -> mirror for the side -> engine -> radio.

Once per vision frame: take the newest valid frame (older ones waiting are
dropped, never queued), apply the referee calls that arrived, mirror the frame
if the team defends +x, run the C engine, encode the radio packet and write it.
Every input and output goes to the match log (docs/matchlog.md) in the order
the loop used them, which is what ``firmware_bridge.replay`` re-runs.

The rule that makes a log replayable (docs/onsite.md): every logged vision
frame is stepped through the engine exactly once, at the next output record,
with the game state and side that the records before it set; the output is the
engine's packet (flags 0), or, when the watchdog or an error says so, a STOP_ALL
packet (``firmware_bridge.watchdog``). Sequence numbers count output records
from 0. A log starts from side ``left`` and game state ``stop``; a loop started
otherwise writes the referee records that get there first.

Clock, vision source, referee source and transport are injected, so tests run
the loop in-process, frame by frame, on a fake clock.
"""

from __future__ import annotations

import math
import select
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import metadata
from typing import Any, Protocol

import numpy as np

from firmware_bridge import radio
from firmware_bridge.referee import RefereeCommand
from firmware_bridge.transport import LinkState
from firmware_bridge.vision_udp import VisionPacket, VisionReceiver, VisionStats, mirrored
from firmware_bridge.watchdog import (
    DEFAULT_STOP_INTERVAL_S,
    DEFAULT_VISION_TIMEOUT_S,
    StopReason,
    Watchdog,
)

SIDES = ("left", "right")
STATS_WINDOW = 3600  # frames kept for p50/p99: one minute at 60 Hz
RATE_WINDOW = 60  # frames over which the frame rate is measured
MAX_WAIT_S = 0.05  # the loop wakes at least this often (console keys, stop flag)
FRAME_BUDGET_S = 1.0 / 60.0  # a frame answered later than this after arrival is late


# --- what the loop talks to ----------------------------------------------------


class VisionSource(Protocol):
    def latest(self) -> VisionPacket | None: ...


class RefereeSource(Protocol):
    def poll(self) -> list[RefereeCommand]: ...


class Transport(Protocol):
    state: LinkState

    def write(self, data: bytes) -> bool: ...


class EngineLike(Protocol):
    def step(self, ball: Any, ours: Any, theirs: Any, game_state: str | int = "play",
             frame: int | None = None) -> np.ndarray: ...

    @property
    def last_actions(self) -> np.ndarray: ...


class MatchLogLike(Protocol):
    def append_vision(self, datagram: bytes) -> None: ...
    def append_referee(self, command: int) -> None: ...
    def append_output(self, radio_bytes: bytes) -> None: ...


class UdpVisionSource:
    """``VisionReceiver`` plus a blocking ``wait`` so the loop sleeps until a datagram."""

    def __init__(self, address: str, clock: Callable[[], float] = time.monotonic) -> None:
        self.receiver = VisionReceiver(address, clock=clock)

    @property
    def stats(self) -> VisionStats:
        return self.receiver.stats

    @property
    def address(self) -> str:
        return self.receiver.address

    def wait(self, timeout: float) -> bool:
        """Block until a datagram is waiting or ``timeout`` s passed; True if one is."""
        ready, _, _ = select.select([self.receiver], [], [], max(0.0, timeout))
        return bool(ready)

    def latest(self) -> VisionPacket | None:
        return self.receiver.latest()

    def close(self) -> None:
        self.receiver.close()


# --- shared with replay ------------------------------------------------------------


def engine_version() -> str:
    """The engine identity written in log headers: package version + the sha256 of the
    engine sources the loaded C library was compiled from (recorded at build time, so a
    rebuilt library in an editable tree is told apart from the sources on disk)."""
    from engine_c._ffi import ffi, lib

    try:
        version = metadata.version("mirosot-masrl")
    except metadata.PackageNotFoundError:
        version = "unknown"
    built_from = ffi.string(lib.mirosot_build_sources_sha256()).decode()
    return f"mirosot-masrl {version} engine_c-src {built_from[:16]}"


@dataclass
class MatchState:
    """What the referee records set: the game state code and the side we defend."""

    game_state: RefereeCommand = RefereeCommand.STOP
    side: str = "left"

    def apply(self, command: RefereeCommand) -> None:
        if command is RefereeCommand.SWAP_SIDES:
            self.side = "right" if self.side == "left" else "left"
        else:
            self.game_state = RefereeCommand(command)

    def team_view(self, packet: VisionPacket) -> VisionPacket:
        """The frame as the engine must see it: own goal at -x."""
        return mirrored(packet) if self.side == "right" else packet


def engine_packet(engine: EngineLike, packet: VisionPacket, state: MatchState,
                  seq: int) -> tuple[bytes, np.ndarray]:
    """Step the engine on one frame; its packet and wheels (ValueError if unsendable)."""
    view = state.team_view(packet)
    wheels = engine.step(view.ball, view.ours, view.theirs,
                         game_state=int(state.game_state), frame=packet.frame)
    return radio.encode(wheels, seq), wheels


# --- statistics ---------------------------------------------------------------------


class FrameTimes:
    """Recent frame times (arrival to bytes written) and arrival times, for the display;
    frames over ``late_s`` (one 60 Hz frame) are counted, with their arrival times and
    durations (``late_frames``); ``keep_history`` keeps every frame time (the soak run's
    percentiles)."""

    def __init__(self, window: int = STATS_WINDOW, late_s: float = FRAME_BUDGET_S,
                 keep_history: bool = False) -> None:
        self._durations: deque[float] = deque(maxlen=window)
        self._arrivals: deque[float] = deque(maxlen=RATE_WINDOW)
        self.count = 0
        self.late_s = late_s
        self.late = 0
        self.late_frames: deque[tuple[float, float]] = deque(maxlen=100_000)
        self.history: list[float] | None = [] if keep_history else None

    def add(self, arrived: float, duration: float) -> None:
        self._durations.append(duration)
        self._arrivals.append(arrived)
        self.count += 1
        if duration > self.late_s:
            self.late += 1
            self.late_frames.append((arrived, duration))
        if self.history is not None:
            self.history.append(duration)

    def percentile_ms(self, q: float) -> float:
        if not self._durations:
            return math.nan
        return float(np.percentile(np.fromiter(self._durations, float), q)) * 1e3

    def rate_hz(self) -> float:
        if len(self._arrivals) < 2:
            return 0.0
        span = self._arrivals[-1] - self._arrivals[0]
        return (len(self._arrivals) - 1) / span if span > 0 else 0.0


@dataclass
class LoopCounters:
    frames: int = 0  # vision frames answered (engine stepped)
    packets: int = 0  # output records (engine + stop)
    stops: dict[str, int] = field(default_factory=dict)  # by StopReason value
    write_failures: int = 0
    engine_errors: int = 0
    last_engine_error: str = ""
    referee_calls: int = 0


@dataclass(frozen=True)
class LoopStatus:
    """A snapshot of the loop for the operator display."""

    game_state: str
    side: str
    frames: int
    packets: int
    frame_rate_hz: float
    frame_ms_p50: float
    frame_ms_p99: float
    vision_age_s: float
    vision_delivered: int
    vision_bad: int
    vision_stale: int
    watchdog: str  # "" when fine, else the StopReason value
    watchdog_trips: int
    link_state: str
    link_errors: int
    link_reopens: int
    link_last_error: str
    actions: tuple[int, ...]
    wheels: tuple[tuple[int, int], ...]
    stops: dict[str, int]
    engine_errors: int
    log_error: str = ""
    link_dropped: int = 0  # radio packets that did not go out (down, slow, replaced)
    display_error: str = ""  # set by the console when it cannot draw


@dataclass(frozen=True)
class TickResult:
    """What one ``tick`` did: the bytes handed to the transport (or None), and why."""

    sent: bytes | None
    stop_reason: StopReason | None
    vision_frame: int | None


# --- the loop ---------------------------------------------------------------------------


class FrameLoop:
    """One match computer: see the module docstring. ``run`` loops; ``tick`` is one step."""

    def __init__(
        self,
        engine: EngineLike,
        transport: Transport,
        vision: VisionSource,
        *,
        referee: RefereeSource | None = None,
        log: MatchLogLike | None = None,
        side: str = "left",
        game_state: RefereeCommand = RefereeCommand.STOP,
        vision_timeout_s: float = DEFAULT_VISION_TIMEOUT_S,
        stop_interval_s: float = DEFAULT_STOP_INTERVAL_S,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if side not in SIDES:
            raise ValueError(f"side must be one of {SIDES}, got {side!r}")
        game_state = RefereeCommand(game_state)
        if not game_state.is_game_state:
            raise ValueError("the initial game state must be a game state, not swap_sides")
        self.engine = engine
        self.transport = transport
        self.vision = vision
        self.referee = referee
        self.log = log
        self.clock = clock
        self._sleep = sleep
        self.watchdog = Watchdog(vision_timeout_s, stop_interval_s)
        self.state = MatchState()
        self.seq = 0
        self.times = FrameTimes()
        self.counters = LoopCounters()
        self.last_wheels = np.zeros((radio.ROBOTS, 2), dtype=np.int64)
        self.last_actions = np.zeros(radio.ROBOTS, dtype=np.int64)
        self.last_stop: StopReason | None = None
        self.log_error = ""
        # The log starts from (left, stop): write the calls that reach the start state.
        if side == "right":
            self._apply(RefereeCommand.SWAP_SIDES)
        if game_state is not RefereeCommand.STOP:
            self._apply(game_state)

    # --- pieces -------------------------------------------------------------------

    def _log(self, method: str, value: Any) -> None:
        """Append to the match log; a failing log (disk full) is dropped, the match goes on."""
        if self.log is None:
            return
        try:
            getattr(self.log, method)(value)
        except (OSError, ValueError) as err:
            self.log_error = f"match log failed, no longer logging: {err}"
            self.log = None

    def _apply(self, command: RefereeCommand) -> None:
        self._log("append_referee", int(command))
        self.state.apply(command)
        self.counters.referee_calls += 1

    def inject(self, command: RefereeCommand) -> None:
        """A referee call from the console, applied and logged like a UDP one."""
        self._apply(RefereeCommand(command))

    def _send(self, data: bytes) -> bool:
        # Logged before the write: a log never misses a packet that reached the radio.
        self._log("append_output", data)
        self.seq += 1
        self.counters.packets += 1
        ok = self.transport.write(data)
        if not ok:
            self.counters.write_failures += 1
        return ok

    def send_stop(self, reason: StopReason) -> bool:
        """Hand a STOP_ALL packet to the transport; True if it went out whole."""
        ok = self._send(radio.encode_stop(self.seq))
        flush = getattr(self.transport, "flush", None)
        if reason is StopReason.EXIT and ok and flush is not None:
            ok = bool(flush())  # leaving: each stop must be out before the next (or the end)
        self.watchdog.stop_sent(self.clock(), ok)
        self.counters.stops[reason.value] = self.counters.stops.get(reason.value, 0) + 1
        self.last_stop = reason
        self.last_wheels[:] = 0
        return ok

    def _answer(self, packet: VisionPacket) -> TickResult:
        """Engine output for a fresh frame, or a stop packet if the link is in fault."""
        try:
            data: bytes | None
            data, wheels = engine_packet(self.engine, packet, self.state, self.seq)
            self.last_actions = np.asarray(self.engine.last_actions, dtype=np.int64)
        except (ValueError, ArithmeticError) as err:
            # A bug upstream (e.g. wheels beyond int16) must not stop the loop: stop robots.
            self.counters.engine_errors += 1
            self.counters.last_engine_error = str(err)
            data, wheels = None, self.last_wheels
        self.counters.frames += 1
        if data is None or self.watchdog.link_fault:
            reason = StopReason.ENGINE if data is None else StopReason.LINK
            self.send_stop(reason)
            return TickResult(radio.encode_stop(self.seq - 1), reason, packet.frame)
        if not self._send(data):
            self.watchdog.link_failed()
        self.last_stop = None
        self.last_wheels[:] = wheels
        return TickResult(data, None, packet.frame)

    # --- one frame -------------------------------------------------------------------

    def tick(self, wait_s: float = 0.0) -> TickResult:
        """Wait up to ``wait_s`` for vision, then answer a fresh frame or keep the watchdog."""
        if wait_s > 0:
            wait = getattr(self.vision, "wait", None)
            if wait is not None:
                wait(wait_s)
            else:
                self._sleep(wait_s)
        packet = self.vision.latest()
        arrived = self.clock()
        if packet is not None:
            self._log("append_vision", packet.raw)
            self.watchdog.vision_fresh(arrived)
        # Referee calls after vision: a call sent before a frame is always seen with it.
        if self.referee is not None:
            for command in self.referee.poll():
                self._apply(command)
        if packet is not None:
            result = self._answer(packet)
            self.times.add(arrived, self.clock() - arrived)
            return result
        reason = self.watchdog.stop_due(arrived)
        if reason is not None:
            self.send_stop(reason)
            return TickResult(radio.encode_stop(self.seq - 1), reason, None)
        return TickResult(None, None, None)

    def next_wait(self) -> float:
        return min(MAX_WAIT_S, self.watchdog.seconds_until_due(self.clock()))

    def run(
        self,
        frames: int | None = None,
        should_stop: Callable[[], bool] = lambda: False,
        on_tick: Callable[[FrameLoop], None] | None = None,
    ) -> None:
        """Tick until ``frames`` vision frames were answered or ``should_stop()``."""
        if frames is not None and frames < 0:
            raise ValueError(f"frames must be >= 0, got {frames}")
        while not should_stop() and (frames is None or self.counters.frames < frames):
            self.tick(self.next_wait())
            if on_tick is not None:
                on_tick(self)

    # --- display ------------------------------------------------------------------------

    def status(self) -> LoopStatus:
        now = self.clock()
        stats: VisionStats | None = getattr(self.vision, "stats", None)
        link_stats = getattr(self.transport, "stats", None)
        reason = self.watchdog.reason(now)
        return LoopStatus(
            game_state=self.state.game_state.wire_name,
            side=self.state.side,
            frames=self.counters.frames,
            packets=self.counters.packets,
            frame_rate_hz=self.times.rate_hz(),
            frame_ms_p50=self.times.percentile_ms(50),
            frame_ms_p99=self.times.percentile_ms(99),
            vision_age_s=self.watchdog.vision_age(now),
            vision_delivered=stats.delivered if stats else self.counters.frames,
            vision_bad=stats.bad_total if stats else 0,
            vision_stale=stats.stale if stats else 0,
            watchdog="" if reason is None else reason.value,
            watchdog_trips=self.watchdog.trips,
            link_state=self.transport.state.value,
            link_errors=getattr(link_stats, "errors", 0),
            link_reopens=getattr(link_stats, "reopens", 0),
            link_last_error=getattr(link_stats, "last_error", ""),
            actions=tuple(int(a) for a in self.last_actions),
            wheels=tuple((int(a), int(b)) for a, b in self.last_wheels),
            stops=dict(self.counters.stops),
            engine_errors=self.counters.engine_errors,
            log_error=self.log_error,
            link_dropped=getattr(link_stats, "dropped", self.counters.write_failures),
        )

