"""The advantage form of the update (TrainConfig.value_form = 'advantage'): hand cases of
its two halves, the invariants that make it safe to export, and a short run (resume
equality, the warm start, refusals)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from trainer_helpers import assert_parallel_refused, assert_resume_bit_identical

from host_trainer.checkpoint import load_checkpoint
from host_trainer.config import TrainConfig
from host_trainer.fql import N_RULES, FuzzyQ, Traces, apply_baseline, apply_latest
from host_trainer.rollout import Learner
from host_trainer.train import CHECKPOINT, run_training

TINY = dict(seed=3, matches=2, trials=4, trial_seconds=6.0, decision_frames=3,
            n_joint_teammates=1, selection="qmax", initial_policy="expert",
            initial_q=-1000.0, initial_expert_q=0.0, warm_start_trials=2,
            warm_start_margin=1.5, explore_hold=4, value_form="advantage", eval_period=2,
            checkpoint_period=1, sharing_period=2, pnn_relabel_period=2, workers=1)


def _alpha(rules: dict[int, float]) -> np.ndarray:
    a = np.zeros((1, 4, N_RULES))
    for j, w in rules.items():
        a[0, 0, j] = w
    return a


def test_baseline_half_by_hand() -> None:
    """v_j += delta * e_j (e = alpha_bar of the tick, decayed by gamma*lambda per tick) and
    every q(j, ., .) of agent 0 shifts by the same amount; A = q - v is untouched."""
    q = np.random.default_rng(0).normal(size=(4, N_RULES, 6, 6))
    v = np.zeros((4, N_RULES))
    a_before = q - v[:, :, None, None]
    tr = Traces(1, 1, 0.9, 0.5, 1e-6, "replacing")
    tr.push(_alpha({7: 0.25, 8: 0.75}), np.zeros((1, 4, N_RULES), dtype=np.int64),
            np.array([[True, False, False, False]]))
    tr.advance()
    tr.push(_alpha({8: 1.0}), np.zeros((1, 4, N_RULES), dtype=np.int64),
            np.array([[True, False, False, False]]))
    apply_baseline(q, v, tr, np.array([[2.0, 0, 0, 0]]))
    # rule 7: one tick old (0.9*0.5) x 0.25 x 2; rule 8: replaced by the newer firing, 1 x 2
    assert v[0, 7] == pytest.approx(0.45 * 0.25 * 2.0)
    assert v[0, 8] == pytest.approx(2.0)
    assert np.count_nonzero(v) == 2
    assert np.allclose(q - v[:, :, None, None], a_before)


def test_latest_half_by_hand() -> None:
    """q[i, j, l] += delta[b, i] * alpha_bar[b, i, j] at each fired rule's own joint index."""
    q = np.zeros((4, N_RULES, 6, 6))
    alpha = _alpha({3: 0.4, 10: 0.6})
    idx = np.zeros((1, 4, N_RULES), dtype=np.int64)
    idx[0, 0, 3], idx[0, 0, 10] = 2 * 6 + 5, 0 * 6 + 1  # own action 2, mate 5 / 0, mate 1
    apply_latest(q, alpha, idx, np.array([[-0.5, 0, 0, 0]]))
    assert q[0, 3, 2, 5] == pytest.approx(-0.2)
    assert q[0, 10, 0, 1] == pytest.approx(-0.3)
    assert np.count_nonzero(q) == 2


def test_baseline_shift_keeps_every_decision() -> None:
    """Adding any v_j to all of rule j's q leaves the greedy q-max action of every state
    unchanged (sum_j alpha_bar_j v_j is the same for all actions), so exporting q = v + A
    plays the A policy."""
    rng = np.random.default_rng(1)
    fq = FuzzyQ(1, selection="qmax")
    fq.q[:] = rng.normal(size=fq.q.shape)
    s = rng.uniform(0.0, 1.0, size=(200, 4, 6))
    post = rng.dirichlet(np.ones(6), size=(200, 4))
    before = fq.decide(s, post, 1.0, None, greedy=True).actions
    fq.q += rng.normal(scale=50.0, size=(4, N_RULES))[:, :, None, None]
    after = fq.decide(s, post, 1.0, None, greedy=True).actions
    # float rounding of a shifted sum may flip an exact near-tie; none in 800 random cases
    assert np.array_equal(before, after)


def test_warm_start_learns_only_v(tmp_path: Path) -> None:
    """During the warm start the expert consequents keep A = 0 (q = v) and the release
    puts every other action at v - margin; after it, A moves."""
    cfg = TrainConfig(**{**TINY, "trials": 2, "warm_start_trials": 2})
    run_training(cfg, tmp_path / "warm", progress=False)
    arrays, _ = load_checkpoint(tmp_path / "warm" / CHECKPOINT)
    learner = Learner(cfg)
    cons = learner.consequents
    v, q = arrays["v"], arrays["q"]
    assert np.count_nonzero(v) > 100  # the expert policy's state values were learned
    adv = q - v[:, :, None, None]
    rules = np.arange(N_RULES)
    assert np.allclose(adv[:, rules, cons - 1, :], 0.0)
    others = np.ones((4, N_RULES, 6), dtype=bool)
    others[:, rules, cons - 1] = False
    assert np.allclose(adv[others], -1.5)  # released at the end of trial 2
    cfg4 = TrainConfig(**TINY)
    run_training(cfg4, tmp_path / "learn", progress=False)
    arrays4, _ = load_checkpoint(tmp_path / "learn" / CHECKPOINT)
    adv4 = arrays4["q"] - arrays4["v"][:, :, None, None]
    assert not np.allclose(adv4[:, rules, cons - 1, :], 0.0)


def test_resume_is_bit_identical(tmp_path: Path) -> None:
    """Stopped inside the warm start and resumed: the same q, v and PNN as a straight run."""
    assert_resume_bit_identical(TrainConfig(**TINY), tmp_path, 1, "v")


def test_checkpoint_without_v_refused(tmp_path: Path) -> None:
    """A q-form checkpoint cannot be resumed as an advantage-form run (no rule values)."""
    from host_trainer.checkpoint import save_checkpoint
    from host_trainer.train import Trainer

    cfg = TrainConfig(**TINY)
    run_training(cfg, tmp_path / "r", progress=False, stop_after=1)
    arrays, meta = load_checkpoint(tmp_path / "r" / CHECKPOINT)
    del arrays["v"]
    save_checkpoint(tmp_path / "r" / CHECKPOINT, arrays, meta)
    with pytest.raises(ValueError, match="without its rule values"):
        Trainer(cfg, tmp_path / "r").load()


def test_refusals() -> None:
    with pytest.raises(ValueError, match="value_form"):
        TrainConfig(value_form="dueling")
    with pytest.raises(ValueError, match="workers = 1"):
        TrainConfig(value_form="advantage", workers=2)
    with pytest.raises(ValueError, match="workers = 1"):
        TrainConfig(value_form="advantage", workers=0)

    assert_parallel_refused(TrainConfig(**TINY), "one process only")
