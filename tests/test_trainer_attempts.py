"""host_trainer.evaluation.attempts: in-match success rates (Table 1) as completions / attempts.

Hand-made frame sequences of one match for each skill (success, failure by an opponent's
touch, by the horizon, an action switch after the touch that still succeeds), the
stoppage and end-of-match rules, bad shapes refused; and one short real evaluation."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from engine_c import field
from host_trainer.evaluation.attempts import HORIZON_S, AttemptTracker, FrameEvidence
from host_trainer.method.success import CLEAR, DRIBBLE, INTERCEPT, MARK, PASS, SHOOT

FPS = 60.0
HORIZON = int(round(HORIZON_S * FPS))
FAR = np.array([[-1000.0, 0.0], [-600.0, 600.0], [-600.0, -600.0], [300.0, 600.0],
                [300.0, -600.0]])  # our robots, none near the ball unless placed


def frame(ball: tuple[float, float] = (0.0, 0.0), vel: tuple[float, float] = (0.0, 0.0),
          us: tuple[int, ...] = (), them: tuple[int, ...] = (), actions: Any = (6, 6, 6, 6),
          ours: np.ndarray | None = None, goals: tuple[int, int] = (0, 0),
          stoppage: bool = False, in_play: bool = True, live: bool = True) -> FrameEvidence:
    """One frame of one match: `us` / `them` the robot indices touching the ball."""
    touch = np.zeros((1, 2, 5), dtype=bool)
    touch[0, 0, list(us)] = True
    touch[0, 1, list(them)] = True
    return FrameEvidence(
        touch=touch, goals=np.array([goals]), stoppage=np.array([stoppage]),
        ball=np.array([ball], dtype=float), ball_vel=np.array([vel], dtype=float),
        ours=(FAR if ours is None else ours)[None].astype(float),
        actions=np.array([actions], dtype=np.int64), in_play=np.array([in_play]),
        live=np.array([live]))


def run(frames: list[FrameEvidence], finish: bool = True) -> AttemptTracker:
    t = AttemptTracker(1, FPS)
    for f in frames:
        t.update(f)
    if finish:
        t.finish()
    return t


def tally(t: AttemptTracker, name: str) -> tuple[int, int, int]:
    """(attempts, successes, discarded) of one skill."""
    return (t.counts("attempts")[name], t.counts("successes")[name],
            t.counts("discarded")[name])


def still(n: int, **kw: Any) -> list[FrameEvidence]:
    return [frame(**kw) for _ in range(n)]


# --- shoot ---------------------------------------------------------------------------

def test_shoot_success_on_target_and_a_push_of_several_frames_is_one_attempt() -> None:
    shot = (SHOOT, 6, 6, 6)
    t = run([frame((500, 0), us=(1,), actions=shot), frame((510, 0), us=(1,), actions=shot),
             frame((530, 0), vel=(900, 50), actions=shot),
             frame((545, 0), vel=(900, 50), us=(1,), actions=shot)])  # the same spell
    assert tally(t, "shoot") == (1, 1, 0)
    assert t.rates()["shoot"] == 1.0 and t.rates()["pass"] is None


def test_shoot_slow_or_wide_ball_is_no_success_and_fails_at_the_horizon() -> None:
    shot = (SHOOT, 6, 6, 6)
    slow = (0.5 * 300.0, 0.0)  # below SHOT_MIN_SPEED
    wide = (300.0, 900.0)  # crosses the goal line far outside the mouth
    frames = [frame((500, 0), us=(1,), actions=shot)]
    frames += still(HORIZON // 2, ball=(520, 0), vel=slow) + still(HORIZON // 2 - 2,
                                                                 ball=(540, 0), vel=wide)
    t = run(frames, finish=False)
    assert tally(t, "shoot") == (0, 0, 0)  # one frame before the horizon: still open
    t.update(frame((540, 0), vel=wide))
    assert tally(t, "shoot") == (1, 0, 0)


def test_shoot_fails_on_an_opponent_touch_and_on_a_teammate_touch() -> None:
    shot = (SHOOT, 6, 6, 6)
    t = run([frame((500, 0), us=(1,), actions=shot), frame((520, 0), them=(2,)),
             frame((540, 0), vel=(900, 0))])  # on target after the block: not the shot
    assert tally(t, "shoot") == (1, 0, 0)
    t = run([frame((500, 0), us=(1,), actions=shot), frame((520, 0), us=(2,)),
             frame((540, 0), vel=(900, 0))])
    assert tally(t, "shoot") == (1, 0, 0)


def test_shoot_action_switch_after_the_touch_still_succeeds_and_a_goal_counts() -> None:
    t = run([frame((500, 0), us=(1,), actions=(SHOOT, 6, 6, 6)),
             frame((520, 0), vel=(200, 0), actions=(MARK, 6, 6, 6)),
             frame((540, 0), vel=(800, 0), actions=(DRIBBLE, 6, 6, 6))])
    assert tally(t, "shoot") == (1, 1, 0)
    t = run([frame((900, 0), us=(1,), actions=(SHOOT, 6, 6, 6)),
             frame((1000, 0), vel=(200, 0), actions=(MARK, 6, 6, 6)),
             frame((1120, 0), goals=(1, 0), stoppage=True)])
    assert tally(t, "shoot") == (1, 1, 0)


def test_a_touch_under_another_action_ends_the_shot() -> None:
    t = run([frame((500, 0), us=(1,), actions=(SHOOT, 6, 6, 6)),
             frame((520, 0), us=(1,), actions=(DRIBBLE, 6, 6, 6)),
             frame((540, 0), vel=(900, 0), actions=(DRIBBLE, 6, 6, 6))])
    assert tally(t, "shoot") == (1, 0, 0)


# --- pass ----------------------------------------------------------------------------

def test_pass_received_by_a_teammate_after_an_action_switch() -> None:
    t = run([frame((0, 0), us=(1,), actions=(PASS, 6, 6, 6)),
             *still(20, ball=(100, 100), vel=(600, 600), actions=(MARK, 6, 6, 6)),
             frame((300, 300), us=(3,), actions=(MARK, 6, 6, 6))])
    assert tally(t, "pass") == (1, 1, 0)


def test_pass_fails_on_opponent_keeper_and_horizon() -> None:
    p = (PASS, 6, 6, 6)
    t = run([frame((0, 0), us=(1,), actions=p), frame((100, 0), them=(3,)),
             frame((300, 0), us=(2,))])  # received after their touch: not our pass
    assert tally(t, "pass") == (1, 0, 0)
    t = run([frame((-600, 0), us=(1,), actions=p), frame((-900, 0), us=(0,))])
    assert tally(t, "pass") == (1, 0, 0)  # the keeper is no field player
    # the touch's frame is the first of the HORIZON frames an attempt may take
    t = run([frame((0, 0), us=(1,), actions=p), *still(HORIZON - 1, ball=(50, 0))])
    assert tally(t, "pass") == (1, 0, 0)
    t = run([frame((0, 0), us=(1,), actions=p), *still(HORIZON - 2, ball=(50, 0))],
            finish=False)
    assert tally(t, "pass") == (0, 0, 0)


# --- clear ---------------------------------------------------------------------------

def test_clear_to_their_half_or_the_wing_after_an_action_switch_and_a_teammate() -> None:
    c = (6, CLEAR, 6, 6)
    t = run([frame((-700, 0), us=(2,), actions=c),
             frame((-400, 100), vel=(1000, 300), actions=(6, MARK, 6, 6)),
             frame((-200, 150), us=(3,)),  # a teammate's touch does not end a clear
             frame((50, 200))])
    assert tally(t, "clear") == (1, 1, 0)
    wing_y = field.PENALTY_AREA_WIDTH / 2 + 50
    t = run([frame((-900, 300), us=(2,), actions=c), frame((-650, wing_y))])
    assert tally(t, "clear") == (1, 1, 0)  # 250 mm up the wing beside the area
    assert t.rates()["clear"] == 1.0
    t = run([frame((-900, 300), us=(2,), actions=c), frame((-750, wing_y))], finish=False)
    assert tally(t, "clear") == (0, 0, 0)  # 150 mm: not yet far enough


def test_clear_fails_on_an_opponent_touch_the_mouth_a_goal_and_the_horizon() -> None:
    c = (6, CLEAR, 6, 6)
    t = run([frame((-700, 0), us=(2,), actions=c), frame((-500, 0), them=(1,)),
             frame((100, 0))])
    assert tally(t, "clear") == (1, 0, 0)
    x = -field.HALF_LENGTH + 150
    t = run([frame((x, 150), us=(2,), actions=c), frame((x + 20, -150)),
             frame((100, -300))])  # across our mouth first
    assert tally(t, "clear") == (1, 0, 0)
    t = run([frame((-700, 0), us=(2,), actions=c), frame((-1120, 0), goals=(0, 1),
                                                         stoppage=True)])
    assert tally(t, "clear") == (1, 0, 0)
    t = run([frame((-700, 0), us=(2,), actions=c), *still(HORIZON, ball=(-600, 0))])
    assert tally(t, "clear") == (1, 0, 0)


def test_no_clear_attempt_in_their_half() -> None:
    t = run([frame((200, 0), us=(2,), actions=(6, CLEAR, 6, 6)), frame((400, 0))])
    assert tally(t, "clear") == (0, 0, 0) and t.rates()["clear"] is None


# --- intercept -----------------------------------------------------------------------

def near(agent: int, ball: tuple[float, float], gap: float = 80.0) -> np.ndarray:
    ours = FAR.copy()
    ours[agent] = (ball[0] - gap, ball[1])
    return ours


def test_intercept_from_their_possession_after_an_action_switch() -> None:
    b = (0.0, 0.0)
    icp = (INTERCEPT, 6, 6, 6)
    frames = [frame(b, them=(2,), ours=near(1, b, 400))]  # they hold it
    frames += [frame(b, them=(2,), actions=icp, ours=near(1, b, 300))]  # start, they dribble
    frames += still(30, ball=b, them=(2,), actions=(DRIBBLE, 6, 6, 6), ours=near(1, b, 100))
    frames += [frame(b, us=(1,), actions=(DRIBBLE, 6, 6, 6), ours=near(1, b, 50))]
    assert tally(run(frames), "intercept") == (1, 1, 0)


def test_intercept_only_by_the_nearest_and_fails_at_the_horizon() -> None:
    b = (0.0, 0.0)
    everyone = (INTERCEPT,) * 4
    frames = [frame(b, them=(2,))] + still(HORIZON, ball=b, actions=everyone,
                                           ours=near(3, b, 200))
    t = run(frames)
    assert tally(t, "intercept") == (1, 0, 0)  # agent 3 alone, 1 attempt, no win


def test_intercept_of_a_loose_ball_fails_when_they_touch_first() -> None:
    b = (-200.0, 0.0)
    icp = (6, INTERCEPT, 6, 6)
    t = run([frame(b, actions=icp, ours=near(2, b, 300)), frame(b, them=(4,), actions=icp,
                                                                ours=near(2, b, 200))])
    assert tally(t, "intercept") == (1, 0, 0)


def test_intercept_won_by_a_teammate_is_discarded_and_we_hold_no_attempt() -> None:
    b = (0.0, 0.0)
    icp = (INTERCEPT, 6, 6, 6)
    t = run([frame(b, them=(2,)), frame(b, actions=icp, ours=near(1, b, 200)),
             frame(b, us=(2,), actions=icp, ours=near(1, b, 200)),
             frame(b, actions=icp, ours=near(1, b, 200))])  # we hold it now: no new one
    assert tally(t, "intercept") == (0, 0, 1)


# --- stoppages, shapes ---------------------------------------------------------------

def test_a_stoppage_discards_and_the_end_of_the_matches_too() -> None:
    t = run([frame((0, 0), us=(1,), actions=(PASS, 6, 6, 6)),
             frame((0, 0), stoppage=True, in_play=False),
             frame((0, 0), us=(1,), actions=(PASS, 6, 6, 6), in_play=False),  # positioning
             frame((0, 0), us=(1,), actions=(SHOOT, 6, 6, 6))])
    assert tally(t, "pass") == (0, 0, 1) and tally(t, "shoot") == (0, 0, 1)


def test_batches_are_independent() -> None:
    a = frame((500, 0), us=(1,), actions=(SHOOT, 6, 6, 6))
    b = frame((500, 0), them=(1,), actions=(SHOOT, 6, 6, 6))
    both = FrameEvidence(*(np.concatenate((getattr(a, k), getattr(b, k)))
                           for k in FrameEvidence.__dataclass_fields__))
    t = AttemptTracker(2, FPS)
    t.update(both)
    on = frame((520, 0), vel=(900, 0))
    t.update(FrameEvidence(*(np.concatenate((getattr(on, k), getattr(on, k)))
                             for k in FrameEvidence.__dataclass_fields__)))
    assert tally(t, "shoot") == (1, 1, 0)


def test_bad_input_is_refused() -> None:
    with pytest.raises(ValueError):
        AttemptTracker(0)
    with pytest.raises(ValueError):
        AttemptTracker(2, fps=0.0)
    with pytest.raises(ValueError):
        AttemptTracker(2, horizon_s=float("nan"))
    t = AttemptTracker(2, FPS)
    with pytest.raises(ValueError, match="touch"):
        t.update(frame())  # a batch of one for a tracker of two
    t1 = AttemptTracker(1, FPS)
    bad = frame()
    bad.actions = np.zeros((1, 5), dtype=np.int64)
    with pytest.raises(ValueError, match="actions"):
        t1.update(bad)
    nan = frame(ball=(float("nan"), 0.0))
    with pytest.raises(ValueError, match="finite"):
        t1.update(nan)
    assert tally(t1, "shoot") == (0, 0, 0)


# --- a real evaluation -----------------------------------------------------------------

@pytest.mark.slow
def test_expert_team_rates_in_matches_are_not_near_zero() -> None:
    """The skill-episode measure gave the expert team 0-5 % in matches; completions over
    attempts must give it rates of the order of its scenario successes. Two minutes of
    match time as 8 matches of 15 s (a batch costs little more than one match; at seed 0:
    shoot 30 attempts at 43 %, intercept 16 at 50 %; 4 x 30 s gave 23 at 39 %, 15 at 60 %)."""
    from host_trainer.evaluation.evaluate import play_evaluation
    from sim.engine_team import expert_tables

    m = play_evaluation(expert_tables(), "tier2", 8, 0, seconds=15.0).metrics
    counted = [name for name in ("shoot", "pass") if m["attempts"][name] > 10]
    assert counted, m["attempts"]
    assert max(m["success"][name] for name in counted) > 0.2, m["success"]
    assert m["attempts"]["intercept"] > 10 and m["success"]["intercept"] > 0.2, m
    for name, v in m["success"].items():
        assert (v is None) == (m["attempts"][name] == 0)
        assert v is None or 0.0 <= v <= 1.0
