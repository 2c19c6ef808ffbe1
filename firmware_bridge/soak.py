"""`mirosot bench bridge --soak SECONDS`: the match computer against the simulator in real
time, with every fault of issue 21 injected on a schedule.

The simulator (``SimLink`` in real-time mode, 60 Hz, in a child process: on site the
camera and the robots are other machines, not threads of this interpreter) plays the
world, sends vision over loopback UDP and drives our robots from the radio bytes it
receives on ``socket://``;
the frame loop runs as in ``mirosot play``: the C engine with the packaged tables, the
radio through ``SerialTransport`` (writer thread), the match log on its writer thread,
the console drawing on its own thread. The faults, each in its own window (``schedule``):

- ``vision_gap``: the camera goes silent (the simulator's vision gap);
- ``vision_flood``: ten times the vision rate (nine stale copies of the previous frame
  sent with each frame);
- ``radio_gap``: the radio's TCP port closes and listens again (the port vanishes);
- ``radio_blocked``: the port takes no bytes (each write waits its timeout, then fails);
- ``console_stuck``: the display's output blocks (a paused terminal);
- ``disk_stall``: the match log's writes block.

Reported: frames published and answered, frames late (answered more than 16.7 ms after
the datagram was taken), and how many of those fall outside every fault window (aim:
0), frames dropped, packets dropped, stop packets by reason, and whether the match log
replays identically. Each late frame comes with where its time went (``_TickProbe``): the
frame thread's CPU time, its run-queue wait (runnable, but the machine gave it no CPU)
and the garbage collector's pauses inside it. Wall-clock figures: a benchmark, never a
test assertion.
"""

from __future__ import annotations

import gc
import hashlib
import io
import multiprocessing
import os
import platform
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import serial

from firmware_bridge.console import Console
from firmware_bridge.frameloop import FrameLoop, FrameTimes, UdpVisionSource, engine_version
from firmware_bridge.matchlog import MatchLogWriter
from firmware_bridge.referee import RefereeReceiver
from firmware_bridge.replay import verify
from firmware_bridge.simlink import SimLink, SimLinkOptions
from firmware_bridge.transport import SerialTransport

FAULTS = ("vision_gap", "vision_flood", "radio_gap", "radio_blocked", "console_stuck",
          "disk_stall")
FLOOD_COPIES = 9  # stale copies per frame: ten times the rate


@dataclass(frozen=True)
class Fault:
    kind: str
    start_s: float  # seconds after the match computer started
    length_s: float


def schedule(seconds: float) -> list[Fault]:
    """Each fault once, spread over the run (at 10 %, 23 %, ... of it, in seconds of
    frames published: the simulator's own clock restarts at half time); the vision
    and radio gaps are the simulator's (``SimLink`` options, ``sim_gap_start``)."""
    lengths = {"vision_gap": 0.4, "vision_flood": 5.0, "radio_gap": 0.5,
               "radio_blocked": 1.0, "console_stuck": 5.0, "disk_stall": 3.0}
    out = []
    for i, kind in enumerate(FAULTS):
        start = seconds * (0.1 + 0.13 * i)
        out.append(Fault(kind, start, min(lengths[kind], seconds * 0.05)))
    return out


def sim_gap_start(fault: Fault) -> float:
    """SimLink starts its gaps on the match clock, which restarts at half time: a gap
    scheduled later than the first half's last 10 s is played there instead."""
    from sim.config import SimConfig

    return min(fault.start_s, SimConfig().half_seconds - 10.0)


class _Windows:
    """Wall-clock windows (monotonic) of the faults as they really happened."""

    def __init__(self) -> None:
        self.spans: dict[str, list[float]] = {}
        self._lock = threading.Lock()

    def begin(self, kind: str) -> None:
        with self._lock:
            self.spans[kind] = [time.monotonic(), np.inf]

    def end(self, kind: str) -> None:
        with self._lock:
            self.spans[kind][1] = time.monotonic()

    def active(self, kind: str) -> bool:
        span = self.spans.get(kind)
        return span is not None and span[1] == np.inf

    def contains(self, t: float, slack_s: float) -> bool:
        return any(a - slack_s <= t <= b + slack_s for a, b in self.spans.values())


