"""Vision model: noise statistics, drop-outs, latency, mirroring, seeding."""

import numpy as np
import pytest

from sim.config import VisionConfig
from sim.referee import Situation
from sim.vision import VisionModel
from sim.world import World


def test_noise_statistics_match_the_configured_sigma() -> None:
    cfg = VisionConfig(pos_sigma_mm=1.4, angle_sigma_rad=0.01, latency_frames=0,
                       ball_dropout=0.0, robot_dropout=0.0)
    world = World(batch=400)
    vision = VisionModel(cfg, batch=400, seed=5)
    truth = world.true_frame(0)
    dx, dth, dball = [], [], []
    for _ in range(10):
        seen, _ = vision.observe(world)
        dx.append(seen.ours[..., 1:3] - truth.ours[..., 1:3])
        diff = seen.ours[..., 3] - truth.ours[..., 3]
        dth.append((diff + np.pi) % (2 * np.pi) - np.pi)
        dball.append(seen.ball[:, 1:] - truth.ball[:, 1:])
    for samples, sigma in ((dx, 1.4), (dth, 0.01), (dball, 1.4)):
        values = np.concatenate([s.ravel() for s in samples])
        assert abs(values.mean()) < 0.05 * sigma
        assert abs(values.std() / sigma - 1.0) < 0.05


def test_dropouts_happen_at_the_configured_rate_and_unseen_is_zero() -> None:
    cfg = VisionConfig(ball_dropout=0.2, robot_dropout=0.1, latency_frames=0)
    world = World(batch=500)
    vision = VisionModel(cfg, batch=500, seed=1)
    ball_seen, robot_seen = [], []
    for _ in range(8):
        f0, f1 = vision.observe(world)
        for f in (f0, f1):
            ball_seen.append(f.ball[:, 0])
            robot_seen.append(f.ours[..., 0])
            assert np.all(f.ball[f.ball[:, 0] == 0][:, 1:] == 0)
            assert np.all(f.theirs[f.theirs[..., 0] == 0][:, 1:] == 0)
            assert set(np.unique(f.ours[..., 0])) <= {0.0, 1.0}
    assert abs(1 - np.mean(ball_seen) - 0.2) < 0.02
    assert abs(1 - np.mean(robot_seen) - 0.1) < 0.01


@pytest.mark.parametrize("latency", [0, 1, 3])
def test_latency_reports_the_state_of_frames_ago(latency: int) -> None:
    cfg = VisionConfig(pos_sigma_mm=0.0, angle_sigma_rad=0.0, latency_frames=latency,
                       ball_dropout=0.0, robot_dropout=0.0)
    world = World(batch=1)
    world.situation[:] = int(Situation.PLAY)
    world.ball_pos[0] = (-500.0, -500.0)
    world.ball_vel[0] = (1000.0, 0.0)
    vision = VisionModel(cfg, batch=1, seed=0)
    history = []
    for _ in range(8):
        history.append(world.ball_pos[0].copy())
        seen, _ = vision.observe(world)
        expected = history[max(len(history) - 1 - latency, 0)]
        np.testing.assert_array_equal(seen.ball[0, 1:], expected)
        world.step(np.zeros((1, 2, 5, 2)))


def test_each_team_sees_its_own_goal_at_minus_x() -> None:
    world = World(batch=1)
    world.ball_pos[0] = (123.0, 45.0)
    f0, f1 = world.true_frame(0), world.true_frame(1)
    np.testing.assert_allclose(f0.ball[0], (1, 123.0, 45.0))
    np.testing.assert_allclose(f1.ball[0], (1, -123.0, -45.0))
    # Keepers stand in front of their own goals: at -x in their own frame.
    assert f0.ours[0, 0, 1] < -900 and f1.ours[0, 0, 1] < -900
    np.testing.assert_allclose(f1.theirs[0, :, 1:3], -world.robots[0, 0, :, :2])
    # Team 1's robots face +x (toward team 0's goal in the absolute frame is -x).
    np.testing.assert_allclose(f1.ours[0, :, 3], 0.0, atol=1e-12)
    assert f0.game_state[0] == 2 and f1.game_state[0] == 3


def test_same_seed_gives_the_same_frames_and_reset_restarts() -> None:
    world = World(batch=3)
    a, b = VisionModel(VisionConfig(), 3, seed=9), VisionModel(VisionConfig(), 3, seed=9)
    fa = [a.observe(world)[1] for _ in range(3)]
    fb = [b.observe(world)[1] for _ in range(3)]
    for x, y in zip(fa, fb, strict=True):
        assert np.array_equal(x.ours, y.ours) and np.array_equal(x.ball, y.ball)
    a.reset()
    assert np.array_equal(a.observe(world)[1].theirs, fa[0].theirs)


def test_batch_mismatch_is_refused() -> None:
    with pytest.raises(ValueError, match="batch"):
        VisionModel(VisionConfig(), batch=2, seed=0).observe(World(batch=3))
    with pytest.raises(ValueError, match="batch"):
        VisionModel(VisionConfig(), batch=0)
