"""BallFilters: the batch entry points fed the step's own ball estimate behave as the step.

A simulated match (noise, latency, 5 % ball drop-outs) is seen by one engine stepping
frame by frame and by the batch path (BallFilters, batch_features, batch_skill_commands
with the step's actions, wheel history and stuck state). Before session 5 the trainer
gave the batch path the true ball velocity and, on a drop-out frame, a ball at the centre:
a different game from the one the tables then play.
"""

from __future__ import annotations

import numpy as np
import pytest

import engine_c
from sim.config import SimConfig, VisionConfig
from sim.vision import VisionModel
from sim.world import World


def test_batch_path_with_ball_filters_plays_as_the_step() -> None:
    cfg = SimConfig()
    world = World(cfg, 1, 11)
    eyes = VisionModel(VisionConfig(), 1, 12)
    step_engine = engine_c.Engine()
    batch_engine = engine_c.Engine()
    filters = engine_c.BallFilters(batch_engine, 1)
    prev = np.zeros((1, 5, 2), dtype=np.int64)
    stuck = np.zeros((1, 5, 5), dtype=np.int32)
    dropouts = decisions = 0
    for f in range(900):
        frame, _ = eyes.observe(world)
        dropouts += int(frame.ball[0, 0] == 0)
        wheels = step_engine.step(frame.ball[0], frame.ours[0], frame.theirs[0],
                                  int(frame.game_state[0]))
        ball, ball_v = filters.update(frame.ball, f)
        actions = step_engine.last_actions[None]
        roles = step_engine._engine.roles
        if roles.decided and int(roles.last_decision) == f:  # the step decided this frame
            s = batch_engine.batch_features(ball, ball_v, frame.ours, frame.theirs)
            assert np.array_equal(s[0], step_engine.last_features), f
            decisions += 1
        batch_wheels = batch_engine.batch_skill_commands(
            ball, ball_v, frame.ours, frame.theirs, actions, frame.game_state, prev,
            stuck=stuck)
        assert np.array_equal(batch_wheels[0], wheels), f
        prev = batch_wheels.astype(np.int64)
        commands = np.stack((wheels[None].astype(np.float64), np.zeros((1, 5, 2))), axis=1)
        world.step(commands)
    assert dropouts > 20 and decisions > 50  # the drop-outs and decisions were exercised


def test_true_velocity_is_not_what_the_step_sees() -> None:
    """The defect this replaces: with the true velocity the batch features differ."""
    world = World(SimConfig(), 1, 5)
    eyes = VisionModel(VisionConfig(), 1, 6)
    e = engine_c.Engine()
    differ = decided = 0
    for f in range(300):
        frame, _ = eyes.observe(world)
        wheels = e.step(frame.ball[0], frame.ours[0], frame.theirs[0], int(frame.game_state[0]))
        roles = e._engine.roles
        if roles.decided and int(roles.last_decision) == f:
            true_v = world.ball_vel * world.team_sign(0)[:, None]
            s = e.batch_features(frame.ball, true_v, frame.ours, frame.theirs)
            differ += int(not np.array_equal(s[0], e.last_features))
            decided += 1
        world.step(np.stack((wheels[None].astype(np.float64), np.zeros((1, 5, 2))), axis=1))
    assert decided > 30 and differ > decided // 4, (differ, decided)


def test_ball_filters_refuse_bad_shapes() -> None:
    e = engine_c.Engine()
    with pytest.raises(ValueError, match="batch"):
        engine_c.BallFilters(e, 0)
    filters = engine_c.BallFilters(e, 2)
    with pytest.raises(ValueError, match="rows"):
        filters.update(np.zeros((3, 3)), 0)
    ball, v = filters.update(np.array([[1.0, 100.0, 50.0], [np.nan, 0.0, 0.0]]), 0)
    assert ball.tolist() == [[1.0, 100.0, 50.0], [0.0, 0.0, 0.0]] and not v.any()
    ball, v = filters.update(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]), 1)
    assert ball[0].tolist() == [1.0, 100.0, 50.0]  # a drop-out keeps the last sighting
