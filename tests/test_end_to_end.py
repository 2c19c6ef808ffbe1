"""The whole on-site path on one machine: sim -> UDP vision -> frame loop -> C engine ->
radio encoder -> socket:// transport -> the simulator's decoders -> our robots.

Every run is bounded: the simulator plays a fixed number of frames, connection and
answer waits have timeouts, and the loop stops when the simulator is done.
"""

from __future__ import annotations

import hashlib
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from engine_c import Engine, default_tables
from firmware_bridge import radio
from firmware_bridge.frameloop import FrameLoop, UdpVisionSource, engine_version
from firmware_bridge.matchlog import RecordKind, read_log
from firmware_bridge.referee import RefereeReceiver
from firmware_bridge.replay import verify
from firmware_bridge.simlink import SimLink, SimLinkOptions, SimLinkResult
from firmware_bridge.transport import SerialTransport
from mirosot.cli import main

FPS = 60


@dataclass
class Match:
    result: SimLinkResult
    loop: FrameLoop
    log: Path
    transport: SerialTransport


def play(tmp_path: Path, name: str, **options: object) -> Match:
    vision = UdpVisionSource("udp://127.0.0.1:0")
    referee = RefereeReceiver("udp://127.0.0.1:0")
    # answer_timeout_s: in lock-step a frame waits for its answer; 10 s only catches a hang
    # (a loaded machine is slow, never that slow), so no assertion below depends on timing
    options.setdefault("answer_timeout_s", 10.0)
    link = SimLink(SimLinkOptions(radio_port=0, vision_address=vision.address,
                                  referee_address=referee.address, connect_timeout_s=5.0,
                                  **options))  # type: ignore[arg-type]
    transport = SerialTransport(link.radio_url)
    log_path = tmp_path / f"{name}.mlog"
    from firmware_bridge.matchlog import MatchLogWriter

    log = MatchLogWriter(log_path, hashlib.sha256(default_tables()).digest(), engine_version())
    loop = FrameLoop(Engine(), transport, vision, referee=referee, log=log)
    done = threading.Event()
    box: dict[str, SimLinkResult] = {}

    def sim() -> None:
        try:
            box["result"] = link.run()
        finally:
            done.set()

    thread = threading.Thread(target=sim, daemon=True)
    thread.start()
    try:
        loop.run(should_stop=done.is_set)
    finally:
        thread.join(timeout=30)
        log.close()
        transport.close()
        vision.close()
        referee.close()
        link.close()
    assert "result" in box, "the simulator did not finish"
    return Match(box["result"], loop, log_path, transport)


@pytest.fixture(scope="module")
def long_match(tmp_path_factory: pytest.TempPathFactory) -> Match:
    return play(tmp_path_factory.mktemp("e2e"), "thirty", seconds=30.0, seed=3)


@pytest.mark.slow
def test_thirty_second_match_runs_through_every_part(long_match: Match) -> None:
    r = long_match.result
    assert r.connected and r.connections == 1
    assert r.frames == 30 * FPS
    assert r.lockstep_timeouts == 0, "every frame was answered in lock-step"
    assert r.decoder_disagreements == 0, "Python and C firmware decoders agree on the stream"
    assert r.frames_bad == 0, "no corrupted frame on a clean link"
    assert r.packets >= r.frames
    assert r.moving_frames > 0.9 * r.frames, "the engine's commands drive our robots"
    assert long_match.loop.counters.engine_errors == 0


@pytest.mark.slow
def test_thirty_second_log_replays_identically(long_match: Match, tmp_path: Path) -> None:
    report = verify(long_match.log, default_tables())
    assert report.identical, report.summary()
    assert report.engine_outputs == 30 * FPS
    assert report.referee_calls >= 2  # the simulator called kick-off, then play
    assert main(["replay", str(long_match.log), "--verify", "--out", str(tmp_path)]) == 0
    assert "frames" in (tmp_path / "replay.html").read_text()


