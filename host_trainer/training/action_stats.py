"""Probe returns per rule and action, and the safe consequents they allow.

Not in the paper. Why (benchmarks/learned_team.md, sessions 4-6): the q values that
Eq 17-19 learn from a few hundred full matches do not separate the actions of a rule
within their noise, and the greedy policy they give, whether by q-max over the tables or
by each rule's best consequent, plays worse than the expert rules it started from. So a
rule's consequent should leave the expert's only where the data show, with a stated
confidence, that another action does better there (safe policy improvement against a
baseline, as in Laroche et al. 2019, "Safe policy improvement with baseline
bootstrapping").

Probes. Comparing the returns after each action inside a rule is confounded when the
actions are chosen by the state: Boltzmann over q-max explores where the vote is close,
at the rule's edges, which are other states than its middle. So the comparison uses
probes (TrainConfig.probe_rate): on a decision tick that is not in an exploration hold,
an agent is probed with a fixed probability, independent of the state; a probe plays an
action drawn uniformly from the six and holds it for `explore_hold` ticks
(rollout.ExplorationHold). Because the draw ignores the state, the states of the probes
of action a and those of the policy's own decisions (not probed, not held) have the same
distribution in every rule, and their mean returns differ only by what a does.

The estimate. Each probe m, and each decision m of the policy itself, is credited to
every fired rule j with its normalised strength alpha_bar_j(s_m) (Eq 3): to column a_m - 1
for a probe of a_m, to column BASELINE for the policy's own decision; decisions inside a
hold are the probe's continuation and are not credited. The return is the discounted
sum of the team reward r^G (Eq 32: score, ball to goals, possession ratio) from that
decision on, G_m = sum_k gamma^(k-m) r^G_k with gamma = TrainConfig.action_stats_gamma per
decision tick, cut at the end of the trial. The team reward, not the agent's assigned
one (Eq 35): the assigned reward adds the agent's own success bonus (Eq 31, w_a of
Eq 35), which favours the skills whose success criterion is easy to meet whatever they
do for the team. The sums S(j, c) = sum_m alpha_bar_j G_m and W(j, c) = sum_m alpha_bar_j
are kept with an accumulating trace of decay gamma per tick (lambda = 1), so no trial
history is stored. A column's value in a rule is mu(j, c) = S / W.

Its error. Decisions within one match are correlated, so the independent units are the
(trial, match, agent) sums: over the n units where the column was played, the delta
method gives Var(mu) = n / (n - 1) * sum_u (S_u - mu W_u)^2 / (sum_u W_u)^2, from the
totals of S, W, S^2, W^2 and S W per unit (`ActionStats`). The advantage of action a in
rule j is mu(j, a) - mu(j, BASELINE) with standard error sqrt(Var(mu_a) + Var(mu_base))
(the two share units; their covariance is left out, which overstates the error when it
is positive).

The gate (`safe_consequents`). A rule changes from its expert consequent e to the action
with the largest lower bound advantage - z SE when that bound is above 0 and above e's
own lower bound, where z is the one-sided normal quantile at family-wise level
1 - confidence, Bonferroni-corrected over every (rule, action) pair tested: both the
probe and the baseline need at least `min_units` effective units, (sum_u W_u)^2 /
sum_u W_u^2 (a unit where the rule barely fired counts for little; with fewer effective
units the normal approximation of the ratio's error is too narrow: on session 7's runs
the null comparisons' t values spread with sd 1.15-1.2 when every unit counted as one,
1.0 at 20 effective units).

Opponents (`--balance`, `--guard`; session 8). Session 7's pooled gate weighed the
opponents as the probe runs happened to play them, and its strongest candidates helped
against tier4 and hurt against tier3. So the statistics of runs that each played one
opponent can be combined two more ways. Balanced: runs are grouped by the opponents they
played (TrainConfig.curriculum), and the advantage is the mean of the groups' advantages,
each opponent weighted equally as the evaluation's mean goal difference weighs them
(its variance the sum of theirs over k^2: the groups' units are distinct). Guarded: a
change that passes must also not be shown harmful against any guard group - in each, its
action must be tested and advantage + z1 SE >= 0, z1 the uncorrected one-sided quantile
at `confidence` (a guard only blocks, so it is not corrected for multiplicity).

Screen, then confirm (`--confirm RUN`; session 8). Bonferroni over ~3,000 pairs needs
t > 4.1, and what tops such a list is partly luck: session 7's strongest candidates,
t 3.0-4.4, had t values of -0.3 to 3.9 on session 8's independent runs (winner's curse).
With confirmation runs, the gated runs only screen: per rule the non-expert action with
the largest t, and of these the `candidates` rules with the largest t > 0. The gate then
tests only those pairs, on the confirmation runs' statistics, Bonferroni-corrected over
the screened pairs the confirmation runs could test (z = 2.58 for 10 at 95 %). The two
data sets are independent, so the family-wise confidence holds.

Fixed thresholds (`--t-min T`, `--guard-t G`; session 8), for studies: the gate's bound
is t > T instead of the Bonferroni z, and a guard asks t >= -G instead of -z1. With
them the export makes no family-wise claim; its tables must be judged in matches
(benchmarks/learned_team.md, session 8: `--t-min 3 --guard-t 0`).

A built-in null check (`SafeResult.null_t`): a probe of the expert's own action in its
rule is close to what the policy does anyway, so its t values should spread as N(0, 1);
a much wider spread says the errors are too narrow for the gate to be trusted.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from statistics import NormalDist

import numpy as np

from host_trainer.method.fql import N_ACTIONS, N_RULES

BASELINE = N_ACTIONS
"""Column of the policy's own decisions; columns 0..5 are the probes of actions 1..6."""
COLUMNS = N_ACTIONS + 1
FIELDS = ("units", "s", "w", "ss", "ww", "sw")
"""Checkpoint arrays of ActionStats, each stored as `action_stats_<field>`."""


