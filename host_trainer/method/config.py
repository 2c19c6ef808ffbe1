"""`TrainConfig`: every hyper-parameter of a training run, loadable from TOML.

A TOML file holds a flat table of the fields below (unknown keys are refused so
that a typo never silently falls back to a default). Validation runs in
`__post_init__`; every error names `TrainConfig.<field>` and the allowed range.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

TIERS = ("tier1", "tier2", "tier3", "tier4")
ENGINE_OPPONENTS = ("expert", "self")
"""Curriculum entries beyond the scripted tiers: the expert rule base run by the C engine,
and self-play against a frozen snapshot of the run's own tables
(host_trainer/method/curriculum.py)."""


@dataclass
class TrainConfig:
    """Hyper-parameters of multi-agent fuzzy Q-learning with PNN action prediction."""

    seed: int = 0
    """Root seed: the worlds, vision, opponents and action selection all derive from it."""
    matches: int = 8
    """Matches stepped together in one batched world (B)."""
    trials: int = 200
    """Trials in the run. A trial is `trial_seconds` of play in every match, from a kick-off."""
    trial_seconds: float = 20.0
    """Match seconds per trial."""
    decision_frames: int = 6
    """Frames between two decisions (K); skills run every frame in between."""
    gamma: float = 0.95
    """Discount factor (gamma of Eq 1, 17, 19; beta of Eq 2)."""
    trace_lambda: float = 0.7
    """Eligibility-trace decay lambda (Eq 19)."""
    trace_kind: str = "replacing"
    """'replacing' (a rule's trace restarts at its latest firing) or 'accumulating' (Eq 19)."""
    batch_step: str = "mean"
    """How one tick's Eq 18 updates of the B matches combine: 'mean' (the mean over the
    matches whose trace takes part: a tick moves an entry once, as one match would) or
    'sequential' (the step those matches' updates would make one after another: it grows
    with the evidence and stops at their mean target; fql.Traces.apply)."""
    trace_cutoff: float = 0.01
    """Traces older than (gamma*lambda)^H < cutoff are dropped (exact up to this factor)."""
    lr_start: float = 0.1
    """Learning rate alpha_t at trial 0 (Eq 17)."""
    lr_end: float = 0.01
    """Learning rate at the last trial; geometric interpolation in between."""
    temperature_start: float = 2.0
    """Boltzmann temperature T at trial 0 (Eq 14)."""
    temperature_end: float = 0.1
    """Temperature at the last trial; geometric interpolation in between."""
    n_joint_teammates: int = 3
    """Teammates in each agent's joint action, 0..3 (the paper: all of them, 3)."""
    teammate_prediction: str = "pnn"
    """How Eq 12-13 weight the teammates' actions: 'pnn' (the PNN's posteriors, the paper)
    or 'uniform' (1/6 each, the ablation without prediction: the PNN is then neither
    trained nor consulted, so the exported tables carry no PNN samples and no class
    counts, and the engine's posteriors fall back to uniform as well; with no prediction
    the updated joint action holds the actions the teammates took, as
    joint_action_source = 'actual')."""
    selection: str = "eq26"
    """'eq26': nearest action to the defuzzified Eq 15 output; 'qmax': argmax of Eq 16."""
    next_value: str = "expected"
    """Next-state value of Eq 17: 'expected' (Eq 2-3, own Boltzmann policy) or 'max' (Eq 1)."""
    joint_action_source: str = "predicted"
    """Teammates' part of the updated joint action: 'predicted' (PNN, the paper) or 'actual'."""
    rule_prune: float = 0.001
    """Un-normalised rule strengths below this are zero (the engine's table threshold)."""
    initial_q: float = 0.0
    """Initial value of every q (with initial_policy 'expert': of every non-expert entry)."""
    initial_policy: str = "zero"
    """'zero': every q starts at initial_q; 'expert': warm start from the expert rule base
    (engine_c/data/expert.rules), each rule's expert consequent starts at initial_expert_q
    for every teammate joint action, the other own actions at initial_q - with selection
    'qmax' the untrained team then decides exactly as the expert team (docs/training.md)."""
    initial_expert_q: float = 1.0
    """q of each rule's expert consequent at trial 0 when initial_policy = 'expert'."""
    warm_start_trials: int = 0
    """With initial_policy = 'expert': the first this many trials evaluate the expert policy
    (set initial_q far below initial_expert_q so only the expert consequents are played
    and learned); after them every other own action of rule j and teammate joint index l
    is set to rule j's learned expert q(j, expert, l) minus `warm_start_margin`, so that a
    rule's vote in the q-max sum reflects learned action differences, not the rule's
    state value (docs/training.md "Warm start"). 0 = the other actions keep initial_q."""
    warm_start_margin: float = 1.0
    """How far below its rule's expert value an untried own action starts at the end of
    the warm start (together with the temperature, how much the team explores then)."""
    explore_hold: int = 1
    """An exploratory action (Eq 14's draw is not the greedy q-max action) is played for
    this many decision ticks, with the held action's q as the next-state value meanwhile
    (rollout.ExplorationHold): one 50 ms tick of another skill hardly changes play, so
    its TD error is mostly noise. 1 = no hold (the paper's draw every tick); q-max only."""
    probe_rate: float = 0.0
    """Per decision tick after the warm start, the chance that an agent not in a hold is
    probed: it plays an action drawn uniformly from the six, whatever the state, held
    for explore_hold ticks (host_trainer/training/action_stats.py: the probes give the unconfounded
    per-rule comparison that `mirosot export --safe` tests, and the run then collects its
    return statistics). 0 = no probes; q-max and a single process (workers = 1) only."""
    action_stats_gamma: float = 0.99
    """Discount per decision tick of the team returns that host_trainer/training/action_stats.py
    sums per rule and action for `mirosot export --safe` (collected after the warm start
    when probe_rate > 0; learning does not use them). 0.99 weighs about the next 5 s at
    20 decisions a second: the time from a decision to the goal it may set up."""
    pnn_sigma: float = 0.3
    """PNN smoothing coefficient sigma (Eq 4)."""
    pnn_max_per_class: int = 64
    """Stored samples per action class (at most the engine's 64)."""
    pnn_add_threshold: float = 2.0
    """A decision whose agent reward r_k is at least this ('great reinforcement') is stored."""
    pnn_add_stride: int = 1
    """A qualifying decision is stored only on every S-th decision tick of its match (tick
    index within the trial, offset by the agent so the four agents take turns) -
    consecutive decisions 50 ms apart are near-duplicates; 1 = every qualifying decision."""
    pnn_lambda1: float = 1.0
    """Loss scale for a positive class reward (Eq 10)."""
    pnn_lambda2: float = 1.0
    """Loss scale for a negative class reward (Eq 10)."""
    pnn_loss_rate: float = 0.05
    """Rate of the running mean of each class's reward that feeds Eq 10."""
    pnn_loss_min: float = 1e-3
    """Eq 10's loss l_K is clamped to [pnn_loss_min, pnn_loss_max] (within the engine's
    [1e-3, 1024]): as a class's mean reward nears 0, Eq 10 runs to 0 from above and to
    infinity from below, and that one factor then silences or dominates the class in
    Eq 8 whatever its samples say (benchmarks/pnn.md)."""
    pnn_loss_max: float = 1024.0
    """Upper clamp of Eq 10's loss l_K (see pnn_loss_min)."""
    pnn_relabel_period: int = 5
    """Every this many trials stored samples move to the class Q now prefers (0 = never)."""
    reward_score: float = 10.0
    """|r^1| for a goal (Eq 27)."""
    reward_tau: float = 0.001
    """tau of Eq 28, per mm of mean d_B2HG - d_B2OG."""
    reward_possession_ratio: float = 3.0
    """|r^3| for the possession ratio rising or not (Eq 29)."""
    reward_possession_change: float = 4.0
    """|r^4| for gaining or losing possession (Eq 30)."""
    reward_right_action: float = 2.0
    """r^5 for performing the right action (Eq 31)."""
    w_role_active: float = 2.0
    """w_r of the active player (nearest our field player to the ball), Eq 35."""
    w_role_helper: float = 1.0
    """w_r of the other field players, Eq 35."""
    w_action_success: float = 1.0
    """w_a when the agent's action succeeded in the interval, Eq 35."""
    w_action_fail: float = 0.0
    """w_a otherwise, Eq 35."""
    w_possession: float = 1.0
    """w_p when the agent's robot holds the ball for our team, Eq 35."""
    w_no_possession: float = 0.0
    """w_p otherwise, Eq 35."""
    sharing_period: int = 5
    """Policy sharing (Eq 34) every P trials; 0 = off."""
    curriculum: list[str] = field(default_factory=lambda: list(TIERS))
    """Opponents in order, weak to strong: tier1..tier4, 'expert' (the expert rule base run
    by the C engine) and 'self' (a frozen snapshot of this run's own tables)."""
    selfplay_period: int = 10
    """A 'self' opponent plays the tables of the last multiple of this many trials (the
    snapshot is refreshed every selfplay_period trials and kept in the checkpoint)."""
    promote_win_rate: float = 0.6
    """Promotion to the next tier when the last evaluation period's win rate reaches this."""
    promote_min_trials: int = 10
    """... and at least this many trials were played at the current tier."""
    final_tier_fraction: float = 0.2
    """The last fraction of the trials always plays the last tier."""
    eval_period: int = 10
    """Trials per evaluation period (metrics rows, promotion checks)."""
    eval_games: int = 0
    """The paper's evaluation protocol (Sect. 4: every 500 trials, 5 games of 5 min against
    the training opponent): at the end of every evaluation period the current tables are
    exported and this many games of `eval_game_seconds` are played by the C engine against
    the period's opponent, as `mirosot eval` plays them (greedy, no learning); the metrics
    row then carries `eval_*` keys and the Fig. 7-11 plots are drawn from them. 0 = none
    (the rows hold the training play only)."""
    eval_game_seconds: float = 300.0
    """Match seconds of each evaluation game (the paper: 5 min)."""
    checkpoint_period: int = 5
    """A checkpoint every this many trials (and at the end)."""
    workers: int = 0
    """Rollout worker processes: 0 = every local core (os.cpu_count(), at most `matches`;
    on Ray the cluster's CPUs), 1 = this process only; each plays its share of the matches
    and the workers synchronise at policy sharing (host_trainer/training/parallel.py)."""

    def __post_init__(self) -> None:
        try:
            self._validate()
        except ValueError as err:
            raise ValueError(f"TrainConfig.{err}") from None

    def _validate(self) -> None:
        ints = {"seed": (0, None), "matches": (1, 4096), "trials": (1, None),
                "decision_frames": (1, 600), "n_joint_teammates": (0, 3),
                "pnn_max_per_class": (1, 64), "pnn_relabel_period": (0, None),
                "sharing_period": (0, None), "promote_min_trials": (0, None),
                "eval_period": (1, None), "checkpoint_period": (1, None),
                "workers": (0, 4096), "selfplay_period": (1, None),
                "warm_start_trials": (0, None), "pnn_add_stride": (1, 10000),
                "explore_hold": (1, 10000), "eval_games": (0, 4096)}  # fmt: skip
        for name, (low, high) in ints.items():
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int):
                raise ValueError(f"{name} must be an integer, got {v!r}")
            if v < low or (high is not None and v > high):
                top = "" if high is None else f"..{high}"
                raise ValueError(f"{name} must be in {low}{top}, got {v}")
        floats = {"trial_seconds": (0.0, None, False), "gamma": (0.0, 1.0, True),
                  "action_stats_gamma": (0.0, 1.0, True), "probe_rate": (0.0, 1.0, True),
                  "trace_lambda": (0.0, 1.0, True), "trace_cutoff": (0.0, 1.0, False),
                  "lr_start": (0.0, 1.0, False), "lr_end": (0.0, 1.0, False),
                  "temperature_start": (0.0, None, False), "temperature_end": (0.0, None, False),
                  "rule_prune": (0.0, 1.0, True), "initial_q": (None, None, True),
                  "initial_expert_q": (None, None, True), "warm_start_margin": (0.0, None, True),
                  "pnn_sigma": (0.0, None, False), "pnn_add_threshold": (None, None, True),
                  "pnn_lambda1": (0.0, None, False), "pnn_lambda2": (0.0, None, False),
                  "pnn_loss_rate": (0.0, 1.0, False), "pnn_loss_min": (1e-3, 1024.0, True),
                  "pnn_loss_max": (1e-3, 1024.0, True), "reward_score": (0.0, None, True),
                  "reward_tau": (0.0, None, True), "reward_possession_ratio": (0.0, None, True),
                  "reward_possession_change": (0.0, None, True),
                  "reward_right_action": (0.0, None, True),
                  "w_role_active": (0.0, None, True), "w_role_helper": (0.0, None, False),
                  "w_action_success": (0.0, None, True), "w_action_fail": (0.0, None, True),
                  "w_possession": (0.0, None, True), "w_no_possession": (0.0, None, True),
                  "promote_win_rate": (0.0, 1.0, True), "eval_game_seconds": (0.0, 600.0, False),
                  "final_tier_fraction": (0.0, 1.0, True)}  # fmt: skip
        for name, (low, high, closed_low) in floats.items():
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ValueError(f"{name} must be a finite number, got {v!r}")
            setattr(self, name, float(v))
            if low is not None and (v < low or (v == low and not closed_low)):
                raise ValueError(f"{name} must be {'>=' if closed_low else '>'} {low}, got {v}")
            if high is not None and v > high:
                raise ValueError(f"{name} must be <= {high}, got {v}")
        choices = {"trace_kind": ("replacing", "accumulating"),
                   "batch_step": ("mean", "sequential"), "selection": ("eq26", "qmax"),
                   "next_value": ("expected", "max"),
                   "joint_action_source": ("predicted", "actual"),
                   "teammate_prediction": ("pnn", "uniform"),
                   "initial_policy": ("zero", "expert")}  # fmt: skip
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name} must be one of {allowed}, got {getattr(self, name)!r}")
        if (not isinstance(self.curriculum, list) or not self.curriculum
                or any(t not in TIERS + ENGINE_OPPONENTS for t in self.curriculum)):
            raise ValueError(f"curriculum must be a non-empty list of {TIERS + ENGINE_OPPONENTS}, "
                             f"got {self.curriculum!r}")
        if self.workers > self.matches:
            raise ValueError(f"workers must be <= matches ({self.matches}): every worker plays "
                             f"at least one match, got {self.workers}")
        if self.warm_start_trials > 0 and self.initial_policy != "expert":
            raise ValueError("warm_start_trials needs initial_policy = 'expert' (it ends the "
                             f"expert warm start), got initial_policy {self.initial_policy!r}")
        if self.warm_start_trials > self.trials:
            raise ValueError(f"warm_start_trials must be <= trials ({self.trials}), "
                             f"got {self.warm_start_trials}")
        if self.explore_hold > 1 and self.selection != "qmax":
            raise ValueError("explore_hold > 1 needs selection = 'qmax' (Eq 26 draws per rule), "
                             f"got selection {self.selection!r}")
        if self.probe_rate > 0.0 and self.selection != "qmax":
            raise ValueError("probe_rate > 0 needs selection = 'qmax' (a probe is held as an "
                             f"exploration hold), got selection {self.selection!r}")
        if self.probe_rate > 0.0 and self.workers != 1:
            raise ValueError("probe_rate > 0 needs workers = 1 (parallel workers do not "
                             f"exchange the probe statistics), got workers {self.workers}")
        if self.eval_games > 0 and "self" in self.curriculum:
            raise ValueError("eval_games > 0 needs scripted or expert opponents: a 'self' "
                             "opponent's frozen tables are not an evaluation opponent")
        sync = self.sharing_period if self.sharing_period > 0 else self.checkpoint_period
        if self.eval_games > 0 and self.eval_period % sync:
            raise ValueError(f"eval_period must be a multiple of {sync} with eval_games > 0: "
                             "parallel workers merge their tables at policy sharing (or at "
                             "checkpoints with sharing off), and the games play merged tables")
        if self.pnn_loss_min > self.pnn_loss_max:
            raise ValueError(f"pnn_loss_min must be <= pnn_loss_max ({self.pnn_loss_max}), "
                             f"got {self.pnn_loss_min}")
        if self.w_role_helper <= 0.0:
            raise ValueError("w_role_helper must be > 0 so that sum(delta) of Eq 35 is > 0")

    @property
    def n_joint(self) -> int:
        """Joint actions per rule: 6^(1 + n_joint_teammates)."""
        return 6 ** (1 + self.n_joint_teammates)

    @property
    def frames_per_trial(self) -> int:
        return max(1, int(round(self.trial_seconds * 60.0)))

    def learning_rate(self, trial: int) -> float:
        """alpha_t: geometric from lr_start to lr_end over the run."""
        return _geometric(self.lr_start, self.lr_end, trial, self.trials)

    def temperature(self, trial: int) -> float:
        """T of Eq 14: geometric from temperature_start to temperature_end over the run."""
        return _geometric(self.temperature_start, self.temperature_end, trial, self.trials)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainConfig:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown TrainConfig field(s) {unknown}; known: {sorted(known)}")
        return cls(**data)

    @classmethod
    def from_toml(cls, path: str | Path) -> TrainConfig:
        """Load a flat TOML table of fields; a `[train]` table is accepted as well."""
        p = Path(path)
        try:
            data = tomllib.loads(p.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ValueError(f"config file {p} does not exist") from None
        except tomllib.TOMLDecodeError as err:
            raise ValueError(f"config file {p} is not valid TOML: {err}") from None
        if set(data) == {"train"} and isinstance(data["train"], dict):
            data = data["train"]
        return cls.from_dict(data)


def _geometric(start: float, end: float, trial: int, trials: int) -> float:
    frac = min(max(trial / max(trials - 1, 1), 0.0), 1.0)
    return float(start * (end / start) ** frac)
