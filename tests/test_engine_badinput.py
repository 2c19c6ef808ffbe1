"""Bad input: any finite (or non-finite) coordinates, any flags, any game state value, any
frame counter -> wheel commands within the limits, on the C engine and the golden one;
bad tables and malformed arrays -> clear errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from engine_strategies import (
    TableShape,
    accepted_ctables,
    c_tables,
    frames,
    sequences,
    table_bytes,
    table_shapes,
)
from hypothesis import given, settings
from hypothesis import strategies as st

import engine_c
from engine_c._ffi import ffi, lib
from engine_c.golden import engine as ge
from engine_c.golden import tables as gt

ANY_FLOAT = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-1300, 1300),
    st.floats(-1300, 1300),
    st.sampled_from([0.0, -0.0, 1e308, -1e308, 5e-324, 6000.0, -6000.0, 6000.1, 2**31, 2**53]),
)
FLAG = st.one_of(st.sampled_from([0.0, 1.0, 1.0, 1.0, -1.0, 0.5, math.nan, math.inf]), ANY_FLOAT)
STATE = st.one_of(st.sampled_from(sorted(engine_c.GAME_STATES)), st.integers(-(2**40), 2**40),
                  st.integers(0, 12))
ROWS = st.lists(st.tuples(FLAG, ANY_FLOAT, ANY_FLOAT, ANY_FLOAT), min_size=5, max_size=5)


@pytest.fixture(scope="module")
def engines() -> tuple[engine_c.Engine, engine_c.GoldenEngine]:
    return engine_c.Engine(table_bytes("full1")), engine_c.GoldenEngine(table_bytes("full1"))


@settings(max_examples=60)
@given(st.lists(st.tuples(st.tuples(FLAG, ANY_FLOAT, ANY_FLOAT), ROWS, ROWS, STATE,
                          st.one_of(st.none(), st.integers(0, 2**32 - 1))),
                min_size=1, max_size=6))
def test_wrapper_step_never_exceeds_limits(engines, frames_: list) -> None:  # noqa: ANN001
    """The wrapper's quantisation takes any float, NaN and inf included."""
    e, g = engines
    e.reset()
    g.reset()
    for ball, ours, theirs, state, counter in frames_:
        we = e.step(ball, np.array(ours), np.array(theirs), state, frame=counter)
        wg = g.step(ball, np.array(ours), np.array(theirs), state, frame=counter)
        assert we.shape == (5, 2) and we.dtype.kind == "i"
        assert (we == wg).all()
        assert np.abs(we).max() <= e.wheel_limit_mm_s
        assert ((e.last_actions >= 0) & (e.last_actions <= 6)).all()
        assert np.isfinite(e.last_features).all()


@settings(max_examples=400)
@given(st.lists(frames(), min_size=1, max_size=8))
def test_c_step_any_int32_frame_within_limits(fs: list) -> None:
    """Raw int32 frames (every field any value) straight into the C step."""
    for kind in ("compact", "full1"):
        t = c_tables(kind)
        lib.mirosot_engine_reset(t.e)
        cmd = ffi.new("mirosot_commands_t *")
        for f in fs:
            assert lib.mirosot_engine_step(t.e, _c_frame(f), cmd) == 0
            limit = t.e.wheel_limit
            assert all(abs(cmd.wheel[i][k]) <= limit for i in range(5) for k in range(2))


@pytest.mark.no_c_engine
@settings(max_examples=15)
@given(sequences(max_len=6))
def test_golden_step_any_int32_frame_within_limits(seq: list) -> None:
    code, view = gt.mirosot_tables_load(table_bytes("compact"))
    g = ge.mirosot_engine_init(view)
    for f in seq:
        wheels = ge.mirosot_engine_step(g, f)
        assert all(abs(v) <= g.wheel_limit for row in wheels for v in row)


