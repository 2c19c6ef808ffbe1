"""Referee: placements, goals at the edges, halves, codes, fouls, stalemate."""

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from engine_c import field
from sim.config import SimConfig
from sim.physics import Geometry
from sim.referee import (
    FOUL_ATTACKERS_GOAL_AREA,
    FOUL_DEFENDERS_GOAL_AREA,
    FOUL_DEFENDERS_PENALTY_AREA,
    FOUL_KEEPER_HOLDING,
    FOUL_NONE,
    Referee,
    Situation,
    default_placement,
    default_placements,
    placement_is_legal,
)
from sim.world import World

HL = field.HALF_LENGTH
R = field.BALL_RADIUS
SITUATIONS = [s for s in Situation if s != Situation.PLAY]


def one(value: float | int) -> np.ndarray:
    return np.array([value])


@pytest.mark.parametrize("situation", SITUATIONS)
@pytest.mark.parametrize("team", [0, 1])
@pytest.mark.parametrize("half", [0, 1])
@pytest.mark.parametrize("quadrant", [1.0, -1.0])
def test_every_default_placement_is_legal(situation: Situation, team: int, half: int,
                                          quadrant: float) -> None:
    poses, ball = default_placement(situation, team, half, quadrant)
    assert poses.shape == (2, 5, 3) and ball.shape == (2,)
    legal = placement_is_legal(poses[None], ball[None], one(int(situation)), one(team), one(half))
    assert legal[0]


def test_placements_put_the_ball_on_its_mark() -> None:
    # Team 0 in the first half: its own frame is the absolute frame.
    assert tuple(default_placement(Situation.KICKOFF, 0)[1]) == (0.0, 0.0)
    assert tuple(default_placement(Situation.PENALTY, 0)[1]) == field.penalty_mark(+1)
    assert tuple(default_placement(Situation.PENALTY, 1)[1]) == field.penalty_mark(-1)
    fb = default_placement(Situation.FREE_BALL, 0, 0, -1.0)[1]
    assert tuple(fb) == (-field.FREE_BALL_MARK_X, -field.FREE_BALL_MARK_Y)
    fb = default_placement(Situation.FREE_BALL, 1, 0, 1.0)[1]
    assert tuple(fb) == (field.FREE_BALL_MARK_X, field.FREE_BALL_MARK_Y)
    gk = default_placement(Situation.GOAL_KICK, 0, 1)[1]  # team 0 defends +x in half 1
    assert field.goal_area(+1).contains(*gk)


def test_illegal_placements_are_detected() -> None:
    poses, ball = default_placement(Situation.KICKOFF, 0)
    bad = poses.copy()
    bad[1, 1, :2] = (150.0, 0.0)  # defender inside the centre circle
    assert not placement_is_legal(bad[None], ball[None], one(1), one(0), one(0))[0]
    bad = poses.copy()
    bad[0, 2, :2] = (-250.0, 30.0)  # a second kicking robot inside the circle
    assert not placement_is_legal(bad[None], ball[None], one(1), one(0), one(0))[0]
    bad = poses.copy()
    bad[0, 3, :2] = bad[0, 4, :2] + (10.0, 0.0)  # two robots overlapping
    assert not placement_is_legal(bad[None], ball[None], one(1), one(0), one(0))[0]
    poses, ball = default_placement(Situation.FREE_BALL, 0)
    bad = poses.copy()
    bad[1, 3, :2] = ball + (0.0, 150.0)  # too close to a free ball
    assert not placement_is_legal(bad[None], ball[None], one(4), one(0), one(0))[0]


@settings(max_examples=25)
@example(situation=Situation.PENALTY, team=0, seed=5500292)  # a move made a legal robot illegal
@given(
    situation=st.sampled_from(SITUATIONS),
    team=st.integers(0, 1),
    seed=st.integers(0, 2**32 - 1),
)
def test_play_resumes_only_from_a_legal_placement(situation: Situation, team: int,
                                                  seed: int) -> None:
    """Robots wander during the positioning phase; when it ends every robot stands legally
    (the referee moved the illegal ones)."""
    cfg = SimConfig(placement_seconds=0.5)
    world = World(cfg, batch=3)
    rng = np.random.default_rng(seed)
    for _ in range(20):  # scatter the robots first
        world.step(rng.uniform(-2000, 2000, size=(3, 2, 5, 2)))
    world._call(np.ones(3, dtype=bool), np.full(3, int(situation)), np.full(3, team),
                teleport=False)
    commands = rng.uniform(-2000, 2000, size=(3, 2, 5, 2))
    for _ in range(200):
        sit, sit_team = world.situation.copy(), world.situation_team.copy()
        info = world.step(commands)
        if info.kicked_off.any():
            k = info.kicked_off
            legal = placement_is_legal(world.robots[k], world.ball_pos[k], sit[k], sit_team[k],
                                       world.half[k], world.geom)
            assert legal.all()
            return
    raise AssertionError("the positioning phase never ended")


