"""Each equation of the trainer against a hand-computed case."""

from __future__ import annotations

import math

import numpy as np
import pytest

from host_trainer.method import fql
from host_trainer.method.assign import AssignWeights, assign_rewards, assignment_factors
from host_trainer.method.rewards import (
    IntervalTracker,
    RewardWeights,
    distance_reward,
    individual_reward,
    possession_change_reward,
    possession_ratio_reward,
    reward_terms,
    score_reward,
    team_reward,
)
from host_trainer.method.sharing import share_q, sharing_due
from host_trainer.method.success import OWNER_THEM, OWNER_US, EpisodeState, Evidence, on_target

MF = (np.full((6, 3), 0.25), np.full((6, 3), 2.0), np.tile([0.0, 0.5, 1.0], (6, 1)), 0.0)


def test_bell_membership_hand_values() -> None:
    # x = 0.25: |0.25-0|/0.25 = 1 -> 1/(1+1) = 0.5; M the same; B: u = 3 -> 1/(1+81)
    mu = fql.bell_memberships(np.full(6, 0.25), *MF[:3])
    assert mu[0] == pytest.approx([0.5, 0.5, 1 / 82])


def test_rule_strengths_product_and_normalisation() -> None:
    mu = np.zeros((6, 3))
    mu[:, 0] = 1.0
    mu[0] = [0.0, 0.25, 0.75]  # s1 splits over M and B, everything else is S
    bar = fql.rule_strengths(mu)
    # rule index t1*243: M -> 243, B -> 486; strengths 0.25 and 0.75 of total 1
    assert bar[243] == pytest.approx(0.25) and bar[486] == pytest.approx(0.75)
    assert bar.sum() == pytest.approx(1.0)
    mu2 = mu.copy()
    mu2[5] = [0.0, 0.0, 1.0]  # t6 = B -> +2
    assert fql.rule_strengths(mu2)[488] == pytest.approx(0.75)


def test_rule_strengths_all_pruned_falls_back_to_winner() -> None:
    mu = np.full((6, 3), 0.1)
    mu[2] = [0.1, 0.3, 0.2]
    bar = fql.rule_strengths(mu, prune=0.5)
    assert bar[27] == 1.0 and bar.sum() == 1.0  # t3 = M, first max elsewhere (S)


def test_eq12_13_marginalisation_hand_case() -> None:
    # one teammate: q(j, a, a2); P(a2) = [0.5, 0.5, 0, 0, 0, 0]
    q = np.zeros((729, 6, 6))
    q[0, 2, 0], q[0, 2, 1] = 4.0, 2.0
    w = fql.teammate_weights(np.array([[[0.5, 0.5, 0, 0, 0, 0]]]))
    qm = fql.marginal_q(q, w)
    assert qm[0, 0, 2] == pytest.approx(3.0)  # Eq 13: 0.5*4 + 0.5*2
    # two teammates: weights are products, teammate 1 most significant
    p = np.zeros((1, 2, 6))
    p[0, 0, 1], p[0, 0, 2], p[0, 1, 4] = 0.25, 0.75, 1.0
    w2 = fql.teammate_weights(p)
    assert w2[0, 1 * 6 + 4] == pytest.approx(0.25) and w2[0, 2 * 6 + 4] == pytest.approx(0.75)


def test_eq14_boltzmann_hand_case() -> None:
    p = fql.boltzmann(np.array([0.0, math.log(3.0), 0, 0, 0, 0]), 1.0)
    assert p[1] == pytest.approx(3 / 8) and p[0] == pytest.approx(1 / 8)
    assert fql.boltzmann(np.array([0.0, 2 * math.log(3.0)]), 2.0)[1] == pytest.approx(0.75)
    with pytest.raises(ValueError, match="temperature"):
        fql.boltzmann(np.zeros(6), 0.0)


def test_eq15_16_26_hand_case() -> None:
    bar = np.zeros(729)
    bar[3], bar[7] = 0.75, 0.25
    acts = np.ones(729)
    acts[3], acts[7] = 2.0, 4.0
    a_bar = fql.inferred_action(bar, acts)
    assert a_bar == pytest.approx(2.5)  # Eq 15: 0.75*2 + 0.25*4
    assert fql.nearest_action(np.array([2.5, 2.51, 0.2, 9.0]))[0] == 2  # tie to the lower
    assert list(fql.nearest_action(np.array([2.5, 2.51, 0.2, 9.0]))) == [2, 3, 1, 6]  # Eq 26
    qsel = np.zeros(729)
    qsel[3], qsel[7] = 2.0, -4.0
    assert fql.q_value(bar, qsel) == pytest.approx(0.5)  # Eq 16


