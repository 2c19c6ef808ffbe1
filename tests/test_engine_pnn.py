"""PNN (Eq 4-10): C == golden bit for bit, the documented fall-backs, the
joint-state layout, and the distance to a float64 PNN."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from engine_c.golden import pnn as gp
from engine_c.golden import tables as gt
from engine_c.tables import build_tables

Q16_ONE = 65536
I32 = st.integers(-(2**31), 2**31 - 1)


@pytest.fixture(scope="module")
def eng():  # noqa: ANN201
    from engine_c import _ffi

    return _ffi


class Loaded:
    def __init__(self, eng, data: bytes) -> None:  # noqa: ANN001
        self.buf = eng.ffi.from_buffer(data)
        self.c = eng.ffi.new("mirosot_tables_t *")
        assert eng.lib.mirosot_tables_load(self.c, self.buf, len(data)) == 0
        self.g = gt.mirosot_tables_load(data)[1]


def pnn_table(seed: int, counts=None, losses=None, n_max: int = 6) -> bytes:  # noqa: ANN001
    rng = np.random.default_rng(seed)
    return build_tables(
        np.full(729, 2),
        params={"pnn_sigma": float(rng.uniform(0.1, 0.8))},
        pnn_samples=[rng.uniform(0, 1, (int(rng.integers(0, n_max + 1)), 24)) for _ in range(6)],
        pnn_class_counts=counts if counts is not None else rng.integers(0, 500, 6).tolist(),
        pnn_losses=losses if losses is not None else rng.uniform(0, 10, 6).tolist(),
        pnn_max_per_class=n_max,
    )


@settings(max_examples=50)
@given(s=st.lists(I32, min_size=24, max_size=24), w=st.lists(I32, min_size=24, max_size=24),
       dim=st.integers(-3, 30), sigma=I32)  # fmt: skip
def test_pattern_matches_golden(eng, s: list[int], w: list[int], dim: int, sigma: int) -> None:
    c = eng.lib.pnn_pattern(eng.ffi.new("q16_t[24]", s), eng.ffi.new("q16_t[24]", w), dim, sigma)
    assert c == gp.pnn_pattern(s, w, dim, sigma)
    assert 0 <= c <= Q16_ONE


@settings(max_examples=30)
@given(seed=st.integers(0, 2**32 - 1),
       joint=st.lists(st.integers(-Q16_ONE, 2 * Q16_ONE), min_size=24, max_size=24))  # fmt: skip
def test_posteriors_match_golden(eng, seed: int, joint: list[int]) -> None:
    t = Loaded(eng, pnn_table(seed))
    cj = eng.ffi.new("q16_t[24]", joint)
    f = eng.ffi.new("q16_t[6]")
    eng.lib.pnn_class_densities(t.c, cj, f)
    assert list(f) == gp.pnn_class_densities(t.g, joint)
    h = eng.ffi.new("q16_t[6]")
    eng.lib.pnn_priors(t.c, h)
    assert list(h) == gp.pnn_priors(t.g)
    post = eng.ffi.new("q16_t[6]")
    eng.lib.pnn_posteriors(t.c, cj, post)
    assert list(post) == gp.pnn_posteriors(t.g, joint)
    assert abs(sum(post) - Q16_ONE) <= 6 or sum(post) == sum(h)
    assert eng.lib.pnn_predict(post) == gp.pnn_predict(list(post))


def test_joint_state_layout(eng) -> None:
    s_all = list(range(24))
    for agent, order in ((0, [0, 1, 2, 3]), (2, [2, 0, 1, 3]), (3, [3, 0, 1, 2]), (9, [3, 0, 1, 2]),
                         (-1, [0, 1, 2, 3])):  # fmt: skip
        out = eng.ffi.new("q16_t[24]")
        eng.lib.pnn_joint_state(eng.ffi.new("q16_t[24]", s_all), agent, out)
        expected = [p * 6 + i for p in order for i in range(6)]
        assert list(out) == expected == gp.pnn_joint_state(s_all, agent)


def test_no_evidence_falls_back_to_priors_then_uniform(eng) -> None:
    post = eng.ffi.new("q16_t[6]")
    joint = eng.ffi.new("q16_t[24]", [30000] * 24)
    empty = Loaded(eng, build_tables(np.full(729, 1)))  # no samples, no counts
    eng.lib.pnn_posteriors(empty.c, joint, post)
    assert list(post) == [10923] * 6
    priors_only = Loaded(eng, build_tables(np.full(729, 1), pnn_class_counts=[1, 0, 3, 0, 0, 0]))
    eng.lib.pnn_posteriors(priors_only.c, joint, post)
    assert list(post) == [16384, 0, 49152, 0, 0, 0]
    assert eng.lib.pnn_predict(post) == 3


def test_predicts_the_class_of_a_stored_sample(eng) -> None:
    rng = np.random.default_rng(4)
    samples = [rng.uniform(0, 1, (4, 24)) for _ in range(6)]
    t = Loaded(eng, build_tables(np.full(729, 1), pnn_samples=samples, params={"pnn_sigma": 0.1},
                                 pnn_class_counts=[10] * 6, pnn_max_per_class=4))  # fmt: skip
    post = eng.ffi.new("q16_t[6]")
    for k in range(6):
        joint = np.floor(samples[k][2] * Q16_ONE + 0.5).astype(int).tolist()
        eng.lib.pnn_posteriors(t.c, eng.ffi.new("q16_t[24]", joint), post)
        assert eng.lib.pnn_predict(post) == k + 1


def test_predict_ties_to_lower_action(eng) -> None:
    assert eng.lib.pnn_predict(eng.ffi.new("q16_t[6]", [5, 9, 9, 1, 9, 0])) == 2
    assert eng.lib.pnn_predict(eng.ffi.new("q16_t[6]", [0] * 6)) == 1


POSTERIOR_BOUND_LSB = 8.0  # docs/fixed-point.md
EVIDENCE_LSB = 4096  # densities summing below 1/16: Q16 g loses precision (documented)


def test_float_vs_fixed_posteriors(eng) -> None:
    worst = 0.0
    checked = 0
    rng = np.random.default_rng(8)
    for seed in range(6):
        data = pnn_table(seed, counts=[50] * 6, losses=[1.0] * 6)
        t = Loaded(eng, data)
        sigma = t.g.params[26] / Q16_ONE
        for _ in range(20):
            joint = rng.integers(0, Q16_ONE + 1, 24)
            post = eng.ffi.new("q16_t[6]")
            eng.lib.pnn_posteriors(t.c, eng.ffi.new("q16_t[24]", joint.tolist()), post)
            s = joint / Q16_ONE
            f = []
            for k in range(6):
                w = np.array([[gt.mirosot_tables_sample(t.g, k, j, i) for i in range(24)]
                              for j in range(t.g.pnn_n[k])]) / Q16_ONE  # fmt: skip
                f.append(np.exp(-((s - w) ** 2).sum(1) / (2 * sigma**2)).mean() if len(w) else 0)
            f = np.array(f)
            if f.sum() * Q16_ONE < EVIDENCE_LSB:
                continue  # all densities a few LSB: fixed point falls back, float does not
            checked += 1
            ref = f / f.sum() * Q16_ONE
            worst = max(worst, float(np.abs(np.array(list(post)) - ref).max()))
    assert checked >= 20, checked
    assert worst <= POSTERIOR_BOUND_LSB, worst
    assert math.isfinite(worst)
