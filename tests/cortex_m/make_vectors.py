"""Golden vectors for the Cortex-M test program (engine_c/cortex_m/harness.c), computed by
the x86 engine and decoder (the cffi builds every other test uses).

    python tests/cortex_m/make_vectors.py OUT_DIR

writes into OUT_DIR (generated at build time, never committed):
  team0..3.bin          the four teams' tables: the shipped expert team
                        (engine_c/data/default.bin: one-hot q votes, m = 0), its compact
                        form (engine_c.bench.compact_tables: consequents only, no q, no
                        PNN), a learned full joint-q team (3 teammates, 6^4 q values per
                        rule, PNN samples) exported from a short seeded training run
                        (LEARNED_CONFIG, ~10 s), and the PC benchmark's full tables
                        (engine_c.bench.full_tables: random q, m = 3, 64 PNN samples per
                        class), so the PC and the Cortex-M costs are of the same tables
  frames.bin            N_FRAMES vision frames, mirosot_frame_t as 45 little-endian int32
                        words each: play, set plays, and the bad input of the engine
                        tests (unseen robots and ball, absurd coordinates, overlapping
                        robots, the ball inside a robot, frame counter jumps and wraps,
                        unknown game states)
  mutations.bin         damaged tables (truncated, a byte flipped, a trailing byte) the
                        loader must refuse with the x86 loader's code
  radio.bin             byte streams for the robot-side decoder: every line of
                        firmware_bridge/data/radio_vectors.txt and seeded streams of
                        packets cut, bit-flipped, with bytes dropped and inserted, noise
                        and stray delimiters, with watchdog ticks
  expected.bin          the result words the target must write (harness.c's layout)
  vectors.h             counts and the CRC-32 of each result section, compiled in
  layout.json           the result sections, for compare.py
The result layout here and the one in harness.c / run_*.c are the two halves of one
format; compare.py checks the target's file against expected.bin word by word.
"""

from __future__ import annotations

import json
import struct
import sys
import tempfile
import zlib
from collections.abc import Iterator
from pathlib import Path

import numpy as np

import engine_c
from engine_c._ffi import ffi, lib

Q = 65536
INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1
SEED = 22
FRAME_WORDS = 45
ENGINE_RECORD_WORDS = 131  # run_engine.c's record_step
RADIO_RECORD_WORDS = 8     # run_radio.c's events
TEAM_BUFFER_BYTES = 32768  # harness.c's copy buffer for damaged tables (team 0 only)
LEARNED_CONFIG = dict(seed=3, matches=2, trials=4, trial_seconds=4.0, decision_frames=3,
                      n_joint_teammates=3, sharing_period=2, pnn_relabel_period=2,
                      eval_period=4, checkpoint_period=4, curriculum=["tier2"], workers=1)
TEAM_NAMES = ("expert", "compact", "learned_full_m3", "bench_full_m3")


# --- tables ---------------------------------------------------------------------------


def learned_full_tables() -> bytes:
    """Full joint-q tables (m = 3) exported from a short seeded training run."""
    from host_trainer.method.config import TrainConfig
    from host_trainer.tools.export import export_tables
    from host_trainer.training.run import run_training

    with tempfile.TemporaryDirectory() as run_dir:
        run_training(TrainConfig(**LEARNED_CONFIG), run_dir, progress=False)  # type: ignore[arg-type]
        data, _ = export_tables(run_dir)
    return data


def load_code(data: bytes) -> int:
    t = ffi.new("mirosot_tables_t *")
    buf = ffi.from_buffer("uint8_t[]", data) if data else ffi.new("uint8_t[]", 1)
    return int(lib.mirosot_tables_load(t, buf, len(data)))