def test_qmax_and_state_values() -> None:
    bar = np.zeros(729)
    bar[0], bar[1] = 0.5, 0.5
    qm = np.zeros((729, 6))
    qm[0] = [1, 3, 0, 0, 0, 0]
    qm[1] = [5, 0, 0, 0, 0, 0]
    assert fql.qmax_action(bar, qm) == 1  # aggregates 3 vs 1.5
    assert fql.state_value(bar, qm, None) == pytest.approx(0.5 * 3 + 0.5 * 5)  # Eq 1 max
    probs = np.zeros((729, 6))
    probs[:, 0] = 1.0
    assert fql.state_value(bar, qm, probs) == pytest.approx(0.5 * 1 + 0.5 * 5)  # Eq 2-3


def test_qmax_expected_value_is_the_selection_policys() -> None:
    """Eq 2-3 under q-max: the aggregate (3, 1.5, 0, 0, 0, 0) of the case above with
    Boltzmann at T = 1 over it; the value is the expectation of the aggregate under those
    probabilities, not the mean of each rule's best action (4.0 here)."""
    agg = np.array([3.0, 1.5, 0.0, 0.0, 0.0, 0.0])
    e = np.exp(agg)
    p = e / e.sum()
    assert fql.qmax_expected_value(agg, fql.boltzmann(agg, 1.0)) == pytest.approx(
        float((p * agg).sum()))
    assert float((p * agg).sum()) < 3.0 < 4.0
    # decide() reports that value for q-max with next_value 'expected'
    fq = fql.FuzzyQ(n_joint_teammates=0, selection="qmax")
    rng = np.random.default_rng(0)
    fq.q[:] = rng.normal(0.0, 2.0, size=fq.q.shape)
    s = rng.uniform(0.0, 1.0, size=(3, 4, 6))
    post = np.full((3, 4, 6), 1.0 / 6.0)
    d = fq.decide(s, post, 0.7, np.random.default_rng(1))
    agg_all = fql.aggregate_q(d.alpha_bar, fq.marginals(post))
    assert np.allclose(d.value, (fql.boltzmann(agg_all, 0.7) * agg_all).sum(axis=-1))


def test_eq17_td_delta_hand_case() -> None:
    assert fql.td_delta(np.array(1.0), 0.9, np.array(2.0), np.array(0.5), 0.1) == pytest.approx(
        0.1 * (1.0 + 1.8 - 0.5))


def _one_rule(rule: int, strength: float = 1.0, batch: int = 1,
              agent: int = 0) -> fql.Fired:
    """Every row fires rule 0 with strength 1 except `agent` of every match, which fires
    `rule` with `strength` (a row always fires something)."""
    bar = np.zeros((batch, 4, 729))
    bar[:, :, 0] = 1.0
    bar[:, agent, 0] = 0.0
    bar[:, agent, rule] = strength
    return fql.Fired.from_dense(bar)


def _idx(fired: fql.Fired, row_rule_to_idx: dict[tuple[int, int], int]) -> np.ndarray:
    return np.array([row_rule_to_idx.get((int(r), int(j)), 0)
                     for r, j in zip(fired.row, fired.rule, strict=True)], dtype=np.int64)


@pytest.mark.parametrize("kind", ["accumulating", "replacing"])
def test_eq18_19_traces_hand_case(kind: str) -> None:
    gamma, lam = 0.5, 0.8  # gamma*lambda = 0.4
    tr = fql.Traces(1, 6, gamma, lam, 1e-6, kind)
    q = np.zeros((4, 729, 6, 1))
    decided = np.array([[True, False, False, False]])
    fired = _one_rule(5, 0.5)
    idx = _idx(fired, {(0, 5): 2})
    tr.push(fired, idx, decided)  # decision 0: e(5, 2) = 0.5
    tr.push(fired, idx, decided)  # decision 1: same rule, same action again
    tr.apply(q, np.array([[1.0, 9.0, 9.0, 9.0]]))
    # the latest decision has age 0, the one before age 1
    expected = 0.5 + 0.4 * 0.5 if kind == "accumulating" else 0.5  # Eq 19 / replacing
    assert q[0, 5, 2, 0] == pytest.approx(expected)  # Eq 18: Delta Q * e
    assert np.count_nonzero(q) == 1  # agents that did not decide get nothing


