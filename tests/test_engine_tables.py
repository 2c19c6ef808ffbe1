"""The table format: Python writer -> C loader -> Python reader round trip,
C loader == golden loader, and every refusal with its own code and message."""

from __future__ import annotations

import re
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from engine_c.golden import crc32 as gcrc
from engine_c.golden import tables as g
from engine_c.tables import (
    DEFAULT_PARAMS,
    ERROR_MESSAGES,
    PARAM_NAMES,
    TableError,
    build_tables,
    raise_for_code,
    read_tables,
)

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def eng():  # noqa: ANN201 - the cffi module
    from engine_c import _ffi

    return _ffi


def c_load(eng, data: bytes | None):  # noqa: ANN001, ANN201
    """(code, view, keep-alive buffer) from the C loader."""
    t = eng.ffi.new("mirosot_tables_t *")
    if data is None:
        return eng.lib.mirosot_tables_load(t, eng.ffi.NULL, 0), t, None
    buf = eng.ffi.from_buffer(data)
    return eng.lib.mirosot_tables_load(t, buf, len(data)), t, buf


def recrc(data: bytes) -> bytes:
    """Fix the CRC after an edit, so a deeper check is reached."""
    body = data[:-4]
    return body + struct.pack("<I", zlib.crc32(body))


def patch(data: bytes, offset: int, fmt: str, value: int) -> bytes:
    b = bytearray(data)
    struct.pack_into(fmt, b, offset, value)
    return recrc(bytes(b))


def full_table(seed: int = 1, teammates: int = 1, per_class: int = 5) -> bytes:
    rng = np.random.default_rng(seed)
    return build_tables(
        rng.integers(1, 7, 729),
        mf_a=rng.uniform(0.05, 0.6, (6, 3)),
        mf_b=rng.integers(1, 5, (6, 3)),
        mf_c=rng.uniform(-0.2, 1.2, (6, 3)),
        params={"skill3": 7.25, "tau2": 0.8, "pnn_sigma": 0.25},
        q_values=rng.normal(0, 5, (729, 6 ** (1 + teammates))),
        n_joint_teammates=teammates,
        pnn_samples=[rng.uniform(0, 1, (int(n), 24)) for n in rng.integers(0, per_class + 1, 6)],
        pnn_class_counts=rng.integers(0, 1000, 6).tolist(),
        pnn_losses=rng.uniform(0, 20, 6).tolist(),
        pnn_max_per_class=per_class,
    )


# --- CRC -------------------------------------------------------------------------


def test_crc32_check_value(eng) -> None:
    assert eng.lib.mirosot_crc32(b"123456789", 9) == 0xCBF43926
    assert gcrc.mirosot_crc32(b"123456789") == 0xCBF43926 == eng.lib.MIROSOT_CRC32_CHECK
    assert eng.lib.mirosot_crc32(eng.ffi.NULL, 0) == 0


@given(st.binary(max_size=300), st.integers(0, 300))
def test_crc32_matches_zlib_and_golden(eng, data: bytes, split: int) -> None:
    c = eng.lib.mirosot_crc32(data, len(data))
    assert c == zlib.crc32(data) == gcrc.mirosot_crc32(data)
    k = min(split, len(data))  # incremental update equals one pass
    part = eng.lib.mirosot_crc32_update(0, data[:k], k)
    assert eng.lib.mirosot_crc32_update(part, data[k:], len(data) - k) == c


# --- round trip --------------------------------------------------------------------


def assert_views_equal(cv, gv) -> None:  # noqa: ANN001 - cffi struct
    for name in ("length", "n_joint_teammates", "n_joint", "pnn_max_per_class", "flags",
                 "q_offset", "crc"):  # fmt: skip
        assert getattr(cv, name) == getattr(gv, name), name
    for name in ("mf_a", "mf_b", "mf_c", "params", "pnn_class_count", "pnn_loss", "pnn_n",
                 "pnn_offset"):  # fmt: skip
        assert list(getattr(cv, name)) == list(getattr(gv, name)), name


