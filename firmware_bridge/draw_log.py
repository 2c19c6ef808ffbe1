"""``mirosot replay LOG --out DIR``: a match log drawn as the simulator's HTML replay.

The one place where the replay tool needs the simulator (``sim.replay_html`` draws the
page, ``sim.match.Recording`` holds the frames): verifying a log (firmware_bridge/replay.py)
and playing a match never import sim (docs/architecture.md).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from firmware_bridge.frameloop import MatchState, engine_packet
from firmware_bridge.matchlog import RecordKind, read_log
from firmware_bridge.referee import RefereeCommand
from firmware_bridge.replay import check_tables
from firmware_bridge.vision_udp import VisionPacket, VisionPacketError, unpack_vision
from sim.match import Recording
from sim.replay_html import write_replay


def write_html(path: str | os.PathLike[str], out_dir: str | os.PathLike[str],
               tables: bytes | None = None, stride: int | None = None) -> Path:
    """Write ``out_dir/replay.html`` from a log: the camera frame, ours as team 0.

    With ``tables`` the engine is re-run to label each robot's action. Objects
    that vision missed stay where they were last seen (the page has no
    'unseen' mark); the score is not in the log and stays 0 : 0.
    """
    log = read_log(path)
    engine = None
    if tables is not None:
        from engine_c import Engine

        check_tables(log, tables)
        engine = Engine(tables)
    packets: list[VisionPacket] = []
    states: list[str] = []
    actions: list[np.ndarray] = []
    state = MatchState()
    for record in log.records:
        if record.kind is RecordKind.REFEREE and len(record.payload) == 1 \
                and record.payload[0] in RefereeCommand._value2member_map_:
            state.apply(RefereeCommand(record.payload[0]))
        elif record.kind is RecordKind.VISION:
            try:
                packet = unpack_vision(record.payload)
            except VisionPacketError:
                continue
            labels = np.zeros(5, dtype=np.int64)
            if engine is not None:
                try:
                    engine_packet(engine, packet, state, 0)
                    labels = np.asarray(engine.last_actions, dtype=np.int64)
                except (ValueError, ArithmeticError):
                    pass
            packets.append(packet)
            states.append(f"{state.game_state.wire_name} (we defend {state.side})")
            actions.append(labels)
    if not packets:
        raise ValueError(f"{path}: the log holds no vision frame to draw")
    times = np.array([p.capture_time for p in packets])
    steps = np.diff(times)
    steps = steps[steps > 0]
    fps = float(1.0 / np.median(steps)) if steps.size else 60.0
    if not math.isfinite(fps) or fps <= 0:
        fps = 60.0
    recording = Recording(fps, "ours", "theirs")
    robots = np.zeros((2, 5, 3))
    ball = np.zeros(2)
    for packet, label, acts in zip(packets, states, actions, strict=True):
        for team, rows in enumerate((packet.ours, packet.theirs)):
            seen = rows[:, 0] != 0
            robots[team, seen] = rows[seen, 1:4]
        if packet.ball[0]:
            ball = packet.ball[1:3].copy()
        recording.robots.append(robots.copy())
        recording.ball.append(ball.copy())
        recording.score.append(np.zeros(2, dtype=np.int64))
        recording.time_s.append(float(packet.capture_time - times[0]))
        recording.half.append(0)
        recording.situation.append(label)
        recording.actions.append(np.stack((acts, np.zeros(5, dtype=np.int64))))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stride = stride or max(1, round(fps / 30.0))
    return write_replay(recording, out / "replay.html", title=f"match log {Path(path).name}",
                        stride=stride)
