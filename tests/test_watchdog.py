"""Watchdog and fail-safe: stale vision, link errors, and every exit path sends stop."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from firmware_bridge import radio
from firmware_bridge.referee import RefereeCommand
from firmware_bridge.replay import verify
from firmware_bridge.vision_udp import pack_vision
from firmware_bridge.watchdog import StopReason, StopSignals, Watchdog, send_exit_stops
from tests.test_frameloop import decode, frame, make_loop

REPO = Path(__file__).resolve().parents[1]


def test_watchdog_trips_at_the_timeout_and_paces_stops() -> None:
    w = Watchdog(vision_timeout_s=0.1, stop_interval_s=0.02)
    assert w.stop_due(0.0) is StopReason.NO_VISION, "no frame yet: robots must stand"
    w.vision_fresh(10.0)
    assert w.stop_due(10.0999) is None
    assert w.stop_due(10.1) is StopReason.NO_VISION
    w.stop_sent(10.1, went_out=True)
    assert w.stop_due(10.11) is None, "paced"
    assert w.stop_due(10.12) is StopReason.NO_VISION
    assert w.trips == 1
    w.vision_fresh(10.2)
    assert w.reason(10.2) is None
    assert w.seconds_until_due(10.25) == pytest.approx(0.05)


def test_link_fault_holds_until_a_stop_goes_out() -> None:
    w = Watchdog()
    w.vision_fresh(0.0)
    w.link_failed()
    assert w.stop_due(0.001) is StopReason.LINK
    w.stop_sent(0.001, went_out=False)
    assert w.link_fault
    w.stop_sent(0.03, went_out=True)
    assert not w.link_fault and w.reason(0.031) is None


def test_bad_parameters() -> None:
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError):
            Watchdog(vision_timeout_s=bad)
        with pytest.raises(ValueError):
            Watchdog(stop_interval_s=bad)


def test_loop_stops_robots_when_vision_stops() -> None:
    loop, vision, transport, clock = make_loop(game_state=RefereeCommand.PLAY,
                                               vision_timeout_s=0.1)
    vision.put(frame(1))
    loop.tick()
    start = clock.t
    sent_at: list[float] = []
    while clock.t < start + 0.3:
        clock.t += 0.001
        if loop.tick().sent is not None:
            sent_at.append(clock.t - start)
    assert sent_at[0] == pytest.approx(0.1, abs=0.0015), "first stop at the timeout"
    assert all(decode(d).stop_all for d in transport.written[1:])
    assert len(sent_at) == pytest.approx(0.2 * 60, abs=2), "then one per frame period"
    vision.put(frame(2))
    assert not decode(loop.tick().sent or b"").stop_all, "fresh vision: engine again"


def test_loop_stops_robots_after_a_link_error() -> None:
    loop, vision, transport, clock = make_loop(game_state=RefereeCommand.PLAY)
    vision.put(frame(1))
    loop.tick()
    transport.ok = False  # the port went away
    vision.put(frame(2))
    loop.tick()  # this write fails
    clock.t += 0.01
    vision.put(frame(3))
    result = loop.tick()
    assert result.stop_reason is StopReason.LINK and decode(result.sent or b"").stop_all
    transport.ok = True
    clock.t += 0.02
    assert loop.tick().stop_reason is StopReason.LINK, "stops until one goes out"
    vision.put(frame(4))
    clock.t += 0.01
    assert not decode(loop.tick().sent or b"").stop_all, "after a stop got through: engine"


def test_exit_stops_on_an_up_link_and_on_a_dead_one() -> None:
    loop, _, transport, _ = make_loop()
    assert send_exit_stops(loop) == 3
    assert all(decode(d).stop_all for d in transport.written)
    transport.ok = False
    t = [0.0]
    n = send_exit_stops(loop, deadline_s=0.1, clock=lambda: t[0],
                        sleep=lambda s: t.__setitem__(0, t[0] + s))
    assert n == 0 and len(transport.written) > 4, "kept trying until the deadline"


def test_stop_signals_turn_sigint_into_a_flag() -> None:
    before = signal.getsignal(signal.SIGINT)  # SIG_IGN when started in the background
    with StopSignals() as signals:
        # raise_signal runs the Python handler before it returns (no sleep-then-assume)
        signal.raise_signal(signal.SIGINT)
        assert signals.requested and signals.signal_name == "SIGINT"
        with pytest.raises(KeyboardInterrupt):
            signal.raise_signal(signal.SIGINT)  # the second one insists
    assert signal.getsignal(signal.SIGINT) is before  # the previous handler is back


class Sink:
    """A TCP server standing in for the radio (socket://), keeping every byte."""

    def __init__(self) -> None:
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.port = self.sock.getsockname()[1]
        self.data = bytearray()
        self.stop = threading.Event()
        self.drained = threading.Event()  # a client closed and every byte it sent is in
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while not self.stop.is_set():
            try:
                conn, _ = self.sock.accept()
            except (TimeoutError, OSError):
                continue
            conn.settimeout(0.05)
            with conn:
                while not self.stop.is_set():
                    try:
                        chunk = conn.recv(4096)
                    except TimeoutError:
                        continue
                    if not chunk:
                        self.drained.set()
                        break
                    self.data += chunk

    def close(self) -> None:
        self.stop.set()
        self.thread.join(timeout=2)
        self.sock.close()


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_play_sends_stop_last_when_interrupted(tmp_path: Path, signum: int) -> None:
    """`mirosot play` as a subprocess against socket://, vision flowing, then a signal."""
    sink = Sink()
    vport, rport = free_udp_port(), free_udp_port()
    log = tmp_path / "match.mlog"
    proc = subprocess.Popen(
        [sys.executable, "-m", "mirosot", "play", "--radio", f"socket://127.0.0.1:{sink.port}",
         "--vision", f"udp://127.0.0.1:{vport}", "--referee", f"udp://127.0.0.1:{rport}",
         "--log", str(log), "--game-state", "play", "--display", "plain"],
        cwd=REPO, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 30
        ours = np.ones((5, 4))
        ours[:, 1] = np.linspace(-800, 800, 5)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            n = 0
            engine_packets = 0
            while engine_packets < 20 and time.monotonic() < deadline:
                n += 1
                sock.sendto(pack_vision(n, n / 60, [1, 100, 0], ours, ours * [1, -1, 1, 1]),
                            ("127.0.0.1", vport))
                time.sleep(1 / 60)
                engine_packets = sum(not p.stop_all for p in radio.Decoder().feed(bytes(sink.data)))
            assert engine_packets >= 20, "the loop answered vision with engine packets"
            proc.send_signal(signum)  # vision still flowing: stop must come last anyway
            for _ in range(5):
                n += 1
                sock.sendto(pack_vision(n, n / 60, [1, 100, 0], ours, ours * [1, -1, 1, 1]),
                            ("127.0.0.1", vport))
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        sink.drained.wait(timeout=10)  # the radio connection closed: every byte is in
        sink.close()
    assert proc.returncode == 0, err.decode()
    packets = radio.Decoder().feed(bytes(sink.data))
    assert packets[-1].stop_all and packets[-2].stop_all and packets[-3].stop_all
    assert signal.Signals(signum).name in err.decode()
    report = verify(log, __import__("engine_c").default_tables())
    assert report.identical, report.summary()


def test_play_refuses_bad_configuration(tmp_path: Path) -> None:
    from mirosot.cli import main

    base = ["play", "--radio", "loop://", "--log", str(tmp_path / "x.mlog"),
            "--vision", "udp://127.0.0.1:0", "--referee", "none", "--display", "off"]
    assert main([*base, "--vision-timeout-ms", "0"]) == 2
    assert main([*base, "--tables", str(tmp_path / "missing.bin")]) == 2
    (tmp_path / "bad.bin").write_bytes(b"not tables")
    assert main([*base, "--tables", str(tmp_path / "bad.bin")]) == 2
    assert main([*base, "--game-state", "halftime"]) == 2
    assert main(["play", "--radio", "nosuch://x", "--log", str(tmp_path / "y.mlog"),
                 "--vision", "udp://127.0.0.1:0", "--referee", "none"]) == 2
    (tmp_path / "exists.mlog").write_bytes(b"")
    assert main([*base[:4], str(tmp_path / "exists.mlog"), *base[5:]]) == 2, "never overwrite"


def test_play_frames_limit_ends_with_stop(tmp_path: Path) -> None:
    """--frames N with nothing sending vision: exits at once after N=0, stop packets sent."""
    from firmware_bridge.matchlog import RecordKind, read_log
    from mirosot.cli import main

    log = tmp_path / "z.mlog"
    assert main(["play", "--radio", "loop://", "--log", str(log), "--vision",
                 "udp://127.0.0.1:0", "--referee", "none", "--display", "off",
                 "--frames", "0"]) == 0
    outputs = [r for r in read_log(log).records if r.kind is RecordKind.OUTPUT]
    assert len(outputs) == 3 and all(decode(r.payload).stop_all for r in outputs)
