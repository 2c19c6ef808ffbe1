"""Fail-safe of the match computer: when the robots must be told to stop, and exit paths.

Two faults make the frame loop send STOP_ALL packets instead of engine output
(docs/onsite.md, "What the robots do on each failure"):

* **no fresh vision** for ``vision_timeout_s`` (100 ms by default; also at start-up,
  before the first frame): stop packets every ``stop_interval_s`` until a fresh
  frame arrives, which is answered by the engine again at once;
* **a link error** (a write that failed or timed out): stop packets on every
  chance until one of them has gone out whole, so the robots hear an explicit
  stop after an outage before they get commands again.

``Watchdog`` is pure bookkeeping on an injected clock, so tests drive it
exactly. ``StopSignals`` turns SIGINT/SIGTERM/SIGHUP into a flag the loop polls,
so Ctrl-C never interrupts a frame half-way and every exit path reaches the
code that sends the final stop packets (``send_exit_stops``).
"""

from __future__ import annotations

import enum
import math
import signal
import time
from collections.abc import Callable
from types import FrameType
from typing import Any, Protocol

DEFAULT_VISION_TIMEOUT_S = 0.100
DEFAULT_STOP_INTERVAL_S = 1.0 / 60.0  # one stop packet per nominal camera frame
EXIT_STOP_PACKETS = 3  # radio links lose packets: say it more than once
EXIT_STOP_DEADLINE_S = 0.5  # how long the exit path keeps trying a link that is down


class StopReason(enum.Enum):
    """Why a packet is a STOP_ALL fail-safe packet and not the engine's output."""

    NO_VISION = "no fresh vision"
    LINK = "link error"
    ENGINE = "engine or encoder error"
    EXIT = "program exit"


class Watchdog:
    """Decides, on an injected clock, whether and when stop packets are due."""

    def __init__(
        self,
        vision_timeout_s: float = DEFAULT_VISION_TIMEOUT_S,
        stop_interval_s: float = DEFAULT_STOP_INTERVAL_S,
    ) -> None:
        if not (math.isfinite(vision_timeout_s) and vision_timeout_s > 0):
            raise ValueError(f"vision timeout must be a positive number of seconds, "
                             f"got {vision_timeout_s}")
        if not (math.isfinite(stop_interval_s) and stop_interval_s > 0):
            raise ValueError(f"stop interval must be a positive number of seconds, "
                             f"got {stop_interval_s}")
        self.vision_timeout_s = float(vision_timeout_s)
        self.stop_interval_s = float(stop_interval_s)
        self.last_fresh_at: float | None = None  # None: no frame yet, robots must stand
        self.link_fault = False
        self._next_stop_at = -math.inf
        self.trips = 0  # times the vision watchdog went from fine to tripped
        self._tripped = True

    def vision_fresh(self, now: float) -> None:
        self.last_fresh_at = now
        self._tripped = False

    def vision_age(self, now: float) -> float:
        return math.inf if self.last_fresh_at is None else now - self.last_fresh_at

    def vision_stale(self, now: float) -> bool:
        # Compared as a deadline, the way seconds_until_due computes it.
        stale = self.last_fresh_at is None or now >= self.last_fresh_at + self.vision_timeout_s
        if stale and not self._tripped:
            self._tripped = True
            self.trips += 1
            self._next_stop_at = now  # the first stop goes out at the timeout itself
        return stale

    def link_failed(self) -> None:
        self.link_fault = True

    def stop_sent(self, now: float, went_out: bool) -> None:
        """Record a stop packet handed to the transport (and whether it went out)."""
        self._next_stop_at = now + self.stop_interval_s
        if went_out:
            self.link_fault = False
        else:
            self.link_fault = True

    def reason(self, now: float) -> StopReason | None:
        """Why robots must be stopped now without a fresh frame, or None."""
        if self.vision_stale(now):
            return StopReason.NO_VISION
        if self.link_fault:
            return StopReason.LINK
        return None

    def stop_due(self, now: float) -> StopReason | None:
        """The reason, if a stop packet should be sent now (they are paced)."""
        why = self.reason(now)
        if why is not None and now >= self._next_stop_at:
            return why
        return None

    def seconds_until_due(self, now: float) -> float:
        """How long the loop may wait for vision before the watchdog needs it again."""
        if self.reason(now) is not None:
            return max(0.0, self._next_stop_at - now)
        assert self.last_fresh_at is not None  # else reason() would be NO_VISION
        return max(0.0, self.last_fresh_at + self.vision_timeout_s - now)


class StopSignals:
    """SIGINT, SIGTERM and SIGHUP set ``requested`` instead of killing the program.

    The loop checks the flag between frames and leaves through its normal exit
    path, which sends the stop packets. A second SIGINT while the flag is set
    raises KeyboardInterrupt (an operator who insists), which the same
    ``finally`` still turns into stop packets. ``restore()`` puts back the old
    handlers. Only the main thread may install signal handlers; elsewhere
    (tests running a loop in a thread) this is a plain flag.
    """

    SIGNALS = ("SIGINT", "SIGTERM", "SIGHUP")

    def __init__(self, install: bool = True) -> None:
        self.requested = False
        self.signal_name = ""
        self._old: dict[int, Any] = {}
        if install:
            for name in self.SIGNALS:
                number = getattr(signal, name, None)
                if number is None:
                    continue
                try:
                    self._old[number] = signal.signal(number, self._handle)
                except ValueError:  # not the main thread
                    break

    def _handle(self, number: int, frame: FrameType | None) -> None:
        if self.requested and number == signal.SIGINT:
            raise KeyboardInterrupt
        self.requested = True
        self.signal_name = signal.Signals(number).name

    def request(self) -> None:
        self.requested = True

    def restore(self) -> None:
        for number, handler in self._old.items():
            signal.signal(number, handler)
        self._old.clear()

    def __enter__(self) -> StopSignals:
        return self

    def __exit__(self, *exc: object) -> None:
        self.restore()


class StopSender(Protocol):
    def send_stop(self, reason: StopReason) -> bool: ...


def send_exit_stops(
    sender: StopSender,
    packets: int = EXIT_STOP_PACKETS,
    deadline_s: float = EXIT_STOP_DEADLINE_S,
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
) -> int:
    """Send ``packets`` stop packets that go out, trying a down link until the deadline.

    Returns how many went out whole (0 if the link never came back in time).
    Always sends at least one, so the log ends with a stop packet.
    """
    end = clock() + deadline_s
    went_out = 0
    while went_out < packets:
        if sender.send_stop(StopReason.EXIT):
            went_out += 1
            continue
        if clock() >= end:
            break
        sleep(0.01)
    return went_out
