"""The frame loop in-process: fake clock, fake or loopback vision, fake transport."""

from __future__ import annotations

import hashlib
import math
import socket
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from engine_c import Engine, default_tables
from firmware_bridge import radio
from firmware_bridge.frameloop import FrameLoop, UdpVisionSource, engine_version
from firmware_bridge.matchlog import MatchLogWriter, RecordKind, read_log
from firmware_bridge.referee import RefereeCommand
from firmware_bridge.replay import verify
from firmware_bridge.transport import LinkState
from firmware_bridge.vision_udp import VisionPacket, mirrored, pack_vision, unpack_vision
from firmware_bridge.watchdog import StopReason


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


class FakeVision:
    """Frames put in are delivered newest-only, like VisionReceiver.latest."""

    def __init__(self) -> None:
        self.waiting: list[VisionPacket] = []

    def put(self, packet: VisionPacket) -> None:
        self.waiting.append(packet)

    def latest(self) -> VisionPacket | None:
        if not self.waiting:
            return None
        newest = max(self.waiting, key=lambda p: p.frame)
        self.waiting.clear()
        return newest


class FakeTransport:
    def __init__(self) -> None:
        self.state = LinkState.UP
        self.ok = True
        self.written: list[bytes] = []

    def write(self, data: bytes) -> bool:
        self.written.append(data)
        return self.ok


class FakeReferee:
    def __init__(self) -> None:
        self.queue: list[RefereeCommand] = []

    def poll(self) -> list[RefereeCommand]:
        out, self.queue = self.queue, []
        return out


def frame(n: int, shift: float = 0.0) -> VisionPacket:
    rng = np.random.default_rng(n)
    ball = [1.0, rng.uniform(-900, 900) + shift, rng.uniform(-700, 700)]
    ours = np.ones((5, 4))
    theirs = np.ones((5, 4))
    for rows in (ours, theirs):
        rows[:, 1] = rng.uniform(-1000, 1000, 5)
        rows[:, 2] = rng.uniform(-800, 800, 5)
        rows[:, 3] = rng.uniform(-3, 3, 5)
    theirs[2, 0] = 0.0  # one unseen robot
    theirs[2, 1:] = 0.0
    return unpack_vision(pack_vision(n, n / 60.0, ball, ours, theirs))


def decode(data: bytes) -> radio.RadioPacket:
    (packet,) = radio.Decoder().feed(data)
    return packet


def make_loop(**kw: object) -> tuple[FrameLoop, FakeVision, FakeTransport, Clock]:
    vision, transport, clock = FakeVision(), FakeTransport(), Clock()
    loop = FrameLoop(Engine(), transport, vision, clock=clock, **kw)  # type: ignore[arg-type]
    return loop, vision, transport, clock


def test_one_frame_gives_the_engines_packet() -> None:
    loop, vision, transport, clock = make_loop(game_state=RefereeCommand.PLAY)
    p = frame(1)
    vision.put(p)
    result = loop.tick()
    reference = Engine()
    wheels = reference.step(p.ball, p.ours, p.theirs, game_state=1, frame=1)
    assert transport.written == [radio.encode(wheels, 0)]
    assert result.sent == transport.written[0] and result.stop_reason is None
    assert np.array_equal(loop.last_actions, reference.last_actions)
    assert loop.seq == 1


def test_no_frame_no_packet_while_vision_is_recent() -> None:
    loop, vision, transport, clock = make_loop(game_state=RefereeCommand.PLAY)
    vision.put(frame(1))
    loop.tick()
    clock.t += 0.05
    assert loop.tick().sent is None
    assert len(transport.written) == 1


def test_side_right_mirrors_vision_before_the_engine() -> None:
    right, vr, tr, _ = make_loop(side="right", game_state=RefereeCommand.PLAY)
    left, vl, tl, _ = make_loop(side="left", game_state=RefereeCommand.PLAY)
    for n in range(1, 30):
        p = frame(n)
        vr.put(p)
        vl.put(mirrored(p))
        right.tick()
        left.tick()
    assert tr.written == tl.written
    assert right.state.side == "right"


