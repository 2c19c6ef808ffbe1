"""Fuzzy Q-learning over joint actions (Jouffe 1998, the paper's Sect. 2.1 and 2.3), float.

Batched over B matches x 4 learning agents (robots 1..4). Layout shared with the
engine (engine_c/golden/fis.py, policy.py):

- memberships mu[..., input, term], bell terms 1 / (1 + |(x - c)/a|^(2b)), the engine's
  table parameters;
- rule j = t1*243 + t2*81 + t3*27 + t4*9 + t5*3 + t6 (term of s1 most significant);
- q[agent, rule, own action, teammate joint index]; teammate joint index
  sum_i a_i * 6^(m-1-i) over the agent's first m teammates in robot order (teammate 1
  most significant) - exactly the engine's 729 x 6^(1+m) q block per rule.

A state fires a few dozen of the 729 rules: decisions (`FuzzyQ.decide`) and traces work
on the fired rules only (`Fired`); the dense forms (`marginal_q`, `state_value`,
`q_value`) state the equations over all rules and are what the tests hold them to.

Eligibility traces (Eq 18-19) are kept per decision row (match, agent) as the row's own
last H decisions (`Traces`), which equals the dense traces up to the dropped factor
(gamma*lambda)^H < trace_cutoff. Following Jouffe, the trace increment of a fired rule
is its strength alpha_bar_j(s_t) rather than 1, and Eq 18's alpha_bar factor lives in
the trace; with lambda = 0 this is exactly Eq 18 with e = 1. When transitions close and
with which next-state value: host_trainer/method/credit.py.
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
MARGINAL_CHUNK = 512
"""Fired entries per step of `FuzzyQ.fired_marginals` (measured at m = 3: 512 x 6 x 216
gathered q values stay in cache, the whole batch at once was 4x slower; entries sorted
by rule a further 1.4x)."""
GROUPED_MIN_K = 216
"""From this many teammate joint actions (m = 3) `fired_marginals` contracts rule by rule
instead of gathering: at B = 125 x 4 agents, 75 fired rules a state, 56 against 112 ms a
call at m = 3, but 53 against 27 ms at m = 2 and 28 against 12 ms at m = 1, where the
per-rule loop costs more than the gather (session 13, 2-vCPU AMD EPYC)."""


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


@dataclass
class Fired:
    """The rules that fired for every agent decision of one tick, sparse.

    Entry e is rule `rule[e]` of decision row `row[e]` (row = match * 4 + agent) with
    normalised strength `alpha[e]` > 0, rows ascending and rules ascending within a row
    (the C order of the dense (B, 4, 729)). Every row fires at least one rule (the
    winner-rule fallback of `rule_strengths`), so `starts[r]` is the first entry of row r.
    A state fires about 65 of the 729 rules (measured at the default memberships), so
    Eq 12-18 over the entries cost a tenth of the dense sweep."""

    row: np.ndarray
    rule: np.ndarray
    alpha: np.ndarray
    starts: np.ndarray
    rows: int

    @classmethod
    def from_dense(cls, alpha_bar: np.ndarray) -> Fired:
        """alpha_bar (..., 729) -> the entries > 0, rows in C order of the leading axes."""
        flat = alpha_bar.reshape(-1, N_RULES)
        row, rule = np.nonzero(flat > 0.0)
        starts = np.searchsorted(row, np.arange(flat.shape[0]))
        return cls(row=row, rule=rule, alpha=flat[row, rule], starts=starts, rows=flat.shape[0])

    @property
    def agent(self) -> np.ndarray:
        return self.row % N_AGENTS

    def row_sum(self, values: np.ndarray) -> np.ndarray:
        """sum over each row's entries: values (n, ...) -> (rows, ...), in entry order."""
        return np.add.reduceat(values, self.starts, axis=0)

    def dense(self, values: np.ndarray | None = None, fill: float = 0.0) -> np.ndarray:
        """(rows, 729) with `values` (default alpha) at the fired entries, `fill` elsewhere."""
        out = np.full((self.rows, N_RULES), fill, dtype=np.float64 if values is None
                      else np.asarray(values).dtype)
        out[self.row, self.rule] = self.alpha if values is None else values
        return out


BATCH_STEPS = ("mean", "sequential")
"""How Eq 18's updates of the B matches of one tick combine (Traces.apply)."""


