"""Serial transports for the radio, through pyserial's ``serial_for_url``.

Any pyserial URL works: a real port (``/dev/ttyUSB0``, baud rate a parameter),
``loop://`` (bytes written come back on read), ``socket://127.0.0.1:PORT`` (the
simulator's virtual radio), ``spy:///dev/ttyUSB0?file=dump.txt`` (hex dump of
the traffic of a real port).

The frame loop must never stop because of the radio, so ``SerialTransport``
never raises after construction: ``write`` returns False when the bytes did not
go out (counted in ``stats.dropped``), the link state says why, and a port that
went away is reopened with exponential back-off on later calls (time comes from
an injectable clock so the schedule is testable).

Nothing that can take long runs on the caller's (the frame loop's) thread: a
write waits at most ``write_timeout`` (default 5 ms, under a third of a 16.7 ms
frame at 60 Hz); reopening a lost port (pyserial's ``socket://`` connect waits
up to 5 s for a host that does not answer) and closing a failed one (closing a
USB serial port with bytes still queued can wait for them to drain) run on a
helper thread, started by ``spawn`` (a daemon thread by default; tests pass a
function that runs it at once). Until the reopened port is handed back, writes
return False at once. Only the first open, in the constructor, happens on the
caller's thread: before a match, not during one.
"""

from __future__ import annotations

import collections
import enum
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import serial

DEFAULT_BAUDRATE = 115200
DEFAULT_WRITE_TIMEOUT = 0.02  # s: how long the port may hold one packet (transport clock)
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
    dropped: int = 0  # write() calls whose bytes did not go out (down, reopening, timeout)
    writer_replaced: int = 0  # of those: a waiting packet replaced by a newer one


Opener = Callable[..., Any]
Spawn = Callable[[Callable[[], None]], None]


def spawn_daemon(work: Callable[[], None]) -> None:
    """Run ``work`` on a new daemon thread (the default ``spawn`` of SerialTransport)."""
    threading.Thread(target=work, name="radio-reopen", daemon=True).start()