def test_traces_lambda_zero_is_plain_eq18() -> None:
    tr = fql.Traces(1, 6, 0.9, 0.0, 0.01, "accumulating")
    assert tr.horizon == 1
    q = np.zeros((4, 729, 6, 1))
    fired = _one_rule(9, 0.3)
    tr.push(fired, np.ones(fired.row.size, dtype=np.int64), np.ones((1, 4), dtype=bool))
    delta = np.zeros((1, 4))
    delta[0, 0] = 2.0
    tr.apply(q, delta)
    assert q[0, 9, 1, 0] == pytest.approx(0.6)  # Delta Q * alpha_bar_j * 1
    assert np.count_nonzero(q) == 1


def test_traces_age_by_the_rows_own_decisions_only() -> None:
    """Match 0 decides at every tick, match 1 only at the first (then out of play for 30
    ticks): match 1's trace keeps its full weight and is not evicted by match 0's
    decisions, though 30 ticks exceed the horizon."""
    gamma, lam = 0.9, 0.5
    tr = fql.Traces(2, 6, gamma, lam, 0.05, "replacing")
    assert tr.horizon < 30
    fired = _one_rule(7, 0.5, batch=2)
    idx = _idx(fired, {(0, 7): 3, (4, 7): 3})
    both = np.array([[True] * 4, [True] * 4])
    only0 = np.array([[True] * 4, [False] * 4])
    tr.push(fired, idx, both)
    for _ in range(30):
        tr.push(fired, idx, only0)
    q = np.zeros((4, 729, 6, 1))
    delta = np.zeros((2, 4))
    delta[1, 0] = 1.0  # only match 1's agent 0 closes a transition
    tr.apply(q, delta)
    assert q[0, 7, 3, 0] == pytest.approx(0.5)  # age 0 in match 1: e = alpha_bar
    assert np.count_nonzero(q) == 1


def test_traces_end_clears_one_match_only() -> None:
    tr = fql.Traces(2, 6, 0.9, 0.5, 0.01, "accumulating")
    fired = _one_rule(7, 0.5, batch=2)
    idx = np.zeros(fired.row.size, dtype=np.int64)
    tr.push(fired, idx, np.ones((2, 4), dtype=bool))
    tr.end(np.array([True, False]))
    q = np.zeros((4, 729, 6, 1))
    tr.apply(q, np.ones((2, 4)))
    # match 0's traces are gone: only match 1's (mean over the one match taking part)
    assert q[0, 7, 0, 0] == pytest.approx(0.5)
    assert q[1, 0, 0, 0] == pytest.approx(1.0)


def test_eq18_batch_mean_not_sum() -> None:
    """Two matches whose agent 0 fired rule 7 with the same joint action: the entry moves
    by the mean of the two matches' updates; an entry eligible in one match only moves by
    that match's update, as with a batch of one."""
    tr = fql.Traces(2, 6, 0.9, 0.5, 0.01, "replacing")
    bar = np.zeros((2, 4, 729))
    bar[:, :, 0] = 1.0
    bar[:, 0, 0] = 0.0
    bar[0, 0, 7], bar[1, 0, 7] = 0.5, 0.25
    bar[1, 0, 8] = 0.75  # match 1 also fires rule 8
    fired = fql.Fired.from_dense(bar)
    tr.push(fired, np.zeros(fired.row.size, dtype=np.int64), np.ones((2, 4), dtype=bool))
    q = np.zeros((4, 729, 6, 1))
    delta = np.zeros((2, 4))
    delta[0, 0], delta[1, 0] = 2.0, -1.0
    tr.apply(q, delta)
    assert q[0, 7, 0, 0] == pytest.approx((0.5 * 2.0 + 0.25 * -1.0) / 2)
    assert q[0, 8, 0, 0] == pytest.approx(0.75 * -1.0)