class _SoakLink(SimLink):
    """SimLink that floods vision in its window (on the seconds of frames published),
    stamps the wall windows of its faults and publishes that clock (``clock``, shared
    with the match computer's process). Its vision and radio gaps are SimLink's own,
    on the match clock of the first half (``sim_gap_start``)."""

    def __init__(self, options: SimLinkOptions, windows: _Windows, faults: dict[str, Fault],
                 clock: Any) -> None:
        super().__init__(options)
        self.windows = windows
        self.faults = faults
        self.flood = faults["vision_flood"]
        self.clock = clock
        self._previous: bytes | None = None
        self._real_send = self.vision.send
        self.vision.send = self._send  # type: ignore[method-assign]
        self.datagrams = 0
        self.frames_published = 0

    def _send(self, datagram: bytes) -> None:
        t = self.frames_published / self.config.fps
        self.clock.value = t
        flooding = self.flood.start_s <= t < self.flood.start_s + self.flood.length_s
        if flooding and not self.windows.active("vision_flood"):
            self.windows.begin("vision_flood")
        elif not flooding and self.windows.active("vision_flood"):
            self.windows.end("vision_flood")
        if flooding and self._previous is not None:
            for _ in range(FLOOD_COPIES):
                self._real_send(self._previous)
                self.datagrams += 1
        self._real_send(datagram)
        self.datagrams += 1
        self.frames_published += 1
        self._previous = datagram

    def _vision_gap(self, wall_s: float) -> None:
        self.windows.begin("vision_gap")
        super()._vision_gap(wall_s)
        self.windows.end("vision_gap")

    def _radio_gap(self, wall_s: float) -> None:
        self.windows.begin("radio_gap")
        super()._radio_gap(wall_s)
        self.windows.end("radio_gap")


class _BlockablePort:
    """A pyserial port whose writes, while ``blocked``, wait as a full buffer does
    (the transport's writer thread writes without a pyserial timeout)."""

    def __init__(self, port: Any, blocked: threading.Event) -> None:
        self._port = port
        self._blocked = blocked

    def write(self, data: bytes) -> Any:
        while self._blocked.is_set():
            time.sleep(0.002)
        return self._port.write(data)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._port, name)


class _StallingFile:
    def __init__(self, inner: Any, stalled: threading.Event) -> None:
        self._inner = inner
        self._stalled = stalled

    def write(self, data: bytes) -> int:
        while self._stalled.is_set():
            time.sleep(0.01)
        return int(self._inner.write(data))

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


class _StuckOut(io.StringIO):
    def __init__(self, stuck: threading.Event) -> None:
        super().__init__()
        self._stuck = stuck

    def write(self, text: str) -> int:
        while self._stuck.is_set():
            time.sleep(0.01)
        return super().write(text[-200:])  # keep the buffer small over a long run


SCHEDSTAT = "/proc/thread-self/schedstat"  # Linux: cpu ns, run-queue wait ns, slices


def _schedstat() -> tuple[int, int] | None:
    try:
        with open(SCHEDSTAT, encoding="ascii") as f:
            cpu, wait, _ = f.read().split()
        return int(cpu), int(wait)
    except (OSError, ValueError):
        return None


class _TickProbe:
    """Where a late frame's time went (the soak's diagnosis; ``mirosot play`` runs
    without it). Marked when the frame thread has taken the datagram (the frame's
    ``arrived``); after the tick a late frame gets the frame thread's CPU time and
    run-queue wait since the mark (``/proc/thread-self/schedstat``: time runnable but
    not running is the machine's, not the program's) and the garbage collector's pauses
    that overlap it. What is left is the thread waiting on something of ours (the GIL
    held by another thread, a lock)."""

    def __init__(self, started: float) -> None:
        self.started = started
        self.mark_stat: tuple[int, int] | None = None
        self.gc_pauses: list[tuple[float, float, int]] = []  # start, end, generation
        self.gc_counts = [0, 0, 0]
        self._gc_start = 0.0
        self.late: list[tuple[float, dict[str, Any]]] = []  # arrived, where its time went

    def mark(self) -> None:
        self.mark_stat = _schedstat()

    def _on_gc(self, phase: str, info: dict[str, int]) -> None:
        if phase == "start":
            self._gc_start = time.monotonic()
            return
        gen = int(info.get("generation", 0))
        self.gc_counts[gen] += 1
        end = time.monotonic()
        if end - self._gc_start > 1e-3:  # the long ones only
            self.gc_pauses.append((self._gc_start, end, gen))

    def start(self) -> None:
        gc.callbacks.append(self._on_gc)

    def stop(self) -> None:
        if self._on_gc in gc.callbacks:
            gc.callbacks.remove(self._on_gc)

    def frame_late(self, arrived: float, duration: float) -> None:
        now = _schedstat()
        cpu = wait = None
        if now is not None and self.mark_stat is not None:
            cpu = round((now[0] - self.mark_stat[0]) / 1e6, 3)
            wait = round((now[1] - self.mark_stat[1]) / 1e6, 3)
        end = arrived + duration
        gc_ms = sum(max(0.0, min(b, end) - max(a, arrived)) for a, b, _ in self.gc_pauses)
        self.late.append((arrived, {"at_s": round(arrived - self.started, 3),
                                    "ms": round(duration * 1e3, 3), "cpu_ms": cpu,
                                    "runq_wait_ms": wait, "gc_ms": round(gc_ms * 1e3, 3)}))

    def late_report(self, windows: _Windows, slack_s: float, most: int = 50) -> list[dict]:
        """The first ``most`` late frames, each marked in a fault window or not (the
        windows complete: the simulator's come back at the end)."""
        return [dict(rec, in_fault_window=windows.contains(arrived, slack_s))
                for arrived, rec in self.late[:most]]

    def gc_report(self) -> dict[str, Any]:
        longest = max((b - a for a, b, _ in self.gc_pauses), default=0.0)
        return {"collections": list(self.gc_counts), "pauses_over_1ms": len(self.gc_pauses),
                "longest_pause_ms": round(longest * 1e3, 3)}