def test_goal_detection_at_the_edges() -> None:
    ref = Referee(SimConfig(), batch=1)
    half0 = one(0)
    # Centre exactly one radius behind the line: the ball touches the line, no goal.
    assert ref.goals(np.array([[HL + R, 0.0]]), half0).sum() == 0
    assert ref.goals(np.array([[HL + R - 1e-9, 0.0]]), half0).sum() == 0
    assert tuple(ref.goals(np.array([[HL + R + 1e-6, 0.0]]), half0)[0]) == (1, 0)
    assert tuple(ref.goals(np.array([[-HL - R - 1e-6, 0.0]]), half0)[0]) == (0, 1)
    # At the post: wholly over the line and just inside the mouth is a goal.
    post = field.GOAL_HALF_WIDTH - R
    assert tuple(ref.goals(np.array([[HL + R + 1.0, post]]), half0)[0]) == (1, 0)
    assert ref.goals(np.array([[HL + R + 1.0, field.GOAL_HALF_WIDTH + 1.0]]), half0).sum() == 0
    # Ends swap at half time.
    assert tuple(ref.goals(np.array([[HL + R + 1.0, 0.0]]), one(1))[0]) == (0, 1)


def test_goal_scores_and_the_conceding_team_kicks_off() -> None:
    world = World(SimConfig(placement_seconds=0.0), batch=1)
    world.step(np.zeros((1, 2, 5, 2)))  # kick-off phase over at once
    assert world.situation[0] == Situation.PLAY
    world.ball_pos[0] = (-HL + 60.0, -100.0)
    world.ball_vel[0] = (-3000.0, 0.0)
    scored = np.zeros(2, dtype=int)
    for _ in range(5):
        info = world.step(np.zeros((1, 2, 5, 2)))
        scored += info.goals[0]
        if info.goals.any():
            assert info.situation_started[0]
            break
    assert tuple(scored) == (0, 1) and tuple(world.score[0]) == (0, 1)
    assert world.situation[0] == Situation.KICKOFF and world.situation_team[0] == 0
    assert tuple(world.ball_pos[0]) == (0.0, 0.0)
    assert world.game_state_codes(0)[0] == 2 and world.game_state_codes(1)[0] == 3


def test_halves_swap_ends_and_the_match_finishes() -> None:
    cfg = SimConfig(half_seconds=1.0, placement_seconds=0.5)
    world = World(cfg, batch=2)
    zero = np.zeros((2, 2, 5, 2))
    for _ in range(60):
        info = world.step(zero)
    assert info.half_ended.all() and (world.half == 1).all()
    assert (world.situation == Situation.KICKOFF).all() and (world.situation_team == 1).all()
    # Team 0 now defends +x: its keeper stands at +x, team 1's at -x.
    assert (world.robots[:, 0, 0, 0] > 0).all() and (world.robots[:, 1, 0, 0] < 0).all()
    assert (world.team_sign(0) == -1).all() and (world.team_sign(1) == 1).all()
    assert (world.game_state_codes(1) == 2).all()
    for _ in range(60):
        world.step(zero)
    assert world.finished.all()
    assert (world.game_state_codes(0) == 0).all() and (world.game_state_codes(1) == 0).all()
    frozen = (world.robots.copy(), world.ball_pos.copy(), world.frame.copy())
    world.step(np.full((2, 2, 5, 2), 2000.0))
    assert np.array_equal(world.robots, frozen[0]) and np.array_equal(world.ball_pos, frozen[1])
    assert np.array_equal(world.frame, frozen[2])


@pytest.mark.parametrize(
    ("situation", "codes"),
    [(Situation.KICKOFF, (2, 3)), (Situation.PENALTY, (4, 5)), (Situation.FREE_KICK, (6, 7)),
     (Situation.FREE_BALL, (8, 9)), (Situation.GOAL_KICK, (10, 11))],
)
def test_game_state_codes_follow_the_contract(situation: Situation,
                                              codes: tuple[int, int]) -> None:
    world = World(batch=2)
    world.situation[:] = int(situation)
    world.situation_team[:] = (0, 1)
    assert tuple(world.game_state_codes(0)) == codes
    assert tuple(world.game_state_codes(1)) == codes[::-1]
    world.situation[:] = int(Situation.PLAY)
    assert tuple(world.game_state_codes(0)) == (1, 1)


