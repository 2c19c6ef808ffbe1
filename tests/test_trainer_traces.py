"""Eq 18-19 traces: the sparse store adds exactly what a dense (H, B, 4, 729) sweep adds.

The reference below is the dense implementation the trainer used until session 5 (every
recorded run before it was trained with it); the sparse one must give bit-identical q
over random firing patterns, decided masks, TD errors and ring-buffer wrap-arounds.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from host_trainer import fql


class DenseTraces:
    def __init__(self, batch: int, n_joint: int, gamma: float, lam: float, cutoff: float,
                 kind: str) -> None:
        self.kind, self.decay, self.n_joint = kind, gamma * lam, n_joint
        self.horizon = fql.trace_horizon(gamma, lam, cutoff)
        self.w = np.zeros((self.horizon, batch, 4, 729))
        self.idx = np.zeros((self.horizon, batch, 4, 729), dtype=np.int64)
        self.tick = np.full(self.horizon, -1, dtype=np.int64)
        self.now = 0

    def push(self, alpha_bar: np.ndarray, joint_idx: np.ndarray, decided: np.ndarray) -> None:
        w = np.where(decided[..., None], alpha_bar, 0.0)
        if self.kind == "replacing":
            self.w *= ~(w > 0.0)[None]
        slot = self.now % self.horizon
        self.w[slot], self.idx[slot], self.tick[slot] = w, joint_idx, self.now

    def apply(self, q: np.ndarray, delta: np.ndarray) -> None:
        used = self.tick >= 0
        if not used.any() or not np.any(delta):
            return
        age = np.where(used, self.now - self.tick, 0)
        factor = np.where(used, self.decay ** age.astype(np.float64), 0.0)
        contrib = self.w * factor[:, None, None, None] * delta[None, :, :, None]
        nz = np.nonzero(contrib)
        flat = (nz[2] * 729 + nz[3]) * self.n_joint + self.idx[nz]
        np.add.at(q.reshape(-1), flat, contrib[nz])


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(["replacing", "accumulating"]),
       lam=st.sampled_from([0.0, 0.3, 0.7]), ticks=st.integers(1, 30),
       batch=st.integers(1, 3), n_rules_fired=st.integers(1, 40))
def test_sparse_traces_equal_dense_bit_for_bit(seed: int, kind: str, lam: float, ticks: int,
                                               batch: int, n_rules_fired: int) -> None:
    rng = np.random.default_rng(seed)
    n_joint = 36
    sparse = fql.Traces(batch, n_joint, 0.95, lam, 0.05, kind)
    dense = DenseTraces(batch, n_joint, 0.95, lam, 0.05, kind)
    q_s = rng.normal(size=(4, 729, 6, 6))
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
        decided = rng.random((batch, 4)) < 0.8
        delta = np.where(rng.random((batch, 4)) < 0.7, rng.normal(size=(batch, 4)), 0.0)
        for t in (sparse, dense):
            t.apply(q_s if t is sparse else q_d, delta)
            t.push(bar, idx, decided)
            t.now += 1
    assert np.array_equal(q_s, q_d)


def test_reset_forgets_every_tick() -> None:
    tr = fql.Traces(1, 6, 0.9, 0.5, 0.01, "replacing")
    bar = np.zeros((1, 4, 729))
    bar[0, 0, 3] = 1.0
    tr.push(bar, np.zeros((1, 4, 729), dtype=np.int64), np.ones((1, 4), dtype=bool))
    tr.reset()
    q = np.zeros((4, 729, 6, 1))
    tr.apply(q, np.ones((1, 4)))
    assert not q.any()
