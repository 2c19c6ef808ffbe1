"""Scripted opponents and the pose controller: shapes, limits, safe behaviour, intent."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from engine_c import field
from sim.drive import DriveLimits, go_to_point, go_to_pose, turn_to, wrap_angle
from sim.opponents import (
    KEEPER_X,
    OWN_GOAL_AREA,
    OWN_PENALTY_AREA,
    THEIR_GOAL_AREA,
    TIERS,
    area_aware_aim,
    in_box,
    keep_rules,
    make_team,
    path_clearance,
    wall_aware_aim,
)
from sim.team import StillTeam, Team
from sim.vision import VisionFrame

LIMITS = DriveLimits()
NAMES = sorted(TIERS)


def make_frame(
    ball: np.ndarray, ours: np.ndarray, theirs: np.ndarray, state: np.ndarray | int = 1
) -> VisionFrame:
    batch = ball.shape[0]
    return VisionFrame(
        ball=np.asarray(ball, dtype=float),
        ours=np.asarray(ours, dtype=float),
        theirs=np.asarray(theirs, dtype=float),
        game_state=np.broadcast_to(np.asarray(state, dtype=np.int64), (batch,)).copy(),
    )


def random_frame(rng: np.random.Generator, batch: int, state: int = 1,
                 seen_p: float = 1.0) -> VisionFrame:
    def rows() -> np.ndarray:
        out = np.zeros((batch, 5, 4))
        out[..., 0] = rng.random((batch, 5)) < seen_p
        out[..., 1] = rng.uniform(-1000, 1000, (batch, 5))
        out[..., 2] = rng.uniform(-800, 800, (batch, 5))
        out[..., 3] = rng.uniform(-np.pi, np.pi, (batch, 5))
        return out * np.where(out[..., :1] > 0, 1.0, 0.0)

    ball = np.zeros((batch, 3))
    ball[:, 0] = rng.random(batch) < seen_p
    ball[:, 1] = rng.uniform(-1050, 1050, batch)
    ball[:, 2] = rng.uniform(-850, 850, batch)
    ball[:, 1:] *= ball[:, :1]
    return make_frame(ball, rows(), rows(), state)


def integrate(pose: np.ndarray, wheels: np.ndarray, dt: float, base: float) -> np.ndarray:
    """Ideal differential drive, one Euler step (enough for the controller tests)."""
    v = wheels.mean(axis=-1)
    w = (wheels[..., 1] - wheels[..., 0]) / base
    out = pose.copy()
    out[..., 0] += v * np.cos(pose[..., 2]) * dt
    out[..., 1] += v * np.sin(pose[..., 2]) * dt
    out[..., 2] = wrap_angle(pose[..., 2] + w * dt)
    return out


# --- drive ---------------------------------------------------------------------
@settings(max_examples=60)
@given(
    start=st.tuples(st.floats(-900, 900), st.floats(-700, 700), st.floats(-3.1, 3.1)),
    goal=st.tuples(st.floats(-900, 900), st.floats(-700, 700)),
)
def test_go_to_point_reaches_any_target(start: tuple, goal: tuple) -> None:
    pose = np.array(start, dtype=float)
    target = np.array(goal, dtype=float)
    for _ in range(int(4.0 * 240)):
        wheels = go_to_point(pose, target, LIMITS)
        assert np.all(np.abs(wheels) <= LIMITS.speed_max + 1e-9)
        pose = integrate(pose, wheels, 1 / 240, LIMITS.wheel_base)
    assert np.hypot(*(pose[:2] - target)) < 15.0, f"from {start} to {goal} ended at {pose}"


def test_go_to_pose_ends_at_heading_and_turn_to_is_in_place() -> None:
    pose = np.array([0.0, 0.0, 0.0])
    target = np.array([300.0, 200.0, np.pi / 2])
    for _ in range(4 * 240):
        pose = integrate(pose, go_to_pose(pose, target, LIMITS), 1 / 240, LIMITS.wheel_base)
    assert np.hypot(*(pose[:2] - target[:2])) < 20.0
    assert abs(wrap_angle(pose[2] - target[2])) < 0.05
    spin = turn_to(np.array([0.0, 0.0, 0.0]), np.array(1.0), LIMITS)
    assert spin[0] == pytest.approx(-spin[1]) and spin[1] > 0  # left turn, no translation


def test_drive_limits_refuse_bad_values() -> None:
    with pytest.raises(ValueError, match="speed_max"):
        DriveLimits(speed_max=-1.0)
    with pytest.raises(ValueError, match="wheel_base"):
        DriveLimits(wheel_base=float("nan"))


# --- the teams -----------------------------------------------------------------
def test_make_team_knows_every_tier_and_refuses_others() -> None:
    for name in [*NAMES, "still"]:
        team = make_team(name)
        assert isinstance(team, Team)
        assert team.name == name
    with pytest.raises(ValueError, match="tier1, tier2, tier3, tier4"):
        make_team("tier9")


@pytest.mark.parametrize("name", NAMES)
@settings(max_examples=25)
@given(seed=st.integers(0, 2**16), batch=st.integers(1, 6), state=st.integers(-3, 14),
       seen_p=st.sampled_from([1.0, 0.7, 0.0]))
def test_commands_are_finite_shaped_and_within_limits(
    name: str, seed: int, batch: int, state: int, seen_p: float
) -> None:
    rng = np.random.default_rng(seed)
    team = make_team(name)
    team.reset(batch, seed)
    for _ in range(3):
        wheels = team.act(random_frame(rng, batch, state, seen_p))
        assert wheels.shape == (batch, 5, 2)
        assert np.all(np.isfinite(wheels))
        assert np.all(np.abs(wheels) <= LIMITS.speed_max + 1e-6)
        labels = team.last_actions
        assert labels.shape == (batch, 5) and labels.min() >= 0 and labels.max() <= 6


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("state", [0, 12, 99, -1])
def test_stop_and_unknown_game_states_stand_still(name: str, state: int) -> None:
    team = make_team(name)
    team.reset(4, 1)
    wheels = team.act(random_frame(np.random.default_rng(0), 4, state))
    assert np.all(wheels == 0.0)


@pytest.mark.parametrize("name", NAMES)
def test_unseen_robots_get_zero_commands(name: str) -> None:
    rng = np.random.default_rng(3)
    frame = random_frame(rng, 3)
    frame.ours[:, 2, :] = 0.0  # robot 2 not seen anywhere
    team = make_team(name)
    team.reset(3, 0)
    wheels = team.act(frame)
    assert np.all(wheels[:, 2] == 0.0)
    assert np.any(wheels[:, [1, 3, 4]] != 0.0)


@pytest.mark.parametrize("name", NAMES)
def test_matches_of_a_batch_are_independent(name: str) -> None:
    """Vectorised over the batch: each match decides as if it were alone. tier1's random
    waypoints are the one thing that depends on the batch (one generator draws for all
    matches): its draws are replaced by fixed points per robot, so the rest of tier1
    (timers, arrival, the controller) is held to the same rule."""
    rng = np.random.default_rng(11)
    frames = [random_frame(rng, 3) for _ in range(4)]
    fixed = np.array([[-1000.0, 0.0], [300.0, 200.0], [-200.0, -500.0], [0.0, 700.0],
                      [800.0, -100.0]])

    def make(batch: int):  # noqa: ANN202 - a scripted team
        team = make_team(name)
        if name == "tier1":
            team._draw = lambda mask, old: np.where(mask[:, :, None], fixed[None], old)
        team.reset(batch, 5)
        return team

    batch_team = make(3)
    together = [batch_team.act(f) for f in frames]
    for b in range(3):
        alone = make(1)
        for k, f in enumerate(frames):
            single = make_frame(f.ball[b:b + 1], f.ours[b:b + 1], f.theirs[b:b + 1],
                                f.game_state[b:b + 1])
            out = alone.act(single)
            np.testing.assert_allclose(out[0], together[k][b], atol=1e-9)


@pytest.mark.parametrize("name", NAMES)
def test_same_seed_same_commands(name: str) -> None:
    rng = np.random.default_rng(2)
    frames = [random_frame(rng, 5) for _ in range(5)]
    first, second = make_team(name), make_team(name)
    first.reset(5, 42)
    second.reset(5, 42)
    for f in frames:
        np.testing.assert_array_equal(first.act(f), second.act(f))


def test_tier1_wanders_slowly() -> None:
    team = make_team("tier1")
    team.reset(8, 0)
    peak = max(np.abs(team.act(random_frame(np.random.default_rng(k), 8))).max() for k in range(5))
    assert peak <= 0.3 * LIMITS.speed_max + 1e-6


def _one_robot_frame(robot: tuple[float, float, float], ball_xy: tuple[float, float],
                     index: int = 3) -> VisionFrame:
    ours = np.zeros((1, 5, 4))
    ours[0, :, 0] = 1.0
    ours[0, :, 1] = -800.0
    ours[0, :, 2] = np.linspace(-600, 600, 5)
    ours[0, 0, 1:] = (KEEPER_X, 0.0, np.pi / 2)
    ours[0, index, 1:] = robot
    theirs = np.zeros((1, 5, 4))
    theirs[0, :, 0] = 1.0
    theirs[0, :, 1] = 900.0
    theirs[0, :, 2] = np.linspace(-600, 600, 5)
    return make_frame(np.array([[1.0, *ball_xy]]), ours, theirs)


def test_tier2_player_drives_at_the_ball() -> None:
    team = make_team("tier2")
    team.reset(1, 0)
    wheels = team.act(_one_robot_frame((0.0, 0.0, 0.0), (400.0, 0.0), index=2))
    assert wheels[0, 2, 0] > 500 and wheels[0, 2, 1] > 500  # straight ahead, fast


@pytest.mark.parametrize("name", ["tier3", "tier4"])
def test_striker_goes_round_a_ball_it_stands_in_front_of(name: str) -> None:
    """A striker between the ball and their goal must not push the ball toward its own goal."""
    team = make_team(name)
    team.reset(1, 0)
    pose = np.array([300.0, 0.0, np.pi])  # facing the ball at (200, 0), their goal behind it
    frame = _one_robot_frame(tuple(pose), (200.0, 0.0))
    for _ in range(40):
        wheels = team.act(frame)[0, 3]
        pose = integrate(pose, wheels, 1 / 60, LIMITS.wheel_base)
        frame.ours[0, 3, 1:] = pose
        gap = np.hypot(pose[0] - 200.0, pose[1])
        assert gap > field.ROBOT_HALF + field.BALL_RADIUS - 12.0 or pose[0] < 200.0


@pytest.mark.parametrize("name", ["tier2", "tier3", "tier4"])
def test_keeper_tracks_the_ball_along_its_goal_line(name: str) -> None:
    team = make_team(name)
    team.reset(1, 0)
    frame = _one_robot_frame((-800.0, 600.0, 0.0), (-300.0, 150.0))
    frame.ours[0, 0, 1:] = (KEEPER_X, -100.0, np.pi / 2)
    wheels = team.act(frame)[0, 0]
    assert wheels[0] > 0 and wheels[1] > 0  # facing +y, drives forward toward y = 150


def test_tier4_keeper_goes_where_the_ball_will_cross() -> None:
    team = make_team("tier4")
    team.reset(1, 0)
    keeper = (KEEPER_X, 0.0, np.pi / 2)
    frame = _one_robot_frame((-800.0, 600.0, 0.0), (-500.0, 0.0))
    frame.ours[0, 0, 1:] = keeper
    team.act(frame)
    # the ball moves toward our goal and to -y: it will cross below the keeper
    moved = _one_robot_frame((-800.0, 600.0, 0.0), (-500.0 - 20.0, -10.0))
    moved.ours[0, 0, 1:] = keeper
    wheels = team.act(moved)[0, 0]
    assert wheels[0] < 0 and wheels[1] < 0  # backs toward -y although the ball is near y = 0


def test_still_team_sends_zeros() -> None:
    team = StillTeam()
    team.reset(2, 0)
    assert np.all(team.act(random_frame(np.random.default_rng(0), 2)) == 0.0)


# --- rule keeping and shot choice ------------------------------------------------
@settings(max_examples=80)
@given(
    pos=st.tuples(st.floats(-1050, 1050), st.floats(-850, 850)),
    goal=st.tuples(st.floats(-1050, 1050), st.floats(-850, 850)),
    chaser=st.booleans(),
)
def test_targets_keep_out_of_the_areas_the_rules_forbid(pos: tuple, goal: tuple,
                                                        chaser: bool) -> None:
    position = np.array([[pos]], dtype=float)
    target = keep_rules(position, np.array([[goal]], dtype=float), np.array([[chaser]]))
    assert not in_box(target, OWN_GOAL_AREA).any()  # nobody but the keeper
    if not chaser:
        assert not in_box(target, OWN_PENALTY_AREA).any()
        assert not in_box(target, THEIR_GOAL_AREA).any()
    outside = not in_box(position, OWN_GOAL_AREA).any()
    if outside:  # a robot outside never gets a straight path through the goal area
        path = position + np.linspace(0, 1, 50)[:, None, None] * (target - position)
        assert not in_box(path, OWN_GOAL_AREA).any()


def test_path_clearance_sees_blockers_ahead_only() -> None:
    ball = np.array([[0.0, 0.0]])
    aims = np.array([[[1000.0, 0.0], [-1000.0, 0.0], [0.0, 1000.0]]])
    obstacles = np.array([[[500.0, 30.0], [-300.0, 0.0]]])
    clearance = path_clearance(ball, aims, obstacles)
    assert clearance[0, 0] == pytest.approx(30.0)  # the one at -300 is behind this shot
    assert clearance[0, 1] == pytest.approx(0.0)  # straight through the one at -300
    assert clearance[0, 2] == pytest.approx(300.0)  # beside the ball, 300 mm off the line


def test_aims_change_where_the_straight_push_is_impossible() -> None:
    goal = np.array([[field.HALF_LENGTH, 0.0]] * 3)
    ball = np.array([
        [-780.0, 40.0],  # just outside our goal area: behind it is forbidden ground
        [0.0, field.HALF_WIDTH - 30.0],  # against the side wall
        [0.0, 0.0],  # open field
    ])
    aim = area_aware_aim(ball, wall_aware_aim(ball, goal))
    assert aim[0, 0] == pytest.approx(ball[0, 0]) and aim[0, 1] > ball[0, 1]  # sideways, out
    assert aim[1, 1] == pytest.approx(ball[1, 1]) and aim[1, 0] > ball[1, 0]  # along the wall
    np.testing.assert_array_equal(aim[2], goal[2])
