"""Set plays in the simulator: from scrambled poses, the engine drives our five robots to a
legal placement (sim.referee's rules) for every referee situation, for either team, within
the positioning phase; stop gives zero wheels at once; play resumes after the situation."""

from __future__ import annotations

import numpy as np
import pytest

import engine_c
from sim.physics import robot_pair_overlaps, robots_clear_of_walls
from sim.referee import Situation, robot_legality
from sim.world import World

SITUATIONS = [Situation.KICKOFF, Situation.PENALTY, Situation.FREE_KICK, Situation.FREE_BALL,
              Situation.GOAL_KICK]
BATCH = 4


def _scramble(world: World, rng: np.random.Generator) -> None:
    """Our robots to random in-field poses away from the ball and each other."""
    for m in range(world.batch):
        placed: list[np.ndarray] = []
        for r in range(5):
            while True:
                p = rng.uniform([-1000, -800], [1000, 800])
                far = [np.hypot(*(p - q)) > 130 for q in placed]
                others = np.hypot(*(world.robots[m, 1, :, :2] - p).T).min() > 130
                if all(far) and others and np.hypot(*(p - world.ball_pos[m])) > 150:
                    break
            placed.append(p)
            world.robots[m, 0, r] = [p[0], p[1], rng.uniform(-np.pi, np.pi)]


CASES = [pytest.param(s, t, id=f"{s.name}-{'us' if t == 0 else 'them'}")
         for s in SITUATIONS for t in (0, 1)]


@pytest.mark.parametrize(("situation", "team"), CASES)
def test_placements_legal_for_every_situation(situation: Situation, team: int) -> None:
    """Tried: each situation for us (team 0) and for them, 4 scrambled starts each; after
    2.8 s of the 3 s positioning phase every one of our robots obeys the placement rule,
    stands clear of the walls, and overlaps no robot."""
    rng = np.random.default_rng([int(situation), team])
    world = World(batch=BATCH, seed=1)
    everyone = np.ones(BATCH, dtype=bool)
    world._call(everyone, np.full(BATCH, int(situation)), np.full(BATCH, team), teleport=True)
    _scramble(world, rng)
    engines = [engine_c.Engine() for _ in range(BATCH)]
    zeros = np.zeros((BATCH, 5, 2))
    for _ in range(int(2.8 * world.config.fps)):
        frame = world.true_frame(0)
        ours = np.stack([e.step(frame.ball[i], frame.ours[i], frame.theirs[i],
                                int(frame.game_state[i])) for i, e in enumerate(engines)])
        world.step(np.stack((ours.astype(float), zeros), axis=1))
    assert (world.situation == int(situation)).all(), "positioning phase ended early"
    legal = robot_legality(world.robots, world.ball_pos, world.situation, world.situation_team,
                           world.half, world.geom)[:, 0]
    flat = world.robots.reshape(BATCH, 10, 3)
    walls = robots_clear_of_walls(flat, world.geom)[:, :5]
    overlaps = robot_pair_overlaps(flat)[:, :5]
    assert legal.all(), f"illegal robots {np.argwhere(~legal)} in {situation.name} for {team}"
    assert walls.all() and not overlaps.any()


def test_stop_is_zero_at_once_and_play_resumes() -> None:
    """Tried: wheels running in play, then one stop frame (zero at once, no ramp), then
    play again (the skills move the robots again)."""
    e = engine_c.Engine()
    rng = np.random.default_rng(5)
    ours = np.column_stack([np.ones(5), rng.uniform(-800, 800, (5, 2)), rng.uniform(-3, 3, 5)])
    theirs = np.column_stack([np.ones(5), rng.uniform(-800, 800, (5, 2)),
                              rng.uniform(-3, 3, 5)])
    ball = (1.0, 200.0, 100.0)
    for _ in range(20):
        w = e.step(ball, ours, theirs, "play")
    assert np.abs(w).max() > 0
    assert not e.step(ball, ours, theirs, "stop").any()
    moving = [np.abs(e.step(ball, ours, theirs, "play")).max() for _ in range(10)]
    assert max(moving) > 0