def mutations(teams: list[bytes]) -> list[tuple[int, int, int, int]]:
    """(team, kind, a, b): kind 0 = truncate to a bytes, 1 = xor byte a with b (team 0
    only: the target copies it to RAM), 2 = append b zero bytes (team 0 only)."""
    rng = np.random.default_rng(SEED + 1)
    out: list[tuple[int, int, int, int]] = []
    for team, data in enumerate(teams):
        n = len(data)
        for cut in (0, 1, 31, 32, 33, 556, 1285, n // 2, n - 5, n - 4, n - 1):
            out.append((team, 0, cut, 0))
    n0 = len(teams[0])
    header = list(range(0, 32))
    body = [int(x) for x in rng.integers(32, n0, 40)]
    for off in header + body + [n0 - 4, n0 - 1]:
        out.append((0, 1, off, int(rng.integers(1, 256))))
    out += [(0, 2, 0, 1), (0, 2, 0, 4)]
    return out


def mutated(data: bytes, kind: int, a: int, b: int) -> bytes:
    if kind == 0:
        return data[:a]
    if kind == 1:
        d = bytearray(data)
        d[a] ^= b
        return bytes(d)
    return data + b"\x00" * b


# --- frames ---------------------------------------------------------------------------


def _frame(ball: tuple[int, int, int], ours: np.ndarray, theirs: np.ndarray, state: int,
           counter: int) -> list[int]:
    words = [int(v) for v in ball]
    for side in (ours, theirs):
        for r in side:
            words += [int(v) for v in r]
    words += [int(state), counter % 2**32]
    return words


def _q(mm: np.ndarray) -> np.ndarray:
    return np.clip(np.round(np.asarray(mm, dtype=np.float64) * Q), INT32_MIN, INT32_MAX)


def _robots(rng: np.random.Generator, spread: float = 1000.0) -> np.ndarray:
    r = np.empty((5, 4))
    r[:, 0] = 1
    r[:, 1] = _q(rng.uniform(-spread, spread, 5))
    r[:, 2] = _q(rng.uniform(-0.8 * spread, 0.8 * spread, 5))
    r[:, 3] = _q(rng.uniform(-np.pi, np.pi, 5))
    return r.astype(np.int64)


def frames() -> np.ndarray:
    """The frame sequence, one engine run from reset (state carries across segments)."""
    rng = np.random.default_rng(SEED)
    out: list[list[int]] = []
    counter = 1000
    ours, theirs = _robots(rng), _robots(rng)
    ours[0, 1:3] = (-1050 * Q, 0)
    ball, vel = np.array([0.0, 0.0]), np.array([14.0, -9.0])

    def play(n: int, state: int = 1, speed: float = 1.0, chase: bool = False) -> None:
        nonlocal counter, ball
        for _ in range(n):
            ball = ball + vel * speed
            for k, lim in ((0, 1080.0), (1, 880.0)):
                if abs(ball[k]) > lim:
                    vel[k] = -vel[k]
                    ball[k] = np.copysign(lim, ball[k])
            ours[1:, 1:3] += _q(rng.normal(0, 4, (4, 2))).astype(np.int64)
            theirs[:, 1:3] += _q(rng.normal(0, 4, (5, 2))).astype(np.int64)
            if chase:  # the two nearest opponents close in on the ball
                b = _q(ball).astype(np.int64)
                theirs[:2, 1:3] += (b - theirs[:2, 1:3]) // 12
            bq = _q(ball)
            out.append(_frame((1, int(bq[0]), int(bq[1])), ours, theirs, state, counter))
            counter += 1

    play(400)                                   # in-field play, every object seen
    for state in range(2, 12):                  # every referee situation, then play
        play(12, state)
        play(6)
    play(10, 0)                                 # stop
    for _ in range(150):                        # vision dropouts, odd seen flags
        o, t = ours.copy(), theirs.copy()
        o[:, 0] = rng.choice([0, 1, 1, 1, 7, -1], 5)
        t[:, 0] = rng.choice([0, 1, 1, 1, 7, -1], 5)
        bq = _q(ball + rng.normal(0, 3, 2))
        seen = int(rng.choice([0, 1, 1, 2, -1]))
        out.append(_frame((seen, int(bq[0]), int(bq[1])), o, t, 1, counter))
        counter += 1
    for _ in range(100):                        # absurd coordinates, any int32 angle
        o, t = ours.copy(), theirs.copy()
        for side in (o, t):
            k = rng.integers(0, 5, 2)
            side[k, 1:3] = rng.choice([INT32_MIN, INT32_MAX, 6001 * Q, -6001 * Q, 20000 * Q,
                                       -32767 * Q, 0], (2, 2))
            side[k, 3] = rng.choice([INT32_MIN, INT32_MAX, 40 * Q, -205887 * 3], 2)
        b = rng.choice([INT32_MIN, INT32_MAX, 7000 * Q, -1200 * Q, 0, 1150 * Q], 2)
        out.append(_frame((1, int(b[0]), int(b[1])), o, t, 1, counter))
        counter += 1
    hot = [(0, 0), (100 * Q, 50 * Q), (-1100 * Q, 0), (1100 * Q, 0), (-500 * Q, -300 * Q)]
    for i in range(100):                        # robots on each other, the ball inside one
        o, t = ours.copy(), theirs.copy()
        p = hot[i % len(hot)]
        o[1:1 + i % 4 + 1, 1:3] = p
        t[: i % 3 + 1, 1:3] = p
        j = int(rng.integers(0, 5))
        inside = (int(o[j, 1]) + int(rng.integers(-20, 21)) * Q,
                  int(o[j, 2]) + int(rng.integers(-20, 21)) * Q)
        b = p if i % 2 else inside
        out.append(_frame((1, b[0], b[1]), o, t, 1, counter))
        counter += 1
    play(40)
    counter = 2**32 - 20                        # counter wrap, then jumps and repeats
    steps = [1, 1, 1, 1, 0, 2, 3, 25, -5, 2**31, 1000, 1, 1]
    for i in range(150):
        play(1)
        counter += steps[i % len(steps)] - 1
    for state in (-1, 12, 99, INT32_MAX, INT32_MIN, 0, 1, 5, 13, 1):  # unknown game states
        play(8, state)
    play(240, speed=6.0, chase=True)            # a fast ball, opponents closing in
    return (np.array(out, dtype=np.int64) & 0xFFFFFFFF).astype(np.uint32).view(np.int32)


# --- engine results ---------------------------------------------------------------------


def record_step(e: object, cmd: object, rc: int) -> list[int]:
    """run_engine.c's record_step, field for field (ENGINE_RECORD_WORDS words)."""
    w: list[int] = [rc]
    w += [cmd.wheel[i][k] for i in range(5) for k in range(2)]  # type: ignore[attr-defined]
    w += list(e.actions)  # type: ignore[attr-defined]
    r = e.roles  # type: ignore[attr-defined]
    w += [r.active, r.decided, r.last_decision, e.keeper_hold, e.last_state]  # type: ignore[attr-defined]
    for f in e.features:  # type: ignore[attr-defined]
        w += [f.valid, *f.s, f.ofi_goal, f.ofi_pass, f.pass_mate, f.best_opponent, f.best_mate]
    w += [p for row in e.posteriors for p in row]  # type: ignore[attr-defined]
    b = e.ball_filter  # type: ignore[attr-defined]
    w += [b.valid, b.x, b.y, b.vx, b.vy, b.frame, b.has_velocity]
    for s in e.stuck:  # type: ignore[attr-defined]
        w += [s.ax, s.ay, s.still, s.recover, s.dir]
    sc = e.scratch  # type: ignore[attr-defined]
    w += [sc.fis.sum & 0xFFFFFFFF, (sc.fis.sum >> 32) & 0xFFFFFFFF, sc.fis.winner,
          sc.fis.fallback, sc.n_fired, sc.n_evaluated]
    assert len(w) == ENGINE_RECORD_WORDS, len(w)
    return w


def engine_fields() -> list[str]:
    """Names of record_step's words, in order (layout.json, for compare.py's messages)."""
    names = ["rc"] + [f"wheel[{i}][{k}]" for i in range(5) for k in range(2)]
    names += [f"actions[{i}]" for i in range(5)]
    names += ["roles.active", "roles.decided", "roles.last_decision", "keeper_hold", "last_state"]
    for i in range(4):
        names += [f"features[{i}].{n}" for n in ("valid", *(f"s[{k}]" for k in range(6)),
                                                 "ofi_goal", "ofi_pass", "pass_mate",
                                                 "best_opponent", "best_mate")]
    names += [f"posteriors[{i}][{k}]" for i in range(4) for k in range(6)]
    names += [f"ball_filter.{n}" for n in ("valid", "x", "y", "vx", "vy", "frame", "has_velocity")]
    names += [f"stuck[{i}].{n}" for i in range(5) for n in ("ax", "ay", "still", "recover", "dir")]
    names += ["fis.sum.lo", "fis.sum.hi", "fis.winner", "fis.fallback", "n_fired", "n_evaluated"]
    assert len(names) == ENGINE_RECORD_WORDS
    return names


RADIO_FIELDS = ["stream", "byte", "kind", "value", "left", "right", "timed_out", "last"]


def engine_results(data: bytes, fr: np.ndarray) -> list[int]:
    e = engine_c.Engine(data)
    out: list[int] = []
    for row in fr:
        e._frame_words[:] = row
        rc = int(lib.mirosot_engine_step(e._engine, e._cframe, e._cmd))
        out += record_step(e._engine, e._cmd, rc)
    return out


# --- radio --------------------------------------------------------------------------------


def radio_streams() -> list[tuple[int, int, int, int, bytes]]:
    """(robot_id, timeout_ms, tick_every_bytes, tick_ms, bytes)."""
    from firmware_bridge import radio

    path = Path(__file__).resolve().parents[2] / "firmware_bridge" / "data" / "radio_vectors.txt"
    streams: list[tuple[int, int, int, int, bytes]] = []
    for i, line in enumerate(path.read_text().splitlines()):
        if line.startswith(("ok ", "bad ")):
            streams.append((i % 5, 100, 29, 3, bytes.fromhex(line.split()[1])))
    rng = np.random.default_rng(SEED + 2)
    for _ in range(60):
        parts: list[bytes] = []
        for _ in range(int(rng.integers(4, 14))):
            wheels = rng.integers(-32767, 32768, (5, 2))
            pkt = radio.encode(wheels, int(rng.integers(0, 65536)), int(rng.integers(0, 2)))
            kind = int(rng.integers(0, 8))
            if kind == 1:    # cut
                pkt = pkt[: int(rng.integers(0, len(pkt)))]
            elif kind == 2:  # noise
                pkt = rng.integers(0, 256, int(rng.integers(0, 41))).astype(np.uint8).tobytes()
            elif kind == 3:  # one to three bit flips
                d = bytearray(pkt)
                for _ in range(int(rng.integers(1, 4))):
                    d[int(rng.integers(0, len(d)))] ^= 1 << int(rng.integers(0, 8))
                pkt = bytes(d)
            elif kind == 4:  # stray delimiters
                pkt = b"\x00" * int(rng.integers(1, 4))
            elif kind == 5:  # a dropped byte
                k = int(rng.integers(0, len(pkt)))
                pkt = pkt[:k] + pkt[k + 1:]
            elif kind == 6:  # an inserted byte
                k = int(rng.integers(0, len(pkt) + 1))
                pkt = pkt[:k] + bytes([int(rng.integers(0, 256))]) + pkt[k:]
            parts.append(pkt)  # kind 0, 7: intact
        streams.append((int(rng.integers(0, 5)), int(rng.choice([1, 20, 100, 2**32 - 1])),
                        int(rng.integers(1, 60)), int(rng.choice([0, 1, 7, 50, 2**31])),
                        b"".join(parts)))
    return streams


def radio_results(streams: list[tuple[int, int, int, int, bytes]]) -> list[int]:
    """run_radio.c's events: per byte whose push ended a frame, per tick, per stream end."""
    from firmware_bridge.firmware.decoder import ffi as rffi
    from firmware_bridge.firmware.decoder import lib as rlib

    out: list[int] = []

    def event(*words: int) -> None:
        assert len(words) == RADIO_RECORD_WORDS
        out.extend(int(w) for w in words)

    for n, (robot, timeout, every, tick_ms, data) in enumerate(streams):
        r = rffi.new("radio_robot_t *")
        rc = int(rlib.radio_robot_init(r, robot, timeout))
        event(n, -1, 3, rc, r.left, r.right, r.timed_out, 0)
        for i, byte in enumerate(data):
            rc = int(rlib.radio_robot_rx_byte(r, byte))
            if rc != 0:
                event(n, i, 0, rc, r.left, r.right, r.timed_out,
                      (r.dec.last.seq << 8) | r.dec.last.flags)
            if (i + 1) % every == 0:
                rlib.radio_robot_tick(r, tick_ms)
                event(n, i, 1, r.ms_since_valid, r.left, r.right, r.timed_out, 0)
        d = r.dec
        event(n, len(data), 2, d.packets_ok, d.frames_bad, r.ms_since_valid,
              zlib.crc32(bytes(rffi.buffer(d.last.wheels))), d.len)
    return out


def pack_streams(streams: list[tuple[int, int, int, int, bytes]]) -> bytes:
    out = b""
    for robot, timeout, every, tick_ms, data in streams:
        out += struct.pack("<5I", robot, timeout, every, tick_ms, len(data))
        out += data + b"\x00" * (-len(data) % 4)
    return out


# --- output -------------------------------------------------------------------------------


def words_bytes(words: list[int]) -> bytes:
    return (np.array(words, dtype=np.int64) & 0xFFFFFFFF).astype("<u4").tobytes()


Stream = tuple[int, int, int, int, bytes]


def sections(teams: list[bytes], muts: list[tuple[int, int, int, int]], fr: np.ndarray,
             streams: list[Stream]) -> Iterator[tuple[str, int, list[int]]]:
    """(name, record words, result words) in the target's order."""
    tables: list[int] = []
    for data in teams:
        tables.append(load_code(data))
    for team, kind, a, b in muts:
        tables.append(load_code(mutated(teams[team], kind, a, b)))
    yield "tables", 1, tables
    for name, data in zip(TEAM_NAMES, teams, strict=True):
        yield f"engine_{name}", ENGINE_RECORD_WORDS, engine_results(data, fr)
    yield "radio", RADIO_RECORD_WORDS, radio_results(streams)


def main(out_dir: str) -> None:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    from engine_c.bench import compact_tables, full_tables

    teams = [engine_c.default_tables(), compact_tables(), learned_full_tables(), full_tables()]
    assert len(teams[0]) <= TEAM_BUFFER_BYTES
    muts = mutations(teams)
    fr = frames()
    streams = radio_streams()
    for i, data in enumerate(teams):
        (out / f"team{i}.bin").write_bytes(data)
    (out / "frames.bin").write_bytes(fr.astype("<i4").tobytes())
    (out / "mutations.bin").write_bytes(words_bytes([w for m in muts for w in m]))
    (out / "radio.bin").write_bytes(pack_streams(streams))
    layout, expected, header = [], b"", []
    offset = 0
    for name, rec, words in sections(teams, muts, fr, streams):
        crc = zlib.crc32(words_bytes(words))
        fields = (engine_fields() if name.startswith("engine_") else
                  RADIO_FIELDS if name == "radio" else ["load rc"])
        layout.append({"name": name, "offset": offset, "words": len(words), "record": rec,
                       "crc32": crc, "fields": fields})
        if not name.startswith("engine_"):
            header.append(f"#define VEC_CRC_{name.upper()} 0x{crc:08x}u")
            header.append(f"#define VEC_WORDS_{name.upper()} {len(words)}u")
        expected += words_bytes(words)
        offset += len(words)
    (out / "expected.bin").write_bytes(expected)
    (out / "layout.json").write_text(json.dumps(
        {"sections": layout, "teams": list(TEAM_NAMES), "frames": len(fr),
         "mutations": len(muts), "streams": len(streams),
         "team_bytes": [len(t) for t in teams]}, indent=1) + "\n")
    (out / "vectors.h").write_text(
        "/* Generated by tests/cortex_m/make_vectors.py from the x86 engine: do not edit. */\n"
        "#ifndef VECTORS_H\n#define VECTORS_H\n"
        f"#define VEC_N_TEAMS {len(teams)}u\n#define VEC_N_FRAMES {len(fr)}u\n"
        f"#define VEC_N_MUTATIONS {len(muts)}u\n#define VEC_N_STREAMS {len(streams)}u\n"
        f"#define VEC_TEAM_BUFFER_BYTES {TEAM_BUFFER_BYTES}u\n"
        + "\n".join(header) + "\n"
        + "#define VEC_TEAM_NAMES {" + ", ".join(f'"{n}"' for n in TEAM_NAMES) + "}\n"
        + "#define VEC_TEAM_CRCS {" + ", ".join(
            f"0x{s['crc32']:08x}u" for s in layout if s["name"].startswith("engine_")) + "}\n"
        + "#define VEC_TEAM_WORDS {" + ", ".join(
            f"{s['words']}u" for s in layout if s["name"].startswith("engine_")) + "}\n"
        + "#endif\n")
    print(f"vectors: {len(fr)} frames x {len(teams)} teams ({', '.join(TEAM_NAMES)}; "
          f"{', '.join(str(len(t)) for t in teams)} bytes), {len(muts)} damaged tables, "
          f"{len(streams)} radio streams ({sum(len(s[4]) for s in streams)} bytes) -> {out}")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: make_vectors.py OUT_DIR")
    main(sys.argv[1])