def test_swap_sides_flips_the_mirroring() -> None:
    loop, vision, transport, _ = make_loop(game_state=RefereeCommand.PLAY)
    referee = FakeReferee()
    loop.referee = referee
    referee.queue.append(RefereeCommand.SWAP_SIDES)
    p = frame(3)
    vision.put(p)
    loop.tick()
    reference = Engine()
    m = mirrored(p)
    wheels = reference.step(m.ball, m.ours, m.theirs, game_state=1, frame=3)
    assert transport.written[-1] == radio.encode(wheels, 0)


def test_referee_calls_reach_the_engine_in_order() -> None:
    class Recorder:
        def __init__(self) -> None:
            self.states: list[int] = []
            self.last_actions = np.zeros(5, dtype=np.int64)

        def step(self, ball: object, ours: object, theirs: object, game_state: int = 1,
                 frame: int | None = None) -> np.ndarray:
            self.states.append(int(game_state))
            return np.zeros((5, 2), dtype=np.int64)

    engine = Recorder()
    vision, transport, referee = FakeVision(), FakeTransport(), FakeReferee()
    loop = FrameLoop(engine, transport, vision, referee=referee, clock=Clock())
    for n, calls in enumerate([[], [RefereeCommand.KICKOFF_US], [],
                               [RefereeCommand.FREE_BALL_THEM, RefereeCommand.PLAY]]):
        referee.queue.extend(calls)
        vision.put(frame(n + 1))
        loop.tick()
    assert engine.states == [0, 2, 2, 1]


def test_stale_frames_are_dropped_not_queued() -> None:
    source = UdpVisionSource("udp://127.0.0.1:0")
    host, port = source.address[len("udp://"):].split(":")
    transport = FakeTransport()
    loop = FrameLoop(Engine(), transport, source, game_state=RefereeCommand.PLAY)
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            for n in range(1, 6):
                sock.sendto(frame(n).raw, (host, int(port)))
            sock.sendto(frame(2).raw, (host, int(port)))  # late, older than 5
            assert source.wait(5.0)  # readable: all six are queued (tests/waits.py)
            result = loop.tick()
    finally:
        source.close()
    assert result.vision_frame == 5
    assert len(transport.written) == 1 and loop.counters.frames == 1
    assert source.stats.stale == 5


def test_engine_or_encoder_error_sends_stop_and_the_loop_goes_on() -> None:
    class Broken:
        last_actions = np.zeros(5, dtype=np.int64)

        def step(self, *a: object, **k: object) -> np.ndarray:
            return np.full((5, 2), 40000)  # beyond int16: radio.encode refuses it

    vision, transport = FakeVision(), FakeTransport()
    loop = FrameLoop(Broken(), transport, vision, clock=Clock())
    vision.put(frame(1))
    result = loop.tick()
    assert result.stop_reason is StopReason.ENGINE
    assert decode(transport.written[-1]).stop_all
    assert loop.counters.engine_errors == 1 and "32767" in loop.counters.last_engine_error


def test_frame_time_statistics_on_a_fake_clock() -> None:
    clock = Clock()

    class SlowEngine:
        last_actions = np.zeros(5, dtype=np.int64)

        def step(self, *a: object, **k: object) -> np.ndarray:
            clock.t += 0.001 if k["frame"] % 10 else 0.005  # every tenth frame is slow
            return np.zeros((5, 2), dtype=np.int64)

    vision = FakeVision()
    loop = FrameLoop(SlowEngine(), FakeTransport(), vision, clock=clock)
    for n in range(1, 101):
        vision.put(frame(n))
        loop.tick()
        clock.t += 1 / 60 - 0.001
    assert loop.times.percentile_ms(50) == pytest.approx(1.0)
    assert loop.times.percentile_ms(99) == pytest.approx(5.0)
    status = loop.status()
    assert status.frames == 100 and status.frame_ms_p50 == pytest.approx(1.0)
    assert 55 < status.frame_rate_hz < 65


