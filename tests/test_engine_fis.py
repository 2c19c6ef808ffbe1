"""Fuzzy inference: C == golden bit for bit (memberships, strengths, pruning,
normalisation, Eq 15, 16, 26, q-max, full inference, batch), the documented
degenerate cases, and the distance to a float64 implementation."""

from __future__ import annotations

import numpy as np
import pytest
from engine_strategies import TableShape, accepted_table_bytes, table_shapes
from hypothesis import example, given, settings
from hypothesis import strategies as st

from engine_c.golden import fis as gf
from engine_c.golden import tables as gt
from engine_c.golden.policy import PARAM_RULE_PRUNE
from engine_c.tables import build_tables

I32 = st.integers(-(2**31), 2**31 - 1)
Q16_ONE = 65536
STATE = st.lists(st.integers(-Q16_ONE // 2, 3 * Q16_ONE // 2), min_size=6, max_size=6)
WILD_STATE = st.lists(I32, min_size=6, max_size=6)


@pytest.fixture(scope="module")
def eng():  # noqa: ANN201
    from engine_c import _ffi

    return _ffi


def make_tables(seed: int) -> bytes:
    rng = np.random.default_rng(seed)
    return build_tables(
        rng.integers(1, 7, 729),
        mf_a=rng.uniform(0.05, 0.6, (6, 3)),
        mf_b=rng.integers(1, 5, (6, 3)),
        mf_c=rng.uniform(-0.1, 1.1, (6, 3)),
    )


class Loaded:
    """One table loaded into C and into the golden model."""

    def __init__(self, eng, data: bytes) -> None:  # noqa: ANN001
        self.data = data
        self.buf = eng.ffi.from_buffer(data)
        self.c = eng.ffi.new("mirosot_tables_t *")
        assert eng.lib.mirosot_tables_load(self.c, self.buf, len(data)) == 0
        code, self.g = gt.mirosot_tables_load(data)
        assert code == 0


@pytest.fixture(scope="module")
def tables(eng) -> list[Loaded]:
    return [Loaded(eng, make_tables(seed)) for seed in range(4)]


@given(x=I32, a=st.integers(1, 2**31 - 1), b=st.integers(1, 4), c=I32)
@example(x=0, a=1, b=1, c=0)
@example(x=2**31 - 1, a=1, b=4, c=-(2**31))
@example(x=-(2**31), a=2**31 - 1, b=1, c=2**31 - 1)
@example(x=32768, a=16384, b=2, c=32768)
def test_bell_matches_golden(eng, x: int, a: int, b: int, c: int) -> None:
    assert eng.lib.fis_bell(x, a, b, c) == gf.fis_bell(x, a, b, c)


def test_bell_safe_on_bad_parameters(eng) -> None:
    assert eng.lib.fis_bell(0, 0, 2, 0) == 0 == gf.fis_bell(0, 0, 2, 0)
    assert eng.lib.fis_bell(0, 100, 0, 0) == 0
    assert eng.lib.fis_bell(5, 100, 2, 5) == Q16_ONE  # at the centre


BELL_BOUND_LSB = 2.5  # docs/fixed-point.md (analysis there)


def test_bell_float_bound(eng) -> None:
    rng = np.random.default_rng(3)
    n = 20000
    x = rng.uniform(-1, 2, n)
    c = rng.uniform(0, 1, n)
    a = rng.uniform(0.02, 1.0, n)
    b = rng.integers(1, 5, n)
    xq, cq, aq = (np.floor(v * Q16_ONE + 0.5).astype(np.int64) for v in (x, c, a))
    fixed = np.array([eng.lib.fis_bell(int(p), int(q), int(r), int(s))
                      for p, q, r, s in zip(xq, aq, b, cq, strict=True)])  # fmt: skip
    ref = 1.0 / (1.0 + np.abs((xq - cq) / aq) ** (2 * b)) * Q16_ONE
    assert np.abs(fixed - ref).max() <= BELL_BOUND_LSB


def c_fire(eng, t: Loaded, s: list[int], thr: int):  # noqa: ANN001, ANN201
    r = eng.ffi.new("fis_result_t *")
    eng.lib.fis_fire(t.c, eng.ffi.new("q16_t[6]", s), thr, r)
    return r


def check_fire_and_select(eng, t: Loaded, s: list[int], thr: int, q: list[int]) -> None:  # noqa: ANN001
    """Memberships, strengths, normalisation, Eq 15 / 26, q-max, full inference and the
    batch entry point: C == golden bit for bit on table t (q: 729 x 6 q values)."""
    r = c_fire(eng, t, s, thr)
    gr = gf.fis_fire(t.g, s, thr)
    assert list(r.mu) == gr.mu
    assert list(r.alpha) == gr.alpha
    assert list(r.alpha_bar) == gr.alpha_bar
    assert (r.sum, r.winner, r.fallback) == (gr.sum, gr.winner, gr.fallback)
    cons = t.g.consequents
    abar = eng.lib.fis_defuzzify(r, t.c.consequents)
    assert abar == gf.fis_defuzzify(gr, cons)
    assert Q16_ONE <= abar <= 6 * Q16_ONE
    assert eng.lib.fis_nearest_action(abar) == gf.fis_nearest_action(abar)
    assert eng.lib.fis_q_value(r, eng.ffi.new("q16_t[]", q[:729])) == gf.fis_q_value(gr, q[:729])
    out = eng.ffi.new("q16_t *")
    act = eng.lib.fis_qmax_action(r, eng.ffi.new("q16_t[]", q), out)
    assert (act, out[0]) == gf.fis_qmax_action(gr, q)
    assert eng.lib.fis_infer_full(t.c, eng.ffi.new("q16_t[6]", s)) == gf.fis_infer_full(t.g, s)
    ffi = eng.ffi
    states = np.array([s, [Q16_ONE // 2] * 6], dtype=np.int32)
    bars, bar = np.zeros((2, 729), dtype=np.int32), np.zeros(2, dtype=np.int32)
    assert eng.lib.fis_batch(t.c, ffi.cast("q16_t *", ffi.from_buffer(states)), 2, thr,
                             ffi.cast("q30_t *", ffi.from_buffer(bars)),
                             ffi.cast("q16_t *", ffi.from_buffer(bar))) == 0  # fmt: skip
    assert (bars.tolist(), bar.tolist()) == tuple(gf.fis_batch(t.g, states.tolist(), thr))


@settings(max_examples=60)
@given(which=st.integers(0, 3), s=STATE | WILD_STATE, thr=st.sampled_from([0, 66, 655, 6554]))
def test_fire_and_select_match_golden(eng, tables, which: int, s: list[int], thr: int) -> None:
    rng = np.random.default_rng(abs(sum(s)) % 2**32)
    check_fire_and_select(eng, tables[which], s, thr,
                          rng.integers(-(2**31), 2**31, 729 * 6).tolist())


@settings(max_examples=200)
@given(shape=table_shapes(teammates=st.just(0)), s=STATE | WILD_STATE,
       thr=st.one_of(st.none(), st.sampled_from([0, 66, 655, 6554]), st.integers(0, Q16_ONE)))
def test_fis_stage_c_equals_golden_over_accepted_tables(eng, shape: TableShape, s: list[int],
                                                        thr: int | None) -> None:
    """The FIS stage over any table the loader accepts: random and extreme memberships
    (widths 1 LSB to int32, centres anywhere), any consequents, the table's own q values
    (up to all of int32) or random ones, and the table's own prune threshold (None) or
    another."""
    t = Loaded(eng, accepted_table_bytes(shape))
    if thr is None:
        thr = t.g.params[PARAM_RULE_PRUNE]
    if t.g.q_offset:
        q = np.frombuffer(t.g.data, "<i4", 729 * 6, t.g.q_offset).tolist()
    else:
        q = np.random.default_rng(shape.seed).integers(-(2**31), 2**31, 729 * 6).tolist()
    check_fire_and_select(eng, t, s, thr, q)


def test_raw_strengths_and_memberships_match(eng, tables) -> None:
    t = tables[0]
    s = [0, 65536, 32768, 10000, 50000, 65536]
    mu = eng.ffi.new("q16_t[18]")
    eng.lib.fis_memberships(t.c, eng.ffi.new("q16_t[6]", s), mu)
    assert list(mu) == gf.fis_memberships(t.g, s)
    alpha = eng.ffi.new("q30_t[729]")
    eng.lib.fis_rule_strengths(mu, alpha)
    assert list(alpha) == gf.fis_rule_strengths(list(mu))
    assert eng.lib.fis_winner_rule(mu) == gf.fis_winner_rule(list(mu))


def test_rule_index_layout(eng) -> None:
    """j = t1*243 + ... + t6 with S/M/B at centres 0, 0.5, 1 (default terms)."""
    t = Loaded(eng, build_tables(np.full(729, 1)))
    for terms in ((0, 0, 0, 0, 0, 0), (2, 1, 0, 2, 1, 0), (2, 2, 2, 2, 2, 2), (1, 0, 0, 0, 0, 2)):
        s = [term * Q16_ONE // 2 for term in terms]
        r = c_fire(eng, t, s, 0)
        j = sum(term * 3 ** (5 - i) for i, term in enumerate(terms))
        assert r.winner == j
        assert int(np.argmax(list(r.alpha))) == j


def test_all_pruned_falls_back_to_the_winner_rule(eng, tables) -> None:
    t = tables[1]
    s = [20000, 30000, 40000, 50000, 60000, 10000]
    r = c_fire(eng, t, s, Q16_ONE - 1)  # nothing reaches 0.99998
    assert r.fallback == 1 and r.sum == 2**30
    assert list(r.alpha_bar).count(0) == 728 and r.alpha_bar[r.winner] == 2**30
    assert eng.lib.fis_defuzzify(r, t.c.consequents) == t.g.consequents[r.winner] * Q16_ONE
    # far outside every term: every raw strength underflows to 0, same rule
    far = [2**31 - 1] * 6
    r2 = c_fire(eng, t, far, 0)
    assert r2.fallback == 1 and gf.fis_fire(t.g, far, 0).winner == r2.winner


def test_pruning_removes_weak_rules_only(eng, tables) -> None:
    t = tables[2]
    s = [30000, 30000, 30000, 30000, 30000, 30000]
    full = c_fire(eng, t, s, 0)
    thr = 655  # 0.01
    pruned = c_fire(eng, t, s, thr)
    for j in range(729):
        kept = full.alpha[j] >= thr * 2**14
        assert pruned.alpha[j] == (full.alpha[j] if kept else 0)
    assert abs(sum(pruned.alpha_bar) - 2**30) <= 729


def test_nearest_action_rule(eng) -> None:
    lib = eng.lib
    cases = {Q16_ONE * 3 // 2: 1, Q16_ONE * 3 // 2 + 1: 2, 0: 1, -(2**31): 1, 2**31 - 1: 6,
             6 * Q16_ONE: 6, 4 * Q16_ONE - 1: 4, 5 * Q16_ONE + Q16_ONE // 2: 5}  # fmt: skip
    for abar, action in cases.items():
        assert lib.fis_nearest_action(abar) == action == gf.fis_nearest_action(abar), abar


def test_qmax_ties_to_lower_action(eng, tables) -> None:
    r = c_fire(eng, tables[0], [30000] * 6, 0)
    q = [7 * Q16_ONE] * (729 * 6)
    assert eng.lib.fis_qmax_action(r, eng.ffi.new("q16_t[]", q), eng.ffi.NULL) == 1
    q = [(k == 4) * Q16_ONE for _ in range(729) for k in range(6)]
    assert eng.lib.fis_qmax_action(r, eng.ffi.new("q16_t[]", q), eng.ffi.NULL) == 5


def test_batch_matches_single_calls(eng, tables) -> None:
    t = tables[3]
    rng = np.random.default_rng(9)
    states = rng.integers(0, Q16_ONE + 1, (5, 6)).astype(np.int32)
    bars = np.zeros((5, 729), dtype=np.int32)
    abar = np.zeros(5, dtype=np.int32)
    ffi = eng.ffi
    rc = eng.lib.fis_batch(t.c, ffi.cast("q16_t *", ffi.from_buffer(states)), 5, 66,
                           ffi.cast("q30_t *", ffi.from_buffer(bars)),
                           ffi.cast("q16_t *", ffi.from_buffer(abar)))  # fmt: skip
    assert rc == 0
    gbars, gabar = gf.fis_batch(t.g, states.tolist(), 66)
    assert bars.tolist() == gbars and abar.tolist() == gabar
    assert eng.lib.fis_batch(t.c, ffi.NULL, -1, 0, ffi.NULL, ffi.NULL) == -1
    assert eng.lib.fis_batch(t.c, ffi.NULL, 0, 0, ffi.NULL, ffi.NULL) == 0


def float_fis(a: np.ndarray, b: np.ndarray, c: np.ndarray, cons: np.ndarray, s: np.ndarray):  # noqa: ANN201
    mu = 1.0 / (1.0 + np.abs((s[:, None] - c) / a) ** (2 * b))  # (6, 3)
    alpha = np.ones(1)
    for i in range(6):
        alpha = (alpha[:, None] * mu[i][None, :]).reshape(-1)
    return float((alpha * cons).sum() / alpha.sum()), alpha / alpha.sum()


ABAR_BOUND_LSB = 64.0  # docs/fixed-point.md: Eq 15 output against float64


def test_float_vs_fixed_defuzzified_action(eng, tables) -> None:
    rng = np.random.default_rng(21)
    worst = 0.0
    for t in tables:
        a = np.array(t.g.mf_a).reshape(6, 3) / Q16_ONE
        b = np.array(t.g.mf_b).reshape(6, 3)
        c = np.array(t.g.mf_c).reshape(6, 3) / Q16_ONE
        cons = np.frombuffer(t.g.consequents, np.uint8).astype(float)
        for _ in range(50):
            sq = rng.integers(0, Q16_ONE + 1, 6)
            ref, _ = float_fis(a, b, c, cons, sq / Q16_ONE)
            fixed = eng.lib.fis_infer_full(t.c, eng.ffi.new("q16_t[6]", sq.tolist()))
            worst = max(worst, abs(fixed - ref * Q16_ONE))
            # Eq 26 decision equal to float's unless float is within the bound of a boundary
            frac = ref - np.floor(ref)
            if abs(frac - 0.5) * Q16_ONE > ABAR_BOUND_LSB:
                float_action = min(6, max(1, int(np.floor(ref + 0.5))))
                assert eng.lib.fis_nearest_action(fixed) == float_action
    assert worst <= ABAR_BOUND_LSB, worst
