"""Skills, motion control and the stuck detector: wheel limits, C == golden, and recovery
from a corner in the simulator."""

from __future__ import annotations

import numpy as np
from engine_strategies import pinned_world
from hypothesis import given, settings
from hypothesis import strategies as st

import engine_c
from engine_c.golden import batch as gbatch

COORD = st.integers(-1050 * 65536, 1050 * 65536)
ANGLE = st.integers(-205886, 205887)


@st.composite
def worlds(draw: st.DrawFn) -> tuple[np.ndarray, ...]:
    """One in-field world (Q16): ball, ball velocity, ours, theirs, all seen or not."""
    def robot() -> list[int]:
        return [draw(st.integers(0, 1)), draw(COORD), draw(COORD) * 8 // 10, draw(ANGLE)]
    ball = [draw(st.integers(0, 1)), draw(COORD), draw(COORD) * 8 // 10]
    v = [draw(st.integers(-3000 * 65536, 3000 * 65536)) for _ in range(2)]
    return (np.array([ball]), np.array([v]), np.array([[robot() for _ in range(5)]]),
            np.array([[robot() for _ in range(5)]]))


@settings(max_examples=60, deadline=None)
@given(worlds(), st.lists(st.integers(-3000, 3000), min_size=10, max_size=10))
def test_every_skill_within_limits_and_bit_exact(world: tuple, prev: list[int]) -> None:
    """Tried: each action 1..6 for all four field players at once, in play, with a random
    previous command; C equals golden, every wheel within the limit and the per-frame
    acceleration limit of the previous command."""
    e = engine_c.Engine()
    g = engine_c.golden.engine.mirosot_engine_init(
        engine_c.golden.tables.mirosot_tables_load(engine_c.default_tables())[1])
    ball, v, ours, theirs = (a.astype(np.int32) for a in world)
    p = np.clip(np.array(prev, dtype=np.int32).reshape(1, 5, 2), -e.wheel_limit_mm_s,
                e.wheel_limit_mm_s)
    for action in range(1, 7):
        acts = np.array([[0, action, action, action, action]], dtype=np.int32)
        out = e.batch_skill_commands_q16(ball, v, ours, theirs, acts, None, p)
        ref = gbatch.mirosot_batch_skill_commands(g, ball, v, ours, theirs, acts, None, p)
        assert out.tolist() == ref
        assert np.abs(out).max() <= e.wheel_limit_mm_s
        accel = int(engine_c.tables.read_tables(engine_c.default_tables()).params[
            "wheel_accel_limit"])
        assert (np.abs(out.astype(np.int64) - p) <= accel).all()


def test_stuck_recovery_frees_a_robot_pinned_in_a_corner() -> None:
    """Tried: robot 1 facing into the top-right corner with the ball wedged there; the engine
    plays on (its policy picks a ball skill that pushes into the corner). Within 240 frames
    (4 s) the stuck detector backs it off: it gets more than 100 mm from where it was."""
    w = pinned_world()
    e = engine_c.Engine()
    start = w.robots[0, 0, 1, :2].copy()
    moved = 0.0
    for _ in range(240):
        f = w.true_frame(0)
        cmd = e.step(f.ball[0], f.ours[0], f.theirs[0], int(f.game_state[0]))
        w.step(np.stack((cmd[None].astype(float), np.zeros((1, 5, 2))), axis=1))
        moved = max(moved, float(np.hypot(*(w.robots[0, 0, 1, :2] - start))))
    assert moved > 100.0


def test_stuck_recovery_c_equals_golden() -> None:
    """Tried: the same frozen frame (nothing moves) for 120 steps: the C engine and the golden
    model give identical commands, and a recovery (reversal of robot 1's push) occurs."""
    e, g = engine_c.Engine(), engine_c.GoldenEngine()
    ours = np.array([[1, -1040, 0, 1.57], [1, 1010, 790, 0.785], [1, -600, -850, 0],
                     [1, -300, -850, 0], [1, 0, -850, 0]], dtype=float)
    theirs = np.array([[1, 1040, 0, 1.57], [1, -600, 850, 0], [1, -300, 850, 0],
                       [1, 0, 850, 0], [1, 300, 850, 0]], dtype=float)
    ball = (1.0, 1060.0, 845.0)
    signs = set()
    for _ in range(120):
        a = e.step(ball, ours, theirs, "play")
        b = g.step(ball, ours, theirs, "play")
        assert a.tolist() == np.asarray(b).tolist()
        signs.add(int(np.sign(a[1].sum())))
    assert {1, -1} <= signs


def test_keeper_lets_go_of_a_held_ball_before_the_limit() -> None:
    """Tried: the ball at rest 70 mm in front of the keeper inside the goal area (the referee
    counts that as holding), the keeper jittering 25 mm along its line so the stuck detector
    stays out of it, for 360 frames. C and golden agree on every command and on the hold
    count; from the 300th frame (5 s at 60 fps, half the 10 s limit) the keeper drives
    sideways along its line (heading pi/2: both wheels forward, nearly equal) away from the
    ball, and the count resets once it is out of reach (100 mm)."""
    e, g = engine_c.Engine(), engine_c.GoldenEngine()
    theirs = np.array([[1, 1040, 0, 1.57], [1, -600, 850, 0], [1, -300, 850, 0],
                       [1, 0, 850, 0], [1, 300, 850, 0]], dtype=float)
    ball = (1.0, -970.0, 0.0)
    held = []
    for k in range(360):
        ours = np.array([[1, -1040, 25.0 * (k % 2), 1.57], [1, 200, -300, 0], [1, 0, 300, 0],
                         [1, -300, -600, 0], [1, -300, 600, 0]], dtype=float)
        a = e.step(ball, ours, theirs, "play")
        b = g.step(ball, ours, theirs, "play")
        assert a.tolist() == np.asarray(b).tolist()
        assert int(e._engine.keeper_hold) == g.engine.keeper_hold == k + 1
        held.append(a[0].copy())
    release = np.array(held[330:])
    assert (release > 0).all() and (np.abs(release[:, 0] - release[:, 1]) < 100).all()
    assert not all((w > 0).all() and abs(w[0] - w[1]) < 100 for w in held[250:299])
    # Out of reach: the count starts again.
    ours[0] = [1, -1040, 190, 1.57]
    e.step(ball, ours, theirs, "play")
    g.step(ball, ours, theirs, "play")
    assert int(e._engine.keeper_hold) == g.engine.keeper_hold == 0


def test_clear_criterion_follows_the_issue_definition() -> None:
    """Tried (host_trainer.method.success, the skill scenarios' and the trainer's criterion): a
    clear counts in the opponent half, or on a wing beside our penalty area 200 mm up the
    field; not a ball left in front of our goal, not a wing ball that did not go up the
    field; a path across our goal mouth spoils the episode, one hit away from it does
    not; a goal against spoils it too; the old rule (clear_rule="half") is kept."""
    from host_trainer.method.success import (
        CLEAR,
        OWNER_THEM,
        OWNER_US,
        EpisodeState,
        cleared_away,
        crossed_mouth,
    )

    x0 = np.full((4, 4), -800.0)
    balls = np.array([[50.0, 0.0], [-560.0, 879.0], [-900.0, 0.0], [-790.0, -879.0]])
    assert cleared_away(balls, x0)[:, 0].tolist() == [True, True, False, False]
    starts = np.array([[-900.0, -150.0], [-900.0, -50.0], [-500.0, -150.0]])
    ends = np.array([[-880.0, 150.0], [-600.0, 60.0], [-480.0, 150.0]])
    assert crossed_mouth(starts, ends).tolist() == [True, False, False]  # sideways / away / far

    def evidence(ball: list[float], touched: bool, goals_against: int = 0,
                 owner: int = OWNER_US) -> object:
        from host_trainer.method.success import Evidence

        t = np.zeros((1, 5), bool)
        t[0, 1] = touched
        z = np.zeros(1)
        return Evidence(goals_for=np.zeros(1, int), goals_against=np.array([goals_against]),
                        touched=t, opponent_touched=np.zeros((1, 5), bool),
                        pass_from=np.zeros((1, 5), bool), owner_start=np.array([OWNER_THEM]),
                        owner_end=np.array([owner]), last_ours_start=np.array([-1]),
                        last_ours_end=np.array([1]), ball_end=np.array([ball]),
                        ball_vel_end=np.zeros((1, 2)), ours_end=np.zeros((1, 5, 2)),
                        theirs_end=np.zeros((1, 5, 2)), possession_share_start=z,
                        possession_share_end=z, mean_goal_distance_diff=z)

    def episode(path: list[tuple[list[float], bool, int]], rule: str = "away") -> bool:
        ep = EpisodeState(1, clear_rule=rule)
        ep.begin(np.array([[CLEAR, 0, 0, 0]]), np.ones((1, 4), bool), np.array([path[0][0][0]]),
                 np.array([OWNER_THEM]))
        return any(bool(ep.judge(evidence(b, t, g))[0, 0]) for b, t, g in path)

    wing = [([-850.0, -300.0], False, 0), ([-800.0, -350.0], True, 0), ([-560.0, -879.0], False, 0)]
    assert episode(wing) and not episode(wing, "half")
    across = [([-900.0, -150.0], False, 0), ([-880.0, 150.0], True, 0), ([50.0, 300.0], False, 0)]
    assert not episode(across) and episode(across, "half")
    conceded = [([-900.0, -150.0], True, 0), ([-1120.0, 0.0], False, 1), ([0.0, 0.0], False, 0)]
    assert not episode(conceded) and episode(conceded, "half")  # the old rule's blind spot


def test_mark_criterion_keeps_the_marker_out_of_our_penalty_area() -> None:
    """Tried: the opponent nearest our goal far out: the goal-side segment counts, but not
    its part inside our penalty area (grown by half a robot's diagonal); the opponent
    inside the area: the mark point is the area's edge on the line goal -> opponent."""
    from host_trainer.method.success import marking_in_place

    theirs = np.zeros((1, 5, 2))
    theirs[0, 1:] = [[-300.0, 0.0], [500.0, 500.0], [600.0, -500.0], [700.0, 0.0]]
    edge = -1100.0 + 350.0 + 37.5 * np.sqrt(2.0)
    for agent, ok in (([-500.0, 40.0], True), ([edge + 5.0, 0.0], True),
                      ([-900.0, 0.0], False), ([-200.0, 0.0], False)):
        assert marking_in_place(np.array([agent]), theirs)[0][0] == ok, agent
    theirs[0, 1] = [-950.0, 100.0]  # inside our penalty area
    t = (edge + 1100.0) / 150.0  # the line goal -> opponent leaves the grown area at x = edge
    exit_pt = np.array([-1100.0, 0.0]) + t * np.array([150.0, 100.0])
    assert marking_in_place(exit_pt[None] + [[10.0, 0.0]], theirs)[0][0]
    assert not marking_in_place(np.array([[-1000.0, 60.0]]), theirs)[0][0]