def _c_frame(f):  # noqa: ANN001, ANN202
    from engine_strategies import c_frame

    return c_frame(ffi, f)


def test_null_pointers_are_refused() -> None:
    t = c_tables("compact")
    cmd = ffi.new("mirosot_commands_t *")
    fr = ffi.new("mirosot_frame_t *")
    assert lib.mirosot_engine_step(ffi.NULL, fr, cmd) == lib.MIROSOT_ENGINE_ERR_NULL
    assert lib.mirosot_engine_step(t.e, ffi.NULL, cmd) == lib.MIROSOT_ENGINE_ERR_NULL
    assert lib.mirosot_engine_step(t.e, fr, ffi.NULL) == lib.MIROSOT_ENGINE_ERR_NULL
    assert lib.mirosot_engine_init(ffi.NULL, t.t) == lib.MIROSOT_ENGINE_ERR_NULL
    empty = ffi.new("mirosot_tables_t *")  # never loaded: no bytes
    assert lib.mirosot_engine_init(ffi.new("engine_t *"), empty) == lib.MIROSOT_ENGINE_ERR_NULL


@pytest.mark.parametrize("cls", [engine_c.Engine, engine_c.GoldenEngine])
def test_bad_tables_raise_table_error(cls: type) -> None:
    good = engine_c.default_tables()
    bad_crc = bytearray(good)
    bad_crc[100] ^= 0xFF
    bad_version = bytearray(good)
    bad_version[4] = 99
    for data, words in ((good[:-10], "truncated"), (bytes(bad_crc), "CRC"),
                        (bytes(bad_version), "version"), (b"", "truncated")):
        with pytest.raises(engine_c.TableError, match=words):
            cls(data)
    with pytest.raises(TypeError):
        cls(12345)


def test_tables_from_a_path(tmp_path) -> None:  # noqa: ANN001
    p = tmp_path / "t.bin"
    p.write_bytes(table_bytes("full1"))
    assert engine_c.Engine(p).wheel_limit_mm_s == engine_c.Engine(str(p)).wheel_limit_mm_s


def test_malformed_arguments_raise_value_error() -> None:
    e = engine_c.Engine()
    ours = np.zeros((5, 4))
    with pytest.raises(ValueError, match="ours"):
        e.step((1, 0, 0), np.zeros((4, 4)), ours)
    with pytest.raises(ValueError, match="ball"):
        e.step((1, 0), ours, ours)
    with pytest.raises(ValueError, match="unknown game state"):
        e.step((1, 0, 0), ours, ours, "halftime")
    with pytest.raises(ValueError):
        e.batch_features(np.zeros((2, 3)), np.zeros((3, 2)), np.zeros((2, 5, 4)),
                         np.zeros((2, 5, 4)))
    with pytest.raises(ValueError, match="out"):
        e.batch_features_q16(np.zeros((1, 3), np.int32), np.zeros((1, 2), np.int32),
                             np.zeros((1, 5, 4), np.int32), np.zeros((1, 5, 4), np.int32),
                             out=np.zeros((1, 4, 6), np.float64))


def test_batch_entry_points_refuse_bad_counts() -> None:
    t = c_tables("compact")
    buf = ffi.new("int32_t[64]")
    assert lib.mirosot_batch_features(t.e, -1, buf, buf, buf, buf, buf) == -1
    assert lib.mirosot_batch_features(t.e, 1, ffi.NULL, buf, buf, buf, buf) == -1
    assert lib.mirosot_batch_rule_strengths(t.e, -5, buf, buf) == -1
    assert lib.mirosot_batch_skill_commands(t.e, -1, buf, buf, buf, buf, buf, ffi.NULL, ffi.NULL,
                                            buf) == -1
    assert lib.mirosot_batch_features(t.e, 0, buf, buf, buf, buf, buf) == 0  # empty batch: fine


