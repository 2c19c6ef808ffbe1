"""A tiny training run: deterministic for a seed, learns something, writes its metrics."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from host_trainer.method.config import TrainConfig
from host_trainer.method.rewards import TERM_NAMES
from host_trainer.training.run import run_training

TINY = dict(seed=2, matches=2, trials=2, trial_seconds=4.0, n_joint_teammates=1,
            eval_period=1, pnn_add_threshold=-100.0,
            workers=1)  # the single-process path; tests/test_trainer_parallel.py covers W > 1


@pytest.mark.slow
def test_tiny_run_is_deterministic_and_learns(tmp_path: Path) -> None:
    cfg = TrainConfig(**TINY)
    a = run_training(cfg, tmp_path / "a", progress=False)
    b = run_training(cfg, tmp_path / "b", progress=False)
    assert np.array_equal(a.learner.fq.q, b.learner.fq.q)
    assert np.array_equal(a.learner.pnn.samples, b.learner.pnn.samples)
    assert np.any(a.learner.fq.q != 0.0)  # TD updates happened
    assert a.learner.pnn.n.sum() > 0  # samples were stored
    c = run_training(TrainConfig(**{**TINY, "seed": 3}), tmp_path / "c", progress=False)
    assert not np.array_equal(a.learner.fq.q, c.learner.fq.q)
    rows = json.loads((tmp_path / "a" / "metrics.json").read_text())
    assert [r["trial"] for r in rows] == [1, 2]
    assert rows[0]["decisions"] > 0 and 0.0 <= rows[0]["possession"] <= 1.0
    # per-term rewards per decision: Eq 29 is +-3 per decision interval; Eq 31 pays only
    # +2, and this run pays it (0.025 per decision): positive, where 0 would mean unpaid
    assert 0.0 < abs(rows[0]["reward_eq29_possession_ratio"]) <= 3.0
    assert rows[0]["reward_eq31_right_action"] > 0.0
    assert all(np.isfinite(rows[0][f"reward_{n}"]) for n in TERM_NAMES)
    with open(tmp_path / "a" / "metrics.csv", newline="") as fh:
        assert len(list(csv.DictReader(fh))) == 2


def test_sharing_makes_tables_equal(tmp_path: Path) -> None:
    cfg = TrainConfig(**{**TINY, "trials": 1, "sharing_period": 1})
    t = run_training(cfg, tmp_path, progress=False)
    q = t.learner.fq.q
    assert all(np.array_equal(q[0], q[i]) for i in range(1, 4))


def test_cli_train(tmp_path: Path) -> None:
    from mirosot.cli import main

    toml = tmp_path / "c.toml"
    toml.write_text("seed = 1\nmatches = 1\ntrials = 1\ntrial_seconds = 3.5\n"
                    "n_joint_teammates = 0\n")
    assert main(["train", "--config", str(toml), "--out", str(tmp_path / "r"),
                 "--no-progress"]) == 0
    assert (tmp_path / "r" / "checkpoint.npz").exists()
    assert main(["train", "--config", str(toml), "--out", str(tmp_path / "r"),
                 "--no-progress"]) == 2  # existing run without --resume
    bad = tmp_path / "bad.toml"
    bad.write_text("matches = 0\n")
    assert main(["train", "--config", str(bad), "--out", str(tmp_path / "x")]) == 2


def test_pnn_offered_tick_rule() -> None:
    from host_trainer.training.rollout import pnn_offered

    closing = np.array([[True, True, True, True], [True, False, True, True]])
    ticks = np.array([[0, 0, 0, 0], [7, 7, 4, 4]])
    assert np.array_equal(pnn_offered(closing, ticks, 1), closing)
    # (tick + agent) % 3 == 0: match 0 agent 0 (0+0), agent 3 (0+3); match 1 agent 2 (4+2)
    expect = np.array([[True, False, False, True], [False, False, True, False]])
    assert np.array_equal(pnn_offered(closing, ticks, 3), expect)


def _stride_run(stride: int) -> tuple[list[np.ndarray], np.ndarray, np.ndarray, int]:
    """One short trial (the first ~3 s are the kick-off; no teammates in the joint action:
    the PNN's samples do not change the decisions, so runs of different strides play the
    same decisions). Returns the joint states of every decision tick, the stored samples
    and their agents in storing order, and the trial's decision count."""
    import engine_c
    from host_trainer.training.rollout import Learner, run_trial

    cfg = TrainConfig(seed=4, matches=2, trial_seconds=6.0, decision_frames=3,
                      n_joint_teammates=0, pnn_add_threshold=-100.0, pnn_add_stride=stride,
                      workers=1)
    learner = Learner(cfg)
    per_tick: list[np.ndarray] = []
    posteriors = learner.posteriors

    def recording(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, post = posteriors(s)
        per_tick.append(x.copy())
        return x, post

    learner.posteriors = recording  # type: ignore[method-assign]
    stored: list[tuple[np.ndarray, np.ndarray]] = []
    add = learner.pnn.add

    def recording_add(x: np.ndarray, actions: np.ndarray, agents: np.ndarray,
                      rewards: np.ndarray, threshold: float) -> int:
        stored.append((np.array(x), np.array(agents)))
        return add(x, actions, agents, rewards, threshold)

    learner.pnn.add = recording_add  # type: ignore[method-assign]
    st = run_trial(learner, engine_c.Engine(), "tier1", [11, 12, 13], 0.05, 1.0,
                   np.random.default_rng(5))
    xs = np.concatenate([p[0] for p in stored])
    agents = np.concatenate([p[1] for p in stored])
    assert st.pnn_added == len(xs) == learner.pnn.next_serial
    return per_tick, xs, agents, st.decisions


def test_pnn_add_stride_stores_every_sth_decision_tick() -> None:
    ticks1, x1, a1, dec1 = _stride_run(1)
    ticks3, x3, a3, dec3 = _stride_run(3)
    assert dec1 == dec3 and all(np.array_equal(p, q) for p, q in zip(ticks1, ticks3,
                                                                     strict=True))
    assert len(x1) == dec1  # stride 1, threshold below every reward: every decision
    # the decision tick of each stored sample: the tick whose joint state it is (x_prev)
    where = {}
    for t, xt in enumerate(ticks1):
        for m in range(xt.shape[0]):
            for a in range(4):
                where.setdefault(xt[m, a].tobytes(), []).append((t, a))
    tick_of = []
    for x, a in zip(x1, a1, strict=True):
        hits = [t for t, agent in where[x.tobytes()] if agent == a]
        assert len(hits) == 1
        tick_of.append(hits[0])
    keep = (np.array(tick_of) + a1) % 3 == 0
    assert np.array_equal(x3, x1[keep]) and np.array_equal(a3, a1[keep])
    assert abs(len(x3) - len(x1) / 3) <= 0.05 * len(x1)
    assert not np.array_equal(keep, (np.array(tick_of) + 1 + a1) % 3 == 0)  # not the closing tick


@pytest.mark.parametrize("bad", [0, -1, 10001, 2.0, True])
def test_pnn_add_stride_validation(bad: object) -> None:
    with pytest.raises(ValueError, match="TrainConfig.pnn_add_stride"):
        TrainConfig(pnn_add_stride=bad)  # type: ignore[arg-type]
    assert TrainConfig(pnn_add_stride=10000).pnn_add_stride == 10000


def test_exploration_hold_hand_sequence() -> None:
    """One match, agents 0-1: agent 0 explores (draw 3, greedy 1) and keeps 3 for 3 ticks
    in all; a greedy draw starts nothing; out of play ends a hold; length 1 = no holds."""
    from host_trainer.training.rollout import ExplorationHold

    h = ExplorationHold(1, 3)
    on = np.ones((1, 4), dtype=bool)
    greedy = np.array([[1, 2, 1, 1]])
    assert not h.forced().any()
    h.update(np.array([[3, 2, 1, 1]]), greedy, on)  # agent 0 explores, the rest greedy
    assert h.forced().tolist() == [[3, 0, 0, 0]]
    h.update(np.array([[3, 2, 1, 1]]), greedy, on)  # held tick 2 of 3
    assert h.forced().tolist() == [[3, 0, 0, 0]]
    h.update(np.array([[3, 2, 1, 1]]), greedy, on)  # held tick 3 of 3: released
    assert h.forced().tolist() == [[0, 0, 0, 0]]
    h.update(np.array([[5, 4, 1, 1]]), greedy, on)  # two new explorations
    assert h.forced().tolist() == [[5, 4, 0, 0]]
    h.update(np.array([[5, 4, 1, 1]]), greedy, np.zeros((1, 4), dtype=bool))  # play stops
    assert h.forced().tolist() == [[0, 0, 0, 0]]
    one = ExplorationHold(1, 1)
    one.update(np.array([[3, 2, 1, 1]]), greedy, on)
    assert one.forced() is None


def test_exploration_hold_in_a_trial() -> None:
    """A short q-max trial with explore_hold 4: every exploratory draw is played on the
    next 3 decision ticks as well, and the trial is deterministic."""
    import engine_c
    from host_trainer.training.rollout import ExplorationHold, Learner, run_trial

    cfg = TrainConfig(seed=1, matches=2, trial_seconds=6.0, decision_frames=3,
                      n_joint_teammates=0, selection="qmax", explore_hold=4, workers=1)

    def play() -> tuple[list[tuple[np.ndarray, ...]], np.ndarray]:
        learner = Learner(cfg)
        learner.fq.q[:] = np.random.default_rng(0).normal(0.0, 0.3, learner.fq.q.shape)
        seen: list[tuple[np.ndarray, ...]] = []
        original = ExplorationHold.update

        def spy(self: ExplorationHold, actions: np.ndarray, greedy: np.ndarray | None,
                decided: np.ndarray, probed: np.ndarray | None = None) -> None:
            assert greedy is not None
            assert probed is None or not probed.any()  # probe_rate 0: no probes
            seen.append((actions.copy(), greedy.copy(), decided.copy(), self.left.copy(),
                         self.action.copy()))
            original(self, actions, greedy, decided, probed)

        ExplorationHold.update = spy  # type: ignore[method-assign]
        try:
            run_trial(learner, engine_c.Engine(), "tier1", [3, 4, 5], 0.05, 1.0,
                      np.random.default_rng(6))
        finally:
            ExplorationHold.update = original  # type: ignore[method-assign]
        return seen, learner.fq.q.copy()

    seen, q = play()
    starts = held_ticks = 0
    for t, (actions, greedy, decided, left, action) in enumerate(seen):
        running = (left > 0) & decided
        assert np.array_equal(actions[running], action[running])  # the hold is played
        held_ticks += int(running.sum())
        new = decided & (left == 0) & (actions != greedy)
        starts += int(new.sum())
        for m, a in zip(*np.nonzero(new), strict=True):
            follow = [s for s in seen[t + 1: t + 4] if s[2][m, a]]
            if len(follow) == 3:  # still in play for the next 3 ticks
                assert all(s[0][m, a] == actions[m, a] for s in follow)
    assert starts > 5 and held_ticks > 2 * starts
    seen2, q2 = play()
    assert np.array_equal(q, q2) and len(seen) == len(seen2)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"explore_hold": 0}, "TrainConfig.explore_hold"),
    ({"explore_hold": 5, "selection": "eq26"}, "TrainConfig.explore_hold"),
])
def test_explore_hold_validation(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        TrainConfig(**kwargs)
