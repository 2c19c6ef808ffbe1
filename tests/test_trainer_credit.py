"""Every path a reward takes into q, by hand case (host_trainer/method/credit.py, Eq 17-19).

The decisions are real ones (FuzzyQ.decide on planted states, the default memberships),
the rewards, goals and stoppages are planted at known ticks, and the expected q entries
are computed from Eq 16-19 written out here.
"""

from __future__ import annotations

import numpy as np
import pytest

from host_trainer.method import fql
from host_trainer.method.credit import Credit

GAMMA, LAM, LR = 0.9, 0.5, 0.1


def _states(batch: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(0.0, 1.0, size=(batch, 4, 6))


def _decide(fq: fql.FuzzyQ, s: np.ndarray) -> tuple[fql.Decision, np.ndarray]:
    post = np.full((*s.shape[:2], 6), 1.0 / 6.0)
    d = fq.decide(s, post, 1.0, None, greedy=True)
    return d, fq.joint_indices(d, fq.actual_index(d.actions))


def _expected_eligibility(decisions: list[tuple[fql.Decision, np.ndarray]], match: int,
                          kind: str) -> dict[tuple[int, int], float]:
    """Eq 19 by hand for one match: {(agent, flat q index): e} after its decisions, the
    latest of age 0 (replacing: a rule keeps only its latest firing)."""
    e: dict[tuple[int, int], float] = {}
    seen: set[tuple[int, int]] = set()
    for age, (d, idx) in enumerate(reversed(decisions)):
        f = d.fired
        for n in np.flatnonzero(f.row // 4 == match):
            agent, rule = int(f.row[n] % 4), int(f.rule[n])
            if kind == "replacing" and (agent, rule) in seen:
                continue
            seen.add((agent, rule))
            flat = (agent * 729 + rule) * 6 + int(idx[n])
            e[(agent, flat)] = e.get((agent, flat), 0.0) + (GAMMA * LAM) ** age * f.alpha[n]
    return e


@pytest.mark.parametrize("kind", ["replacing", "accumulating"])
def test_planted_goal_changes_exactly_the_entries_eq17_19_say(kind: str) -> None:
    """Two matches decide at ticks 0 and 1; a goal falls in match 0 before tick 2 (its
    agents are paid 10), match 1 gets 1 and plays on. q starts at 0, so every TD error
    before tick 2 is 0 and at tick 2 it is lr * r (V(s') = 0 after the goal; 0 from the
    zero q in match 1). Each q entry moves by the mean, over the matches whose trace
    holds it, of lr * r * e (Eq 18); nothing else moves."""
    fq = fql.FuzzyQ(n_joint_teammates=0, selection="qmax")
    credit = Credit(fq, 2, GAMMA, LAM, 1e-9, kind)
    playing = np.ones(2, dtype=bool)
    decided = np.ones((2, 4), dtype=bool)
    no_goal = np.zeros(2, dtype=bool)
    history = []
    for t in range(2):
        d, idx = _decide(fq, _states(2, t))
        credit.reward(np.zeros((2, 4)))
        credit.close(d.value, no_goal, playing, LR)
        credit.open(d, idx, decided, np.zeros((2, 4, 24)), t)
        history.append((d, idx))
    assert not fq.q.any()
    d2, _ = _decide(fq, _states(2, 2))
    credit.reward(np.array([[10.0] * 4, [1.0] * 4]))
    closed = credit.close(d2.value, np.array([True, False]), playing, LR)
    assert closed.mask.all() and np.array_equal(closed.reward[:, 0], [10.0, 1.0])
    paid = {0: LR * 10.0, 1: LR * 1.0}
    sums: dict[int, float] = {}
    counts: dict[int, int] = {}
    for match in (0, 1):
        for (_, flat), e in _expected_eligibility(history, match, kind).items():
            sums[flat] = sums.get(flat, 0.0) + paid[match] * e
            counts[flat] = counts.get(flat, 0) + 1
    expected = np.zeros(fq.q.size)
    for flat, total in sums.items():
        expected[flat] = total / counts[flat]
    assert np.allclose(fq.q.reshape(-1), expected, rtol=1e-12, atol=0.0)
    assert np.count_nonzero(fq.q) == len(sums)
    # the goal ended match 0's episode: its traces are gone, match 1's are all still there
    assert not np.any(credit.traces.row // 4 == 0)
    assert np.any(credit.traces.row // 4 == 1)


def test_a_goal_in_one_match_leaves_the_others_contribution_unchanged() -> None:
    """The same two matches as a batch, and each as a batch of one (q from 0, rewards at
    tick 2 only, so the three runs take the same decisions): an entry only match 1 is
    eligible for moves exactly as in match 1 alone, whatever match 0 scored, and the
    other way round; an entry both hold moves by the mean of their updates."""

    def run(states: list[np.ndarray], rewards: np.ndarray, goal: np.ndarray) -> np.ndarray:
        batch = states[0].shape[0]
        fq = fql.FuzzyQ(n_joint_teammates=1, selection="qmax")
        credit = Credit(fq, batch, GAMMA, LAM, 1e-9, "replacing")
        for t, s in enumerate(states[:-1]):
            d, idx = _decide(fq, s)
            credit.reward(np.zeros((batch, 4)))
            credit.close(d.value, np.zeros(batch, dtype=bool), np.ones(batch, dtype=bool), LR)
            credit.open(d, idx, np.ones((batch, 4), dtype=bool), np.zeros((batch, 4, 24)), t)
        d, _ = _decide(fq, states[-1])
        credit.reward(rewards)
        credit.close(d.value, goal, np.ones(batch, dtype=bool), LR)
        return fq.q.copy()

    both = [_states(2, 10 + t) for t in range(3)]
    rewards = np.array([[10.0] * 4, [-2.0] * 4])
    q_both = run(both, rewards, np.array([True, False]))
    q_one = run([s[1:] for s in both], rewards[1:], np.array([False]))
    q_zero = run([s[:1] for s in both], rewards[:1], np.array([True]))
    moved_0 = q_zero != 0.0
    moved_1 = q_one != 0.0
    only_1 = moved_1 & ~moved_0
    assert only_1.any() and np.array_equal(q_both[only_1], q_one[only_1])
    only_0 = moved_0 & ~moved_1
    assert only_0.any() and np.array_equal(q_both[only_0], q_zero[only_0])
    # an entry both hold moves by the mean of the two matches' updates
    shared = moved_0 & moved_1
    assert shared.any()
    assert np.allclose(q_both[shared],
                       ((q_one[shared]) + (q_zero[shared])) / 2, rtol=1e-12)


def test_a_stoppage_closes_with_the_reward_so_far_and_bootstraps_on_the_stopped_state() -> None:
    """A foul stops match 0 before tick 1: its transition closes there with the reward of
    the interval and gamma V(s_stop); the match then waits 40 ticks out of play (no
    decision, no ageing) and its traces are gone (no credit across the restart)."""
    fq = fql.FuzzyQ(n_joint_teammates=0, selection="qmax")
    fq.q[:] = 1.0
    credit = Credit(fq, 1, GAMMA, LAM, 1e-9, "replacing")
    d0, idx0 = _decide(fq, _states(1, 3))
    q0 = fq.q_value(d0, idx0)
    credit.open(d0, idx0, np.ones((1, 4), dtype=bool), np.zeros((1, 4, 24)), 0)
    d1, _ = _decide(fq, _states(1, 4))  # the state at the stoppage
    credit.reward(np.full((1, 4), 3.0))
    before = fq.q.copy()
    closed = credit.close(d1.value, np.array([False]), np.array([False]), LR)
    delta = LR * (3.0 + GAMMA * d1.value - q0)  # Eq 17 at the stoppage, (1, 4)
    assert closed.mask.all() and np.allclose(closed.reward, 3.0)
    f = d0.fired
    for n in range(f.row.size):
        agent, rule = int(f.row[n] % 4), int(f.rule[n])
        flat = (agent * 729 + rule) * 6 + int(idx0[n])
        assert fq.q.reshape(-1)[flat] - before.reshape(-1)[flat] == pytest.approx(
            delta[0, agent] * f.alpha[n], rel=1e-12)
    assert credit.traces.row.size == 0
    for _ in range(40):  # out of play: nothing open, nothing learned
        credit.reward(np.full((1, 4), 5.0))
        closed = credit.close(d1.value, np.array([False]), np.array([False]), LR)
        assert not closed.mask.any()
    assert np.count_nonzero(fq.q != before) == f.row.size


def test_goal_reward_alone_learns_to_shoot_where_shooting_scores() -> None:
    """A toy field: every match's agents see one state; if agent 0 shoots, a goal falls
    before its next tick (Eq 27's +10 to it, the episode ends, play restarts at once);
    any other action gives nothing and play goes on. With only the goal reward, Boltzmann
    exploration (Eq 14) and the q-max selection, agent 0's greedy action turns from clear
    (q starts 0.5 above the others there) to shoot, and only the q entries of the rules
    that state fires moved."""
    batch, shoot, clear = 8, 1, 5
    fq = fql.FuzzyQ(n_joint_teammates=0, selection="qmax")
    fq.q[:, :, clear - 1, :] = 0.5
    start = fq.q.copy()
    credit = Credit(fq, batch, 0.95, 0.7, 0.01, "replacing")
    s = np.tile(np.array([0.8, 0.2, 0.5, 0.6, 0.9, 0.7]), (batch, 4, 1))
    post = np.full((batch, 4, 6), 1.0 / 6.0)
    rng = np.random.default_rng(0)
    assert fq.decide(s[:1], post[:1], 1.0, None, greedy=True).actions[0, 0] == clear
    scored = np.zeros(batch, dtype=bool)
    goals = 0
    for t in range(300):
        d = fq.decide(s, post, 1.0, rng)
        r = np.zeros((batch, 4))
        r[:, 0] = np.where(scored, 10.0, 0.0)
        credit.reward(r)
        credit.close(d.value, scored, np.ones(batch, dtype=bool), 0.1)
        idx = fq.joint_indices(d)
        credit.open(d, idx, np.ones((batch, 4), dtype=bool), np.zeros((batch, 4, 24)), t)
        scored = d.actions[:, 0] == shoot
        goals += int(scored.sum())
    assert goals > 20
    greedy = fq.decide(s[:1], post[:1], 1.0, None, greedy=True)
    assert greedy.actions[0, 0] == shoot
    fired = set(greedy.fired.rule[greedy.fired.row == 0].tolist())
    assert set(np.flatnonzero(np.any(fq.q[0] != start[0], axis=(1, 2))).tolist()) <= fired


@pytest.mark.slow
def test_goals_only_trial_moves_q_and_reaches_the_pnn() -> None:
    """The issue-18 symptom as a regression test, in real matches: every reward weight 0
    but Eq 27's and q from 0, so every TD error is 0 until a goal pays (r + gamma V(s') -
    Q(s, a) = 0 + 0 - 0): q stays exactly 0 unless a goal's reward reaches it. After a
    trial with goals q has moved, and the PNN's class rewards (Eq 10) saw the goals'
    +-10 shares. Six minutes of play as 24 matches of 15 s (the simulator's cost per frame
    barely grows with the batch; at seed 3: 10 goals, max |q| 0.20; 12 x 30 s gave 7, 0.24)."""
    import engine_c
    from host_trainer.method.config import TrainConfig
    from host_trainer.training.rollout import Learner, run_trial

    cfg = TrainConfig(seed=3, matches=24, trial_seconds=15.0, decision_frames=6,
                      n_joint_teammates=0, selection="qmax", reward_tau=0.0,
                      reward_possession_ratio=0.0, reward_possession_change=0.0,
                      reward_right_action=0.0, workers=1)
    learner = Learner(cfg)
    assert not learner.fq.q.any()
    recorded: list[np.ndarray] = []
    record = learner.pnn.record_rewards

    def spy(actions: np.ndarray, rewards: np.ndarray) -> None:
        recorded.append(np.array(rewards))
        record(actions, rewards)

    learner.pnn.record_rewards = spy  # type: ignore[method-assign]
    stats = run_trial(learner, engine_c.Engine(), "tier1", [21, 22, 23], 0.1, 1.0,
                      np.random.default_rng(0))
    assert stats.goals_for + stats.goals_against > 0
    assert np.abs(learner.fq.q).max() > 1e-3  # goal credit reached q
    paid = np.concatenate(recorded)
    assert np.any(np.abs(paid) > 1.0)  # goals' shares of +-10 reached Eq 10's records
    assert np.all((paid == 0.0) | (np.abs(paid) > 0.5))  # nothing but goals pays
    assert stats.reward_sum == pytest.approx(float(paid.sum()))
