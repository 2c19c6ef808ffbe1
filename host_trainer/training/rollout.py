"""One training trial: B matches in sim.world.World, our team (team 0) run by the method.

Every frame: the vision model reports each team's view; our five robots' wheel
commands come from the C engine's batch skill entry point given the agents' current
actions (the keeper is the engine's); the opponent is a scripted tier. Every K frames,
in each match in play, a decision tick: state variables from the C engine's batch
feature entry point (Eq 20-25) on the noisy vision, PNN posteriors (Eq 8), fuzzy
Q-learning selection (Eq 12-16, 26), the TD update of the transition that ends here
(Eq 17-19) with the rewards of the interval (Eq 27-33) assigned by Eq 35, and the PNN
samples of that transition.

Credit is per match (docs/training.md "Credit"): every transition closes at the next
decision tick of its match. If the match is still in play there, Eq 17 bootstraps on the
value of the new state; if a goal fell in the interval, the goal ends the episode (the
next-state value is 0) and the match's traces are cleared; if the match left play for
another reason (foul, free ball, goal kick, half time), the transition ends with the
reward accumulated up to that tick, bootstrapped on the state at the stoppage, and the
match's traces are cleared too (no action links the stopped state to the restart). A
match out of play makes no decision and its traces do not age.

The ball the engine's batch entry points are given is the on-site step's own estimate
(engine_c.BallFilters: the last sighting and the filtered velocity), not the truth.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from host_trainer.method.assign import (
    AssignWeights,
    active_player,
    assign_rewards,
    assignment_factors,
)
from host_trainer.method.config import TrainConfig
from host_trainer.method.credit import Credit
from host_trainer.method.fql import FuzzyQ
from host_trainer.method.pnn import PNN, joint_states, states_from_joint
from host_trainer.method.rewards import IntervalTracker, RewardWeights, combine_terms, reward_terms
from host_trainer.method.success import OWNER_US, EpisodeState
from host_trainer.training.action_stats import ActionStats, ReturnTraces, credit_columns

STATE_PLAY = 1


@dataclass
class TrialStats:
    """Numbers of one trial, summed over its B matches."""

    matches: int = 0
    wins: int = 0
    draws: int = 0
    goals_for: int = 0
    goals_against: int = 0
    possession_frames: list[int] = field(default_factory=lambda: [0, 0])
    frames: int = 0
    opponent_half_frames: int = 0
    decisions: int = 0
    reward_sum: float = 0.0
    reward_terms: list[float] = field(default_factory=lambda: [0.0] * 5)
    """Sums of rewards.TERM_NAMES over the agents' decision intervals (team terms unsplit)."""
    episodes: list[int] = field(default_factory=lambda: [0] * 6)
    successes: list[int] = field(default_factory=lambda: [0] * 6)
    pnn_correct: int = 0
    pnn_predicted: int = 0
    pnn_added: int = 0