@settings(max_examples=25)
@given(seed=st.integers(0, 2**32 - 1), teammates=st.integers(0, 2), per_class=st.integers(0, 8))
def test_round_trip_writer_c_loader_reader(eng, seed: int, teammates: int, per_class: int) -> None:
    data = full_table(seed, teammates, per_class)
    code, cv, _buf = c_load(eng, data)
    assert code == 0
    gcode, gv = g.mirosot_tables_load(data)
    assert gcode == 0
    assert_views_equal(cv, gv)
    t = read_tables(data)
    assert t.n_joint_teammates == teammates and t.pnn_max_per_class == per_class
    assert list(t.consequents) == [eng.lib.mirosot_tables_consequent(cv, j) for j in range(729)]
    rng = np.random.default_rng(seed)
    for _ in range(50):
        rule, joint = int(rng.integers(0, 729)), int(rng.integers(0, 6 ** (1 + teammates)))
        assert eng.lib.mirosot_tables_q(cv, rule, joint) == t.q_raw[rule, joint]
        assert g.mirosot_tables_q(gv, rule, joint) == t.q_raw[rule, joint]
    for k in range(6):
        for j in range(len(t.pnn_samples_raw[k])):
            for i in (0, 7, 23):
                assert eng.lib.mirosot_tables_sample(cv, k, j, i) == t.pnn_samples_raw[k][j, i]
    assert list(t.params_raw) == list(cv.params)


def test_round_trip_values_are_the_quantised_inputs() -> None:
    rng = np.random.default_rng(5)
    q = rng.normal(0, 3, (729, 6))
    cons = rng.integers(1, 7, 729)
    samples = [rng.uniform(0, 1, (3, 24)) for _ in range(6)]
    t = read_tables(build_tables(cons, q_values=q, pnn_samples=samples, params={"tau1": 2.5},
                                 pnn_class_counts=[1, 2, 3, 4, 5, 6]))  # fmt: skip
    assert np.array_equal(t.consequents, cons)
    assert np.abs(t.q_values - q).max() <= 0.5 / 65536 + 1e-12
    assert all(np.abs(a - b).max() <= 0.5 / 65536 + 1e-12
               for a, b in zip(t.pnn_samples, samples, strict=True))  # fmt: skip
    assert t.params["tau1"] == 2.5 and t.params["field_length"] == 2200.0
    assert list(t.pnn_class_counts) == [1, 2, 3, 4, 5, 6]
    assert t.params_raw[PARAM_NAMES.index("skill0")] == 0


def test_accessors_out_of_range_read_zero(eng) -> None:
    data = full_table(3, 1, 2)
    code, cv, _buf = c_load(eng, data)
    assert code == 0
    lib = eng.lib
    assert lib.mirosot_tables_q(cv, -1, 0) == 0 and lib.mirosot_tables_q(cv, 729, 0) == 0
    assert lib.mirosot_tables_q(cv, 0, 36) == 0 and lib.mirosot_tables_q(cv, 0, -1) == 0
    assert lib.mirosot_tables_sample(cv, 6, 0, 0) == 0
    assert lib.mirosot_tables_sample(cv, 0, 0, 24) == 0
    assert lib.mirosot_tables_sample(cv, 0, 99, 0) == 0
    assert lib.mirosot_tables_param(cv, 77) == 0 and lib.mirosot_tables_param(cv, -1) == 0
    assert lib.mirosot_tables_consequent(cv, 729) == 0
    compact, cc, _b2 = c_load(eng, build_tables(np.full(729, 3)))
    assert compact == 0 and lib.mirosot_tables_has_q(cc) == 0
    assert lib.mirosot_tables_q(cc, 0, 0) == 0


# --- refusals ------------------------------------------------------------------------


def both_codes(eng, data: bytes | None) -> int:
    code, cv, _buf = c_load(eng, data)
    gcode, _ = g.mirosot_tables_load(data)
    assert code == gcode, f"C {code} != golden {gcode}"
    if code != 0:
        assert cv.length == 0 and cv.bytes == eng.ffi.NULL  # view zeroed on error
    return code


