"""Fault injection on the match computer: nothing that can block runs on the frame thread.

Each test drives the real FrameLoop with the real SerialTransport / MatchLogWriter /
VisionReceiver around an injected fault: a radio port that vanishes and takes long to
come back, a port that stops taking bytes, a disk that stalls, ten times the vision
rate (the console that cannot draw is in tests/test_console.py). Time is a fake clock
wherever the loop reads one; the claim "the frame thread never blocks" is checked by
what can be observed without a wall clock: every blocking call of the fault is made on
another thread, and every frame offered is answered (the engine's packet, or a stop
while the link is in fault) while the fault lasts.
"""

from __future__ import annotations

import hashlib
import socket
import threading
from typing import Any

import serial
from waits import wait_readable

from engine_c import Engine, default_tables
from firmware_bridge.frameloop import FrameLoop, UdpVisionSource, engine_version
from firmware_bridge.matchlog import MatchLogWriter
from firmware_bridge.referee import RefereeCommand
from firmware_bridge.replay import verify
from firmware_bridge.transport import LinkState, SerialTransport
from tests.test_frameloop import Clock, FakeVision, decode, frame

FRAME_S = 1 / 60


class FakePort:
    """A pyserial-like port: records which thread called it; faults on demand."""

    def __init__(self, write_timeout: float | None) -> None:
        self.write_timeout = write_timeout  # None: a blocking write (the writer thread's)
        self.written: list[bytes] = []
        self.vanished = False
        self.drained = threading.Event()  # cleared: write blocks like a full buffer
        self.drained.set()
        self.blocking = threading.Event()  # a write is blocked in the full buffer
        self.threads: set[str] = set()

    def write(self, data: bytes) -> int:
        self.threads.add(threading.current_thread().name)
        if self.vanished:
            raise serial.SerialException("device reports readiness to read but returned no data")
        if not self.drained.is_set():
            self.blocking.set()
            if not self.drained.wait(30):
                raise serial.SerialTimeoutException("Write timeout")
        self.written.append(bytes(data))
        return len(data)

    def read(self, size: int = 1) -> bytes:
        return b""

    def close(self) -> None:
        self.threads.add(threading.current_thread().name)


class Radio:
    """The opener of a SerialTransport: the first port at once; a reopen blocks (on the
    helper thread, if the transport is right) until ``plug_in`` is set."""

    def __init__(self) -> None:
        self.ports: list[FakePort] = []
        self.plug_in = threading.Event()
        self.opening = threading.Event()
        self.open_threads: list[str] = []

    def __call__(self, url: str, **kwargs: Any) -> Any:
        if kwargs.get("do_not_open"):
            return None
        self.open_threads.append(threading.current_thread().name)
        if self.ports:  # a reopen: a slow connect (socket:// waits up to 5 s)
            self.opening.set()
            if not self.plug_in.wait(30):
                raise serial.SerialException("never plugged in")
        port = FakePort(kwargs["write_timeout"])
        self.ports.append(port)
        return port


def _ticks(loop: FrameLoop, vision: FakeVision, clock: Clock, first: int, count: int,
           settle: bool = False) -> None:
    """Frames ``first`` .. on the fake clock; ``settle``: let the writer thread finish
    each packet before the next frame, as a real frame period does (otherwise the ticks
    come faster than any thread and the newest packet replaces the waiting one)."""
    for n in range(first, first + count):
        vision.put(frame(n))
        assert loop.tick().vision_frame == n, "every frame offered is answered"
        clock.t += FRAME_S
        if settle:
            flush = getattr(loop.transport, "flush", None)
            if flush is not None:
                flush()


def _sent(port: FakePort) -> list[bool]:
    """stop_all of each packet the port took, in order."""
    return [decode(d).stop_all for d in port.written]


MAIN = threading.main_thread().name