@pytest.mark.slow
def test_truncated_log_replays_its_whole_records(long_match: Match, tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    data = long_match.log.read_bytes()
    full = read_log(long_match.log)
    cut_record = full.records[len(full.records) // 2]
    cut = cut_record.offset + 7  # in the middle of that record's header
    cut_path = tmp_path / "cut.mlog"
    cut_path.write_bytes(data[:cut])
    report = verify(cut_path, default_tables())
    assert report.identical, report.summary()
    assert report.stopped_at == cut_record.offset
    whole = full.records[: len(full.records) // 2]
    assert report.outputs == sum(rec.kind is RecordKind.OUTPUT for rec in whole)
    capsys.readouterr()
    assert main(["replay", str(cut_path), "--verify"]) == 0
    out = capsys.readouterr().out
    assert f"at byte {cut_record.offset}" in out and "IDENTICAL" in out


def test_lockstep_match_is_deterministic(tmp_path: Path) -> None:
    first = play(tmp_path, "a", seconds=3.0, seed=11)
    second = play(tmp_path, "b", seconds=3.0, seed=11)
    assert first.result.trajectory_sha256 == second.result.trajectory_sha256
    # The engine's commands must be identical. The sequence number is the link's counter:
    # it also counts fail-safe stops, whose number depends on wall-clock timing (a stop
    # before the first frame arrives), so it is left out of the comparison.
    def engine_commands(log: Path) -> list[tuple[int, list[list[int]]]]:
        packets = [radio.Decoder().feed(rec.payload)[0] for rec in read_log(log).records
                   if rec.kind is RecordKind.OUTPUT]
        return [(p.flags, np.asarray(p.wheels).tolist()) for p in packets if not p.stop_all]

    outputs = [engine_commands(m.log) for m in (first, second)]
    assert outputs[0] and outputs[0] == outputs[1], "the engine sends the same commands"
    other = play(tmp_path, "c", seconds=3.0, seed=12)
    assert other.result.trajectory_sha256 != first.result.trajectory_sha256


def test_vision_stopping_stops_robots_within_the_timeout(tmp_path: Path) -> None:
    # The camera goes silent for 0.4 s at match second 1; the loop's timeout is 100 ms.
    m = play(tmp_path, "blind", seconds=2.0, seed=5, vision_gap=(1.0, 0.4))
    # When the stop leaves (100 ms after the last frame) is checked on a fake clock in
    # test_watchdog; here, with no wall-clock bound: a STOP_ALL reached the robots during
    # the gap, no engine command did, the loop says why it stopped, and in the log the
    # stop comes after the last frame before the gap and before the next one.
    assert m.result.vision_gap_stop_after_s is not None, "a STOP_ALL reached the robots"
    assert m.result.vision_gap_engine_packets == 0, "no engine command while blind"
    assert m.loop.watchdog.trips >= 1
    assert m.loop.counters.stops.get("no fresh vision", 0) >= 1
    kinds = [(rec.kind, rec.payload) for rec in read_log(m.log).records]
    stops = [i for i, (kind, payload) in enumerate(kinds) if kind is RecordKind.OUTPUT
             and radio.Decoder().feed(payload)[0].stop_all]
    visions = [i for i, (kind, _) in enumerate(kinds) if kind is RecordKind.VISION]
    gap_stop = next(i for i in stops if i > visions[0])
    assert any(v < gap_stop for v in visions) and any(v > gap_stop for v in visions)
    assert verify(m.log, default_tables()).identical


def test_radio_port_vanishing_and_coming_back(tmp_path: Path) -> None:
    # At match second 1 the radio's TCP port closes for 0.3 s, then listens again.
    m = play(tmp_path, "unplugged", seconds=3.0, seed=6, radio_gap=(1.0, 0.3))
    assert m.result.radio_gap_reconnected
    assert m.result.radio_gap_first_flags == radio.FLAG_STOP_ALL, \
        "after the outage the robots hear an explicit stop first"
    assert m.result.radio_gap_engine_packets_after > 0, "then engine commands resume"
    assert m.transport.stats.reopens >= 1 and m.transport.stats.errors >= 1
    assert m.result.connections == 2
    assert m.loop.counters.stops.get("link error", 0) >= 1
    report = verify(m.log, default_tables())
    assert report.identical, report.summary()


def test_sim_serve_verb_arguments() -> None:
    import argparse

    from firmware_bridge.simlink import add_arguments, run

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    args = parser.parse_args(["--radio-port", "70000"])
    assert run(args) == 2, "a port beyond 65535 is refused"
