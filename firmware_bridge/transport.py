"""Serial transports for the radio, through pyserial's ``serial_for_url``.

Any pyserial URL works: a real port (``/dev/ttyUSB0``, baud rate a parameter),
``loop://`` (bytes written come back on read), ``socket://127.0.0.1:PORT`` (the
simulator's virtual radio), ``spy:///dev/ttyUSB0?file=dump.txt`` (hex dump of
the traffic of a real port).

The frame loop must never stop because of the radio, so ``SerialTransport``
never raises after construction: ``write`` returns False when the bytes did not
go out, the link state says why, and a port that went away is reopened with
exponential back-off on later calls, without blocking or sleeping (time comes
from an injectable clock so the schedule is testable). One caveat: pyserial's
``socket://`` connect waits up to 5 s for a host that does not answer; on
loopback a closed port is refused at once.
"""

from __future__ import annotations

import enum
import queue
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import serial

DEFAULT_BAUDRATE = 115200
DEFAULT_WRITE_TIMEOUT = 0.02  # s; a frame is ~16 ms at 60 Hz
DEFAULT_BACKOFF_INITIAL = 0.05  # s
DEFAULT_BACKOFF_MAX = 2.0  # s
DEFAULT_TIMEOUTS_BEFORE_DOWN = 3


class LinkState(enum.Enum):
    """What the operator display shows for the radio link."""

    UP = "up"  # open, last write went out whole
    SLOW = "slow"  # open, last write timed out (bytes may be partly sent)
    DOWN = "down"  # closed after an error, reopening with back-off
    CLOSED = "closed"  # closed by the caller


@dataclass
class LinkStats:
    bytes_written: int = 0
    writes_ok: int = 0
    write_timeouts: int = 0
    errors: int = 0  # open failures and write errors
    reopen_attempts: int = 0
    reopens: int = 0  # successful opens after the first
    last_error: str = ""


Opener = Callable[..., Any]


class SerialTransport:
    """A pyserial port that reopens itself; ``write(bytes) -> bool`` never raises.

    ``url`` that pyserial does not know raises ValueError at construction (a
    configuration error). A port that cannot be opened yet (robot radio not
    plugged in) is not an error: the transport starts DOWN and keeps trying.
    ``timeouts_before_down`` consecutive write timeouts count as a dead link.
    """

    def __init__(
        self,
        url: str,
        *,
        baudrate: int = DEFAULT_BAUDRATE,
        write_timeout: float = DEFAULT_WRITE_TIMEOUT,
        backoff_initial: float = DEFAULT_BACKOFF_INITIAL,
        backoff_max: float = DEFAULT_BACKOFF_MAX,
        timeouts_before_down: int = DEFAULT_TIMEOUTS_BEFORE_DOWN,
        clock: Callable[[], float] = time.monotonic,
        opener: Opener = serial.serial_for_url,
    ) -> None:
        if baudrate <= 0:
            raise ValueError(f"baudrate must be positive, got {baudrate}")
        if not write_timeout > 0:
            raise ValueError(f"write_timeout must be positive (seconds), got {write_timeout}")
        if not 0 < backoff_initial <= backoff_max:
            raise ValueError(
                f"need 0 < backoff_initial <= backoff_max, got {backoff_initial}, {backoff_max}"
            )
        if timeouts_before_down < 1:
            raise ValueError(f"timeouts_before_down must be >= 1, got {timeouts_before_down}")
        self.url = url
        self.baudrate = baudrate
        self.write_timeout = write_timeout
        self.backoff_initial = backoff_initial
        self.backoff_max = backoff_max
        self.timeouts_before_down = timeouts_before_down
        self._clock = clock
        self._opener = opener
        self.stats = LinkStats()
        self._port: Any = None
        self._delay = backoff_initial
        self._next_attempt = clock()
        self._timeouts_in_row = 0
        self._ever_opened = False
        self.state = LinkState.DOWN
        # Validate the URL now (ValueError for an unknown scheme), without opening.
        opener(url, do_not_open=True)
        self._try_open()

    # --- opening --------------------------------------------------------

    def _try_open(self) -> bool:
        self.stats.reopen_attempts += self._ever_opened
        try:
            port = self._opener(
                self.url,
                baudrate=self.baudrate,
                timeout=0,  # reads never block the frame loop
                write_timeout=self.write_timeout,
            )
        except (serial.SerialException, OSError) as err:
            self._fail(f"open {self.url}: {err}")
            return False
        self._port = port
        if self._ever_opened:
            self.stats.reopens += 1
        self._ever_opened = True
        self._delay = self.backoff_initial
        self._timeouts_in_row = 0
        self.state = LinkState.UP
        return True

    def _fail(self, message: str) -> None:
        """Close, record the error and schedule the next open attempt."""
        self.stats.errors += 1
        self.stats.last_error = message
        self._close_port()
        self.state = LinkState.DOWN
        self._next_attempt = self._clock() + self._delay
        self._delay = min(self._delay * 2.0, self.backoff_max)

    def _close_port(self) -> None:
        if self._port is not None:
            try:
                self._port.close()
            except (serial.SerialException, OSError):
                pass  # closing a vanished port may fail; it is gone either way
            self._port = None

    @property
    def next_attempt_in(self) -> float:
        """Seconds until the next reopen attempt (0 when up or due)."""
        if self.state is not LinkState.DOWN:
            return 0.0
        return max(0.0, self._next_attempt - self._clock())

    def poll(self) -> LinkState:
        """Reopen the port if it is down and its back-off has elapsed."""
        if self.state is LinkState.DOWN and self._clock() >= self._next_attempt:
            self._try_open()
        return self.state

    # --- I/O --------------------------------------------------------------

    def write(self, data: bytes) -> bool:
        """Send ``data``; True only if all of it went out within the write timeout."""
        if self.poll() not in (LinkState.UP, LinkState.SLOW):
            return False
        try:
            written = self._port.write(data)
        except (serial.SerialTimeoutException, queue.Full):
            # loop:// signals a full buffer past write_timeout with queue.Full, not
            # SerialTimeoutException: the same slow link for the frame loop.
            self.stats.write_timeouts += 1
            self._timeouts_in_row += 1
            if self._timeouts_in_row >= self.timeouts_before_down:
                self._fail(f"write to {self.url}: {self._timeouts_in_row} timeouts in a row")
            else:
                self.state = LinkState.SLOW
            return False
        except (serial.SerialException, OSError) as err:
            self._fail(f"write to {self.url}: {err}")
            return False
        if written is not None and written != len(data):
            self._fail(f"write to {self.url}: {written} of {len(data)} bytes")
            return False
        self._timeouts_in_row = 0
        self.state = LinkState.UP
        self.stats.writes_ok += 1
        self.stats.bytes_written += len(data)
        return True

    def read(self, size: int = 4096) -> bytes:
        """Bytes available now (never blocks); b"" when down or nothing arrived."""
        if self.poll() not in (LinkState.UP, LinkState.SLOW):
            return b""
        try:
            data = self._port.read(size)
        except (serial.SerialException, OSError) as err:
            self._fail(f"read from {self.url}: {err}")
            return b""
        return bytes(data)

    def close(self) -> None:
        self._close_port()
        self.state = LinkState.CLOSED

    def __enter__(self) -> SerialTransport:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