def test_port_vanishes_and_comes_back_slowly() -> None:
    """Tried: the radio port fails mid-match and its reopen takes as long as the test
    wants (a socket:// connect to a host that does not answer). The frame loop answers
    every frame meanwhile, the reopen runs on the helper thread, the dropped packets are
    counted and shown, the first packet on the new port is a stop, then engine packets."""
    clock, radio_ = Clock(), Radio()
    transport = SerialTransport("socket://radio:1", opener=radio_, clock=clock,
                                backoff_initial=0.05)
    vision = FakeVision()
    loop = FrameLoop(Engine(), transport, vision, game_state=RefereeCommand.PLAY, clock=clock)
    first = radio_.ports[0]
    _ticks(loop, vision, clock, 1, 30, settle=True)
    assert transport.flush() and _sent(first) == [False] * 30
    first.vanished = True
    n = 31
    while transport.state is not LinkState.DOWN and n < 600:  # the failed write is taken
        _ticks(loop, vision, clock, n, 1, settle=True)
        n += 1
    assert transport.state is LinkState.DOWN
    while not radio_.opening.is_set() and n < 1200:  # the back-off (50 ms) elapses
        _ticks(loop, vision, clock, n, 1, settle=True)
        n += 1
    assert radio_.opening.wait(5.0), "a reopen started"
    _ticks(loop, vision, clock, n, 120)  # two seconds with the reopen stuck
    n += 120
    assert transport.reopening and transport.state is LinkState.DOWN
    assert loop.counters.frames == n - 1
    status = loop.status()
    assert status.link_state == "down" and status.link_dropped >= 120
    assert status.watchdog == "link error"
    radio_.plug_in.set()
    for k in range(n, n + 400):  # until the new port is handed over and takes packets
        _ticks(loop, vision, clock, k, 1, settle=True)
        if len(radio_.ports) == 2 and transport.flush() and len(radio_.ports[1].written) >= 5:
            break
    second = radio_.ports[1]
    assert _sent(second)[0], "after the outage the robots hear a stop first"
    assert not any(_sent(second)[1:]), "then the engine's commands again"
    assert transport.stats.reopens == 1 and loop.counters.stops.get("link error", 0) >= 1
    assert radio_.open_threads[0] == MAIN  # the constructor's open, before the match
    assert MAIN not in radio_.open_threads[1:], "reopening ran off the frame thread"
    assert MAIN not in first.threads | second.threads, "writes and closes too"
    transport.close()


def test_port_that_stops_taking_bytes() -> None:
    """Tried: the radio stops taking bytes for a second (a full buffer: the write blocks
    on the writer thread). Every frame is still answered at once; after a frame period
    with the packet still held the transport counts a write timeout on its clock, the
    link is SLOW and the watchdog sends stops (dropped while the port is full); when the
    port drains, the packet it held goes out, then a stop, then engine packets."""
    clock, radio_ = Clock(), Radio()
    transport = SerialTransport("socket://radio:1", opener=radio_, clock=clock,
                                write_timeout=0.02, timeouts_before_down=1000)
    vision = FakeVision()
    loop = FrameLoop(Engine(), transport, vision, game_state=RefereeCommand.PLAY, clock=clock)
    port = radio_.ports[0]
    assert port.write_timeout is None, "the writer thread writes without pyserial's timeout"
    _ticks(loop, vision, clock, 1, 10, settle=True)
    assert transport.flush()
    port.drained.clear()
    _ticks(loop, vision, clock, 11, 1)
    assert port.blocking.wait(5.0)
    _ticks(loop, vision, clock, 12, 60)  # a second more of stalled radio
    assert loop.counters.stops.get("link error", 0) >= 1, "the watchdog saw the stall"
    status = loop.status()
    assert status.link_state == "slow" and status.link_dropped >= 1
    assert transport.stats.write_timeouts >= 1 and loop.counters.frames == 71
    before = len(port.written)
    port.drained.set()
    for k in range(72, 672):
        _ticks(loop, vision, clock, k, 1, settle=True)
        if transport.flush() and len(port.written) >= before + 4:
            break
    after = _sent(port)[before:]
    first_stop = after.index(True)
    assert first_stop <= 1, "at most the packet the full port held, then a stop"
    assert not any(after[first_stop + 1:]), "then engine packets"
    assert transport.state is LinkState.UP
    assert MAIN not in port.threads, "no write on the frame thread"
    transport.close()


