"""Fuzzy Q-learning over joint actions (Jouffe 1998, the paper's Sect. 2.1 and 2.3), float.

Batched over B matches x 4 learning agents (robots 1..4). Layout shared with the
engine (engine_c/golden/fis.py, policy.py):

- memberships mu[..., input, term], bell terms 1 / (1 + |(x - c)/a|^(2b)), the engine's
  table parameters;
- rule j = t1*243 + t2*81 + t3*27 + t4*9 + t5*3 + t6 (term of s1 most significant);
- q[agent, rule, own action, teammate joint index]; teammate joint index
  sum_i a_i * 6^(m-1-i) over the agent's first m teammates in robot order (teammate 1
  most significant) - exactly the engine's 729 x 6^(1+m) q block per rule.

Eligibility traces (Eq 18-19) are kept as a bounded history of the last H decision
ticks (`Traces`), which equals the dense traces up to the dropped factor
(gamma*lambda)^H < trace_cutoff. Following Jouffe, the trace increment of a fired rule
is its strength alpha_bar_j(s_t) rather than 1, and Eq 18's alpha_bar factor lives in
the trace; with lambda = 0 this is exactly Eq 18 with e = 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

N_INPUTS = 6
N_TERMS = 3
N_RULES = 729
N_ACTIONS = 6
N_AGENTS = 4


def default_memberships() -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(a, b, c, rule_prune) of the engine's packaged default tables (same parameters)."""
    import engine_c
    from engine_c.tables import read_tables

    t = read_tables(engine_c.default_tables())
    return t.mf_a.copy(), t.mf_b.astype(np.float64), t.mf_c.copy(), t.params["rule_prune"]