@pytest.mark.no_c_engine
@settings(max_examples=300)
@given(st.tuples(FLAG, ANY_FLOAT, ANY_FLOAT), ROWS, ROWS, STATE, st.integers(0, 2**32 - 1))
def test_c_quantiser_equals_the_documented_numpy_rule(ball, ours, theirs, state,  # noqa: ANN001
                                                      counter: int) -> None:
    """engine_c/host/quantize.c (Engine's fast path) == engine_c.quantize_frame (numpy)."""
    host = pytest.importorskip("engine_c._host")
    words = np.zeros(45, dtype=np.int32)
    b, o, t = (np.ascontiguousarray(x, dtype=np.float64) for x in (ball, ours, theirs))
    host.lib.mirosot_host_quantize(
        host.ffi.from_buffer("double[]", b), host.ffi.from_buffer("double[]", o),
        host.ffi.from_buffer("double[]", t), engine_c.game_state_code(state), counter,
        host.ffi.cast("int32_t *", host.ffi.from_buffer(words)))
    ref = engine_c.quantize_frame(ball, ours, theirs, state, counter)
    assert words.tolist() == ref.astype(np.uint32).view(np.int32).tolist()


@settings(max_examples=100)
@given(table_shapes(), st.lists(frames(), min_size=1, max_size=4))
def test_any_accepted_table_keeps_commands_within_limits(shape: TableShape, fs: list) -> None:
    """Any table the loader accepts (engine_strategies.table_shapes: every parameter and
    skill slot anywhere in its range, q values up to all of int32, m = 0..3, PNN classes
    empty to full) with raw int32 frames: C == golden and every command within the
    table's wheel limit. (100 examples: the 200-example claim over the same tables is
    test_engine_step.test_step_sequences_c_equal_golden; these frames are rawer.)"""
    t = accepted_ctables(shape)
    lib.mirosot_engine_reset(t.e)
    ge.mirosot_engine_reset(t.g)
    cmd = ffi.new("mirosot_commands_t *")
    for f in fs:
        assert lib.mirosot_engine_step(t.e, _c_frame(f), cmd) == 0
        wheels = ge.mirosot_engine_step(t.g, f)
        assert [list(cmd.wheel[i]) for i in range(5)] == wheels
        assert all(abs(v) <= t.g.wheel_limit for row in wheels for v in row)


def test_issue21_slot_table_is_refused_by_both_loaders() -> None:
    """Issue 21's table (the default parameters, one skill slot at 32767.0, every rule on
    clear) was accepted and then C and golden gave different wheels; now both refuse it
    with an error naming the slot, and the same slot at the top of its range plays with
    C == golden."""
    from engine_c.golden import tables as gt
    from engine_c.tables import TableError, build_tables

    for slot, name in ((36, "avoid_clearance"), (7, "kick_align"), (38, "kick_heading")):
        with pytest.raises(TableError, match=rf"skill slot {slot} \({name}"):
            build_tables(np.full(729, 5), params={f"skill{slot}": 32767.0})
        data = build_tables(np.full(729, 5), params={f"skill{slot}": gt.SKILL_HI[slot] / 65536})
        e, g = engine_c.Engine(data), engine_c.GoldenEngine(data)
        rng = np.random.default_rng(slot)
        for k in range(40):
            ours = np.column_stack([np.ones(5), rng.uniform(-1000, 1000, (5, 2)),
                                    rng.uniform(-3, 3, 5)])
            theirs = np.column_stack([np.ones(5), rng.uniform(-1000, 1000, (5, 2)),
                                      rng.uniform(-3, 3, 5)])
            ball = (1, float(rng.uniform(-1000, 1000)), float(rng.uniform(-800, 800)))
            we = e.step(ball, ours, theirs, "play", frame=k)
            assert (we == g.step(ball, ours, theirs, "play", frame=k)).all()
            assert np.abs(we).max() <= 2000