def playing_world(config: SimConfig) -> World:
    world = World(config, batch=1)
    world.situation[:] = int(Situation.PLAY)
    # Robots parked along the walls, far from the goal areas and the ball.
    for team in range(2):
        for k in range(5):
            world.robots[0, team, k] = (-700.0 + 150.0 * (5 * team + k), 820.0, 0.0)
    world.ball_pos[0] = (0.0, -300.0)
    world.referee.since_restart[:] = config.area_foul_grace_seconds  # play has been going on
    return world


def test_area_fouls_wait_out_the_grace_after_a_restart() -> None:
    cfg = SimConfig()
    world = playing_world(cfg)
    world.referee.since_restart[:] = 0.0  # play has just resumed
    world.robots[0, 0, 0, :2] = (-HL + 50.0, 0.0)
    world.robots[0, 0, 1, :2] = (-HL + 100.0, 150.0)  # two defenders in the goal area
    grace_frames = round(cfg.area_foul_grace_seconds * cfg.fps)
    for _ in range(grace_frames - 1):
        info = world.step(np.zeros((1, 2, 5, 2)))
        assert info.fouls[0] == FOUL_NONE and world.situation[0] == Situation.PLAY
    for _ in range(2):
        info = world.step(np.zeros((1, 2, 5, 2)))
    assert world.situation[0] == Situation.PENALTY and world.situation_team[0] == 1


def test_stalemate_gives_a_free_ball_in_the_quadrant() -> None:
    cfg = SimConfig(stalemate_seconds=1.0)
    world = playing_world(cfg)
    world.ball_pos[0] = (300.0, -300.0)  # team 1's half in the first half
    called = None
    for frame in range(70):
        info = world.step(np.zeros((1, 2, 5, 2)))
        if info.situation_started[0]:
            called = frame
            break
    assert called is not None and abs((called + 1) * cfg.dt - 1.0) < 2 * cfg.dt
    assert world.situation[0] == Situation.FREE_BALL and world.situation_team[0] == 1
    assert tuple(world.ball_pos[0]) == (field.FREE_BALL_MARK_X, -field.FREE_BALL_MARK_Y)
    assert world.game_state_codes(1)[0] == 8 and world.game_state_codes(0)[0] == 9


def test_a_moving_ball_is_no_stalemate() -> None:
    cfg = SimConfig(stalemate_seconds=1.0, ball_rolling_decel_mm_s2=0.0)
    world = playing_world(cfg)
    world.ball_vel[0] = (0.0, 300.0)  # rolls up and down between the walls
    world.ball_pos[0] = (0.0, 0.0)
    world.robots[0, :, :, 0] = np.linspace(-800, 800, 10).reshape(2, 5)
    world.robots[0, :, :, 1] = 860.0 - field.ROBOT_HALF
    world.ball_vel[0] = (300.0, 0.0)
    for _ in range(90):
        info = world.step(np.zeros((1, 2, 5, 2)))
        assert not info.situation_started[0]


def test_two_defenders_in_the_goal_area_give_a_penalty() -> None:
    world = playing_world(SimConfig())
    world.robots[0, 0, 0, :2] = (-HL + 50.0, 0.0)
    world.robots[0, 0, 1, :2] = (-HL + 100.0, 150.0)
    info = world.step(np.zeros((1, 2, 5, 2)))
    assert info.fouls[0] == FOUL_DEFENDERS_GOAL_AREA
    assert world.situation[0] == Situation.PENALTY and world.situation_team[0] == 1
    assert tuple(world.ball_pos[0]) == field.penalty_mark(-1)


def test_four_defenders_in_the_penalty_area_give_a_penalty() -> None:
    world = playing_world(SimConfig())
    for k, y in enumerate((0.0, 300.0, -300.0, 150.0)):
        world.robots[0, 1, k, :2] = (HL - (60.0 if k == 0 else 300.0), y)
    world.robots[0, 1, 3, 0] = HL - 450.0 + 100.0
    info = world.step(np.zeros((1, 2, 5, 2)))
    assert info.fouls[0] == FOUL_DEFENDERS_PENALTY_AREA
    assert world.situation[0] == Situation.PENALTY and world.situation_team[0] == 0


def test_two_attackers_in_the_goal_area_give_a_goal_kick() -> None:
    world = playing_world(SimConfig())
    world.robots[0, 1, 1, :2] = (-HL + 60.0, 150.0)
    world.robots[0, 1, 2, :2] = (-HL + 60.0, -150.0)
    info = world.step(np.zeros((1, 2, 5, 2)))
    assert info.fouls[0] == FOUL_ATTACKERS_GOAL_AREA
    assert world.situation[0] == Situation.GOAL_KICK and world.situation_team[0] == 0
    assert field.goal_area(-1).contains(*world.ball_pos[0])