class Traces:
    """Eligibility traces (Eq 19) of B matches x 4 agents, each decision row on its own.

    An entry is one fired rule of one decision: its row (match * 4 + agent), strength
    w = alpha_bar_j(s_k), the flat q index of the chosen joint action l and the row's own
    decision count k. The trace of (row, j, l) after the row's n-th decision is
    sum_k (gamma lambda)^(n-1-k) w_k [l_k = l] ('accumulating', Eq 19 with increment
    alpha_bar; the latest decision has age 0). 'replacing': a rule that fires again in the
    row drops its older entries (Singh and Sutton's replacing traces: the other actions
    of the rule reset to 0). Ages count the row's own decisions only: ticks in which a
    match did not decide (out of play) and other matches' decisions never decay or evict
    a row's traces (docs/training.md "Credit"). Entries of age >= H (weight below
    trace_cutoff) are dropped; `end` drops a match's entries at an episode boundary.
    """

    def __init__(self, batch: int, n_joint: int, gamma: float, lam: float, cutoff: float,
                 kind: str, batch_step: str = "mean") -> None:
        if kind not in ("replacing", "accumulating"):
            raise ValueError(f"trace kind must be 'replacing' or 'accumulating', got {kind!r}")
        if batch_step not in BATCH_STEPS:
            raise ValueError(f"batch step must be one of {BATCH_STEPS}, got {batch_step!r}")
        self.kind = kind
        self.batch_step = batch_step
        self.decay = gamma * lam
        self.horizon = trace_horizon(gamma, lam, cutoff)
        self.n_joint = n_joint
        self.batch = batch
        self.steps = np.zeros(batch * N_AGENTS, dtype=np.int64)  # decisions taken per row
        self.latest = np.full((batch * N_AGENTS, N_RULES), -1, dtype=np.int64)  # replacing
        self.reset()

    def reset(self) -> None:
        self.row = np.zeros(0, dtype=np.int64)
        self.rule = np.zeros(0, dtype=np.int64)
        self.w = np.zeros(0)
        self.flat = np.zeros(0, dtype=np.int64)
        self.tick = np.zeros(0, dtype=np.int64)

    def _keep(self, keep: np.ndarray) -> None:
        self.row, self.rule, self.w = self.row[keep], self.rule[keep], self.w[keep]
        self.flat, self.tick = self.flat[keep], self.tick[keep]

    def push(self, fired: Fired, joint_idx: np.ndarray, decided: np.ndarray) -> None:
        """Eq 19 for the rows that decided: fired entries, joint_idx (n,) the chosen joint
        index of each entry, decided (B, 4) bool."""
        did = np.asarray(decided).reshape(-1)
        take = did[fired.row]
        row, rule = fired.row[take], fired.rule[take]
        tick = self.steps[row]
        flat = ((row % N_AGENTS) * N_RULES + rule) * self.n_joint + joint_idx[take]
        self.row = np.concatenate((self.row, row))
        self.rule = np.concatenate((self.rule, rule))
        self.w = np.concatenate((self.w, fired.alpha[take]))
        self.flat = np.concatenate((self.flat, flat))
        self.tick = np.concatenate((self.tick, tick))
        self.steps += did
        keep = self.steps[self.row] - self.tick <= self.horizon  # age = steps - 1 - tick < H
        if self.kind == "replacing":
            self.latest[row, rule] = tick
            keep &= self.latest[self.row, self.rule] == self.tick
        self._keep(keep)

    def end(self, matches: np.ndarray) -> None:
        """Episode boundary of the matches where `matches` (B,) is True: their traces go."""
        if np.any(matches):
            self._keep(~np.asarray(matches)[self.row // N_AGENTS])

    def apply(self, q: np.ndarray, delta: np.ndarray, lr: float | None = None) -> None:
        """Eq 18: q[i, j, l] += Delta Q_b,i * e_b,i(j, l) over the matches b whose trace of
        (i, j, l) takes part (delta (B, 4) = lr * TD error, q (4, 729, 6, K) in place),
        combined over the batch by `batch_step` (docs/training.md "Batch normalisation"):

        - 'mean': the mean of the n matches' Eq 18 updates, so the step does not grow with
          the batch size - and a tick of B matches moves an entry once, as one match would;
        - 'sequential': the step that n matches' Eq 18 updates taken one after another
          would make toward their common target: the trace-weighted mean TD error
          e_bar = sum_b e_b err_b / sum_b e_b times 1 - prod_b (1 - lr e_b) (each factor
          clipped at 0), so the step grows with the evidence and never passes the mean
          target. `lr` is then required.

        One match: both are exactly Eq 18."""
        if self.row.size == 0 or not np.any(delta):
            return
        d = np.asarray(delta, dtype=np.float64).reshape(-1)[self.row]
        sel = np.flatnonzero(d != 0.0)
        if sel.size == 0:
            return
        row = self.row[sel]
        age = (self.steps[row] - 1 - self.tick[sel]).astype(np.float64)
        elig = self.w[sel] * self.decay ** age
        contrib = elig * d[sel]
        rows = self.batch * N_AGENTS
        # one sum per (q entry, row), then the combination over the rows (= matches)
        key, inv = np.unique(self.flat[sel] * rows + row, return_inverse=True)
        per_key = np.bincount(inv, weights=contrib, minlength=key.size)
        flat, first, count = np.unique(key // rows, return_index=True, return_counts=True)
        out = q.reshape(-1)
        if self.batch_step == "mean":
            out[flat] += np.add.reduceat(per_key, first) / count
            return
        if lr is None or not lr > 0:
            raise ValueError(f"the sequential batch step needs lr > 0, got {lr!r}")
        e_key = np.bincount(inv, weights=elig, minlength=key.size)  # e_b per (entry, row)
        e_sum = np.add.reduceat(e_key, first)
        mean_err = np.add.reduceat(per_key, first) / (lr * e_sum)  # e_bar (delta = lr * err)
        keep = np.log1p(-np.minimum(lr * e_key, 1.0 - 1e-12))  # log (1 - lr e_b)
        out[flat] += -np.expm1(np.add.reduceat(keep, first)) * mean_err


@dataclass
class Decision:
    """One decision tick of B matches x 4 agents."""

    actions: np.ndarray
    """(B, 4) executed action numbers 1..6."""
    fired: Fired
    """The fired rules of the B x 4 decisions (rows match * 4 + agent)."""
    entry_actions: np.ndarray
    """(n,) own action chosen in each fired rule, 0-based (Eq 14), per entry of `fired`."""
    teammate_index: np.ndarray
    """(B, 4) teammate joint index of the predicted (most probable) teammates' actions."""
    value: np.ndarray
    """(B, 4) state value of this state (Eq 2-3 or Eq 1), the V(s_t+1) of the last tick."""
    greedy_actions: np.ndarray | None = None
    """(B, 4) the q-max greedy action numbers (q-max selection only), to tell an
    exploratory draw from a greedy one."""

    @property
    def alpha_bar(self) -> np.ndarray:
        """(B, 4, 729) normalised rule strengths, dense (for readers of whole rows)."""
        return self.fired.dense().reshape(*self.actions.shape, N_RULES)

    @property
    def rule_actions(self) -> np.ndarray:
        """(B, 4, 729) own action of each fired rule, 0-based; -1 where the rule did not fire."""
        return self.fired.dense(self.entry_actions, -1).reshape(*self.actions.shape, N_RULES)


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

    @property
    def n_joint(self) -> int:
        return N_ACTIONS * self.k

    def strengths(self, s: np.ndarray) -> np.ndarray:
        """s (..., 6) -> alpha_bar (..., 729)."""
        return rule_strengths(bell_memberships(s, self.mf_a, self.mf_b, self.mf_c), self.prune)

    def teammate_posteriors(self, post: np.ndarray, agent: int) -> np.ndarray:
        """post (N, 4, 6) every agent's predicted probabilities -> (N, m, 6) of agent's mates."""
        return post[:, teammates_of(agent, self.m), :]

    def marginals(self, post: np.ndarray) -> np.ndarray:
        """Eq 12-13 for every agent and all 729 rules: post (B, 4, 6) -> qm (B, 4, 729, 6).
        The dense form, for whole-table readers; decisions use `fired_marginals`."""
        out = np.empty((post.shape[0], N_AGENTS, N_RULES, N_ACTIONS))
        for i in range(N_AGENTS):
            w = teammate_weights(self.teammate_posteriors(post, i))
            out[:, i] = marginal_q(self.q[i], w)
        return out

    def fired_marginals(self, fired: Fired, post: np.ndarray) -> np.ndarray:
        """Eq 12-13 over the fired rules only: post (B, 4, 6) -> q(s, a^1) per entry (n, 6)."""
        out = np.empty((fired.row.size, N_ACTIONS))
        agent, match = fired.agent, fired.row // N_AGENTS
        for i in range(N_AGENTS):
            sel = np.flatnonzero(agent == i)
            sel = sel[np.argsort(fired.rule[sel], kind="stable")]  # a rule's q rows stay hot
            w = teammate_weights(self.teammate_posteriors(post, i))  # (B, K)
            if self.k >= GROUPED_MIN_K:
                # per fired rule: its (6, K) block read once, times the (n_r, K) teammate
                # weights of the decisions that fired it (no (n, 6, K) gather)
                rules = fired.rule[sel]
                wm = w[match[sel]]
                cut = np.flatnonzero(np.diff(rules)) + 1
                q_i = self.q[i]
                for a, b in zip(np.concatenate(([0], cut)).tolist(),
                                np.concatenate((cut, [sel.size])).tolist(), strict=True):
                    out[sel[a:b]] = wm[a:b] @ q_i[rules[a]].T
                continue
            # in chunks: the gathered (chunk, 6, K) rules stay in cache (4x faster at m = 3)
            for c in range(0, sel.size, MARGINAL_CHUNK):
                part = sel[c:c + MARGINAL_CHUNK]
                q_rules = self.q[i][fired.rule[part]]  # (chunk, 6, K)
                out[part] = np.matmul(q_rules, w[match[part], :, None])[..., 0]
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
        with it: exploration hold, rollout.ExplorationHold). Every sum over rules runs over
        the fired rules only (the others have alpha_bar_j = 0)."""
        bsz = s.shape[0]
        fired = Fired.from_dense(self.strengths(s))
        alpha = fired.alpha
        qm = self.fired_marginals(fired, post)  # Eq 12-13, (n, 6)
        probs = None  # per-rule Boltzmann (Eq 14): only Eq 26 selection draws from it
        value = None
        greedy_actions = None
        if self.selection == "qmax":
            agg = fired.row_sum(alpha[:, None] * qm).reshape(bsz, N_AGENTS, N_ACTIONS)
            greedy_choice = np.argmax(agg, axis=-1)
            greedy_actions = greedy_choice + 1
            if greedy:
                choice = greedy_choice
            else:
                assert rng is not None
                p_agg = boltzmann(agg, temperature)
                choice = sample_categorical(p_agg, rng.random((bsz, N_AGENTS)))
                if self.next_value == "expected":
                    value = qmax_expected_value(agg, p_agg)
            if held is not None:
                forced = held > 0
                choice = np.where(forced, held - 1, choice)
                if value is not None:
                    kept = np.take_along_axis(agg, choice[..., None], axis=-1)[..., 0]
                    value = np.where(forced, kept, value)
            entry_actions = choice.reshape(-1)[fired.row]
            actions = choice + 1
        else:
            if held is not None and np.any(held > 0):
                raise ValueError("an exploration hold needs q-max selection")
            if greedy:
                entry_actions = np.argmax(qm, axis=-1)
            else:
                assert rng is not None
                probs = boltzmann(qm, temperature)
                entry_actions = sample_categorical(probs, rng.random(alpha.size))
            a_bar = fired.row_sum(alpha * (entry_actions + 1.0))  # Eq 15
            actions = nearest_action(a_bar).reshape(bsz, N_AGENTS)  # Eq 26
        if value is None:  # Eq 1 (max per rule) or Eq 2-3 (expectation per rule)
            per_rule = qm.max(axis=-1) if probs is None or self.next_value == "max" \
                else (probs * qm).sum(axis=-1)
            value = fired.row_sum(alpha * per_rule).reshape(bsz, N_AGENTS)
        return Decision(actions=actions.astype(np.int64), fired=fired,
                        entry_actions=entry_actions.astype(np.int64),
                        teammate_index=self.predicted_index(post), value=value,
                        greedy_actions=greedy_actions)

    def joint_indices(self, d: Decision, teammate_index: np.ndarray | None = None) -> np.ndarray:
        """(n,) joint index of the chosen joint action a_jl* of every fired rule."""
        mates = d.teammate_index if teammate_index is None else teammate_index
        return d.entry_actions * self.k + mates.reshape(-1)[d.fired.row]

    def q_selected(self, fired: Fired, joint_idx: np.ndarray) -> np.ndarray:
        """(n,) q_jl* of the given joint indices, per fired entry."""
        flat = (fired.agent * N_RULES + fired.rule) * self.n_joint + joint_idx
        return self.q.reshape(-1)[flat]

    def q_value(self, d: Decision, joint_idx: np.ndarray) -> np.ndarray:
        """Eq 16: Q = sum_j alpha_bar_j q_jl* of every decision, (B, 4)."""
        qs = self.q_selected(d.fired, joint_idx)
        return d.fired.row_sum(d.fired.alpha * qs).reshape(d.actions.shape)