def _damaged(offset: int, value: int, fmt: str = "<i") -> bytes:
    """The packaged tables with one field overwritten and the CRC recomputed, so the
    damage passes the checksum and must be caught by the field's own check."""
    import struct
    import zlib

    data = bytearray(engine_c.default_tables())
    struct.pack_into(fmt, data, offset, value)
    body = bytes(data[:-4])
    return body + struct.pack("<I", zlib.crc32(body))


PNN0 = gt.OFF_Q + 729 * 6 * 4  # the packaged table: q values for m = 0, then class 0
DAMAGE = [  # (what, offset, value, fmt, error code, words of the message)
    ("membership width a = 0", gt.OFF_MF, 0, "<i", gt.ERR_MEMBERSHIP, "membership"),
    ("membership exponent b = 9", gt.OFF_MF + 4, 9, "<i", gt.ERR_MEMBERSHIP, "membership"),
    ("decision period 0", gt.OFF_PARAMS + 4 * 19, 0, "<i", gt.ERR_PARAM, "parameter"),
    ("wheel limit 20000 mm/s", gt.OFF_PARAMS + 4 * 23, 20000 * 65536, "<i", gt.ERR_PARAM,
     "parameter"),
    ("skill slot 36 = 32767", gt.OFF_PARAMS + 4 * (29 + 36), 32767 * 65536, "<i", gt.ERR_SKILL,
     r"skill slot 36 \(avoid_clearance"),
    ("reserved skill slot 45 = 1", gt.OFF_PARAMS + 4 * (29 + 45), 65536, "<i", gt.ERR_SKILL,
     r"skill slot 45 \(reserved45.*0 only"),
    ("consequent 7", gt.OFF_CONSEQUENTS + 5, 7, "<B", gt.ERR_CONSEQUENT, "consequent"),
    ("PNN loss -1", PNN0 + 4, -1, "<i", gt.ERR_PNN, "PNN"),
    ("PNN samples above the maximum", PNN0 + 8, 65, "<I", gt.ERR_PNN, "PNN"),
]


@pytest.mark.parametrize("what, offset, value, fmt, code, words", DAMAGE,
                         ids=[d[0] for d in DAMAGE])
def test_damaged_tables_with_a_recomputed_crc_are_refused(
        what: str, offset: int, value: int, fmt: str, code: int, words: str, tmp_path,  # noqa: ANN001
        capsys: pytest.CaptureFixture[str]) -> None:
    """Tried: the packaged tables damaged in one field, CRC recomputed. The C engine, the
    golden engine and `mirosot play --tables` refuse them with that field's error (play
    exits 2 before it opens the radio or the vision port)."""
    from mirosot.cli import main

    data = _damaged(offset, value, fmt)
    for cls in (engine_c.Engine, engine_c.GoldenEngine):
        with pytest.raises(engine_c.TableError, match=words) as err:
            cls(data)
        assert err.value.code == code, what
    path = tmp_path / "damaged.bin"
    path.write_bytes(data)
    capsys.readouterr()
    log = tmp_path / "match.mlog"
    assert main(["play", "--tables", str(path), "--radio", "loop://", "--vision",
                 "udp://127.0.0.1:0", "--referee", "none", "--display", "plain",
                 "--log", str(log)]) == 2
    err_text = capsys.readouterr().err
    assert "cannot load tables" in err_text and f"code {code}" in err_text
    assert not log.exists(), "refused before the match started"


@pytest.mark.no_c_engine
def test_no_c_engine_marker_makes_the_library_unusable() -> None:
    """The guard behind the marker (tests/conftest.py): in a marked test the C engine
    library fails on use, through engine_c.Engine and through a module's own `lib`, so a
    marked test that calls it fails here instead of being left out of the sanitizer run."""
    with pytest.raises(AssertionError, match="marked no_c_engine"):
        engine_c.Engine()
    with pytest.raises(AssertionError, match="marked no_c_engine"):
        lib.mirosot_engine_reset(ffi.NULL)