class ReturnTraces:
    """A trial's sums S_u, W_u per unit (match b, agent i): (B, 4, 729, 7) each."""

    def __init__(self, batch: int, gamma: float) -> None:
        self.gamma = float(gamma)
        shape = (batch, 4, N_RULES, COLUMNS)
        self.trace = np.zeros(shape)
        self.s = np.zeros(shape)
        self.w = np.zeros(shape)

    def reward(self, r_team: np.ndarray) -> None:
        """The team reward r^G (B,) of the interval ending at this tick (Eq 32) joins the
        returns of every earlier credited decision in its match, discounted by the trace."""
        self.s += r_team[:, None, None, None] * self.trace

    def advance(self) -> None:
        """One decision tick passes (as the learning traces, also outside play)."""
        self.trace *= self.gamma

    def decide(self, alpha_bar: np.ndarray, column: np.ndarray) -> None:
        """Credit this tick's decisions: strengths (B, 4, 729), column (B, 4) 0..5 for a
        probe of action column + 1, BASELINE for the policy's own decision, -1 for none."""
        b, i = np.nonzero(column >= 0)
        if b.size == 0:
            return
        c = column[b, i]
        weights = alpha_bar[b, i]  # (n, 729); (b, i) pairs are distinct
        self.trace[b, i, :, c] += weights
        self.w[b, i, :, c] += weights


def credit_columns(decided: np.ndarray, was_held: np.ndarray, probed: np.ndarray,
                   actions: np.ndarray) -> np.ndarray:
    """(B, 4) ReturnTraces.decide columns of a tick: a probe's action, the policy's own
    decision (decided, not held before this tick, not probed) as BASELINE, else -1."""
    own = decided & ~was_held & ~probed
    return np.where(probed, actions - 1, np.where(own, BASELINE, -1)).astype(np.int64)