class Learner:
    """The learning state of a run: q tables, PNN, and the weights of the method."""

    def __init__(self, cfg: TrainConfig) -> None:
        self.cfg = cfg
        self.fq = FuzzyQ(cfg.n_joint_teammates, cfg.initial_q, cfg.selection, cfg.next_value)
        self.fq.prune = cfg.rule_prune
        if cfg.initial_policy == "expert":
            from sim.engine_team import expert_consequents

            self.consequents = expert_consequents()
            warm_start_expert(self.fq.q, self.consequents, cfg.initial_expert_q)
        self.pnn = PNN.from_config(cfg)
        self.warming = cfg.warm_start_trials > 0
        """True until release_warm_start (TrainConfig.warm_start_trials)."""
        self.action_stats: ActionStats | None = None
        """Return statistics per rule and action (host_trainer/training/action_stats.py), summed
        over the trials after the warm start; None = not collected (set by the Trainer
        of a run with probes)."""
        self.rw = RewardWeights(cfg.reward_score, cfg.reward_tau, cfg.reward_possession_ratio,
                                cfg.reward_possession_change, cfg.reward_right_action)
        self.aw = AssignWeights(cfg.w_role_active, cfg.w_role_helper, cfg.w_action_success,
                                cfg.w_action_fail, cfg.w_possession, cfg.w_no_possession)

    @property
    def learns_pnn(self) -> bool:
        """False for `teammate_prediction = 'uniform'`: the PNN is neither trained nor used."""
        return self.cfg.teammate_prediction == "pnn"

    def posteriors(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """s (N, 4, 6) -> (joint states (N, 4, 24), posteriors (N, 4, 6)): the PNN's (Eq 8),
        or 1/6 each with `teammate_prediction = 'uniform'` (Eq 12-13 then average the
        teammates' actions with equal weights)."""
        x = joint_states(s)
        if not self.learns_pnn:
            return x, np.full((*s.shape[:2], 6), 1.0 / 6.0)
        return x, self.pnn.posteriors(x.reshape(-1, x.shape[-1])).reshape(*s.shape[:2], 6)

    def release_warm_start(self) -> None:
        """End of the warm start (TrainConfig.warm_start_trials): `release_warm_start`."""
        release_warm_start(self.fq.q, self.consequents, self.cfg.warm_start_margin)
        self.warming = False

    def preferred(self, x: np.ndarray, agents: np.ndarray) -> np.ndarray:
        """The action Q now prefers (greedy) for stored joint states x (N, 24) of agents."""
        s = states_from_joint(x, agents)
        _, post = self.posteriors(s)
        d = self.fq.decide(s, post, 1.0, None, greedy=True)
        return d.actions[np.arange(agents.size), agents]


def warm_start_expert(q: np.ndarray, consequents: np.ndarray, value: float) -> None:
    """Warm start from the expert rule base (the paper's conclusion: expert rules merged
    with the learned rule base): q[agent, j, cons_j - 1, every teammate joint action] =
    value for each rule j, the other own actions keep their initial q. With q-max
    selection the aggregate sum_j alpha_bar_j q(j, a) is then initial_q + (value -
    initial_q) x the expert vote for a, whatever the teammates' posteriors (they sum to
    1 in Eq 12-13), so the untrained team decides as the expert team."""
    if consequents.shape != (q.shape[1],) or consequents.min() < 1 or consequents.max() > 6:
        raise ValueError(f"expert consequents must be {q.shape[1]} actions 1..6")
    q[:, np.arange(q.shape[1]), consequents - 1, :] = float(value)


def release_warm_start(q: np.ndarray, consequents: np.ndarray, margin: float) -> None:
    """q[agent, j, a, l] = q[agent, j, cons_j - 1, l] - margin for every own action a that
    is not rule j's expert consequent, in place on q (4, 729, 6, K).

    Why: after the warm start only the expert consequents have learned values, near the
    value of their rule's region (up to ~r_max / (1 - gamma)); the other actions still hold
    the initial q. In the q-max sum_j alpha_bar_j q(j, a) a rule then votes with the
    weight q(j, expert) - initial_q, i.e. by its state value: a rule near their goal
    out-votes its neighbours whatever the actions are worth. Setting the others just
    below their own rule's value makes every rule vote with the same margin again (the
    untrained decision is still the expert's), and from here on Eq 17-18 learn the action
    differences inside each rule."""
    rules = np.arange(q.shape[1])
    expert = q[:, rules, consequents - 1, :].copy()  # (4, 729, K)
    others = np.ones(q.shape[:3], dtype=bool)
    others[:, rules, consequents - 1] = False
    q[:] = np.where(others[..., None], expert[:, :, None, :] - float(margin), q)


def pnn_offered(closing: np.ndarray, decision_tick: np.ndarray, stride: int) -> np.ndarray:
    """The closing transitions (B, 4) whose samples are offered to the PNN
    (TrainConfig.pnn_add_stride): those whose decision was taken on a decision tick t
    (index within the trial, `decision_tick` (B, 4)) with (t + agent) % stride == 0, so
    the four agents take turns. Deterministic (no generator): runs stay resumable and
    mergeable. stride 1 = every closing transition."""
    agent = np.arange(closing.shape[-1])
    return closing & ((np.asarray(decision_tick) + agent) % int(stride) == 0)


class ExplorationHold:
    """An exploratory action is kept for `length` decision ticks (TrainConfig.explore_hold).

    A draw of Eq 14 that is not the greedy q-max action starts a hold: the agent plays it
    on this and the next length - 1 decision ticks (the draws of those ticks are not
    used), and the state value of a held tick is the held action's q (fql.FuzzyQ.decide),
    so Eq 17 learns the value of committing to the action rather than of one 50 ms tick
    of it, which hardly changes play and is lost in the noise. A match out of play ends
    its holds. length 1 = no hold (every tick's draw is played)."""

    def __init__(self, batch: int, length: int) -> None:
        self.length = int(length)
        self.action = np.zeros((batch, 4), dtype=np.int64)
        self.left = np.zeros((batch, 4), dtype=np.int64)

    def forced(self) -> np.ndarray | None:
        """(B, 4) the held action number where a hold runs, else 0 (None: no holds)."""
        if self.length <= 1:
            return None
        return np.where(self.left > 0, self.action, 0)

    def held(self) -> np.ndarray:
        """(B, 4) True where a hold runs into this tick."""
        return self.left > 0

    def update(self, actions: np.ndarray, greedy_actions: np.ndarray | None,
               decided: np.ndarray, probed: np.ndarray | None = None) -> None:
        """After a tick's decision (actions played, greedy q-max actions, who decided);
        `probed` (B, 4) starts a hold of the played action whatever the greedy one is
        (TrainConfig.probe_rate)."""
        if self.length <= 1 or greedy_actions is None:
            return
        was_held = self.left > 0
        self.left = np.where(was_held, self.left - 1, 0)
        start = decided & ~was_held & (actions != greedy_actions)
        if probed is not None:
            start |= probed & decided & ~was_held
        self.action = np.where(start, actions, self.action)
        self.left = np.where(start, self.length - 1, self.left)
        self.left = np.where(decided, self.left, 0)


def _team_view(world_xy: np.ndarray, sign: np.ndarray) -> np.ndarray:
    return world_xy * sign.reshape(-1, *([1] * (world_xy.ndim - 1)))


def run_trial(learner: Learner, engine: object, opponent: str, seeds: list[int], lr: float,
              temperature: float, rng: np.random.Generator,
              opponent_tables: bytes | None = None) -> TrialStats:
    """Play and learn one trial of `cfg.trial_seconds` in `cfg.matches` matches against
    `opponent` (a tier, 'expert', or 'self' playing `opponent_tables`)."""
    from engine_c import BallFilters
    from sim.config import SimConfig, VisionConfig
    from sim.drive import DriveLimits
    from sim.engine_team import opponent_team
    from sim.vision import VisionModel
    from sim.world import World

    cfg = learner.cfg
    fq, pnn = learner.fq, learner.pnn
    b = cfg.matches
    sim_cfg = SimConfig()
    world = World(sim_cfg, b, seeds[0])
    eyes = VisionModel(VisionConfig(), b, seeds[1])
    opp = opponent_team(opponent, DriveLimits.from_config(sim_cfg), sim_cfg.fps,
                        opponent_tables)
    opp.reset(b, seeds[2])
    balls = BallFilters(engine, b)  # type: ignore[arg-type]
    tracker = IntervalTracker(b)
    episodes = EpisodeState(b)
    credit = Credit(fq, b, cfg.gamma, cfg.trace_lambda, cfg.trace_cutoff, cfg.trace_kind,
                    cfg.batch_step)
    returns = (ReturnTraces(b, cfg.action_stats_gamma)
               if learner.action_stats is not None and not learner.warming else None)
    stats = TrialStats(matches=b)
    hold = ExplorationHold(b, cfg.explore_hold)
    actions = np.zeros((b, 5), dtype=np.int64)
    prev = np.zeros((b, 5, 2), dtype=np.int64)
    stuck = np.zeros((b, 5, 5), dtype=np.int32)  # the engine's stuck detectors (csrc/batch.h)
    last_active = np.zeros(b, dtype=np.int64)
    frames = cfg.frames_per_trial
    k = cfg.decision_frames

    def truth() -> tuple[np.ndarray, ...]:
        sign = world.team_sign(0)
        return (_team_view(world.ball_pos, sign), _team_view(world.ball_vel, sign),
                _team_view(world.robots[:, 0, :, :2], sign),
                _team_view(world.robots[:, 1, :, :2], sign))

    def tick(frame0: object, seen_ball: tuple[np.ndarray, np.ndarray], final: bool,
             t: int) -> None:
        nonlocal last_active
        ball, ball_v, ours, theirs = truth()  # the true state: rewards and success only
        ev = tracker.take_evidence(ball, ball_v, ours, theirs)
        running = episodes.action > 0
        success = episodes.judge(ev) & running
        holds = ((ev.owner_end == OWNER_US)[:, None]
                 & (ev.last_ours_end[:, None] == np.arange(1, 5)[None, :]))
        delta_k = assignment_factors(last_active, success, holds, learner.aw)
        terms = reward_terms(ev, success, learner.rw)
        r_team, r_own = combine_terms(terms)
        r = assign_rewards(r_team, r_own, delta_k)
        if returns is not None:
            returns.reward(r_team)
        stats.reward_terms = [total + float(v) for total, v in
                              zip(stats.reward_terms, terms[:, credit.pending].sum(axis=1),
                                  strict=True)]
        credit.reward(r)
        for a in range(6):
            stats.successes[a] += int((success & (episodes.action == a + 1)).sum())
        playing = np.asarray(frame0.game_state) == STATE_PLAY  # type: ignore[attr-defined]
        goal = (ev.goals_for + ev.goals_against) > 0  # (B,) a goal fell in the interval
        decided = np.broadcast_to(playing[:, None] & (not final), (b, 4))
        s = engine.batch_features(*seen_ball, frame0.ours,  # type: ignore[attr-defined]
                                  frame0.theirs)  # type: ignore[attr-defined]
        x, post = learner.posteriors(s)
        was_held = hold.held()
        forced = hold.forced()
        probed = np.zeros((b, 4), dtype=bool)
        if cfg.probe_rate > 0.0 and not learner.warming:
            # probes (host_trainer/training/action_stats.py): a uniform action, whatever the state
            probed = decided & ~was_held & (rng.random((b, 4)) < cfg.probe_rate)
            pick = rng.integers(1, 7, size=(b, 4))
            forced = np.where(probed, pick, 0 if forced is None else forced)
        d = fq.decide(s, post, temperature, rng, held=forced)
        hold.update(d.actions, d.greedy_actions, decided, probed)
        closed = credit.close(d.value, goal, playing, lr)  # Eq 17-18 (method/credit.py)
        closing = closed.mask
        if closing.any() and learner.learns_pnn:
            pnn.record_rewards(closed.action[closing], closed.reward[closing])  # Eq 10
            # every closing transition feeds Eq 10; only every pnn_add_stride-th decision
            # tick (of the transition's decision) offers its sample
            offer = pnn_offered(closing, closed.tick, cfg.pnn_add_stride)
            stats.pnn_added += pnn.add(closed.x[offer], closed.action[offer],
                                       np.nonzero(offer)[1], closed.reward[offer],
                                       cfg.pnn_add_threshold)
        stats.reward_sum += float(closed.reward.sum())
        if final:
            return
        if returns is not None:
            returns.advance()
        if decided.any() and learner.learns_pnn:  # no predictor, nothing to track or count
            before = (pnn.correct, pnn.predicted)
            pnn.track(np.argmax(post, axis=-1)[decided] + 1, d.actions[decided])
            stats.pnn_correct += pnn.correct - before[0]
            stats.pnn_predicted += pnn.predicted - before[1]
            pnn.count_actions(d.actions[decided])
        if decided.any():
            # without a predictor there is no "most probable" teammate action (argmax of
            # 1/6 would be shoot by the tie rule): the actions taken are the joint action
            predicted = cfg.joint_action_source == "predicted" and learner.learns_pnn
            mates = None if predicted else fq.actual_index(d.actions)
            idx = fq.joint_indices(d, mates)
            credit.open(d, idx, decided, x, t)
            if returns is not None:
                returns.decide(d.alpha_bar, credit_columns(decided, was_held, probed,
                                                           d.actions))
            stats.decisions += int(decided.sum())
        started = episodes.begin(d.actions, decided, ball[:, 0], tracker.owner)
        episodes.stop(~decided)
        for a in range(6):
            stats.episodes[a] += int((started & (d.actions == a + 1)).sum())
        actions[:, 1:5] = np.where(decided, d.actions, 0)
        last_active = active_player(ball, ours)

    frame0 = None
    for f in range(frames):
        frame0, frame1 = eyes.observe(world)
        # the ball as the on-site step sees it: the last sighting and the filtered velocity
        seen_ball = balls.update(frame0.ball, f)
        if f % k == 0:
            tick(frame0, seen_ball, final=False, t=f // k)
        wheels = engine.batch_skill_commands(  # type: ignore[attr-defined]
            *seen_ball, frame0.ours, frame0.theirs, actions, frame0.game_state, prev,
            stuck=stuck)
        prev = wheels.astype(np.int64)
        commands = np.stack((wheels.astype(np.float64), opp.act(frame1)), axis=1)
        live = ~world.finished
        info = world.step(commands)
        sign = world.team_sign(0)
        ball_team = _team_view(world.ball_pos, sign)
        tracker.update(info.goals, info.ball_touch, info.situation_started, ball_team, live)
        stats.frames += int(live.sum())
        stats.opponent_half_frames += int(((ball_team[:, 0] > 0) & live).sum())
    if frame0 is not None:
        last = eyes.observe(world)[0]
        tick(last, balls.update(last.ball, frames), final=True, t=(frames - 1) // k + 1)
    if returns is not None and learner.action_stats is not None:
        learner.action_stats.add_trial(returns)
    stats.goals_for = int(world.score[:, 0].sum())
    stats.goals_against = int(world.score[:, 1].sum())
    stats.wins = int((world.score[:, 0] > world.score[:, 1]).sum())
    stats.draws = int((world.score[:, 0] == world.score[:, 1]).sum())
    stats.possession_frames = [int(v) for v in tracker.ct.sum(axis=0)]
    return stats