def test_truncated_at_every_length(eng) -> None:
    for data in (build_tables(np.full(729, 2)), full_table(7, 1, 3)):
        for n in range(len(data)):
            code, _, _buf = c_load(eng, data[:n])
            assert code == g.ERR_TRUNCATED, f"length {n}: code {code}"
        for n in range(0, len(data), 97):  # the golden loader agrees (sampled lengths)
            assert g.mirosot_tables_load(data[:n])[0] == g.ERR_TRUNCATED


def test_null_refused(eng) -> None:
    assert both_codes(eng, None) == g.ERR_NULL
    assert eng.lib.mirosot_tables_load(eng.ffi.NULL, b"x", 1) == g.ERR_NULL


SIZE_FIELDS = [(6, "<H", 33), (8, "<B", 5), (9, "<B", 4), (10, "<H", 728), (12, "<B", 7),
               (13, "<B", 5), (14, "<B", 4), (15, "<B", 23), (16, "<H", 65),
               (18, "<H", 76)]  # fmt: skip


def test_each_header_error(eng) -> None:
    data = full_table(11, 1, 4)
    assert both_codes(eng, patch(data, 0, "<I", 0x544F534E)) == g.ERR_MAGIC
    assert both_codes(eng, patch(data, 4, "<H", 2)) == g.ERR_VERSION
    assert both_codes(eng, patch(data, 4, "<H", 0)) == g.ERR_VERSION
    for off, fmt, value in SIZE_FIELDS:
        assert both_codes(eng, patch(data, off, fmt, value)) == g.ERR_SIZES, (off, value)
    assert both_codes(eng, patch(data, 20, "<B", 15)) == g.ERR_QFORMAT
    assert both_codes(eng, patch(data, 21, "<B", 31)) == g.ERR_QFORMAT
    assert both_codes(eng, patch(data, 22, "<H", 1)) == g.ERR_FLAGS
    assert both_codes(eng, patch(data, 24, "<I", 3)) == g.ERR_FLAGS
    assert both_codes(eng, patch(data, 28, "<I", 9 * 2**20)) == g.ERR_TOO_LARGE
    assert both_codes(eng, data + b"\0") == g.ERR_TRAILING
    # total length consistent with the buffer but not with the sections
    shorter = patch(data[:-8] + data[-4:], 28, "<I", len(data) - 4)
    assert both_codes(eng, shorter) == g.ERR_SIZES
    # q flag cleared: the q block is then read as PNN classes
    assert both_codes(eng, patch(data, 24, "<I", 0)) in (g.ERR_SIZES, g.ERR_PNN)


def test_bad_crc_anywhere_in_the_body(eng) -> None:
    data = full_table(13, 0, 2)
    for off in list(range(32, len(data), 41)) + [len(data) - 1]:
        b = bytearray(data)
        b[off] ^= 0x10
        assert both_codes(eng, bytes(b)) == g.ERR_CRC, off


def test_each_value_range_error(eng) -> None:
    data = full_table(17, 0, 3)
    for i, delta, fmt in ((0, 0, "<i"), (0, -5, "<i"), (1, 0, "<i"), (1, 5, "<i")):
        off = g.OFF_MF + 12 * 4 + 4 * i  # mf 4: a or b
        assert both_codes(eng, patch(data, off, fmt, delta)) == g.ERR_MEMBERSHIP
    for i in range(g.N_RANGED_PARAMS):
        off = g.OFF_PARAMS + 4 * i
        assert both_codes(eng, patch(data, off, "<i", g.PARAM_LO[i] - 1)) == g.ERR_PARAM, i
        assert both_codes(eng, patch(data, off, "<i", g.PARAM_HI[i] + 1)) == g.ERR_PARAM, i
    for i in (19, 22):  # K and the selection mode must be integers
        assert both_codes(eng, patch(data, g.OFF_PARAMS + 4 * i, "<i", 65536 + 1)) == g.ERR_PARAM
    for value in (0, 7, 255):
        bad = patch(data, g.OFF_CONSEQUENTS + 100, "<B", value)
        assert both_codes(eng, bad) == g.ERR_CONSEQUENT
    pnn = g.OFF_Q + 6 * 729 * 4
    assert both_codes(eng, patch(data, pnn, "<I", 2**24 + 1)) == g.ERR_PNN  # v_K
    assert both_codes(eng, patch(data, pnn + 4, "<i", -1)) == g.ERR_PNN  # l_K < 0
    assert both_codes(eng, patch(data, pnn + 4, "<i", 2**26 + 1)) == g.ERR_PNN
    assert both_codes(eng, patch(data, pnn + 8, "<I", 4)) == g.ERR_PNN  # n_K > max 3