def bell_memberships(s: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """s (..., 6) -> mu (..., 6, 3): generalised bell terms S/M/B of every input."""
    x = np.asarray(s, dtype=np.float64)[..., :, None]
    u = np.abs((x - c) / a)
    return 1.0 / (1.0 + u ** (2.0 * b))


def rule_strengths(mu: np.ndarray, prune: float = 0.0) -> np.ndarray:
    """mu (..., 6, 3) -> normalised strengths alpha_bar (..., 729) (product t-norm).

    Strengths below `prune` are zero (the engine's threshold); if every rule is pruned,
    the winner rule (strongest term of each input, first on ties) gets 1, as the engine.
    """
    lead = mu.shape[:-2]
    m = mu.reshape(-1, N_INPUTS, N_TERMS)
    alpha = m[:, 0, :]
    for i in range(1, N_INPUTS):
        alpha = (alpha[:, :, None] * m[:, i, None, :]).reshape(alpha.shape[0], -1)
    alpha = np.where(alpha < prune, 0.0, alpha)
    total = alpha.sum(axis=1, keepdims=True)
    winner = np.zeros(m.shape[0], dtype=np.int64)
    for i in range(N_INPUTS):
        winner = winner * 3 + np.argmax(m[:, i, :], axis=1)
    fallback = np.zeros_like(alpha)
    fallback[np.arange(m.shape[0]), winner] = 1.0
    bar = np.where(total > 0, alpha / np.where(total > 0, total, 1.0), fallback)
    return bar.reshape(*lead, N_RULES)


def teammates_of(agent: int, m: int) -> list[int]:
    """The first m teammates of `agent` (0..3) in robot order, as the engine takes them."""
    return [p for p in range(N_AGENTS) if p != agent][:m]


def teammate_weights(post: np.ndarray) -> np.ndarray:
    """post (..., m, 6) teammates' action probabilities -> (..., 6^m) products, teammate 1
    most significant (the P^2 ... P^n factors of Eq 12-13)."""
    lead, m = post.shape[:-2], post.shape[-2]
    w = np.ones((*lead, 1))
    for i in range(m):
        w = (w[..., :, None] * post[..., i, None, :]).reshape(*lead, -1)
    return w


def marginal_q(q_agent: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Eq 12-13: q_agent (729, 6, K), weights (N, K) -> q(s, a^1) per rule (N, 729, 6)."""
    k = q_agent.shape[-1]
    flat = q_agent.reshape(N_RULES * N_ACTIONS, k)
    # einsum streams the table once; BLAS gemm was ~4x slower on this shape (2 shared cores)
    return np.einsum("jk,bk->bj", flat, weights).reshape(weights.shape[0], N_RULES, N_ACTIONS)


def boltzmann(q: np.ndarray, temperature: float) -> np.ndarray:
    """Eq 14 with beta = 1 (folded into T): probabilities over the last axis."""
    if not temperature > 0:
        raise ValueError(f"temperature must be > 0, got {temperature}")
    z = q / temperature
    z = z - z.max(axis=-1, keepdims=True)  # shift for exp range; cancels in the ratio
    e = np.exp(z)
    return e / e.sum(axis=-1, keepdims=True)


def sample_categorical(probs: np.ndarray, u: np.ndarray) -> np.ndarray:
    """0-based draws from probs (..., n) with uniforms u (...) in [0, 1)."""
    cdf = np.cumsum(probs, axis=-1)
    draw = (u[..., None] >= cdf).sum(axis=-1)
    return np.minimum(draw, probs.shape[-1] - 1)


def inferred_action(alpha_bar: np.ndarray, rule_actions: np.ndarray) -> np.ndarray:
    """Eq 15: a(s) = sum_j alpha_bar_j a_jl* (action numbers 1..6)."""
    return (alpha_bar * rule_actions).sum(axis=-1)


def nearest_action(a_bar: np.ndarray) -> np.ndarray:
    """Eq 26: the action number nearest to a_bar (1..6); an exact tie goes to the lower."""
    a = np.clip(a_bar, 1.0, 6.0)
    return np.clip(np.ceil(a - 0.5), 1, 6).astype(np.int64)


def q_value(alpha_bar: np.ndarray, q_selected: np.ndarray) -> np.ndarray:
    """Eq 16: Q = sum_j alpha_bar_j q_jl*."""
    return (alpha_bar * q_selected).sum(axis=-1)


def aggregate_q(alpha_bar: np.ndarray, qm: np.ndarray) -> np.ndarray:
    """sum_j alpha_bar_j q(j, a) for every own action a: (..., 729), (..., 729, 6) -> (..., 6)."""
    return np.einsum("...j,...ja->...a", alpha_bar, qm)


def qmax_action(alpha_bar: np.ndarray, qm: np.ndarray) -> np.ndarray:
    """The q-max selection: argmax_a sum_j alpha_bar_j q(j, a), as action numbers 1..6."""
    return np.argmax(aggregate_q(alpha_bar, qm), axis=-1) + 1


def state_value(alpha_bar: np.ndarray, qm: np.ndarray, probs: np.ndarray | None) -> np.ndarray:
    """Value of a state for Eq 17: teammates already marginalised in qm (Eq 3).

    probs None: Eq 1's max over the own action per rule; otherwise Eq 2-3's expectation
    under the own Boltzmann policy per rule.
    """
    per_rule = qm.max(axis=-1) if probs is None else (probs * qm).sum(axis=-1)
    return (alpha_bar * per_rule).sum(axis=-1)


def qmax_expected_value(agg: np.ndarray, p_agg: np.ndarray) -> np.ndarray:
    """Eq 2-3 under q-max selection: the one action drawn from Boltzmann over the aggregate
    (Eq 14 on sum_j alpha_bar_j q(j, a)) is every rule's action, so each rule's action
    distribution is p_agg and V = sum_j alpha_bar_j sum_a p_agg(a) q(j, a) = sum_a p_agg(a)
    agg(a). (A per-rule Boltzmann expectation would value each rule by its own best action,
    which the q-max team does not play: a max-like bias that grew q past r_max / (1 -
    gamma) in a run.)"""
    return (p_agg * agg).sum(axis=-1)


def td_delta(reward: np.ndarray, gamma: float, v_next: np.ndarray, q_now: np.ndarray,
             lr: float) -> np.ndarray:
    """Eq 17: Delta Q = alpha [r + gamma V(s_t+1) - Q(s_t, a_t)]."""
    return lr * (reward + gamma * v_next - q_now)


def trace_horizon(gamma: float, lam: float, cutoff: float, cap: int = 256) -> int:
    """History length H with (gamma*lambda)^H < cutoff (1 when gamma*lambda = 0)."""
    gl = gamma * lam
    if gl <= 0.0:
        return 1
    if gl >= 1.0:
        return cap
    return int(min(cap, max(1, math.ceil(math.log(cutoff) / math.log(gl)))))


class Traces:
    """Eligibility traces (Eq 19) of B x 4 agents as the last H decision ticks.

    Tick k holds weights w_k[b, i, j] = alpha_bar_j(s_k) (0 where agent i did not decide)
    and the chosen joint index idx_k[b, i, j]. The trace of (i, j, l) at tick t is
    sum_k (gamma lambda)^(t-k) w_k [idx_k = l] ('accumulating', Eq 19 with increment
    alpha_bar). 'replacing': when rule j fires again for (b, i), its older ticks are
    cleared, so its trace is (gamma lambda)^(t-k*) alpha_bar_j(s_k*) on the latest choice
    only (Singh and Sutton's replacing traces: the other actions of the rule reset to 0).

    Each tick is stored sparsely - only the (b, i, j) whose rule fired, in C order - since
    a state fires a few dozen of the 729 rules; Eq 18 then adds the same products in the
    same order as a dense (H, B, 4, 729) sweep would, so q is bit-identical to it.
    """

    def __init__(self, batch: int, n_joint: int, gamma: float, lam: float, cutoff: float,
                 kind: str) -> None:
        if kind not in ("replacing", "accumulating"):
            raise ValueError(f"trace kind must be 'replacing' or 'accumulating', got {kind!r}")
        self.kind = kind
        self.decay = gamma * lam
        self.horizon = trace_horizon(gamma, lam, cutoff)
        self.n_joint = n_joint
        # per slot: (b, i, j, w, idx) of the rules that fired at that tick
        self.slots: list[tuple[np.ndarray, ...] | None] = [None] * self.horizon
        self.tick = np.full(self.horizon, -1, dtype=np.int64)  # -1 = empty slot
        # replacing: the tick of each (b, i, j)'s latest firing; older ticks are cleared
        self.latest = np.full((batch, N_AGENTS, N_RULES), -1, dtype=np.int64)
        self.now = 0

    def reset(self) -> None:
        self.slots = [None] * self.horizon
        self.tick[:] = -1
        self.latest[:] = -1
        self.now = 0

    def push(self, alpha_bar: np.ndarray, joint_idx: np.ndarray, decided: np.ndarray) -> None:
        """Eq 19 at tick `now`: alpha_bar (B,4,729), joint_idx (B,4,729), decided (B,4) bool."""
        w = np.where(decided[..., None], alpha_bar, 0.0)
        b, i, j = np.nonzero(w > 0.0)
        slot = self.now % self.horizon
        self.slots[slot] = (b, i, j, w[b, i, j], joint_idx[b, i, j])
        self.tick[slot] = self.now
        if self.kind == "replacing":
            self.latest[b, i, j] = self.now

    def advance(self) -> None:
        """One decision tick passes (every trace decays by gamma*lambda)."""
        self.now += 1

    def apply(self, q: np.ndarray, delta: np.ndarray) -> None:
        """Eq 18: q[i, j, l] += Delta Q_b,i * e_b,i(j, l), summed over the B matches.

        q (4, 729, 6, K) is updated in place; delta (B, 4).
        """
        used = self.tick >= 0
        if not used.any() or not np.any(delta):
            return
        age = np.where(used, self.now - self.tick, 0)
        factor = np.where(used, self.decay ** age.astype(np.float64), 0.0)  # (H,)
        flats, contribs = [], []
        for slot in np.flatnonzero(used):
            entry = self.slots[slot]
            assert entry is not None
            b, i, j, w, idx = entry
            if self.kind == "replacing":  # a later firing of the rule cleared this tick
                alive = self.latest[b, i, j] == self.tick[slot]
                b, i, j, w, idx = b[alive], i[alive], j[alive], w[alive], idx[alive]
            contrib = w * factor[slot] * delta[b, i]
            keep = contrib != 0.0
            flats.append((i[keep] * N_RULES + j[keep]) * self.n_joint + idx[keep])
            contribs.append(contrib[keep])
        out = q.reshape(-1)
        np.add.at(out, np.concatenate(flats), np.concatenate(contribs))


def apply_baseline(q: np.ndarray, v: np.ndarray, traces: Traces, delta: np.ndarray) -> None:
    """Advantage form, the state-value half: v_j += Delta_V e_j (Eq 18 on the rule traces,
    `traces` built with n_joint 1) and the same shift of every q(j, ., .), so that
    A = q - v is untouched and the greedy decision (V cancels in the argmax) too.
    q (4, 729, 6, K), v (4, 729), delta (B, 4) = lr [r + gamma V(s') - V(s)]."""
    dv = np.zeros_like(v)
    traces.apply(dv, delta)
    v += dv
    q += dv[:, :, None, None]


def apply_latest(q: np.ndarray, alpha_bar: np.ndarray, joint_idx: np.ndarray,
                 delta: np.ndarray) -> None:
    """q[i, j, l_bij] += delta[b, i] alpha_bar[b, i, j] over the fired rules of one decision
    (no trace): the advantage form's -lr A(s_k, a_k) term, applied once to the decision
    it belongs to. alpha_bar, joint_idx (B, 4, 729), delta (B, 4)."""
    b, i, j = np.nonzero((alpha_bar > 0.0) & (delta[..., None] != 0.0))
    if b.size == 0:
        return
    n_joint = q.shape[2] * q.shape[3]
    flat = (i * N_RULES + j) * n_joint + joint_idx[b, i, j]
    np.add.at(q.reshape(-1), flat, delta[b, i] * alpha_bar[b, i, j])


@dataclass
class Decision:
    """One decision tick of B matches x 4 agents."""

    actions: np.ndarray
    """(B, 4) executed action numbers 1..6."""
    alpha_bar: np.ndarray
    """(B, 4, 729) normalised rule strengths."""
    rule_actions: np.ndarray
    """(B, 4, 729) own action chosen in each rule, 0-based (Eq 14)."""
    teammate_index: np.ndarray
    """(B, 4) teammate joint index of the predicted (most probable) teammates' actions."""
    value: np.ndarray
    """(B, 4) state value of this state (Eq 2-3 or Eq 1), the V(s_t+1) of the last tick."""
    greedy_actions: np.ndarray | None = None
    """(B, 4) the q-max greedy action numbers (q-max selection only), to tell an
    exploratory draw from a greedy one."""


class FuzzyQ:
    """Four agents' joint-action q tables and the selection / update of the method."""

    def __init__(self, n_joint_teammates: int = 3, initial_q: float = 0.0,
                 selection: str = "eq26", next_value: str = "expected",
                 memberships: tuple[np.ndarray, np.ndarray, np.ndarray, float] | None = None,
                 ) -> None:
        if not 0 <= n_joint_teammates <= 3:
            raise ValueError(f"n_joint_teammates must be 0..3, got {n_joint_teammates}")
        if selection not in ("eq26", "qmax"):
            raise ValueError(f"selection must be 'eq26' or 'qmax', got {selection!r}")
        if next_value not in ("expected", "max"):
            raise ValueError(f"next_value must be 'expected' or 'max', got {next_value!r}")
        self.m = n_joint_teammates
        self.k = 6 ** n_joint_teammates
        self.selection = selection
        self.next_value = next_value
        a, b, c, prune = memberships if memberships is not None else default_memberships()
        self.mf_a, self.mf_b, self.mf_c = (np.asarray(v, dtype=np.float64) for v in (a, b, c))
        self.prune = float(prune)
        self.q = np.full((N_AGENTS, N_RULES, N_ACTIONS, self.k), float(initial_q))
        # per-rule state values of the advantage form (TrainConfig.value_form); q holds
        # v + A there, so everything that reads q (selection, sharing, export) is unchanged
        self.v = np.zeros((N_AGENTS, N_RULES))

    @property
    def n_joint(self) -> int:
        return N_ACTIONS * self.k

    def rule_value(self, alpha_bar: np.ndarray) -> np.ndarray:
        """Advantage form: V(s) = sum_j alpha_bar_j v_j of every agent, (B, 4, 729) -> (B, 4)."""
        return np.einsum("bij,ij->bi", alpha_bar, self.v)

    def strengths(self, s: np.ndarray) -> np.ndarray:
        """s (..., 6) -> alpha_bar (..., 729)."""
        return rule_strengths(bell_memberships(s, self.mf_a, self.mf_b, self.mf_c), self.prune)

    def teammate_posteriors(self, post: np.ndarray, agent: int) -> np.ndarray:
        """post (N, 4, 6) every agent's predicted probabilities -> (N, m, 6) of agent's mates."""
        return post[:, teammates_of(agent, self.m), :]

    def marginals(self, post: np.ndarray) -> np.ndarray:
        """Eq 12-13 for every agent: post (B, 4, 6) -> qm (B, 4, 729, 6)."""
        out = np.empty((post.shape[0], N_AGENTS, N_RULES, N_ACTIONS))
        for i in range(N_AGENTS):
            w = teammate_weights(self.teammate_posteriors(post, i))
            out[:, i] = marginal_q(self.q[i], w)
        return out

    def predicted_index(self, post: np.ndarray) -> np.ndarray:
        """(B, 4) teammate joint index of each agent's teammates' most probable actions."""
        return self.actual_index(np.argmax(post, axis=-1) + 1)

    def actual_index(self, actions: np.ndarray) -> np.ndarray:
        """(B, 4) teammate joint index from the agents' action numbers (B, 4) 1..6."""
        idx = np.zeros((actions.shape[0], N_AGENTS), dtype=np.int64)
        for i in range(N_AGENTS):
            for p in teammates_of(i, self.m):
                idx[:, i] = idx[:, i] * N_ACTIONS + (actions[:, p] - 1)
        return idx

    def decide(self, s: np.ndarray, post: np.ndarray, temperature: float,
               rng: np.random.Generator | None, greedy: bool = False,
               held: np.ndarray | None = None) -> Decision:
        """One tick: s (B, 4, 6) states, post (B, 4, 6) the PNN's predicted probabilities of
        each agent's action. Boltzmann per rule (Eq 14) unless `greedy`. `held` (B, 4)
        (q-max only): where > 0, that action number is played instead of the draw and, with
        next_value 'expected', the state's value is its aggregate q (the policy continues
        with it: exploration hold, rollout.ExplorationHold)."""
        alpha_bar = self.strengths(s)
        qm = self.marginals(post)
        probs = None  # per-rule Boltzmann (Eq 14): only Eq 26 selection draws from it
        bsz = s.shape[0]
        value = None
        greedy_actions = None
        if self.selection == "qmax":
            agg = aggregate_q(alpha_bar, qm)  # (B, 4, 6)
            greedy_choice = np.argmax(agg, axis=-1)
            greedy_actions = greedy_choice + 1
            if greedy:
                choice = greedy_choice
            else:
                assert rng is not None
                p_agg = boltzmann(agg, temperature)
                choice = sample_categorical(p_agg, rng.random((bsz, 4)))
                if self.next_value == "expected":
                    value = qmax_expected_value(agg, p_agg)
            if held is not None:
                forced = held > 0
                choice = np.where(forced, held - 1, choice)
                if value is not None:
                    kept = np.take_along_axis(agg, choice[..., None], axis=-1)[..., 0]
                    value = np.where(forced, kept, value)
            rule_actions = np.broadcast_to(choice[..., None], alpha_bar.shape).copy()
            actions = choice + 1
        else:
            if held is not None and np.any(held > 0):
                raise ValueError("an exploration hold needs q-max selection")
            if greedy:
                rule_actions = np.argmax(qm, axis=-1)
            else:
                assert rng is not None
                probs = boltzmann(qm, temperature)
                rule_actions = sample_categorical(probs, rng.random(alpha_bar.shape))
            actions = nearest_action(inferred_action(alpha_bar, rule_actions + 1.0))  # Eq 15, 26
        if value is None:
            use_probs = probs if self.next_value == "expected" else None
            value = state_value(alpha_bar, qm, use_probs)
        return Decision(actions=actions.astype(np.int64), alpha_bar=alpha_bar,
                        rule_actions=rule_actions.astype(np.int64),
                        teammate_index=self.predicted_index(post), value=value,
                        greedy_actions=greedy_actions)

    def joint_indices(self, d: Decision, teammate_index: np.ndarray | None = None) -> np.ndarray:
        """(B, 4, 729) joint index of the chosen joint action a_jl* of every rule."""
        mates = d.teammate_index if teammate_index is None else teammate_index
        return d.rule_actions * self.k + mates[..., None]

    def q_selected(self, joint_idx: np.ndarray) -> np.ndarray:
        """(B, 4, 729) q_jl* of the given joint indices."""
        flat = self.q.reshape(N_AGENTS, N_RULES, self.n_joint)
        ag = np.arange(N_AGENTS)[None, :, None]
        rules = np.arange(N_RULES)[None, None, :]
        return flat[ag, rules, joint_idx]
