"""PNN (Eq 4-10) and the policy's early exit: C == golden bit for bit, the documented
fall-backs, the joint-state layout, the Q30 exponential's error bound, the distance
of the posteriors to a float64 PNN (including states whose raw densities underflow),
and the end-to-end float vs fixed decision agreement."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from engine_strategies import TableShape, accepted_table_bytes, table_shapes
from hypothesis import example, given, settings
from hypothesis import strategies as st

from engine_c.golden import pnn as gp
from engine_c.golden import policy as gpol
from engine_c.golden import tables as gt
from engine_c.golden.fis import fis_defuzzify, fis_fire, fis_nearest_action
from engine_c.tables import build_tables

Q16_ONE = 65536
Q30_ONE = 1 << 30
I32 = st.integers(-(2**31), 2**31 - 1)
I64 = st.integers(-(2**63), 2**63 - 1)

EXP_BOUND_LSB_Q30 = 1.5  # docs/fixed-point.md (measured 1.38)
POSTERIOR_BOUND_LSB = 1.0  # docs/fixed-point.md: Q16 LSB against float64 (measured 0.51)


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


def pnn_table(seed: int, counts=None, losses=None, n_max: int = 6,  # noqa: ANN001
              sigma: float | None = None) -> bytes:
    rng = np.random.default_rng(seed)
    return build_tables(
        np.full(729, 2),
        params={"pnn_sigma": float(rng.uniform(0.1, 0.8)) if sigma is None else sigma},
        pnn_samples=[rng.uniform(0, 1, (int(rng.integers(0, n_max + 1)), 24)) for _ in range(6)],
        pnn_class_counts=counts if counts is not None else rng.integers(0, 500, 6).tolist(),
        pnn_losses=losses if losses is not None else rng.uniform(0, 10, 6).tolist(),
        pnn_max_per_class=n_max,
    )


# --- pattern layer ------------------------------------------------------------------


@settings(max_examples=50)
@given(s=st.lists(I32, min_size=24, max_size=24), w=st.lists(I32, min_size=24, max_size=24),
       dim=st.integers(-3, 30))  # fmt: skip
def test_sq_distance_exact_and_matches_golden(eng, s: list[int], w: list[int], dim: int) -> None:
    c = eng.lib.pnn_sq_distance(eng.ffi.new("q16_t[24]", s), eng.ffi.new("q16_t[24]", w), dim)
    assert c == gp.pnn_sq_distance(s, w, dim)
    n = min(max(dim, 0), 24)
    su, wu = np.clip(s, 0, Q16_ONE)[:n], np.clip(w, 0, Q16_ONE)[:n]
    assert c == int(((su - wu).astype(np.int64) ** 2).sum())  # exact Q32


@settings(max_examples=300)
@given(x=st.one_of(I64, st.integers(0, 23 << 24), st.integers(-5, 1 << 20)))
@example(x=0)
@example(x=-1)
@example(x=(22 << 24) - 1)
@example(x=22 << 24)
@example(x=2**63 - 1)
def test_exp_neg_q30_matches_golden(eng, x: int) -> None:
    c = eng.lib.pnn_exp_neg_q30(x)
    assert c == gp.pnn_exp_neg_q30(x)
    assert 0 <= c <= Q30_ONE
    if x <= 0:
        assert c == Q30_ONE
    if x >= 22 << 24:
        assert c == 0


def test_exp_neg_q30_float_bound(eng) -> None:
    """Every 61st code of [0, 1) (each table interval and Taylor remainder) and 200 000
    random codes of [0, 22]: within EXP_BOUND_LSB_Q30 of math.exp, monotone."""
    rng = np.random.default_rng(3)
    xs = np.concatenate([np.arange(0, 1 << 24, 61), rng.integers(0, 22 << 24, 200_000)])
    xs.sort()
    arr = eng.ffi.new("int64_t[]", xs.tolist())
    got = np.array([eng.lib.pnn_exp_neg_q30(arr[i]) for i in range(len(xs))], dtype=np.float64)
    ref = np.exp(-xs / 2.0**24) * 2.0**30
    worst = float(np.abs(got - ref).max())
    assert worst <= EXP_BOUND_LSB_Q30, worst
    assert np.all(np.diff(got) <= 1)  # non-increasing up to a rounding step


@settings(max_examples=100)
@given(d2=st.integers(0, 24 << 32), d2_min=st.integers(0, 24 << 32), sigma=I32)
@example(d2=24 << 32, d2_min=0, sigma=1)  # the largest ratio: capped, no overflow
def test_pattern_matches_golden(eng, d2: int, d2_min: int, sigma: int) -> None:
    c = eng.lib.pnn_pattern(d2, d2_min, sigma)
    assert c == gp.pnn_pattern(d2, d2_min, sigma)
    assert 0 <= c <= Q30_ONE
    if d2 <= d2_min:
        assert c == Q30_ONE  # Eq 4 relative to the nearest sample: exactly 1


# --- densities and posteriors -------------------------------------------------------


@settings(max_examples=30)
@given(seed=st.integers(0, 2**32 - 1),
       joint=st.lists(st.integers(-Q16_ONE, 2 * Q16_ONE), min_size=24, max_size=24))  # fmt: skip
def test_posteriors_match_golden(eng, seed: int, joint: list[int]) -> None:
    t = Loaded(eng, pnn_table(seed))
    cj = eng.ffi.new("q16_t[24]", joint)
    f = eng.ffi.new("q30_t[6]")
    any_c = eng.lib.pnn_class_densities(t.c, cj, f)
    assert (list(f), any_c) == gp.pnn_class_densities(t.g, joint)
    h = eng.ffi.new("q16_t[6]")
    eng.lib.pnn_priors(t.c, h)
    assert list(h) == gp.pnn_priors(t.g)
    post = eng.ffi.new("q16_t[6]")
    eng.lib.pnn_posteriors(t.c, cj, post)
    assert list(post) == gp.pnn_posteriors(t.g, joint)
    assert abs(sum(post) - Q16_ONE) <= 6 or list(post) == list(h) or list(post) == [10923] * 6
    assert eng.lib.pnn_predict(post) == gp.pnn_predict(list(post))


@settings(max_examples=20)
@given(seed=st.integers(0, 2**32 - 1), counts=st.lists(st.integers(0, 1 << 24), min_size=6,
       max_size=6), losses=st.lists(st.sampled_from([0.0, 1 / 65536, 1.0, 1024.0]),
       min_size=6, max_size=6))  # fmt: skip
def test_extreme_counts_and_losses_match_golden(eng, seed: int, counts: list[int],
                                                losses: list[float]) -> None:
    """v_K up to 2^24 and l_K up to 1024 (Eq 8 products up to 2^80, 128-bit in C)."""
    t = Loaded(eng, pnn_table(seed, counts=counts, losses=losses, n_max=64))
    joint = np.random.default_rng(seed).integers(0, Q16_ONE + 1, 24).tolist()
    post = eng.ffi.new("q16_t[6]")
    eng.lib.pnn_posteriors(t.c, eng.ffi.new("q16_t[24]", joint), post)
    assert list(post) == gp.pnn_posteriors(t.g, joint)
    assert all(0 <= v <= Q16_ONE for v in post)


def team_c(eng, t: Loaded, s_all: list[int]) -> tuple[list[list[int]], list[list[int]]]:  # noqa: ANN001
    """(pnn_posteriors_team, pnn_posteriors of each agent's joint state), both from C."""
    cs = eng.ffi.new("q16_t[24]", s_all)
    team = eng.ffi.new("q16_t[24]")
    eng.lib.pnn_posteriors_team(t.c, cs, team)
    joint, post, single = eng.ffi.new("q16_t[24]"), eng.ffi.new("q16_t[6]"), []
    for a in range(4):
        eng.lib.pnn_joint_state(cs, a, joint)
        eng.lib.pnn_posteriors(t.c, joint, post)
        single.append(list(post))
    return [list(team[6 * a : 6 * a + 6]) for a in range(4)], single


JOINT_VALUE = st.one_of(st.integers(-Q16_ONE, 2 * Q16_ONE), st.sampled_from([0, Q16_ONE]), I32)


@settings(max_examples=200)
@given(shape=table_shapes(teammates=st.just(0)),
       s_all=st.lists(JOINT_VALUE, min_size=24, max_size=24))  # fmt: skip
def test_pnn_stage_c_equals_golden_over_accepted_tables(eng, shape: TableShape,
                                                        s_all: list[int]) -> None:
    """The PNN stage (Eq 4-10) over any table the loader accepts: classes empty to full
    (0-64 per class), samples outside [0, 1], counts up to 2^24, losses and sigma anywhere
    in their ranges; states anywhere in int32. Densities, priors and posteriors of one
    agent, the one-pass team posteriors of all four, and the prediction."""
    t = Loaded(eng, accepted_table_bytes(shape))
    team, single = team_c(eng, t, s_all)
    assert team == single == gp.pnn_posteriors_team(t.g, s_all)
    agent = sum(s_all) % 4
    joint = gp.pnn_joint_state(s_all, agent)
    f = eng.ffi.new("q30_t[6]")
    any_c = eng.lib.pnn_class_densities(t.c, eng.ffi.new("q16_t[24]", joint), f)
    assert (list(f), any_c) == gp.pnn_class_densities(t.g, joint)
    h = eng.ffi.new("q16_t[6]")
    eng.lib.pnn_priors(t.c, h)
    assert list(h) == gp.pnn_priors(t.g)
    assert gp.pnn_posteriors(t.g, joint) == team[agent]
    for post in team:
        assert all(0 <= v <= Q16_ONE for v in post)
        assert eng.lib.pnn_predict(post) == gp.pnn_predict(post)


@settings(max_examples=30)
@given(seed=st.integers(0, 2**32 - 1),
       s_all=st.lists(st.integers(-Q16_ONE, 2 * Q16_ONE), min_size=24, max_size=24))  # fmt: skip
@example(seed=1, s_all=[0] * 24)
@example(seed=2, s_all=[Q16_ONE] * 24)
def test_team_posteriors_equal_each_agents(eng, seed: int, s_all: list[int]) -> None:
    """One pass over the samples for all four agents: the same integers as four
    pnn_posteriors calls on the four joint states, in C and in the golden model
    (tables with empty, short and non-contributing classes; states out of [0, 1])."""
    t = Loaded(eng, pnn_table(seed))
    team, single = team_c(eng, t, s_all)
    assert team == single
    assert team == gp.pnn_posteriors_team(t.g, s_all)
    assert team == [gp.pnn_posteriors(t.g, gp.pnn_joint_state(s_all, a)) for a in range(4)]


@settings(max_examples=10)
@given(seed=st.integers(0, 2**32 - 1), counts=st.lists(st.integers(0, 1 << 24), min_size=6,
       max_size=6), losses=st.lists(st.sampled_from([0.0, 1 / 65536, 1.0, 1024.0]),
       min_size=6, max_size=6), sigma=st.sampled_from([1 / 64, 0.05, 0.3, 1024.0]))  # fmt: skip
def test_team_posteriors_full_tables_and_extreme_sigma(eng, seed: int, counts: list[int],
                                                       losses: list[float], sigma: float) -> None:
    """64 samples per class (the MAX_SAMPLES bound), extreme counts and losses, sigma at
    both ends of its allowed range [1/64, 1024] (docs/tables.md)."""
    t = Loaded(eng, pnn_table(seed, counts=counts, losses=losses, n_max=64, sigma=sigma))
    s_all = np.random.default_rng(seed).integers(0, Q16_ONE + 1, 24).tolist()
    team, single = team_c(eng, t, s_all)
    assert team == single == gp.pnn_posteriors_team(t.g, s_all)


def test_team_posteriors_without_evidence(eng) -> None:
    """No samples: every agent gets the priors, or the uniform fall-back without counts."""
    s_all = [Q16_ONE // 3] * 24
    empty = Loaded(eng, build_tables(np.full(729, 1)))
    assert team_c(eng, empty, s_all)[0] == [[(Q16_ONE + 3) // 6] * 6] * 4
    priors = Loaded(eng, build_tables(np.full(729, 1), pnn_class_counts=[1, 0, 3, 0, 0, 0]))
    team, single = team_c(eng, priors, s_all)
    assert team == single == [gp.pnn_priors(priors.g)] * 4


def test_joint_state_layout(eng) -> None:
    s_all = list(range(24))
    for agent, order in ((0, [0, 1, 2, 3]), (2, [2, 0, 1, 3]), (3, [3, 0, 1, 2]), (9, [3, 0, 1, 2]),
                         (-1, [0, 1, 2, 3])):  # fmt: skip
        out = eng.ffi.new("q16_t[24]")
        eng.lib.pnn_joint_state(eng.ffi.new("q16_t[24]", s_all), agent, out)
        expected = [p * 6 + i for p in order for i in range(6)]
        assert list(out) == expected == gp.pnn_joint_state(s_all, agent)


def test_sample_row_accessor(eng) -> None:
    t = Loaded(eng, pnn_table(5, n_max=6))
    row = eng.ffi.new("q16_t[24]")
    for k in range(6):
        for j in range(int(t.g.pnn_n[k]) + 1):  # one past the end reads zeros
            eng.lib.mirosot_tables_sample_row(t.c, k, j, row)
            assert list(row) == [eng.lib.mirosot_tables_sample(t.c, k, j, i) for i in range(24)]
            assert list(row) == gt.mirosot_tables_sample_row(t.g, k, j)
    for k, j in ((-1, 0), (6, 0), (0, -1)):
        eng.lib.mirosot_tables_sample_row(t.c, k, j, row)
        assert list(row) == [0] * 24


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
    # samples only in classes with h_K l_K = 0 (no count, or a zero loss): no evidence
    rng = np.random.default_rng(1)
    dead = Loaded(eng, build_tables(
        np.full(729, 1), pnn_samples=[rng.uniform(0, 1, (2, 24))] * 6,
        pnn_class_counts=[0, 5, 0, 0, 0, 0], pnn_losses=[1, 0, 1, 1, 1, 1], pnn_max_per_class=2))
    eng.lib.pnn_posteriors(dead.c, joint, post)
    assert list(post) == [0, Q16_ONE, 0, 0, 0, 0] == gp.pnn_posteriors(dead.g, [30000] * 24)


def test_non_contributing_class_does_not_set_the_shift(eng) -> None:
    """A sample on the state in a class with v_K = 0 must not push the contributing
    classes' patterns to 0: class 2 (far, but the only evidence) keeps the posterior."""
    on = np.full((1, 24), 0.5)
    far = np.full((1, 24), 0.0)
    empty = np.zeros((0, 24))
    t = Loaded(eng, build_tables(np.full(729, 1), pnn_samples=[on, far] + [empty] * 4,
                                 pnn_class_counts=[0, 10, 0, 0, 0, 0], pnn_max_per_class=1,
                                 params={"pnn_sigma": 0.05}))  # fmt: skip
    post = eng.ffi.new("q16_t[6]")
    eng.lib.pnn_posteriors(t.c, eng.ffi.new("q16_t[24]", [Q16_ONE // 2] * 24), post)
    assert list(post) == [0, Q16_ONE, 0, 0, 0, 0]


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


def float_posteriors(t: gt.TablesView, joint: np.ndarray) -> np.ndarray:
    """float64 Eq 4-9 on the table's (quantised) samples, in log space (no underflow)."""
    s = np.clip(joint / Q16_ONE, 0, 1)
    sigma = t.params[26] / Q16_ONE
    hl = np.array([c * min(max(loss, 0), gt.PNN_LOSS_MAX) / Q16_ONE
                   for c, loss in zip(t.pnn_class_count, t.pnn_loss, strict=True)])  # fmt: skip
    logs = np.full(6, -np.inf)
    for k in range(6):
        if t.pnn_n[k] == 0 or hl[k] == 0:
            continue
        w = np.clip(np.array([gt.mirosot_tables_sample_row(t, k, j)
                              for j in range(t.pnn_n[k])]) / Q16_ONE, 0, 1)  # fmt: skip
        e = -((s - w) ** 2).sum(1) / (2 * sigma**2)
        logs[k] = np.log(hl[k]) + np.logaddexp.reduce(e) - np.log(len(w))
    p = np.exp(logs - logs.max())
    return p / p.sum()


@pytest.mark.parametrize("sigma", [0.05, 0.3, 0.8])
def test_float_vs_fixed_posteriors(eng, sigma: float) -> None:
    """Random states and states near stored samples (the case that matters), including
    sigma = 0.05 where float64 exp(-d^2 / 2 sigma^2) itself underflows: every posterior
    within POSTERIOR_BOUND_LSB of the float64 PNN."""
    worst = 0.0
    rng = np.random.default_rng(8)
    for seed in range(4):
        t = Loaded(eng, pnn_table(seed, counts=rng.integers(1, 1000, 6).tolist(),
                                  losses=rng.uniform(0.01, 20, 6).tolist(), n_max=64,
                                  sigma=sigma))  # fmt: skip
        for trial in range(12):
            if trial % 2 == 0:
                joint = rng.integers(0, Q16_ONE + 1, 24)
            else:
                k = int(rng.integers(0, 6))
                while t.g.pnn_n[k] == 0:
                    k = (k + 1) % 6
                j = int(rng.integers(0, t.g.pnn_n[k]))
                base = np.array(gt.mirosot_tables_sample_row(t.g, k, j))
                joint = np.clip(base + rng.normal(0, 0.1 * Q16_ONE, 24), 0, Q16_ONE).astype(int)
            post = eng.ffi.new("q16_t[6]")
            eng.lib.pnn_posteriors(t.c, eng.ffi.new("q16_t[24]", joint.tolist()), post)
            ref = float_posteriors(t.g, joint) * Q16_ONE
            worst = max(worst, float(np.abs(np.array(list(post)) - ref).max()))
    print(f"sigma {sigma}: worst posterior error {worst:.3f} LSB")
    assert worst <= POSTERIOR_BOUND_LSB, worst
    assert math.isfinite(worst)


# --- policy: the exact early exit of mode 0 -------------------------------------------


def full_decide(t: gt.TablesView, s: list[int], posteriors: list[int]) -> int:
    """Reference: every fired rule marginalised (Eq 12-13), then Eq 15 + Eq 26."""
    fis = fis_fire(t, s, t.params[gpol.PARAM_RULE_PRUNE])
    w = gpol.mirosot_policy_weights(posteriors, t.n_joint_teammates)
    chosen = bytearray(t.consequents)
    for j in range(729):
        if fis.alpha[j]:
            chosen[j] = gpol.argmax6(gpol.mirosot_policy_rule_q(t, j, w))
    return fis_nearest_action(fis_defuzzify(fis, bytes(chosen)))


_POLICY_TABLES: dict[tuple[int, float], bytes] = {}


def policy_table(m: int, prune: float) -> bytes:
    if (m, prune) not in _POLICY_TABLES:
        rng = np.random.default_rng(m)
        _POLICY_TABLES[(m, prune)] = build_tables(
            rng.integers(1, 7, 729), q_values=rng.normal(0, 2, (729, 6 ** (1 + m))),
            n_joint_teammates=m, params={"rule_prune": prune})
    return _POLICY_TABLES[(m, prune)]


S_STATE = st.lists(st.one_of(st.integers(0, Q16_ONE), st.sampled_from([0, Q16_ONE // 2])),
                   min_size=6, max_size=6)
POSTERIORS = st.lists(st.lists(st.integers(0, Q16_ONE), min_size=6, max_size=6), min_size=3,
                      max_size=3)


@settings(max_examples=25, deadline=None)
@given(m=st.sampled_from([1, 2]), prune=st.sampled_from([0.0, 0.001, 0.01]), s=S_STATE,
       post=POSTERIORS)  # fmt: skip
def test_early_exit_equals_full_marginalisation(eng, m: int, prune: float, s: list[int],
                                                post: list[list[int]]) -> None:
    data = policy_table(m, prune)
    t = Loaded(eng, data)
    flat = [v for row in post for v in row]
    sc = eng.ffi.new("mirosot_policy_scratch_t *")
    got = eng.lib.mirosot_policy_decide(t.c, s, flat, sc)
    stats: dict[str, int] = {}
    assert got == gpol.mirosot_policy_decide(t.g, s, flat, stats) == full_decide(t.g, s, flat)
    assert (sc.n_fired, sc.n_evaluated) == (stats["n_fired"], stats["n_evaluated"])
    assert 0 <= sc.n_evaluated <= sc.n_fired
    order = [sc.order[i] for i in range(sc.n_fired)]
    assert sorted(order) == [j for j in range(729) if sc.fis.alpha[j]]
    # the marginalised rules first, strongest first (ties: lower index), and none of the
    # rules left (kept in heap order) comes before them
    key = [(-sc.fis.alpha[j], j) for j in order]
    done, left = key[: sc.n_evaluated], key[sc.n_evaluated:]
    assert done == sorted(done) and (not done or not left or max(done) < min(left))


def test_early_exit_skips_rules_on_the_default_rule_base(eng) -> None:
    """On states of the default rule base far from a decision boundary, fewer rules than
    fired are marginalised (the saving), and never a different action."""
    import engine_c

    base = gt.mirosot_tables_load(engine_c.default_tables())[1]
    rng = np.random.default_rng(2)
    data = build_tables(np.frombuffer(base.consequents, np.uint8).astype(int),
                        q_values=rng.normal(0, 2, (729, 36)), n_joint_teammates=1)  # fmt: skip
    t = Loaded(eng, data)
    fired = evaluated = 0
    for _ in range(40):
        s = rng.integers(0, Q16_ONE + 1, 6).tolist()
        post = rng.integers(0, Q16_ONE + 1, 18).tolist()
        sc = eng.ffi.new("mirosot_policy_scratch_t *")
        assert eng.lib.mirosot_policy_decide(t.c, s, post, sc) == full_decide(t.g, s, post)
        fired += sc.n_fired
        evaluated += sc.n_evaluated
    assert evaluated < fired, (evaluated, fired)


# --- end to end: fixed-point engine vs float policy ------------------------------------


def test_end_to_end_decision_agreement(tmp_path: Path) -> None:
    """A run with a full PNN (sigma 0.3, 24 dimensions: raw class densities ~1e-6): the C
    engine's decisions over a 10 s match equal the float policy's in >= 99 %."""
    import sys

    sys.path.insert(0, str(Path(__file__).parent))
    from test_trainer_export import make_run

    from host_trainer.evaluation.evaluate import play_evaluation
    from host_trainer.evaluation.quantize_report import agreement_report
    from host_trainer.tools.export import export_tables, float_policy

    make_run(tmp_path, seed=1)
    data, _ = export_tables(tmp_path)
    played = play_evaluation(data, "tier1", 1, 6, seconds=10.0)
    rep = agreement_report(float_policy(tmp_path), [played.log])
    assert rep["decisions"] > 200
    assert rep["prediction_agreement"] >= 0.99
    assert rep["posterior_error"]["max"] <= 2e-4
    assert rep["agreement"] >= 0.99, rep["agreement"]