def test_eq18_sequential_batch_step_hand_case() -> None:
    """batch_step 'sequential', the same two matches as above at lr 0.5: rule 7's entry
    moves by the trace-weighted mean TD error times 1 - (1 - lr e_0)(1 - lr e_1); rule 8,
    eligible in match 1 only, moves by exactly Eq 18 (lr err e), as with a batch of one."""
    lr = 0.5
    tr = fql.Traces(2, 6, 0.9, 0.5, 0.01, "replacing", batch_step="sequential")
    bar = np.zeros((2, 4, 729))
    bar[:, :, 0] = 1.0
    bar[:, 0, 0] = 0.0
    bar[0, 0, 7], bar[1, 0, 7] = 0.5, 0.25
    bar[1, 0, 8] = 0.75
    fired = fql.Fired.from_dense(bar)
    tr.push(fired, np.zeros(fired.row.size, dtype=np.int64), np.ones((2, 4), dtype=bool))
    q = np.zeros((4, 729, 6, 1))
    err = np.zeros((2, 4))
    err[0, 0], err[1, 0] = 4.0, -2.0  # TD errors; delta = lr * err
    tr.apply(q, lr * err, lr)
    mean_err = (0.5 * 4.0 + 0.25 * -2.0) / (0.5 + 0.25)
    assert q[0, 7, 0, 0] == pytest.approx((1 - (1 - lr * 0.5) * (1 - lr * 0.25)) * mean_err)
    assert q[0, 8, 0, 0] == pytest.approx(lr * -2.0 * 0.75)
    # agents 1-3 fired rule 0 at full strength in both matches with TD error 0: no move
    assert np.count_nonzero(q) == 2


def test_eq18_sequential_step_saturates_at_the_mean_target() -> None:
    """Many matches with the same TD error on one entry: the step tends to that error
    (1 - (1 - lr e)^n), never past it, where the mean step stays at lr e err."""
    n, lr, e, err = 400, 0.2, 0.5, 3.0
    steps = {}
    for how in fql.BATCH_STEPS:
        tr = fql.Traces(n, 6, 0.9, 0.0, 0.01, "replacing", batch_step=how)
        fired = _one_rule(11, e, batch=n)
        tr.push(fired, np.zeros(fired.row.size, dtype=np.int64), np.ones((n, 4), dtype=bool))
        q = np.zeros((4, 729, 6, 1))
        delta = np.zeros((n, 4))
        delta[:, 0] = lr * err
        tr.apply(q, delta, lr)
        steps[how] = q[0, 11, 0, 0]
    assert steps["mean"] == pytest.approx(lr * e * err)
    assert steps["sequential"] == pytest.approx((1 - (1 - lr * e) ** n) * err)
    assert lr * e * err < steps["sequential"] <= err


def test_eq18_sequential_step_needs_the_rate() -> None:
    tr = fql.Traces(1, 6, 0.9, 0.0, 0.01, "replacing", batch_step="sequential")
    fired = _one_rule(3, 0.5)
    tr.push(fired, np.zeros(fired.row.size, dtype=np.int64), np.ones((1, 4), dtype=bool))
    with pytest.raises(ValueError, match="needs lr"):
        tr.apply(np.zeros((4, 729, 6, 1)), np.ones((1, 4)))
    with pytest.raises(ValueError, match="batch step"):
        fql.Traces(1, 6, 0.9, 0.0, 0.01, "replacing", batch_step="sum")


def test_fuzzyq_joint_index_layout_matches_engine() -> None:
    f = fql.FuzzyQ(n_joint_teammates=2, memberships=MF)
    acts = np.array([[1, 2, 3, 4]])
    idx = f.actual_index(acts)
    # agent 0's first two mates are agents 1, 2 (actions 2, 3): (2-1)*6 + (3-1) = 8
    assert idx[0, 0] == 8 and idx[0, 3] == (1 - 1) * 6 + (2 - 1)