@dataclass
class ActionStats:
    """Totals over units of S_u, W_u and their squares and product, (729, 7) each."""

    units: np.ndarray
    s: np.ndarray
    w: np.ndarray
    ss: np.ndarray
    ww: np.ndarray
    sw: np.ndarray

    @classmethod
    def empty(cls) -> ActionStats:
        shape = (N_RULES, COLUMNS)
        return cls(np.zeros(shape, dtype=np.int64), *(np.zeros(shape) for _ in range(5)))

    def add_trial(self, traces: ReturnTraces) -> None:
        """Every (match, agent) of a finished trial is one unit; a (rule, column) counts
        the units in which it was credited."""
        s = traces.s.reshape(-1, N_RULES, COLUMNS)
        w = traces.w.reshape(-1, N_RULES, COLUMNS)
        self.units += (w > 0).sum(axis=0)
        self.s += s.sum(axis=0)
        self.w += w.sum(axis=0)
        self.ss += (s * s).sum(axis=0)
        self.ww += (w * w).sum(axis=0)
        self.sw += (s * w).sum(axis=0)

    def arrays(self) -> dict[str, np.ndarray]:
        return {f"action_stats_{name}": getattr(self, name) for name in FIELDS}

    def pooled(self, other: ActionStats) -> ActionStats:
        """The statistics of both runs' units together (every field is a sum over units)."""
        return ActionStats(*(getattr(self, n) + getattr(other, n) for n in FIELDS))

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> ActionStats | None:
        """The statistics of a checkpoint, or None when it holds none."""
        if any(f"action_stats_{name}" not in arrays for name in FIELDS):
            return None
        parts = [np.asarray(arrays[f"action_stats_{name}"]) for name in FIELDS]
        if any(p.shape != (N_RULES, COLUMNS) for p in parts):
            raise ValueError(f"action statistics must be ({N_RULES}, {COLUMNS}) arrays")
        return cls(parts[0].astype(np.int64), *(p.astype(np.float64) for p in parts[1:]))

    def effective_units(self) -> np.ndarray:
        """(729, 7) (sum_u W_u)^2 / sum_u W_u^2: the number of equally weighted units
        the weighted sum is worth (0 where never credited)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self.ww > 0, self.w * self.w / self.ww, 0.0)

    def means(self) -> tuple[np.ndarray, np.ndarray]:
        """(mu, its variance), (729, 7) each; nan where a column was credited in fewer
        than 2 units."""
        with np.errstate(invalid="ignore", divide="ignore"):
            mu = self.s / self.w
            resid = self.ss - 2.0 * mu * self.sw + mu * mu * self.ww
            n = self.units.astype(np.float64)
            var = n / (n - 1.0) * np.maximum(resid, 0.0) / (self.w * self.w)
        ok = (self.w > 0) & (self.units >= 2)
        return np.where(ok, mu, np.nan), np.where(ok, var, np.nan)


@dataclass
class Comparison:
    """Each probe's advantage over the baseline in each rule, (729, 6) each."""

    advantage: np.ndarray
    """mu(j, probe of a) - mu(j, BASELINE); nan where not tested."""
    stderr: np.ndarray
    tested: np.ndarray
    """Both columns have at least `min_units` effective units (bool)."""

    @classmethod
    def of(cls, stats: ActionStats, min_units: int) -> Comparison:
        if min_units < 2:
            raise ValueError(f"min_units must be >= 2, got {min_units}")
        mu, var = stats.means()
        advantage = mu[:, :N_ACTIONS] - mu[:, BASELINE:]
        stderr = np.sqrt(var[:, :N_ACTIONS] + var[:, BASELINE:])
        supported = stats.effective_units() >= min_units
        tested = supported[:, :N_ACTIONS] & supported[:, BASELINE:] & np.isfinite(advantage)
        return cls(np.where(tested, advantage, np.nan), np.where(tested, stderr, np.nan),
                   tested)

    @classmethod
    def balanced(cls, groups: list[Comparison]) -> Comparison:
        """Equal weight per opponent group: the mean of the groups' advantages; their
        units are distinct, so the variances add (module docstring, "Opponents")."""
        if not groups:
            raise ValueError("a balanced comparison needs at least one group")
        k = float(len(groups))
        tested = np.logical_and.reduce([g.tested for g in groups])
        advantage = sum(np.nan_to_num(g.advantage) for g in groups) / k
        stderr = np.sqrt(sum(np.nan_to_num(g.stderr) ** 2 for g in groups)) / k
        return cls(np.where(tested, advantage, np.nan), np.where(tested, stderr, np.nan),
                   tested)

    def t(self) -> np.ndarray:
        """(729, 6) advantage / stderr; nan where not tested."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return self.advantage / self.stderr


@dataclass
class SafeResult:
    consequents: np.ndarray
    """(729,) actions 1..6: the expert's, or the action that passed the gate."""
    advantage: np.ndarray
    """(729, 6) mu(j, probe of a) - mu(j, BASELINE); nan where not tested."""
    stderr: np.ndarray
    tested: int
    z: float
    null_t: tuple[int, float, float]
    """(count, mean, sd) of the t values of the expert actions' own probes."""
    guarded: list[tuple[int, int]]
    """(rule, action 1..6) pairs that passed the gate but a guard showed harmful or could
    not test; the rule kept its expert consequent or the next action that passed."""
    screened: list[tuple[int, int, float]] = field(default_factory=list)
    """With confirmation data: the (rule, action 1..6, screening t) pairs tested."""

    def _entry(self, j: int, a: int, expert: np.ndarray) -> dict[str, float | int]:
        adv, se = float(self.advantage[j, a]), float(self.stderr[j, a])
        return {"rule": j, "from": int(expert[j]), "to": a + 1, "advantage": adv,
                "stderr": se, "t": adv / se if se > 0 else float("inf")}

    def changes(self, expert: np.ndarray) -> list[dict[str, float | int]]:
        return [self._entry(int(j), int(self.consequents[j]) - 1, expert)
                for j in np.nonzero(self.consequents != expert)[0]]

    def strongest(self, expert: np.ndarray, count: int = 10) -> list[dict[str, float | int]]:
        """The `count` tested non-expert actions with the largest advantage / stderr."""
        with np.errstate(invalid="ignore", divide="ignore"):
            t = _non_expert_t(self.advantage / self.stderr, expert)
        out = []
        for flat in np.argsort(-t, axis=None, kind="stable")[:count]:
            j, a = divmod(int(flat), N_ACTIONS)
            if not np.isfinite(t[j, a]):
                break
            out.append(self._entry(j, a, expert))
        return out