def run_now(work: Callable[[], None]) -> None:
    """Run ``work`` on the calling thread (for tests and single-threaded embedders)."""
    work()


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
        spawn: Spawn = spawn_daemon,
        write_thread: bool = True,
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
        self._spawn = spawn
        self._lock = threading.Lock()
        self._opening = False  # an open attempt is running on the helper thread
        self._handover: tuple[Any, str] | None = None  # (port or None, error) from it
        self._closed = False
        self._writer: _PortWriter | None = None
        self._busy_since: float | None = None  # transport clock: the writer took a packet
        self.stats = LinkStats()
        self._port: Any = None
        self._delay = backoff_initial
        self._next_attempt = clock()
        self._timeouts_in_row = 0
        self._ever_opened = False
        self.state = LinkState.DOWN
        # Validate the URL now (ValueError for an unknown scheme), without opening.
        opener(url, do_not_open=True)
        if write_thread:  # after the URL check: a refused URL leaves no thread behind
            self._writer = _PortWriter(url)
        port, error = self._open_port()
        self._install(port, error)

    # --- opening --------------------------------------------------------

    def _open_port(self) -> tuple[Any, str]:
        """One open attempt (any thread): (port, "") or (None, the error)."""
        try:
            port = self._opener(
                self.url,
                baudrate=self.baudrate,
                timeout=0,  # reads never block the frame loop
                # the writer thread may block; its timeout is kept on the transport's clock
                # (pyserial's own can fire after a complete write when the thread was
                # descheduled, a false "slow link" on a loaded machine)
                write_timeout=None if self._writer is not None else self.write_timeout,
            )
        except (serial.SerialException, OSError) as err:
            return None, f"open {self.url}: {err}"
        return port, ""

    def _open_in_background(self) -> None:
        """The helper thread's work: open, then hand the result to the caller's thread."""
        port, error = self._open_port()
        with self._lock:
            if not self._closed:
                self._handover = (port, error)
                return
        if port is not None:  # closed meanwhile: nobody will take it
            _close_quietly(port)

    def _start_reopen(self) -> None:
        self.stats.reopen_attempts += 1  # every attempt after the constructor's
        self._opening = True
        self._spawn(self._open_in_background)

    def _collect(self) -> None:
        """Take the helper thread's finished open attempt, if there is one."""
        with self._lock:
            done, self._handover = self._handover, None
        if done is None:
            return
        self._opening = False
        self._install(*done)

    def _install(self, port: Any, error: str) -> bool:
        if port is None:
            self._fail(error)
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
        """Let go of the port; the close itself runs on the helper thread (it may block)."""
        if self._port is not None:
            port, self._port = self._port, None
            self._spawn(lambda: _close_quietly(port))

    @property
    def next_attempt_in(self) -> float:
        """Seconds until the next reopen attempt (0 when up or due)."""
        if self.state is not LinkState.DOWN:
            return 0.0
        return max(0.0, self._next_attempt - self._clock())

    @property
    def reopening(self) -> bool:
        """An open attempt is running on the helper thread."""
        return self._opening

    def poll(self) -> LinkState:
        """Take a finished reopen; start one if the port is down and its back-off elapsed.
        Never waits: the attempt runs on the helper thread (``spawn``)."""
        if self._opening:
            self._collect()
        if (self.state is LinkState.DOWN and not self._opening
                and self._clock() >= self._next_attempt):
            self._start_reopen()
            if self._opening:
                self._collect()  # spawn may have run it already (run_now)
        return self.state

    # --- I/O --------------------------------------------------------------

    def write(self, data: bytes) -> bool:
        """Send ``data``; False (counted in ``stats.dropped``) when it did not go out.

        With the writer thread (the default) the caller never waits for the port: the
        packet is handed to the thread, and True means it is on its way (written in
        order after those the thread holds). The thread holds at most
        ``WRITER_QUEUE`` packets (three frames); a packet beyond that pushes out the
        oldest waiting one (newest wins, counted in ``stats.dropped`` and
        ``writer_replaced``): a port that slow is stalled anyway. False means this packet
        will not go out: the link is down, or an earlier write is found to have failed
        (taken now: the link goes SLOW or DOWN as with an inline write, and the frame
        loop's watchdog sees the failure at once). After a failed write the thread
        drops what was waiting and takes nothing until the failure is taken, so the
        first packet after a fault is the one the watchdog chose then (a stop).
        A port that holds one packet for longer than ``write_timeout`` on the
        transport's clock is a write timeout (SLOW; ``timeouts_before_down`` of them
        close and reopen it, which also ends the blocked write): the packet and those
        waiting are dropped. Without the thread
        (``write_thread=False``) the write runs here and waits up to write_timeout.
        """
        ok = self._write_threaded(data) if self._writer is not None else self._write_inline(data)
        if not ok:
            self.stats.dropped += 1
        return ok

    def _write_inline(self, data: bytes) -> bool:
        if self.poll() not in (LinkState.UP, LinkState.SLOW):
            return False
        return self._account(len(data), *_port_write(self._port, data))

    def _write_threaded(self, data: bytes) -> bool:
        assert self._writer is not None
        taken = self._take_write_result()
        if self.poll() not in (LinkState.UP, LinkState.SLOW):
            return False
        if taken is False:
            return False  # the earlier packet did not go out: report it, drop this one
        now = self._clock()
        if not self._writer.busy:
            self._busy_since = now
        elif self._busy_since is not None and now - self._busy_since > self.write_timeout:
            # the port has held a packet longer than a write may take: a write timeout
            self._busy_since = now  # the next one counts from here
            self._writer.discard_waiting()
            self._account(0, "timeout", "")
            return False
        outcome = self._writer.submit(self._port, data)
        if outcome == "refused":  # a write failed just now: take it, drop this one
            self._take_write_result()
            return False
        if outcome == "replaced":
            self.stats.dropped += 1  # an older packet that had not started: replaced
            self.stats.writer_replaced += 1
        return True

    def _take_write_result(self) -> bool | None:
        """Account for the writer thread's finished writes: None if none, else whether all
        of them went out."""
        assert self._writer is not None
        ok: bool | None = None
        for port, size, outcome, message in self._writer.take_results():
            if port is not self._port:
                continue  # a port closed meanwhile (a read error): its outcome is moot
            went = self._account(size, outcome, message)
            ok = went if ok is None else ok and went
        return ok

    def _account(self, size: int, outcome: str, message: str) -> bool:
        """State and counters after one write of ``size`` bytes ended with ``outcome``."""
        if outcome == "timeout":
            self.stats.write_timeouts += 1
            self._timeouts_in_row += 1
            if self._timeouts_in_row >= self.timeouts_before_down:
                self._fail(f"write to {self.url}: {self._timeouts_in_row} timeouts in a row")
            else:
                self.state = LinkState.SLOW
            return False
        if outcome == "error":
            self._fail(f"write to {self.url}: {message}")
            return False
        self._timeouts_in_row = 0
        self.state = LinkState.UP
        self.stats.writes_ok += 1
        self.stats.bytes_written += size
        return True

    def flush(self, timeout: float = 1.0) -> bool:
        """Wait (at most ``timeout`` s) until the writer thread has written what it holds;
        True if it is idle and all of that went out (then counted in ``stats``); a
        failure is left for the next ``write`` to take (it reaches the caller there, as
        always). For the exit path and tests, never per frame."""
        if self._writer is None:
            return True
        idle = self._writer.wait_idle(timeout)
        if self._writer.failed:
            return False
        self._take_write_result()  # all went out: count them now
        return idle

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
        if self._writer is not None:
            self.flush(self.write_timeout + 0.5)  # the last packets (exit stops) go out
            self._take_write_result()
            self._writer.stop()
        with self._lock:
            self._closed = True
            done, self._handover = self._handover, None
        if done is not None and done[0] is not None:  # an attempt already handed back
            self._spawn(lambda: _close_quietly(done[0]))
        self._opening = False
        self._close_port()
        self.state = LinkState.CLOSED

    def __enter__(self) -> SerialTransport:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _close_quietly(port: Any) -> None:
    try:
        port.close()
    except (serial.SerialException, OSError):
        pass  # closing a vanished port may fail; it is gone either way