def test_each_skill_slot_range(eng) -> None:
    """Every skill slot at 0, at each end of its range, and one LSB past each end (also
    the int32 extremes and 32767.0, the value of issue 21): the C and golden loaders
    return the same code, ERR_SKILL for the ones outside, and the message names the slot."""
    data = full_table(19, 0, 2)
    for i in range(g.N_SKILL_PARAMS):
        off = g.OFF_PARAMS + 4 * (g.PARAM_SKILL0 + i)
        lo, hi = g.SKILL_LO[i], g.SKILL_HI[i]
        inside = [0] + ([lo, hi] if lo <= hi else [])
        outside = [-1, -(2**31), 2**31 - 1, 32767 * 65536, hi + 1] + ([lo - 1] if lo > 1 else [])
        for v in inside:
            assert both_codes(eng, patch(data, off, "<i", v)) == 0, (i, v)
        for v in outside:
            if v == 0 or (lo <= v <= hi):
                continue
            bad = patch(data, off, "<i", v)
            assert both_codes(eng, bad) == g.ERR_SKILL, (i, v)
            with pytest.raises(TableError, match=rf"skill slot {i} \(") as err:
                read_tables(bad)
            assert err.value.code == g.ERR_SKILL
            assert g.mirosot_tables_check_skills(
                [struct.unpack_from("<i", bad, g.OFF_PARAMS + 4 * (g.PARAM_SKILL0 + k))[0]
                 for k in range(48)]) == i  # fmt: skip
    # the C function names the same slot as the golden one
    slots = [0] * 48
    assert eng.lib.mirosot_tables_check_skills(slots) == g.mirosot_tables_check_skills(slots) == -1
    slots[36] = 32767 * 65536
    assert eng.lib.mirosot_tables_check_skills(slots) == g.mirosot_tables_check_skills(slots) == 36
    with pytest.raises(TableError, match=r"skill slot 36 \(avoid_clearance.*= 32767 .*\(0, 1000\]"):
        build_tables(np.full(729, 5), params={"skill36": 32767.0})


def test_skill_ranges_documented() -> None:
    """docs/tables.md's Skill slots table is the loader's SKILL_LO / SKILL_HI."""
    from engine_c.golden.skills import SLOT_NAMES

    text = (REPO / "docs" / "tables.md").read_text()
    text = text[text.index("## Skill slots"):text.index("## Validation order")]
    rows = re.findall(r"^\| (\d+) \| (\w+) \|.*\| ([\[(])([\d.]+), ([\d.]+|π/2)\]", text, re.M)
    assert [int(r[0]) for r in rows] == list(range(41))
    for i, name, bracket, lo, hi in rows:
        k = int(i)
        assert name == SLOT_NAMES[k]
        assert (bracket == "(" and lo == "0") == (g.SKILL_LO[k] == 1), k
        if bracket == "[":
            assert float(lo) * 65536 == g.SKILL_LO[k], k
        assert (hi == "π/2" and g.SKILL_HI[k] == 102944) or float(hi) * 65536 == g.SKILL_HI[k], k
    assert all(g.SKILL_LO[k] > g.SKILL_HI[k] for k in range(41, 48))  # reserved: 0 only
    assert "| 41–47 | reserved | | | none: 0 only |" in text