def _non_expert_t(t: np.ndarray, expert: np.ndarray) -> np.ndarray:
    """(729, 6) t values with the expert's own action and untested pairs at -inf."""
    t = t.copy()
    t[np.arange(N_RULES), expert - 1] = np.nan
    return np.where(np.isfinite(t), t, -np.inf)


def screen(comp: Comparison, expert: np.ndarray, candidates: int) -> list[tuple[int, int, float]]:
    """(rule, action 1..6, t): per rule the tested non-expert action with the largest t,
    and of those the `candidates` with the largest t > 0 (module docstring, "Screen")."""
    t = _non_expert_t(comp.t(), expert)
    best = np.argmax(t, axis=1)
    best_t = t[np.arange(N_RULES), best]
    order = np.argsort(-best_t, kind="stable")[:candidates]
    return [(int(j), int(best[j]) + 1, float(best_t[j])) for j in order if best_t[j] > 0.0]


def safe_consequents(stats: ActionStats | Comparison, expert: np.ndarray,
                     confidence: float = 0.95, min_units: int = 20,
                     guards: list[Comparison] | None = None,
                     confirm: Comparison | None = None, candidates: int = 10,
                     t_min: float | None = None, guard_t: float | None = None) -> SafeResult:
    """The gate of the module docstring: expert consequents (729,) 1..6, changed only
    where another action's advantage is above 0 with the given family-wise confidence
    and no guard shows it harmful. `stats` is one group's statistics (tested at
    `min_units`) or an already formed Comparison (Comparison.balanced). With `confirm`,
    `stats` only screens `candidates` pairs and the gate tests them on `confirm`.
    t_min / guard_t replace the gate's z and the guards' z1 (module docstring, "Fixed
    thresholds")."""
    if not 0.5 <= confidence < 1.0:
        raise ValueError(f"confidence must be in [0.5, 1), got {confidence}")
    if min_units < 2:
        raise ValueError(f"min_units must be >= 2, got {min_units}")
    expert = np.asarray(expert, dtype=np.int64)
    if expert.shape != (N_RULES,) or expert.min() < 1 or expert.max() > N_ACTIONS:
        raise ValueError(f"expert consequents must be {N_RULES} actions 1..6")
    if candidates < 1:
        raise ValueError(f"candidates must be >= 1, got {candidates}")
    for name, value in (("t_min", t_min), ("guard_t", guard_t)):
        if value is not None and not (np.isfinite(value) and value >= 0.0):
            raise ValueError(f"{name} must be a finite number >= 0, got {value}")
    comp = stats if isinstance(stats, Comparison) else Comparison.of(stats, min_units)
    screened: list[tuple[int, int, float]] = []
    if confirm is not None:
        screened = screen(comp, expert, candidates)
        comp = confirm
    advantage, stderr, tested = comp.advantage, comp.stderr, comp.tested
    rules = np.arange(N_RULES)
    e = expert - 1
    others = tested.copy()
    others[rules, e] = False
    if confirm is not None:  # the family is the screened pairs only
        family = np.zeros_like(others)
        for j, a, _ in screened:
            family[j, a - 1] = True
        others &= family
    n_tested = int(others.sum())
    z = (NormalDist().inv_cdf(1.0 - (1.0 - confidence) / max(n_tested, 1))
         if t_min is None else float(t_min))
    lower = np.where(others, advantage - z * stderr, -np.inf)
    # guards: uncorrected one-sided bound, untested counts as not shown safe
    z_guard = NormalDist().inv_cdf(confidence) if guard_t is None else float(guard_t)
    harmless = np.ones_like(others)
    for guard in guards or []:
        harmless &= guard.tested & (np.nan_to_num(guard.advantage + z_guard * guard.stderr,
                                                  nan=-1.0) >= 0.0)
    # the expert's own probe bound, where it was tested; else 0 (the baseline itself)
    expert_lower = np.where(tested[rules, e], advantage[rules, e] - z * stderr[rules, e], 0.0)
    gate_ok = (lower > 0.0) & (lower > expert_lower[:, None])
    guarded = [(int(j), int(a) + 1) for j, a in zip(*np.nonzero(gate_ok & ~harmless),
                                                    strict=True)]
    lower = np.where(harmless, lower, -np.inf)
    best = np.argmax(lower, axis=1)
    passed = (lower[rules, best] > 0.0) & (lower[rules, best] > expert_lower)
    consequents = np.where(passed, best + 1, expert).astype(np.int64)
    own = tested[rules, e]
    t_own = advantage[rules, e][own] / stderr[rules, e][own]
    null = (int(t_own.size), float(t_own.mean()) if t_own.size else float("nan"),
            float(t_own.std()) if t_own.size else float("nan"))
    return SafeResult(consequents, advantage, stderr, n_tested, float(z), null, guarded,
                      screened)
