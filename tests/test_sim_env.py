"""The PettingZoo ParallelEnv wrapper: API conformance, layout, rewards, episode ends."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pettingzoo")

from pettingzoo.test import parallel_api_test  # noqa: E402

from sim import field  # noqa: E402
from sim.config import SimConfig  # noqa: E402
from sim.env import AGENTS, OBS_DIM, MiroSotParallelEnv, parallel_env  # noqa: E402
from sim.referee import Situation  # noqa: E402


def test_passes_the_pettingzoo_parallel_api_test() -> None:
    parallel_api_test(parallel_env(opponent="tier2", seconds=2.0), num_cycles=200)


def test_spaces_and_observation_layout() -> None:
    env = MiroSotParallelEnv(opponent="tier3", seconds=1.0, seed=4)
    obs, infos = env.reset(seed=4)
    assert env.agents == list(AGENTS) and set(infos) == set(AGENTS)
    frame = env._frames[0]
    for i, agent in enumerate(AGENTS, start=1):
        vector = obs[agent]
        assert vector.shape == (OBS_DIM,) and vector.dtype == np.float32
        assert env.observation_space(agent).contains(vector)
        np.testing.assert_allclose(vector[:4], frame.ours[0, i], atol=1e-3)  # own row first
        np.testing.assert_allclose(vector[4:7], frame.ball[0], atol=1e-3)
        np.testing.assert_allclose(vector[7:27].reshape(5, 4), frame.ours[0], atol=1e-3)
        np.testing.assert_allclose(vector[27:].reshape(5, 4), frame.theirs[0], atol=1e-3)
    space = env.action_space("player_1")
    assert space.shape == (2,) and space.high[0] == pytest.approx(SimConfig().wheel_speed_max_mm_s)


def test_same_seed_same_episode() -> None:
    def roll(seed: int) -> list[np.ndarray]:
        env = MiroSotParallelEnv(seconds=1.0)
        obs, _ = env.reset(seed=seed)
        out = [obs["player_2"]]
        rng = np.random.default_rng(0)
        while env.agents:
            actions = {a: rng.uniform(-1000, 1000, 2).astype(np.float32) for a in env.agents}
            obs, *_ = env.step(actions)
            out.append(obs["player_2"])
        return out

    first, second = roll(9), roll(9)
    assert len(first) == 61
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a, b)
    assert not all(np.array_equal(a, b) for a, b in zip(first, roll(10), strict=True))


def test_goal_difference_is_the_reward() -> None:
    env = MiroSotParallelEnv(opponent="still", seconds=5.0, seed=0)
    env.reset(seed=0)
    world = env.world
    world.situation[:] = int(Situation.PLAY)  # skip the kick-off positioning phase
    sign = world.team_sign(0)[0]
    # the ball rolling fast into the goal that team 0 attacks, just before the line
    world.ball_pos[0] = (sign * (field.HALF_LENGTH - 5.0), 0.0)
    world.ball_vel[0] = (sign * 2000.0, 0.0)
    rewards_seen = []
    for _ in range(10):
        _, rewards, *_ = env.step({})
        rewards_seen.append(rewards["player_1"])
        assert len(set(rewards.values())) == 1  # the same team reward for all four
        if rewards["player_1"]:
            break
    assert rewards_seen[-1] == 1.0 and sum(rewards_seen) == 1.0


def test_truncation_ends_the_episode_and_further_steps_are_refused() -> None:
    env = MiroSotParallelEnv(seconds=0.5)
    env.reset(seed=1)
    for k in range(30):
        _, _, terms, truncs, _ = env.step({a: np.zeros(2) for a in env.agents})
        assert not any(terms.values())
        assert all(truncs.values()) == (k == 29)
    assert env.agents == []
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})


def test_bad_actions_are_refused_or_made_safe() -> None:
    env = MiroSotParallelEnv(seconds=1.0)
    env.reset(seed=2)
    with pytest.raises(ValueError, match="2 wheel speeds"):
        env.step({"player_1": np.zeros(3)})
    env.step({"player_1": np.array([np.nan, np.inf]), "player_2": np.array([1e9, -1e9])})
    vmax = SimConfig().wheel_speed_max_mm_s
    assert np.all(np.abs(env.world.wheels) <= vmax + 1e-9)
    assert np.all(np.isfinite(env.world.robots))


def test_bad_construction_is_refused() -> None:
    with pytest.raises(ValueError, match="seconds"):
        MiroSotParallelEnv(seconds=0.0)
    with pytest.raises(ValueError, match="render_mode"):
        MiroSotParallelEnv(render_mode="human")
    with pytest.raises(ValueError, match="unknown team"):
        MiroSotParallelEnv(opponent="tier0")


def test_rgb_render_mode() -> None:
    env = MiroSotParallelEnv(seconds=1.0, render_mode="rgb_array")
    env.reset(seed=0)
    image = env.render()
    assert image is not None and image.ndim == 3 and image.shape[2] == 3