def test_log_starts_from_left_and_stop(tmp_path: Path) -> None:
    log = MatchLogWriter(tmp_path / "m.mlog", b"\0" * 32, "test")
    loop, vision, transport, _ = make_loop(log=log, side="right",
                                           game_state=RefereeCommand.KICKOFF_THEM)
    vision.put(frame(1))
    loop.tick()
    log.close()
    records = read_log(tmp_path / "m.mlog").records
    kinds = [(r.kind, r.payload) for r in records]
    assert kinds[0] == (RecordKind.REFEREE, bytes([RefereeCommand.SWAP_SIDES]))
    assert kinds[1] == (RecordKind.REFEREE, bytes([RefereeCommand.KICKOFF_THEM]))
    assert kinds[2] == (RecordKind.VISION, frame(1).raw)
    assert kinds[3] == (RecordKind.OUTPUT, transport.written[0])


def test_a_failing_log_does_not_stop_the_match() -> None:
    class FullDisk:
        def append_vision(self, datagram: bytes) -> None:
            raise OSError(28, "No space left on device")

        append_referee = append_output = append_vision

    loop, vision, transport, _ = make_loop(log=FullDisk(), game_state=RefereeCommand.PLAY)
    for n in range(1, 4):
        vision.put(frame(n))
        loop.tick()
    assert len(transport.written) == 3 and not decode(transport.written[-1]).stop_all
    assert "No space left" in loop.status().log_error


def test_bad_arguments_are_refused() -> None:
    with pytest.raises(ValueError, match="side"):
        make_loop(side="middle")
    with pytest.raises(ValueError, match="swap_sides"):
        make_loop(game_state=RefereeCommand.SWAP_SIDES)
    with pytest.raises(ValueError, match="timeout"):
        make_loop(vision_timeout_s=0.0)
    loop, *_ = make_loop()
    with pytest.raises(ValueError, match="frames"):
        loop.run(frames=-1)


EVENTS = st.lists(st.one_of(
    st.tuples(st.just("frame"), st.integers(1, 3)),  # frames arriving (newest is used)
    st.tuples(st.just("referee"), st.sampled_from(list(RefereeCommand))),
    st.tuples(st.just("wait"), st.floats(0.001, 0.3)),  # clock moves, watchdog may fire
    st.tuples(st.just("link"), st.booleans()),  # the link fails / recovers
), min_size=1, max_size=40)


@settings(max_examples=25)
@given(events=EVENTS, side=st.sampled_from(["left", "right"]))
def test_any_session_replays_identically(tmp_path_factory: pytest.TempPathFactory,
                                         events: list[tuple[str, object]], side: str) -> None:
    """Frames, referee calls, watchdog timeouts and link faults in any order: replay agrees."""
    path = tmp_path_factory.mktemp("prop") / "s.mlog"
    log = MatchLogWriter(path, hashlib.sha256(default_tables()).digest(), engine_version())
    referee = FakeReferee()
    loop, vision, transport, clock = make_loop(log=log, side=side, referee=referee)
    n = 0
    for kind, value in events:
        if kind == "frame":
            for _ in range(int(value)):  # type: ignore[call-overload]
                n += 1
                vision.put(frame(n))
        elif kind == "referee":
            referee.queue.append(value)  # type: ignore[arg-type]
        elif kind == "wait":
            clock.t += float(value)  # type: ignore[arg-type]
        else:
            transport.ok = bool(value)
        loop.tick()
    log.close()
    report = verify(path, default_tables())
    assert report.identical, report.summary()
    assert report.outputs == len(transport.written)


def test_bridge_bench_reports_latency_keys() -> None:
    from firmware_bridge.bench import run_bridge_bench

    report = run_bridge_bench(frames=40, interval_s=0.003)
    # how many frames are answered rather than skipped as stale depends on the machine's
    # load (the loop answers the newest frame), so only the accounting is asserted here;
    # the rates are measured in benchmarks/bridge.md
    assert report["frames_answered"] >= 1
    assert report["frames_answered"] + report["frames_dropped_stale"] <= report["frames_sent"]
    # stamps on one clock: every figure a positive time, and the loop's own frame time
    # (datagram taken -> written) is a part of each frame's latency (sendto -> written)
    for key in ("frame_latency_us_p50", "loop_frame_time_us_p50", "engine_step_us_p50"):
        assert math.isfinite(report[key]) and report[key] > 0, key
    assert report["loop_frame_time_us_p50"] <= report["frame_latency_us_p50"]