def _percentiles_ms(values: list[float]) -> dict[str, float]:
    if not values:
        return {"p50": float("nan"), "p99": float("nan"), "max": float("nan")}
    ms = np.asarray(values) * 1e3
    return {"p50": round(float(np.percentile(ms, 50)), 3),
            "p99": round(float(np.percentile(ms, 99)), 3), "max": round(float(ms.max()), 3)}


def _simulate(options: SimLinkOptions, faults: dict[str, Fault], clock: Any, ready: Any,
              pipe: Any) -> None:
    """The child process: the simulator's side of the soak; its figures back by pipe."""
    windows = _Windows()
    link = _SoakLink(options, windows, faults, clock)
    ready.send(link.radio_url)
    try:
        result = link.run()
    finally:
        link.close()
    pipe.send({"result": result, "spans": windows.spans,
               "frames_published": link.frames_published, "datagrams": link.datagrams})


def run_soak(seconds: float = 600.0, seed: int = 0, log_dir: str | None = None,
             opponent: str = "tier3") -> dict[str, Any]:
    """Play ``seconds`` of match time with every fault of ``schedule``; the report."""
    from engine_c import Engine, default_tables

    if not (np.isfinite(seconds) and seconds >= 10):
        raise ValueError(f"a soak needs at least 10 s, got {seconds}")
    from sim.bench import cpu_model

    load_at_start = list(os.getloadavg())
    faults = {f.kind: f for f in schedule(seconds)}
    windows = _Windows()
    tables = default_tables()
    own_dir = tempfile.TemporaryDirectory() if log_dir is None else None
    log_path = Path(own_dir.name if own_dir else log_dir) / f"soak-{seed}-{os.getpid()}.mlog"

    vision = UdpVisionSource("udp://127.0.0.1:0")
    referee = RefereeReceiver("udp://127.0.0.1:0")
    options = SimLinkOptions(
        seconds=seconds, seed=seed, opponent=opponent, lockstep=False,
        vision_address=vision.address, referee_address=referee.address, radio_port=0,
        connect_timeout_s=10.0,
        vision_gap=(sim_gap_start(faults["vision_gap"]), faults["vision_gap"].length_s),
        radio_gap=(sim_gap_start(faults["radio_gap"]), faults["radio_gap"].length_s))
    ctx = multiprocessing.get_context("fork")
    match_clock = ctx.Value("d", 0.0, lock=False)
    ready_rx, ready_tx = ctx.Pipe(duplex=False)
    result_rx, result_tx = ctx.Pipe(duplex=False)
    child = ctx.Process(target=_simulate, args=(options, faults, match_clock, ready_tx,
                                                 result_tx), daemon=True)
    child.start()
    ready_tx.close()
    result_tx.close()
    if not ready_rx.poll(60):
        child.kill()
        raise RuntimeError("the simulator did not start")
    radio_url = ready_rx.recv()
    blocked, stalled, stuck = threading.Event(), threading.Event(), threading.Event()

    def opener(url: str, **kwargs: Any) -> Any:
        port = serial.serial_for_url(url, **kwargs)
        if kwargs.get("do_not_open"):
            return port
        return _BlockablePort(port, blocked)

    transport = SerialTransport(radio_url, opener=opener)
    log = MatchLogWriter(log_path, hashlib.sha256(tables).digest(), engine_version(),
                         background=True)
    log._file = _StallingFile(log._file, stalled)  # type: ignore[assignment]  # noqa: SLF001
    console = Console(None, keys=None, display="plain", out=_StuckOut(stuck),
                      refresh_s=0.25)  # the live panel's rate, on a status line
    loop = FrameLoop(Engine(tables), transport, vision, referee=referee, log=log)
    loop.times = FrameTimes(keep_history=True)
    harness = {"radio_blocked": blocked, "disk_stall": stalled, "console_stuck": stuck}

    started = time.monotonic()
    answered: set[int] = set()
    child_report: dict[str, Any] = {}
    probe = _TickProbe(started)
    take_latest = vision.latest

    def latest() -> Any:
        packet = take_latest()
        probe.mark()  # the frame's `arrived` is stamped right after this returns
        return packet

    vision.latest = latest  # type: ignore[method-assign]
    slack = 0.1  # a frame that arrived just before a window opened or after it closed
    try:
        gc.collect()  # the setup's garbage collected before the match, not during it
        probe.start()
        while True:
            if result_rx.poll(0):
                child_report = result_rx.recv()
                break
            if not child.is_alive():
                break
            late_before = loop.times.late
            result = loop.tick(loop.next_wait())
            if loop.times.late != late_before:
                arrived, duration = loop.times.late_frames[-1]
                probe.frame_late(arrived, duration)
            if result.vision_frame is not None:
                answered.add(result.vision_frame)
            console.show(loop.status)
            match_s = float(match_clock.value)
            for kind, event in harness.items():
                f = faults[kind]
                inside = f.start_s <= match_s < f.start_s + f.length_s
                if inside and not event.is_set():
                    windows.begin(kind)
                    event.set()
                elif not inside and event.is_set():
                    event.clear()
                    windows.end(kind)
    finally:
        probe.stop()
        for kind, event in harness.items():
            if event.is_set():
                event.clear()
                windows.end(kind)
        child.join(timeout=30)
        if child.is_alive():
            child.kill()
        wall_s = time.monotonic() - started
        console.close()
        transport.close()
        log.close()
        vision.close()
        referee.close()
    sim_result = child_report.get("result")
    windows.spans.update(child_report.get("spans", {}))
    report = verify(log_path, tables)
    times = loop.times
    late_outside = sum(not windows.contains(t, slack) for t, _ in times.late_frames)
    vstats, lstats = vision.stats, transport.stats
    out = {
        "seconds": seconds,
        "wall_seconds": round(wall_s, 1),
        "frames_published": child_report.get("frames_published", 0),
        "datagrams_sent": child_report.get("datagrams", 0),
        "frames_answered": loop.counters.frames,
        "distinct_frames_answered": len(answered),
        "frames_dropped": child_report.get("frames_published", 0) - len(answered),
        "frames_late": times.late,
        "frames_late_outside_faults": late_outside,
        "late_threshold_ms": round(times.late_s * 1e3, 2),
        "late_frames": probe.late_report(windows, slack),
        "gc": probe.gc_report(),
        "frame_time_ms": _percentiles_ms(times.history or []),
        "packets": loop.counters.packets,
        "packets_dropped": lstats.dropped,
        "stops": dict(loop.counters.stops),
        "link": {"errors": lstats.errors, "reopens": lstats.reopens,
                 "write_timeouts": lstats.write_timeouts, "last_error": lstats.last_error},
        "vision": {"received": vstats.received, "decoded": vstats.decoded,
                   "stale": vstats.stale, "bad": vstats.bad_total},
        "console": {"draws": console.draws, "draws_skipped": console.draws_skipped},
        "log_error": loop.log_error,
        "log_verifies": bool(report.identical),
        "log_outputs": report.outputs,
        "sim": None if sim_result is None else {
            "frames": sim_result.frames, "packets": sim_result.packets,
            "stop_packets": sim_result.stop_packets,
            "radio_gap_reconnected": sim_result.radio_gap_reconnected,
            "radio_gap_first_flags": sim_result.radio_gap_first_flags,
            "vision_gap_stop_after_s": sim_result.vision_gap_stop_after_s,
            "score": sim_result.score},
        "faults": [{"kind": k, "match_start_s": round(faults[k].start_s, 2),
                    "length_s": faults[k].length_s,
                    "wall_window_s": None if k not in windows.spans else
                    [round(v - started, 3) for v in windows.spans[k]]}
                   for k in FAULTS],
        "machine": {"python": platform.python_version(), "platform": platform.platform(),
                    "cpu_model": cpu_model(), "cpus": os.cpu_count(),
                    "load_average_at_start": load_at_start,
                    "load_average": list(os.getloadavg())},
    }
    if own_dir is not None:
        own_dir.cleanup()
    return out