def test_fuzzyq_greedy_decision_follows_q() -> None:
    f = fql.FuzzyQ(n_joint_teammates=1, memberships=MF)
    s = np.zeros((1, 4, 6))
    post = np.full((1, 4, 6), 1 / 6)
    f.q[:, 0, 4, :] = 1.0  # rule 0 (all S) prefers clear; the other fired rules say shoot
    d = f.decide(s, post, 1.0, None, greedy=True)
    # Eq 15: alpha_bar_0 = 0.694 -> 0.694*5 + 0.306*1 = 3.78 -> Eq 26 gives 4
    assert d.alpha_bar[0, 0, 0] == pytest.approx(0.6942, abs=1e-4)
    assert np.allclose(d.fired.dense().reshape(1, 4, 729), f.strengths(s))
    assert (d.actions == 4).all()
    fq = fql.FuzzyQ(n_joint_teammates=1, selection="qmax", memberships=MF)
    fq.q[:] = f.q
    assert (fq.decide(s, post, 1.0, None, greedy=True).actions == 5).all()


def test_eq34_sharing() -> None:
    q = np.arange(8.0).reshape(4, 2)
    share_q(q)
    assert np.allclose(q, [[3.0, 4.0]] * 4)
    assert sharing_due(10, 5) and not sharing_due(11, 5) and not sharing_due(10, 0)


def _evidence(**kw: object) -> Evidence:
    b = 1
    base = dict(goals_for=np.zeros(b, int), goals_against=np.zeros(b, int),
                touched=np.zeros((b, 5), bool), opponent_touched=np.zeros((b, 5), bool),
                pass_from=np.zeros((b, 5), bool), owner_start=np.array([-1]),
                owner_end=np.array([-1]), last_ours_start=np.array([-1]),
                last_ours_end=np.array([-1]), ball_end=np.zeros((b, 2)),
                ball_vel_end=np.zeros((b, 2)), ours_end=np.zeros((b, 5, 2)),
                theirs_end=np.full((b, 5, 2), 500.0), possession_share_start=np.array([0.5]),
                possession_share_end=np.array([0.5]), mean_goal_distance_diff=np.zeros(b))
    base.update(kw)
    return Evidence(**base)  # type: ignore[arg-type]


def test_eq27_to_33_hand_case() -> None:
    w = RewardWeights()
    ev = _evidence(goals_for=np.array([1]), goals_against=np.array([0]),
                   mean_goal_distance_diff=np.array([500.0]),
                   possession_share_start=np.array([0.4]), possession_share_end=np.array([0.5]),
                   owner_start=np.array([OWNER_THEM]), owner_end=np.array([OWNER_US]),
                   last_ours_end=np.array([2]))
    assert score_reward(ev, w)[0] == 10.0  # Eq 27
    assert distance_reward(ev, w)[0] == pytest.approx(0.5)  # Eq 28: 0.001 * 500
    assert possession_ratio_reward(ev, w)[0] == 3.0  # Eq 29
    assert list(possession_change_reward(ev, w)[0]) == [0, 4, 0, 0]  # Eq 30, robot 2 = agent 1
    assert team_reward(ev, w)[0] == pytest.approx(13.5)  # Eq 32
    success = np.array([[True, False, False, False]])
    assert list(individual_reward(ev, success, w)[0]) == [2, 4, 0, 0]  # Eq 31, 33
    terms = reward_terms(ev, success, w)  # the metrics' per-term split, (5, B, 4)
    assert terms[:, 0].tolist() == [[10.0] * 4, [0.5] * 4, [3.0] * 4, [0, 4, 0, 0],
                                    [2, 0, 0, 0]]
    assert terms[:3, :, 0].sum(axis=0)[0] == team_reward(ev, w)[0]
    assert list(terms[3:, 0].sum(axis=0)) == list(individual_reward(ev, success, w)[0])
    lost = _evidence(owner_start=np.array([OWNER_US]), owner_end=np.array([OWNER_THEM]),
                     last_ours_start=np.array([4]))
    assert list(possession_change_reward(lost, w)[0]) == [0, 0, 0, -4]
    assert possession_ratio_reward(lost, w)[0] == -3.0  # unchanged ratio: "others"


def test_eq35_assignment_hand_case() -> None:
    w = AssignWeights()  # active 2 / helper 1, success +1, possession +1
    delta = assignment_factors(np.array([0]), np.array([[True, False, False, False]]),
                               np.array([[True, False, False, False]]), w)
    assert list(delta[0]) == [4.0, 1.0, 1.0, 1.0]
    r = assign_rewards(np.array([14.0]), np.array([[1.0, 0, 0, -1.0]]), delta)
    assert list(r[0]) == pytest.approx([8.0 + 1.0, 2.0, 2.0, 2.0 - 1.0])  # 14 * delta / 7
    with pytest.raises(ValueError, match="delta"):
        assign_rewards(np.array([1.0]), np.zeros((1, 4)), np.zeros((1, 4)))