def test_keeper_holding_the_ball_gives_a_penalty() -> None:
    cfg = SimConfig(keeper_hold_seconds=0.5)
    world = playing_world(cfg)
    world.robots[0, 0, 0] = (-HL + 50.0, 0.0, 0.0)
    world.ball_pos[0] = (-HL + 50.0 + field.ROBOT_HALF + R + 2.0, 0.0)
    fouls = []
    for _ in range(40):
        fouls.append(int(world.step(np.zeros((1, 2, 5, 2))).fouls[0]))
        if fouls[-1] != -1:
            break
    assert fouls[-1] == FOUL_KEEPER_HOLDING and len(fouls) in (30, 31)
    assert world.situation[0] == Situation.PENALTY and world.situation_team[0] == 1


def test_default_placements_batched_matches_single() -> None:
    sit = np.array([1, 2, 3, 4, 5, 4])
    team = np.array([0, 1, 0, 1, 0, 0])
    half = np.array([1, 0, 0, 1, 1, 0])
    sign = np.array([1.0, 1.0, -1.0, -1.0, 1.0, -1.0])
    poses, ball = default_placements(sit, team, half, sign, Geometry(HL, field.HALF_WIDTH))
    for i in range(sit.size):
        p, b = default_placement(int(sit[i]), int(team[i]), int(half[i]), float(sign[i]))
        assert np.array_equal(p, poses[i]) and np.array_equal(b, ball[i])


def _reference_area_counts(poses: np.ndarray, half: np.ndarray) -> tuple[np.ndarray, ...]:
    """Every robot's bounding box against every area, no screening (the rule as written)."""
    b = poses.shape[0]
    flat = poses.reshape(b, 10, 3)
    ext = field.ROBOT_HALF * (np.abs(np.cos(flat[..., 2])) + np.abs(np.sin(flat[..., 2])))
    toward0 = flat[..., 0] * np.where(half == 0, -1.0, 1.0)[:, None]  # toward goal 0
    y_in = np.abs(flat[..., 1]) - ext
    out = []
    for depth, width in ((field.GOAL_AREA_DEPTH, field.GOAL_AREA_WIDTH),
                         (field.PENALTY_AREA_DEPTH, field.PENALTY_AREA_WIDTH)):
        inside = np.stack((toward0 + ext >= HL - depth, ext - toward0 >= HL - depth), axis=1)
        inside &= (y_in <= width / 2.0)[:, None, :]
        out.append(inside.reshape(b, 2, 2, 5).sum(axis=3))  # (B, goal g, team t)
    ga, pa = out
    return (np.stack((ga[:, 0, 0], ga[:, 1, 1]), 1), np.stack((pa[:, 0, 0], pa[:, 1, 1]), 1),
            np.stack((ga[:, 1, 0], ga[:, 0, 1]), 1))


@settings(max_examples=60)
@given(seed=st.integers(0, 2**32 - 1))
def test_screened_area_counts_match_checking_every_robot(seed: int) -> None:
    """Robots crowded around both goals (on the area edges too), both halves: the counts
    the referee uses equal the unscreened rule, with or without the physics' extents."""
    rng = np.random.default_rng(seed)
    b = 12
    x = rng.choice([-1.0, 1.0], (b, 2, 5)) * rng.uniform(HL - 460, HL + 150, (b, 2, 5))
    y = rng.uniform(-480, 480, (b, 2, 5))
    x[:3] = rng.uniform(-HL, HL, (3, 2, 5))  # and some anywhere
    theta = rng.uniform(-np.pi, np.pi, (b, 2, 5))
    theta[:, :, 0] = 0.0  # axis-aligned boxes land exactly on the area edges
    x[:, :, 0] = np.sign(x[:, :, 0]) * (HL - field.PENALTY_AREA_DEPTH - field.ROBOT_HALF)
    poses = np.stack((x, y, theta), axis=-1)
    half = rng.integers(0, 2, b)
    ref = Referee(SimConfig(), b)
    sign0 = np.where(half == 0, 1.0, -1.0)
    expected = _reference_area_counts(poses, half)
    ext = field.ROBOT_HALF * (np.abs(np.cos(theta)) + np.abs(np.sin(theta)))
    for extent in (None, ext.reshape(b, 10)):
        got = ref._area_counts(poses, sign0, extent)
        for g, e in zip(got, expected, strict=True):
            assert np.array_equal(g, e)
