"""`mirosot bench bridge`: latency from a vision datagram sent on loopback to radio bytes written.

A sender process sends ``frames`` vision datagrams (seeded random but legal
positions, so the engine takes its real decisions) every ``interval_s`` to the
frame loop's UDP port; the loop runs as in ``mirosot play`` (the C engine with
the packaged tables, game state play, the radio on pyserial ``loop://``). For
each answered frame the latency is the time from just before ``sendto`` to
just after the transport's ``write`` returned, on ``time.perf_counter_ns``.
The loop's own frame time (datagram taken -> bytes written) and the bare
engine step are reported beside it.
"""

from __future__ import annotations

import multiprocessing
import os
import platform
import socket
import time
from typing import Any

import numpy as np

from engine_c import field as fld
from firmware_bridge import radio
from firmware_bridge.cobs import cobs_decode
from firmware_bridge.frameloop import FrameLoop, UdpVisionSource
from firmware_bridge.referee import RefereeCommand
from firmware_bridge.transport import LinkState, SerialTransport
from firmware_bridge.vision_udp import VisionPacket, pack_vision


def synthetic_frames(count: int, seed: int = 0) -> list[bytes]:
    """``count`` legal vision datagrams with robots and ball spread over the field."""
    rng = np.random.default_rng(seed)
    lim_x, lim_y = fld.HALF_LENGTH - 50.0, fld.HALF_WIDTH - 50.0
    out = []
    for i in range(count):
        ball = np.array([1.0, rng.uniform(-lim_x, lim_x), rng.uniform(-lim_y, lim_y)])
        teams = []
        for _ in range(2):
            rows = np.ones((5, 4))
            rows[:, 1] = rng.uniform(-lim_x, lim_x, 5)
            rows[:, 2] = rng.uniform(-lim_y, lim_y, 5)
            rows[:, 3] = rng.uniform(-np.pi, np.pi, 5)
            teams.append(rows)
        out.append(pack_vision(i, i / 60.0, ball, teams[0], teams[1]))
    return out


class _TimedVision:
    """Remembers which frame the loop took last."""

    def __init__(self, inner: UdpVisionSource) -> None:
        self.inner = inner
        self.stats = inner.stats
        self.last_frame = -1

    def wait(self, timeout: float) -> bool:
        return self.inner.wait(timeout)

    def latest(self) -> VisionPacket | None:
        packet = self.inner.latest()
        if packet is not None:
            self.last_frame = packet.frame
        return packet


class _TimedTransport:
    """Stamps each engine packet's write completion with the frame it answers."""

    def __init__(self, inner: SerialTransport, vision: _TimedVision, frames: int) -> None:
        self.inner = inner
        self.vision = vision
        self.written_ns = np.full(frames, -1, dtype=np.int64)
        self._drain = 0

    @property
    def state(self) -> LinkState:
        return self.inner.state

    def write(self, data: bytes) -> bool:
        ok = self.inner.write(data)
        done = time.perf_counter_ns()
        stop = radio.parse_raw(cobs_decode(data[1:-1])).stop_all  # after the stamp
        if ok and not stop and 0 <= self.vision.last_frame < len(self.written_ns):
            self.written_ns[self.vision.last_frame] = done
        self._drain += 1
        if self._drain % 64 == 0:
            self.inner.read(1 << 16)  # loop:// keeps what is written; do not let it grow
        return ok


def _send_frames(datagrams: list[bytes], port: int, interval_s: float, pipe: Any) -> None:
    sent = []
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        next_at = time.perf_counter()
        for datagram in datagrams:
            next_at += interval_s
            while (delay := next_at - time.perf_counter()) > 0:
                time.sleep(delay)
            sent.append(time.perf_counter_ns())  # CLOCK_MONOTONIC: the same in both processes
            sock.sendto(datagram, ("127.0.0.1", port))
    time.sleep(0.05)  # the last frame's answer goes out before the loop is told to end
    pipe.send(sent)
    pipe.close()


def _percentiles_us(values_ns: np.ndarray) -> dict[str, float]:
    us = values_ns / 1e3
    return {"p50": round(float(np.percentile(us, 50)), 1),
            "p99": round(float(np.percentile(us, 99)), 1),
            "max": round(float(us.max()), 1)}


def run_bridge_bench(frames: int = 2000, interval_s: float = 0.005,
                     seed: int = 0) -> dict[str, Any]:
    from engine_c import Engine

    datagrams = synthetic_frames(frames, seed)
    vision = _TimedVision(UdpVisionSource("udp://127.0.0.1:0"))
    port = int(vision.inner.address.rsplit(":", 1)[1])
    link = SerialTransport("loop://")
    transport = _TimedTransport(link, vision, frames)
    engine = Engine()
    loop = FrameLoop(engine, transport, vision, game_state=RefereeCommand.PLAY,
                     vision_timeout_s=1.0)
    # The vision system is another program: send from a child process, so the sender
    # never competes with the loop for the interpreter lock.
    ctx = multiprocessing.get_context("fork")
    receive_end, send_end = ctx.Pipe(duplex=False)
    sender = ctx.Process(target=_send_frames, args=(datagrams, port, interval_s, send_end),
                         daemon=True)
    sender.start()
    send_end.close()
    try:
        loop.run(should_stop=lambda: receive_end.poll(0))
        sent_ns = np.asarray(receive_end.recv(), dtype=np.int64)
    finally:
        sender.join(timeout=5.0)
        if sender.is_alive():
            sender.kill()
        receive_end.close()
        vision.inner.close()
        link.close()
    answered = (transport.written_ns >= 0) & (sent_ns >= 0)
    latency = transport.written_ns[answered] - sent_ns[answered]
    # The bare engine step on the same frames, for context.
    from firmware_bridge.vision_udp import unpack_vision

    bare = Engine()
    step_ns = []
    for datagram in datagrams[: min(frames, 1000)]:
        p = unpack_vision(datagram)
        t0 = time.perf_counter_ns()
        bare.step(p.ball, p.ours, p.theirs, game_state=1, frame=p.frame)
        step_ns.append(time.perf_counter_ns() - t0)
    lat = _percentiles_us(latency.astype(np.float64))
    return {
        "frame_latency_us_p50": lat["p50"],
        "frame_latency_us_p99": lat["p99"],
        "frame_latency_us_max": lat["max"],
        "loop_frame_time_us_p50": round(loop.times.percentile_ms(50) * 1e3, 1),
        "loop_frame_time_us_p99": round(loop.times.percentile_ms(99) * 1e3, 1),
        "engine_step_us_p50": _percentiles_us(np.array(step_ns, dtype=np.float64))["p50"],
        "engine_step_us_p99": _percentiles_us(np.array(step_ns, dtype=np.float64))["p99"],
        "frames_sent": frames,
        "frames_answered": int(answered.sum()),
        "frames_dropped_stale": int(vision.stats.stale),
        "interval_ms": interval_s * 1e3,
        "transport": "pyserial loop://",
        "machine": {"python": platform.python_version(), "platform": platform.platform(),
                    "processor": platform.processor() or platform.machine(),
                    "cpus": os.cpu_count()},
        "definition": "time.perf_counter_ns just before the vision datagram's sendto on "
                      "loopback UDP to just after the radio packet's transport write returned",
    }
