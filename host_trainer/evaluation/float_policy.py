"""The float reading of a team's decision rule: what the fixed-point engine approximates.

`FloatPolicy` decides, for the four field players' state variables s (N, 4, 6), the
action each takes, in float64 with the trainer's own functions (host_trainer.method.fql,
host_trainer.method.pnn): PNN posteriors of every agent from its joint state (Eq 4-10),
teammates marginalised per rule (Eq 12-13), greedy per-rule action, Eq 15 + 26 (or
q-max). Without q values (a compact table) the per-rule actions are the consequents
(Eq 15 + 26), as the engine does.

Two sources: a run's checkpoint (its float q and PNN, i.e. before quantisation:
host_trainer.tools.export.float_policy, which reads the run) and `from_tables` (the values
a table holds, de-quantised).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from host_trainer.method.fql import (
    FuzzyQ,
    bell_memberships,
    inferred_action,
    nearest_action,
    rule_strengths,
)
from host_trainer.method.pnn import PNN, joint_states


@dataclass
class FloatPolicy:
    """Float decision rule; see the module docstring."""

    mf_a: np.ndarray
    mf_b: np.ndarray
    mf_c: np.ndarray
    prune: float
    selection: str  # "eq26" or "qmax"
    consequents: np.ndarray  # (729,) 1..6
    q: np.ndarray | None  # (729, 6, 6^m) shared q block, or None (compact)
    n_joint_teammates: int
    pnn: PNN

    def posteriors(self, s: np.ndarray) -> np.ndarray:
        """s (N, 4, 6) -> (N, 4, 6) every agent's predicted action probabilities (Eq 8)."""
        x = joint_states(np.asarray(s, dtype=np.float64))
        return self.pnn.posteriors(x.reshape(-1, x.shape[-1])).reshape(*x.shape[:2], 6)

    def decide(self, s: np.ndarray, posteriors: np.ndarray | None = None) -> np.ndarray:
        """s (N, 4, 6) -> actions (N, 4) 1..6. `posteriors` (N, 4, 6) replaces the float
        PNN's (to compare the policy stage alone with the engine's)."""
        s = np.asarray(s, dtype=np.float64)
        if self.q is None:
            alpha = rule_strengths(bell_memberships(s, self.mf_a, self.mf_b, self.mf_c),
                                   self.prune)
            return nearest_action(inferred_action(alpha, self.consequents.astype(np.float64)))
        fq = FuzzyQ(self.n_joint_teammates, selection=self.selection,
                    memberships=(self.mf_a, self.mf_b, self.mf_c, self.prune))
        fq.q = np.broadcast_to(self.q, (4, *self.q.shape))  # one shared table (read only)
        post = self.posteriors(s) if posteriors is None else np.asarray(posteriors, np.float64)
        return fq.decide(s, post, 1.0, None, greedy=True).actions

    @classmethod
    def from_tables(cls, data: bytes) -> FloatPolicy:
        from engine_c.tables import read_tables

        t = read_tables(data)
        p = t.params
        m = t.n_joint_teammates
        q = None if t.q_values is None else t.q_values.reshape(729, 6, 6**m)
        pnn = pnn_from_tables(data)
        return cls(t.mf_a, t.mf_b.astype(np.float64), t.mf_c, p["rule_prune"],
                   "qmax" if p["selection_mode"] == 1.0 else "eq26",
                   t.consequents.astype(np.int64), q, m, pnn)


class FixedLossPNN(PNN):
    """A PNN whose losses l_K (Eq 10) are given values (a table stores l_K, not rewards)."""

    def __init__(self, sigma: float, max_per_class: int, losses: np.ndarray) -> None:
        super().__init__(sigma=sigma, max_per_class=max_per_class)
        self.fixed_losses = np.asarray(losses, dtype=np.float64).copy()

    def losses(self) -> np.ndarray:
        return self.fixed_losses


def pnn_from_tables(data: bytes) -> PNN:
    """A float PNN holding a table's samples, class counts, losses and sigma."""
    from engine_c.tables import read_tables

    t = read_tables(data)
    pnn = FixedLossPNN(t.params["pnn_sigma"], max(1, t.pnn_max_per_class), t.pnn_losses)
    for k, samples in enumerate(t.pnn_samples):
        n = samples.shape[0]
        pnn.samples[k, :n] = samples
        pnn.n[k] = n
    pnn.class_count = t.pnn_class_counts.astype(np.int64).copy()
    return pnn