def _port_write(port: Any, data: bytes) -> tuple[str, str]:
    """One pyserial write: ("ok", ""), ("timeout", "") or ("error", message)."""
    try:
        written = port.write(data)
    except (serial.SerialTimeoutException, queue.Full):
        # loop:// signals a full buffer past write_timeout with queue.Full, not
        # SerialTimeoutException: the same slow link for the frame loop.
        return "timeout", ""
    except (serial.SerialException, OSError) as err:
        return "error", str(err)
    if written is not None and written != len(data):
        return "error", f"{written} of {len(data)} bytes"
    return "ok", ""


WRITER_QUEUE = 3  # packets the writer thread holds besides the one it writes


class _PortWriter:
    """The writer thread of a SerialTransport: writes packets in order, one at a time;
    ``submit`` never waits (beyond WRITER_QUEUE waiting packets the oldest is dropped)
    and the transport accounts for each finished write through ``take_results``."""

    def __init__(self, url: str) -> None:
        self._cv = threading.Condition()
        self._pending: collections.deque[tuple[Any, bytes]] = collections.deque()
        self._results: list[tuple[Any, int, str, str]] = []
        self._writing = False
        self._stopping = False
        self._thread = threading.Thread(target=self._run, name=f"radio-writer {url}",
                                        daemon=True)
        self._thread.start()

    @property
    def busy(self) -> bool:
        return self._writing or bool(self._pending)

    @property
    def failed(self) -> bool:
        """A failed write is waiting to be taken."""
        with self._cv:
            return any(outcome != "ok" for _, _, outcome, _ in self._results)

    def submit(self, port: Any, data: bytes) -> str:
        """Queue ``data``: "queued", "replaced" (the oldest waiting packet was dropped
        for it) or "refused" (a failed write is waiting to be taken)."""
        with self._cv:
            if any(outcome != "ok" for _, _, outcome, _ in self._results):
                return "refused"
            replaced = len(self._pending) >= WRITER_QUEUE
            if replaced:
                self._pending.popleft()
            self._pending.append((port, data))
            self._cv.notify_all()
        return "replaced" if replaced else "queued"

    def discard_waiting(self) -> None:
        """Drop the packets not started (the port is stalled: a stop must come first)."""
        with self._cv:
            self._pending.clear()

    def take_results(self) -> list[tuple[Any, int, str, str]]:
        """(port, size, outcome, message) of each write finished since the last call."""
        with self._cv:
            done, self._results = self._results, []
        return done

    def wait_idle(self, timeout: float) -> bool:
        with self._cv:
            return self._cv.wait_for(lambda: not self.busy, timeout)

    def stop(self) -> None:
        with self._cv:
            self._stopping = True
            self._cv.notify_all()

    def _run(self) -> None:
        while True:
            with self._cv:
                self._cv.wait_for(lambda: bool(self._pending) or self._stopping)
                if not self._pending:
                    return
                port, data = self._pending.popleft()
                self._writing = True
            outcome, message = _port_write(port, data)
            with self._cv:
                self._results.append((port, len(data), outcome, message))
                if outcome != "ok":
                    self._pending.clear()  # written after a failure they would overtake a stop
                self._writing = False
                self._cv.notify_all()