def test_tracker_pass_possession_and_distance() -> None:
    t = IntervalTracker(1)
    touch = np.zeros((1, 2, 5), bool)
    touch[0, 0, 1] = True
    nothing = np.zeros(1, bool)
    live = np.ones(1, bool)
    ball = np.array([[0.0, 0.0]])
    t.update(np.zeros((1, 2), int), touch, nothing, ball, live)
    touch2 = np.zeros((1, 2, 5), bool)
    touch2[0, 0, 3] = True
    t.update(np.zeros((1, 2), int), touch2, nothing, np.array([[1100.0, 0.0]]), live)
    ev = t.take_evidence(ball, np.zeros((1, 2)), np.zeros((1, 5, 2)), np.zeros((1, 5, 2)))
    assert ev.pass_from[0, 1] and ev.pass_from.sum() == 1  # robot 1 -> robot 3
    assert ev.owner_end[0] == OWNER_US and ev.last_ours_end[0] == 3
    # frame 1: d_home - d_opp = 0; frame 2: 2200 - 0 -> mean 1100
    assert ev.mean_goal_distance_diff[0] == pytest.approx(1100.0)
    assert ev.possession_share_end[0] == 1.0


def test_success_criteria() -> None:
    ep = EpisodeState(1)
    ep.begin(np.array([[1, 5, 3, 4]]), np.ones((1, 4), bool), np.array([-300.0]),
             np.array([OWNER_THEM]))
    touched = np.zeros((1, 5), bool)
    touched[0, 1] = touched[0, 2] = True  # agents 0 (shoot), 1 (clear)
    ev = _evidence(touched=touched, ball_end=np.array([[100.0, 0.0]]),
                   ball_vel_end=np.array([[1000.0, 50.0]]), owner_end=np.array([OWNER_US]))
    ok = ep.judge(ev)
    assert list(ok[0]) == [True, True, False, False]  # intercept: agent 3 never touched
    assert not ep.judge(ev).any()  # an episode succeeds once
    assert on_target(np.array([[0.0, 0.0]]), np.array([[1000.0, 100.0]]))[0]
    assert not on_target(np.array([[0.0, 0.0]]), np.array([[1000.0, 300.0]]))[0]


def test_qmax_decide_with_held_actions() -> None:
    """Exploration hold (rollout.ExplorationHold): a held agent plays its held action and
    its state value is that action's aggregate q; the others draw (Eq 14) and get the
    Boltzmann expectation; the greedy q-max actions are reported for every agent."""
    fq = fql.FuzzyQ(n_joint_teammates=0, selection="qmax")
    rng = np.random.default_rng(2)
    fq.q[:] = rng.normal(0.0, 2.0, size=fq.q.shape)
    s = rng.uniform(0.0, 1.0, size=(5, 4, 6))
    post = np.full((5, 4, 6), 1.0 / 6.0)
    held = np.zeros((5, 4), dtype=np.int64)
    held[0, 1], held[3, 2], held[4, 0] = 6, 2, 3
    free = fq.decide(s, post, 0.7, np.random.default_rng(1))
    d = fq.decide(s, post, 0.7, np.random.default_rng(1), held=held)
    agg = fql.aggregate_q(d.alpha_bar, fq.marginals(post))
    forced = held > 0
    assert np.array_equal(d.actions[forced], held[forced])
    assert np.array_equal(d.actions[~forced], free.actions[~forced])  # same draws elsewhere
    fired_rules = d.alpha_bar[forced] > 0
    assert np.all((d.rule_actions[forced] == (held[forced] - 1)[:, None])[fired_rules])
    kept = np.take_along_axis(agg, (held - 1).clip(0)[..., None], axis=-1)[..., 0]
    assert np.allclose(d.value[forced], kept[forced])
    assert np.allclose(d.value[~forced], free.value[~forced])
    assert np.array_equal(d.greedy_actions, np.argmax(agg, axis=-1) + 1)
    eq26 = fql.FuzzyQ(n_joint_teammates=0, selection="eq26")
    with pytest.raises(ValueError, match="q-max"):
        eq26.decide(s, post, 0.7, np.random.default_rng(1), held=held)
