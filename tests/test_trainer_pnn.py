"""The PNN action-prediction element (Eq 4-10) against hand-computed cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from engine_c.golden import pnn as golden_pnn
from host_trainer.method.pnn import PNN, joint_states, loss_from_reward, states_from_joint


def test_joint_state_layout_matches_engine() -> None:
    s_all = np.arange(24.0).reshape(4, 6)
    x = joint_states(s_all[None])[0]
    for i in range(4):
        assert list(x[i]) == golden_pnn.pnn_joint_state(list(s_all.reshape(-1)), i)
    back = states_from_joint(x, np.arange(4))
    assert np.array_equal(back, np.broadcast_to(s_all, (4, 4, 6)))


def test_eq4_to_9_hand_case() -> None:
    p = PNN(sigma=0.5, max_per_class=4)
    a = np.zeros(24)
    b = np.zeros(24)
    b[0] = 1.0
    p.add(np.stack([a, b]), np.array([1, 2]), np.array([0, 0]), np.array([5.0, 5.0]), 2.0)
    p.count_actions(np.array([1, 1, 1, 2]))  # v = 4: h = [0.75, 0.25, 0...]  (Eq 9)
    assert p.priors()[:2] == pytest.approx([0.75, 0.25])
    f = p.densities(a[None])[0]
    assert f[0] == pytest.approx(1.0)  # Eq 4: distance 0
    assert f[1] == pytest.approx(math.exp(-1.0 / (2 * 0.25)))  # |a-b|^2 = 1
    post = p.posteriors(a[None])[0]
    e = math.exp(-2.0)
    assert post[0] == pytest.approx(0.75 / (0.75 + 0.25 * e))  # Eq 8 with l = 1
    assert post.sum() == pytest.approx(1.0)


def test_eq10_losses() -> None:
    r = np.array([2.0, -4.0, 0.0, 1e9, -1e-9])
    assert list(loss_from_reward(r, 0.5, 2.0)) == pytest.approx([1.0, 0.5, 1.0, 1024.0, 1024.0])
    p = PNN(lambda1=1.0, lambda2=3.0, loss_rate=0.5)
    p.record_rewards(np.array([1, 1, 2]), np.array([2.0, 4.0, -1.0]))
    p.record_rewards(np.array([1]), np.array([1.0]))
    # class 1: mean 3 then 3 + 0.5 (1 - 3) = 2; class 2: -1 -> 3 / 1; others neutral
    assert list(p.losses()) == pytest.approx([2.0, 3.0, 1.0, 1.0, 1.0, 1.0])


def test_eq10_loss_bounds() -> None:
    """A class mean reward near 0 gives Eq 10 ~0 (from above) or ~inf (from below); the
    configured bounds hold it, and the config's bounds reach the PNN the run builds."""
    from host_trainer.method.config import TrainConfig

    r = np.array([0.007, -0.01, 3.0, 0.9, -20.0])
    assert list(loss_from_reward(r, 1.0, 0.1, 0.5, 2.0)) == pytest.approx(
        [0.5, 2.0, 2.0, 0.9, 0.5])
    p = PNN.from_config(TrainConfig(pnn_lambda2=0.1, pnn_loss_min=0.5, pnn_loss_max=2.0))
    p.record_rewards(np.array([1, 6, 3]), np.array([-0.01, 0.007, 1.5]))
    assert list(p.losses()) == pytest.approx([2.0, 1.0, 1.5, 1.0, 1.0, 0.5])
    with pytest.raises(ValueError, match="loss bounds"):
        PNN(loss_min=3.0, loss_max=2.0)


def test_empty_network_predicts_priors_or_uniform() -> None:
    p = PNN()
    assert p.posteriors(np.zeros((1, 24)))[0] == pytest.approx([1 / 6] * 6)
    p.count_actions(np.array([3, 3, 0, 9]))  # 0 and 9 are not actions: ignored
    assert list(p.posteriors(np.zeros((1, 24)))[0]) == [0, 0, 1, 0, 0, 0]


def test_threshold_fifo_replacement_and_counts() -> None:
    p = PNN(max_per_class=2)
    x = np.eye(24)[:4]
    stored = p.add(x, np.array([1, 1, 1, 4]), np.zeros(4, int), np.array([3, 3, 3, 0.5]), 2.0)
    assert stored == 3 and list(p.n) == [2, 0, 0, 0, 0, 0]  # the low reward is not stored
    kept = {int(np.argmax(r)) for r in p.stored()[0]}
    assert kept == {1, 2}  # the oldest (row 0) was replaced


def test_relabel_moves_to_preferred_class() -> None:
    p = PNN(max_per_class=3)
    x = np.eye(24)[:3]
    p.add(x, np.array([1, 1, 2]), np.array([0, 1, 2]), np.full(3, 9.0), 0.0)
    moved = p.relabel(lambda xs, agents: np.where(agents == 1, 6, np.where(agents == 0, 1, 2)))
    assert moved == 1 and list(p.n) == [1, 1, 0, 0, 0, 1]
    assert np.argmax(p.stored()[5][0]) == 1 and p.sample_agent[5, 0] == 1


def test_accuracy_tracking() -> None:
    p = PNN()
    p.track(np.array([1, 2, 3, 4]), np.array([1, 2, 0, 5]))  # 0 = no decision: not counted
    assert p.take_accuracy() == pytest.approx(2 / 3)
    assert math.isnan(p.take_accuracy())


def test_bad_parameters_refused() -> None:
    with pytest.raises(ValueError, match="sigma"):
        PNN(sigma=0.0)
    with pytest.raises(ValueError, match="max_per_class"):
        PNN(max_per_class=65)
