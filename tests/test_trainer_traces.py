"""The fast paths of Eq 12-19 against plain dense references.

- Traces: the sparse per-row store against a dense (B, 4, 729, n_joint) eligibility
  array updated exactly as Eq 19 says per decision row (decay by gamma*lambda at each of
  the row's own decisions, + alpha_bar at the chosen joint action; replacing: the rule's
  other actions reset), Eq 18 applied as the mean over the matches in which an entry is
  eligible, a match's traces cleared at an episode boundary.
- FuzzyQ.decide over the fired rules against the dense Eq 12-16 over all 729 rules.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from host_trainer.method import fql


class DenseTraces:
    """Eq 19 as written, per decision row: slot h of E[b, i] holds what the row's decision
    h decisions ago added (alpha_bar at its joint action), so e = sum_h (gamma lambda)^h
    E[b, i, h] over the H slots the cutoff keeps."""

    def __init__(self, batch: int, n_joint: int, gamma: float, lam: float, cutoff: float,
                 kind: str) -> None:
        self.kind, self.decay = kind, gamma * lam
        self.horizon = fql.trace_horizon(gamma, lam, cutoff)
        self.hist = np.zeros((batch, 4, self.horizon, 729, n_joint))

    def push(self, alpha_bar: np.ndarray, joint_idx: np.ndarray, decided: np.ndarray) -> None:
        for b, i in zip(*np.nonzero(decided), strict=True):
            h = self.hist[b, i]
            h[1:] = h[:-1].copy()  # one decision older; the oldest leaves the horizon
            h[0] = 0.0
            for j in np.flatnonzero(alpha_bar[b, i] > 0):
                if self.kind == "replacing":
                    h[:, j] = 0.0  # the rule fired again: its older traces reset
                h[0, j, joint_idx[b, i, j]] = alpha_bar[b, i, j]

    def end(self, matches: np.ndarray) -> None:
        self.hist[matches] = 0.0

    def apply(self, q: np.ndarray, delta: np.ndarray) -> None:
        weights = self.decay ** np.arange(self.horizon, dtype=np.float64)
        e = np.einsum("bihjl,h->bijl", self.hist, weights)
        taking = (self.hist > 0).any(axis=2) & (delta[:, :, None, None] != 0)
        n = taking.sum(axis=0)  # matches in which each (agent, rule, joint) is eligible
        total = (e * delta[:, :, None, None]).sum(axis=0)
        q.reshape(4, 729, -1)[:] += np.where(n > 0, total / np.maximum(n, 1), 0.0)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(["replacing", "accumulating"]),
       lam=st.sampled_from([0.0, 0.3, 0.7]), ticks=st.integers(1, 25),
       batch=st.integers(1, 3), n_rules_fired=st.integers(1, 30))
def test_sparse_traces_equal_dense_eq19(seed: int, kind: str, lam: float, ticks: int,
                                        batch: int, n_rules_fired: int) -> None:
    rng = np.random.default_rng(seed)
    n_joint = 6
    sparse = fql.Traces(batch, n_joint, 0.95, lam, 0.05, kind)
    dense = DenseTraces(batch, n_joint, 0.95, lam, 0.05, kind)
    q_s = rng.normal(size=(4, 729, 6, 1))
    q_d = q_s.copy()
    # a small pool of rules, so that rules fire again (replacing) and entries collide
    pool = rng.choice(729, size=min(729, 2 * n_rules_fired), replace=False)
    for _ in range(ticks):
        bar = np.zeros((batch, 4, 729))
        for b in range(batch):
            for i in range(4):
                rules = rng.choice(pool, size=n_rules_fired, replace=False)
                bar[b, i, rules] = rng.random(n_rules_fired) + 1e-3
        idx = rng.integers(0, n_joint, size=(batch, 4, 729))
        decided = rng.random((batch, 4)) < 0.7
        delta = np.where(rng.random((batch, 4)) < 0.7, rng.normal(size=(batch, 4)), 0.0)
        ended = rng.random(batch) < 0.15
        fired = fql.Fired.from_dense(bar)
        sparse.apply(q_s, delta)
        dense.apply(q_d, delta)
        sparse.end(ended)
        dense.end(ended)
        sparse.push(fired, idx.reshape(-1, 729)[fired.row, fired.rule], decided)
        dense.push(bar, idx, decided)
    assert np.allclose(q_s, q_d, rtol=1e-12, atol=1e-12)


def _dense_decide(fq: fql.FuzzyQ, s: np.ndarray, post: np.ndarray) -> tuple[np.ndarray, ...]:
    """Greedy Eq 12-16 and Eq 1 / Eq 26 over all 729 rules with the dense functions."""
    alpha = fq.strengths(s)
    qm = fq.marginals(post)
    if fq.selection == "qmax":
        actions = fql.qmax_action(alpha, qm)
    else:
        actions = fql.nearest_action(fql.inferred_action(alpha, np.argmax(qm, axis=-1) + 1.0))
    return actions, fql.state_value(alpha, qm, None), alpha


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(0, 3),
       selection=st.sampled_from(["eq26", "qmax"]), batch=st.integers(1, 4))
def test_fired_rule_decision_equals_dense(seed: int, m: int, selection: str,
                                          batch: int) -> None:
    rng = np.random.default_rng(seed)
    fq = fql.FuzzyQ(n_joint_teammates=m, selection=selection)
    fq.q[:] = rng.normal(0.0, 2.0, size=fq.q.shape)
    s = rng.uniform(0.0, 1.0, size=(batch, 4, 6))
    post = rng.dirichlet(np.ones(6), size=(batch, 4))
    d = fq.decide(s, post, 1.0, None, greedy=True)
    actions, value, alpha = _dense_decide(fq, s, post)
    assert np.allclose(d.alpha_bar, alpha, rtol=0, atol=0)
    assert np.allclose(d.value, value, rtol=1e-12, atol=1e-12)
    # an exact tie of two sums that differ only in rounding order could flip an argmax:
    # compare where the decision is not within rounding of a tie
    assert np.array_equal(d.actions, actions)
    # Eq 16 of the chosen joint actions: the fired-entry sum equals the dense sum
    idx = fq.joint_indices(d)
    dense_idx = d.fired.dense(idx.astype(np.float64)).astype(np.int64).reshape(batch, 4, 729)
    flat = fq.q.reshape(4, 729, -1)
    q_sel = flat[np.arange(4)[None, :, None], np.arange(729)[None, None, :],
                 np.maximum(dense_idx, 0)]
    assert np.allclose(fq.q_value(d, idx), fql.q_value(alpha, q_sel), rtol=1e-12, atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(0, 3), batch=st.integers(1, 6))
def test_fired_marginals_equal_the_dense_eq12_13(seed: int, m: int, batch: int) -> None:
    """Both paths of FuzzyQ.fired_marginals (the chunked gather, and rule by rule from
    GROUPED_MIN_K teammate joint actions) give each fired entry its dense Eq 12-13 row."""
    rng = np.random.default_rng(seed)
    fq = fql.FuzzyQ(n_joint_teammates=m)
    fq.q[:] = rng.normal(0.0, 2.0, size=fq.q.shape)
    s = rng.uniform(0.0, 1.0, size=(batch, 4, 6))
    post = rng.dirichlet(np.ones(6), size=(batch, 4))
    fired = fql.Fired.from_dense(fq.strengths(s))
    dense = fq.marginals(post).reshape(batch * 4, 729, 6)[fired.row, fired.rule]
    assert np.allclose(fq.fired_marginals(fired, post), dense, rtol=1e-12, atol=1e-12)
