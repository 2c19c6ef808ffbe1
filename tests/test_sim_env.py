"""The PettingZoo ParallelEnv wrapper: API conformance of both observation kinds, their
layouts (features = the C engine's s1..s6 on the same frame), rewards, episode ends."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pettingzoo")

from pettingzoo.test import parallel_api_test  # noqa: E402

from engine_c import field  # noqa: E402
from sim.config import SimConfig  # noqa: E402
from sim.env import (  # noqa: E402
    AGENTS,
    FEATURES_DIM,
    POSES_DIM,
    MiroSotParallelEnv,
    parallel_env,
)
from sim.referee import Situation  # noqa: E402


@pytest.mark.parametrize("observation", ["features", "poses"])
def test_passes_the_pettingzoo_parallel_api_test(observation: str) -> None:
    parallel_api_test(parallel_env(opponent="tier2", seconds=2.0, observation=observation),
                      num_cycles=200)


def test_features_are_the_default_and_a_unit_box() -> None:
    env = MiroSotParallelEnv(seconds=1.0)
    space = env.observation_space("player_3")
    assert env.observation == "features"
    assert space.shape == (FEATURES_DIM,) and space.dtype == np.float32
    assert np.all(space.low == 0.0) and np.all(space.high == 1.0)


def _random_actions(env: MiroSotParallelEnv, rng: np.random.Generator) -> dict:
    return {a: rng.uniform(-2000, 2000, 2).astype(np.float32) for a in env.agents}


def test_features_equal_the_engines_batch_features_on_the_same_frame() -> None:
    from engine_c import BallFilters, Engine

    engine = Engine()  # a separate engine: the env's answers must not depend on its own
    balls = BallFilters(engine, 1)  # the step's ball estimate from the same frames
    env = MiroSotParallelEnv(opponent="tier4", seconds=3.0, seed=5)
    obs, _ = env.reset(seed=5)
    rng = np.random.default_rng(5)
    seen_values = []
    unseen_players = 0
    while True:
        frame = env._frames[0]
        s = engine.batch_features(*balls.update(frame.ball, env.frames), frame.ours,
                                  frame.theirs)[0]
        assert np.all((s >= 0.0) & (s <= 1.0))  # the engine's own range, not the env's clip
        for i, agent in enumerate(AGENTS):
            assert obs[agent].dtype == np.float32
            assert env.observation_space(agent).contains(obs[agent])
            np.testing.assert_array_equal(obs[agent], s[i].astype(np.float32))
            if frame.ours[0, i + 1, 0] == 0:
                unseen_players += 1
                assert not obs[agent].any()  # an unseen player gets s = 0
        seen_values.append(s)
        if not env.agents:
            break
        obs, *_ = env.step(_random_actions(env, rng))
    values = np.stack(seen_values)
    assert values.shape == (181, 4, 6)
    # a frozen or constant observation would pass the equality above without meaning much
    assert all(np.ptp(values[:, :, k]) > 0.01 for k in range(5)), np.ptp(values, axis=(0, 1))


def test_features_see_the_ball_velocity_in_team_zeros_frame() -> None:
    # s2 (Eq 21) is about the ball's direction of motion, as the engine's ball filter sees it
    # over a few vision frames: rolling toward the opponent goal must give a smaller s2 than
    # rolling toward our own goal, in either half
    from sim.referee import Situation

    for half in (0, 1):
        s2 = []
        for vx in (1500.0, -1500.0):  # toward the opponent goal, then toward ours
            env = MiroSotParallelEnv(opponent="still", keeper="still", seconds=1.0, seed=0)
            env.reset(seed=0)
            env.world.half[:] = half
            env.world.situation[:] = int(Situation.PLAY)  # the kick-off would hold the ball
            env.world.referee.restart_clocks(env.world.ball_pos, np.ones(1, dtype=bool))
            sign = env.world.team_sign(0)[0]
            env.world.ball_vel[0] = (sign * vx, 0.0)
            for _ in range(8):
                env.step({})
            s2.append(env.features()[:, 1])
        assert np.all(s2[0] < s2[1]), (half, s2)


def test_bad_observation_kind_is_refused() -> None:
    with pytest.raises(ValueError, match="observation must be one of"):
        MiroSotParallelEnv(observation="pixels")


def test_bad_tables_are_refused_with_a_clear_error() -> None:
    from engine_c import TableError

    with pytest.raises(TableError):
        MiroSotParallelEnv(tables=b"not a table")


def test_spaces_and_observation_layout_of_poses() -> None:
    env = MiroSotParallelEnv(opponent="tier3", seconds=1.0, seed=4, observation="poses")
    obs, infos = env.reset(seed=4)
    assert env.agents == list(AGENTS) and set(infos) == set(AGENTS)
    frame = env._frames[0]
    for i, agent in enumerate(AGENTS, start=1):
        vector = obs[agent]
        assert vector.shape == (POSES_DIM,) and vector.dtype == np.float32
        assert env.observation_space(agent).contains(vector)
        np.testing.assert_allclose(vector[:4], frame.ours[0, i], atol=1e-3)  # own row first
        np.testing.assert_allclose(vector[4:7], frame.ball[0], atol=1e-3)
        np.testing.assert_allclose(vector[7:27].reshape(5, 4), frame.ours[0], atol=1e-3)
        np.testing.assert_allclose(vector[27:].reshape(5, 4), frame.theirs[0], atol=1e-3)
    space = env.action_space("player_1")
    assert space.shape == (2,) and space.high[0] == pytest.approx(SimConfig().wheel_speed_max_mm_s)


@pytest.mark.parametrize("observation", ["features", "poses"])
def test_same_seed_same_episode(observation: str) -> None:
    def roll(seed: int) -> list[np.ndarray]:
        env = MiroSotParallelEnv(seconds=1.0, observation=observation)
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