class StallingFile:
    """A file whose writes block until ``release`` (a disk that stalls)."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.release = threading.Event()
        self.threads: set[str] = set()

    def write(self, data: bytes) -> int:
        self.threads.add(threading.current_thread().name)
        self.release.wait(30)
        return int(self.inner.write(data))

    def flush(self) -> None:
        self.inner.flush()

    def fileno(self) -> int:
        return int(self.inner.fileno())

    def close(self) -> None:
        self.inner.close()


def test_a_stalled_disk_does_not_hold_up_frames(tmp_path: Any) -> None:
    """Tried: the match log's disk stalls for 300 frames. The frames are answered, the
    records wait in the writer thread's queue, and once the disk moves the log holds every
    record in order and replays identically."""
    clock = Clock()
    path = tmp_path / "stall.mlog"
    log = MatchLogWriter(path, hashlib.sha256(default_tables()).digest(), engine_version(),
                         clock=clock, background=True)
    stalling = StallingFile(log._file)  # noqa: SLF001 - the fault goes under the writer
    log._file = stalling  # type: ignore[assignment]  # noqa: SLF001
    radio_ = Radio()
    transport = SerialTransport("socket://radio:1", opener=radio_, clock=clock)
    vision = FakeVision()
    loop = FrameLoop(Engine(), transport, vision, log=log, game_state=RefereeCommand.PLAY,
                     clock=clock)
    _ticks(loop, vision, clock, 1, 300, settle=True)  # the radio keeps up, the disk does not
    assert loop.counters.frames == 300 and loop.log_error == ""
    stalling.release.set()
    transport.close()
    log.close()
    assert MAIN not in stalling.threads, "no disk write on the frame thread"
    report = verify(path, default_tables())
    assert report.identical and report.engine_outputs == 300, report.summary()


def test_ten_times_the_vision_rate() -> None:
    """Tried: 10 datagrams per frame on loopback UDP for 60 frames (600 Hz). Each tick
    answers the newest of its 10 and decodes that one only; the rest count as stale."""
    source = UdpVisionSource("udp://127.0.0.1:0")
    host, port = source.address[len("udp://"):].split(":")
    radio_ = Radio()
    clock = Clock()
    transport = SerialTransport("socket://radio:1", opener=radio_, clock=clock)
    loop = FrameLoop(Engine(), transport, source, game_state=RefereeCommand.PLAY, clock=clock)
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            for k in range(60):
                for n in range(10 * k + 1, 10 * k + 11):
                    sock.sendto(frame(n).raw, (host, int(port)))
                assert wait_readable(source.receiver)
                assert loop.tick().vision_frame == 10 * k + 10
                clock.t += FRAME_S
    finally:
        source.close()
        transport.close()
    stats = source.stats
    assert loop.counters.frames == 60 and stats.decoded == 60
    assert stats.received == 600 and stats.stale == 540 and stats.bad_total == 0


def test_soak_schedule_and_refusal(capsys: Any) -> None:
    """The soak's schedule puts every fault in its own window inside the run, and the
    CLI refuses a soak too short to hold them (the soak itself is a benchmark: a real-time
    match, recorded in benchmarks/bridge.md, not run here)."""
    from firmware_bridge.soak import FAULTS, schedule
    from mirosot.cli import main

    for seconds in (10.0, 600.0):
        faults = schedule(seconds)
        assert [f.kind for f in faults] == list(FAULTS)
        ends = [(f.start_s, f.start_s + f.length_s) for f in faults]
        assert all(0 < a < b <= seconds for a, b in ends)
        assert all(b1 <= a2 for (_, b1), (a2, _) in zip(ends, ends[1:], strict=False))
    assert main(["bench", "bridge", "--soak", "5", "--json"]) == 2
    assert "at least 10 s" in capsys.readouterr().err


def test_soak_probe_says_where_a_late_frame_went() -> None:
    """The soak's diagnosis of a late frame: the collector's pauses inside it (those
    outside it not counted), whether it fell in a fault window, and the frame thread's
    own CPU time since the mark."""
    import gc
    import time

    from firmware_bridge.soak import _schedstat, _TickProbe, _Windows

    probe = _TickProbe(started=100.0)
    probe.start()
    try:
        gc.collect()
    finally:
        probe.stop()
    assert probe.gc_counts[2] >= 1 and probe._on_gc not in gc.callbacks  # noqa: SLF001
    probe.gc_pauses = [(100.010, 100.015, 2), (100.018, 100.030, 0), (100.5, 100.6, 1)]
    probe.mark()
    spin = time.thread_time()
    while time.thread_time() - spin < 0.02:  # 20 ms of this thread's CPU, whatever the load
        pass
    probe.frame_late(100.005, 0.015)  # 100.005 .. 100.020
    windows = _Windows()
    windows.spans["disk_stall"] = [100.2, 100.4]
    probe.frame_late(100.35, 0.02)
    late = probe.late_report(windows, slack_s=0.1)
    assert (late[0]["at_s"], late[0]["ms"], late[0]["gc_ms"]) == (0.005, 15.0, 7.0)
    assert [r["in_fault_window"] for r in late] == [False, True]
    if _schedstat() is not None:  # Linux
        assert late[0]["cpu_ms"] >= 19.0
    assert probe.gc_report()["pauses_over_1ms"] == 3
    assert probe.gc_report()["longest_pause_ms"] == 100.0