def test_codes_distinct_with_messages(eng) -> None:
    codes = [v for k, v in vars(g).items() if k.startswith("ERR_")]
    assert len(set(codes)) == len(codes) == 15
    assert set(codes) == set(ERROR_MESSAGES)
    for name in (k for k in vars(g) if k.startswith("ERR_")):
        assert getattr(eng.lib, "MIROSOT_TABLES_" + name) == getattr(g, name)
    with pytest.raises(TableError, match="bad CRC") as err:
        raise_for_code(g.ERR_CRC)
    assert isinstance(err.value, ValueError) and err.value.code == g.ERR_CRC
    with pytest.raises(TableError, match="truncated"):
        read_tables(build_tables(np.full(729, 1))[:-1])


def test_writer_refuses_bad_input() -> None:
    with pytest.raises(TableError, match="consequent"):
        build_tables(np.full(729, 7))
    with pytest.raises(TableError, match="shape"):
        build_tables(np.full(728, 1))
    with pytest.raises(TableError, match="unknown parameter"):
        build_tables(np.full(729, 1), params={"nope": 1.0})
    with pytest.raises(TableError, match="out of its allowed range"):
        build_tables(np.full(729, 1), params={"decision_period": 0.0})
    with pytest.raises(TableError, match="NaN"):
        build_tables(np.full(729, 1), params={"tau1": float("nan")})
    with pytest.raises(TableError, match="PNN"):
        build_tables(np.full(729, 1), pnn_samples=[np.zeros((3, 24))] * 6, pnn_max_per_class=2)
    with pytest.raises(TableError, match="q_values"):
        build_tables(np.full(729, 1), q_values=np.zeros((729, 36)))


# --- constants shared by C, golden and Python ------------------------------------------


def test_param_enum_matches_python_names(eng) -> None:
    text = (REPO / "engine_c" / "csrc" / "tables.h").read_text()
    enum = dict((m.group(1).lower(), int(m.group(2)))
                for m in re.finditer(r"MIROSOT_PARAM_(\w+) = (\d+)", text))  # fmt: skip
    assert enum.pop("count") == len(PARAM_NAMES) == g.PARAM_COUNT == eng.lib.MIROSOT_PARAM_COUNT
    assert enum.pop("skill0") == PARAM_NAMES.index("skill0") == g.PARAM_SKILL0
    for name, index in enum.items():
        assert PARAM_NAMES[index] == name


def test_constants_match(eng) -> None:
    lib = eng.lib
    assert lib.MIROSOT_TABLES_MAGIC == g.MAGIC and struct.pack("<I", g.MAGIC) == b"MSOT"
    assert (lib.MIROSOT_TABLES_VERSION, lib.MIROSOT_N_RULES, lib.MIROSOT_PNN_DIM) == (1, 729, 24)
    assert lib.MIROSOT_PNN_MAX_PER_CLASS == g.PNN_MAX_PER_CLASS
    assert lib.MIROSOT_PNN_LOSS_MAX == g.PNN_LOSS_MAX


def test_engine_field_copy_matches_sim() -> None:
    from engine_c import field

    assert DEFAULT_PARAMS["field_length"] == field.FIELD_LENGTH
    assert DEFAULT_PARAMS["field_width"] == field.FIELD_WIDTH
    assert DEFAULT_PARAMS["goal_width"] == field.GOAL_WIDTH
    assert DEFAULT_PARAMS["goal_depth"] == field.GOAL_DEPTH
    assert DEFAULT_PARAMS["robot_size"] == field.ROBOT_SIZE
    assert DEFAULT_PARAMS["ball_radius"] == field.BALL_RADIUS


def test_shipped_default_is_current_and_loads(eng) -> None:
    from engine_c.make_default import DEFAULT_PATH, default_table_bytes

    data = DEFAULT_PATH.read_bytes()
    assert data == default_table_bytes(), "run python -m engine_c.make_default"
    assert both_codes(eng, data) == 0
