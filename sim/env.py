"""PettingZoo `ParallelEnv` for the four field players of team 0 against a scripted team.

Needs the `env` extra (pettingzoo, gymnasium); nothing else in `sim` imports
this module, so the simulator works without it.

- agents: `player_1` .. `player_4` (robots 1..4 of team 0); the keeper (robot 0)
  is driven by a scripted team (`keeper`, default tier3's keeper).
- observation, chosen by `observation=`:
  - `"features"` (default): `Box(0, 1, (6,))` float32, the agent's state
    variables s1..s6 (Eq 20-25) as the C engine computes them
    (`engine_c.Engine.batch_features`, the function the engine's step uses, with
    the τ constants of `tables`, default the packaged tables) from team 0's noisy
    vision frame, with the ball as the engine's step estimates it (the last sighting
    and the filtered velocity, `engine_c.BallFilters`) -- the same inputs the trainer
    gives it (host_trainer/training/rollout.py), so a policy sees here what it saw in training
    and what it will see on site. Order: s1 ball position, s2 ball direction of motion,
    s3 competition, s4 cooperation, s5 own position, s6 kick target. An agent that
    vision did not see this frame gets all zeros (the engine's rule).
  - `"poses"`: float32, `POSES_DIM` = 47, from team 0's noisy vision frame in its
    own field frame (own goal at -x): the agent's own row (seen, x, y, theta), the
    ball (seen, x, y), then all five teammates' rows and all five opponents' rows
    (seen, x, y, theta each). Unseen objects are all zeros. mm and radians.
- action: `Box(-v, v, (2,))`, the left and right wheel speeds in mm/s, v the
  config's wheel speed limit; values are clipped to the box, a missing agent
  or a non-finite value means zero.
- reward: the change of the goal difference this step (+1 for our goal, -1 for
  theirs), the same for all four agents.
- termination: the match is over (two halves); truncation: `seconds` of match
  time have been played.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

try:
    from gymnasium import spaces
    from pettingzoo import ParallelEnv
except ModuleNotFoundError as err:  # pragma: no cover - depends on the install
    raise ImportError(
        "sim.env needs the 'env' extra: pip install 'mirosot-masrl[env]' (pettingzoo, gymnasium)"
    ) from err

from engine_c import field
from sim.match import derive_seeds
from sim.opponents import make_team
from sim.team import Team

AGENTS = tuple(f"player_{i}" for i in range(1, 5))
POSES_DIM = 4 + 3 + 5 * 4 + 5 * 4
OBS_DIM = POSES_DIM  # the name the poses layout had before the features existed
FEATURES_DIM = 6
OBSERVATIONS = ("features", "poses")
POSITION_BOUND_X = field.HALF_LENGTH + field.GOAL_DEPTH + 100.0
POSITION_BOUND_Y = field.HALF_WIDTH + 100.0


def observation_bounds() -> tuple[np.ndarray, np.ndarray]:
    """Low and high bounds of the observation vector (see the module docstring)."""
    row = np.array([1.0, POSITION_BOUND_X, POSITION_BOUND_Y, np.pi])
    high = np.concatenate((row, row[:3], np.tile(row, 10))).astype(np.float32)
    low = -high
    low[0] = low[4] = 0.0
    low[7::4] = 0.0  # the seen flags of the ten robot rows
    return low, high


class MiroSotParallelEnv(ParallelEnv):
    """Four learning field players (team 0) against a scripted opponent (team 1), B = 1."""

    metadata = {"name": "mirosot_v0", "render_modes": ["rgb_array"], "is_parallelizable": True}

    def __init__(
        self,
        opponent: str | Team = "tier2",
        seconds: float = 60.0,
        keeper: str | Team = "tier3",
        config: Any = None,
        vision: Any = None,
        seed: int = 0,
        render_mode: str | None = None,
        observation: str = "features",
        tables: bytes | str | Path | None = None,
    ) -> None:
        from sim.config import SimConfig, VisionConfig
        from sim.drive import DriveLimits

        if not np.isfinite(seconds) or seconds <= 0:
            raise ValueError(f"seconds must be positive, got {seconds}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if observation not in OBSERVATIONS:
            raise ValueError(f"observation must be one of {OBSERVATIONS}, got {observation!r}")
        self.observation = observation
        self.engine: Any = None
        if observation == "features":
            from engine_c import Engine  # the C engine computes the features, as on site

            self.engine = Engine(tables)
        self.config = config or SimConfig()
        self.vision_config = vision or VisionConfig()
        limits = DriveLimits.from_config(self.config)
        self.opponent = make_team(opponent, limits, self.config.fps) if isinstance(
            opponent, str) else opponent
        self.keeper = make_team(keeper, limits, self.config.fps) if isinstance(
            keeper, str) else keeper
        self.max_frames = int(round(seconds * self.config.fps))
        self.render_mode = render_mode
        self.possible_agents = list(AGENTS)
        self.agents: list[str] = []
        self._next_seed = int(seed)
        if observation == "features":
            self._obs_space = spaces.Box(0.0, 1.0, shape=(FEATURES_DIM,), dtype=np.float32)
        else:
            low, high = observation_bounds()
            self._obs_space = spaces.Box(low, high, dtype=np.float32)
        v = float(self.config.wheel_speed_max_mm_s)
        self._act_space = spaces.Box(-v, v, shape=(2,), dtype=np.float32)
        self.world: Any = None

    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Box:
        return self._act_space

    def reset(
        self, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict]]:
        from sim.vision import VisionModel
        from sim.world import World

        if seed is None:
            seed = self._next_seed
        self._next_seed = int(seed) + 1
        world_seed, vision_seed, keeper_seed, opponent_seed = derive_seeds(int(seed))
        self.world = World(self.config, 1, world_seed)
        self.world.reset()
        self.eyes = VisionModel(self.vision_config, 1, vision_seed)
        self.keeper.reset(1, keeper_seed)
        self.opponent.reset(1, opponent_seed)
        self.frames = 0
        self.agents = list(self.possible_agents)
        self._frames = self.eyes.observe(self.world)
        if self.engine is not None:
            from engine_c import BallFilters

            self._balls = BallFilters(self.engine, 1)
        self._see_ball()
        return self._observations(), {agent: {} for agent in self.agents}

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        if not self.agents:
            raise RuntimeError("step() called on a finished episode; call reset() first")
        frame0, frame1 = self._frames
        ours = np.zeros((1, 5, 2))
        ours[:, 0] = self.keeper.act(frame0)[:, 0]
        for i, agent in enumerate(AGENTS, start=1):
            action = np.asarray(actions.get(agent, np.zeros(2)), dtype=np.float64).reshape(-1)
            if action.shape != (2,):
                raise ValueError(f"action of {agent} must have 2 wheel speeds, got {action.shape}")
            action = np.where(np.isfinite(action), action, 0.0)
            ours[0, i] = np.clip(action, self._act_space.low, self._act_space.high)
        commands = np.stack((ours, self.opponent.act(frame1)), axis=1)
        info = self.world.step(commands)
        self.frames += 1
        goals = np.asarray(info.goals)[0]
        reward = float(goals[0] - goals[1])
        self._frames = self.eyes.observe(self.world)
        self._see_ball()
        finished = bool(np.asarray(self.world.finished)[0])
        truncated = self.frames >= self.max_frames and not finished
        observations = self._observations()
        score = [int(v) for v in self.world.score[0]]
        step_info = {"score": score, "time_s": float(self.world.time_s[0])}
        rewards = {agent: reward for agent in self.agents}
        terminations = {agent: finished for agent in self.agents}
        truncations = {agent: truncated for agent in self.agents}
        infos = {agent: dict(step_info) for agent in self.agents}
        if finished or truncated:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def _observations(self) -> dict[str, np.ndarray]:
        if self.observation == "features":
            return self._feature_observations()
        return self._pose_observations()

    def _see_ball(self) -> None:
        """One step of the engine's ball filter on the new vision frame (frame counter =
        frames played, as an engine reset at kick-off counts)."""
        if self.engine is not None:
            self._seen_ball = self._balls.update(self._frames[0].ball, self.frames)

    def features(self) -> np.ndarray:
        """(4, 6) float64 s1..s6 of players 1..4 on the current vision frame (Eq 20-25)."""
        frame = self._frames[0]
        return self.engine.batch_features(*self._seen_ball, frame.ours, frame.theirs)[0]

    def _feature_observations(self) -> dict[str, np.ndarray]:
        s = np.clip(self.features(), 0.0, 1.0).astype(np.float32)  # the engine keeps s in [0,1]
        return {agent: s[i].copy() for i, agent in enumerate(AGENTS)}

    def _pose_observations(self) -> dict[str, np.ndarray]:
        frame = self._frames[0]
        ball = np.asarray(frame.ball, dtype=np.float64)[0]
        ours = np.asarray(frame.ours, dtype=np.float64)[0].copy()
        theirs = np.asarray(frame.theirs, dtype=np.float64)[0].copy()
        for rows in (ours, theirs):
            rows[:, 3] = (rows[:, 3] + np.pi) % (2.0 * np.pi) - np.pi
        low, high = self._obs_space.low, self._obs_space.high
        shared = np.concatenate((ball, ours.reshape(-1), theirs.reshape(-1)))
        out = {}
        for i, agent in enumerate(AGENTS, start=1):
            vector = np.concatenate((ours[i], shared)).astype(np.float32)
            out[agent] = np.clip(vector, low, high)
        return out

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array" or self.world is None:
            return None
        from sim.render import render_rgb

        return render_rgb(self.world.robots[0], self.world.ball_pos[0])

    def close(self) -> None:
        self.world = None


def parallel_env(**kwargs: Any) -> MiroSotParallelEnv:
    """PettingZoo-style constructor."""
    return MiroSotParallelEnv(**kwargs)
