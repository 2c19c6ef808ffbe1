"""Each skill's success criterion: what "performing the right action" (Eq 31) means.

Judged from the true world state in our team frame (own goal at -x) over a *skill
episode*: the run of consecutive decisions in which an agent keeps the same action.
An episode succeeds at most once; `EpisodeState.judge` reports the decision interval in
which it first does (that interval earns r^5 = +2, Eq 31). Criteria (docs/training.md):

- shoot (1): the agent touched the ball in the episode, and then we scored, or the
  ball rolls toward the opponent goal mouth (vx > 0, speed >= 300 mm/s, straight-line
  crossing of the goal line within the mouth);
- dribble (2): the agent touched the ball in this interval, our team holds it, and the
  ball is at least 100 mm nearer the opponent goal line (x) than at the episode start;
- pass (3): the agent touched the ball and the next touch was by another of our
  field players, with no opponent touch in between;
- intercept (4): our team did not hold the ball at the episode start; the agent
  touched it in the episode and our team holds it now;
- clear (5): the ball was in our half (x < 0) at the episode start, the agent touched
  it in the episode, and it is in the opponent half (x >= 0) now;
- mark (6): the agent stands within 150 mm of the segment from the marked opponent
  (the opponent field player nearest our goal) to our goal centre, on the goal side of
  that opponent, and the opponent did not touch the ball in this interval.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim import field

SHOOT, DRIBBLE, PASS, INTERCEPT, CLEAR, MARK = 1, 2, 3, 4, 5, 6
SHOT_MIN_SPEED = 300.0  # mm/s: slower balls are not shots
DRIBBLE_ADVANCE = 100.0  # mm toward the opponent goal line
MARK_DISTANCE = 150.0  # mm from the opponent-to-goal segment
OWNER_NOBODY, OWNER_US, OWNER_THEM = -1, 0, 1


@dataclass
class Evidence:
    """What happened in one decision interval (team frame, robots 0..4 of ours)."""

    goals_for: np.ndarray  # (B,) int
    goals_against: np.ndarray  # (B,) int
    touched: np.ndarray  # (B, 5) bool our robots touched the ball in the interval
    opponent_touched: np.ndarray  # (B, 5) bool
    pass_from: np.ndarray  # (B, 5) bool a pass by this robot was received in the interval
    owner_start: np.ndarray  # (B,) OWNER_*
    owner_end: np.ndarray  # (B,)
    last_ours_start: np.ndarray  # (B,) our robot that touched last, -1 none
    last_ours_end: np.ndarray  # (B,)
    ball_end: np.ndarray  # (B, 2) mm
    ball_vel_end: np.ndarray  # (B, 2) mm/s
    ours_end: np.ndarray  # (B, 5, 2) mm
    theirs_end: np.ndarray  # (B, 5, 2) mm
    possession_share_start: np.ndarray  # (B,) CT_H / (CT_H + CT_O) at the interval start
    possession_share_end: np.ndarray  # (B,)
    mean_goal_distance_diff: np.ndarray  # (B,) mean over frames of d_B2HG - d_B2OG, mm


def on_target(ball: np.ndarray, vel: np.ndarray) -> np.ndarray:
    """(B,) the ball rolls toward the opponent goal mouth (straight line)."""
    vx, vy = vel[:, 0], vel[:, 1]
    speed = np.hypot(vx, vy)
    t = np.where(vx > 0, (field.HALF_LENGTH - ball[:, 0]) / np.where(vx > 0, vx, 1.0), -1.0)
    y_cross = ball[:, 1] + vy * t
    return (vx > 0) & (speed >= SHOT_MIN_SPEED) & (t >= 0) & (
        np.abs(y_cross) < field.GOAL_HALF_WIDTH)


def marking_in_place(agent_xy: np.ndarray, theirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(B,) agent within MARK_DISTANCE of the segment marked-opponent -> our goal, goal side;
    and (B,) the marked opponent's index (field players 1..4 nearest our goal)."""
    goal = np.array([-field.HALF_LENGTH, 0.0])
    opp = theirs[:, 1:5]
    target = 1 + np.argmin(np.hypot(*(opp - goal).transpose(2, 0, 1)), axis=1)
    o = theirs[np.arange(theirs.shape[0]), target]
    seg = goal - o
    length2 = np.maximum((seg**2).sum(axis=1), 1e-9)
    u = ((agent_xy - o) * seg).sum(axis=1) / length2
    closest = o + np.clip(u, 0.0, 1.0)[:, None] * seg
    dist = np.hypot(*(agent_xy - closest).T)
    return (u > 0.0) & (dist <= MARK_DISTANCE), target


class EpisodeState:
    """Per (match, agent) memory of the current skill episode."""

    def __init__(self, batch: int) -> None:
        self.action = np.zeros((batch, 4), dtype=np.int64)
        self.touched = np.zeros((batch, 4), dtype=bool)
        self.ball_x0 = np.zeros((batch, 4))
        self.owner0 = np.full((batch, 4), OWNER_NOBODY, dtype=np.int64)
        self.succeeded = np.zeros((batch, 4), dtype=bool)

    def begin(self, actions: np.ndarray, decided: np.ndarray, ball_x: np.ndarray,
              owner: np.ndarray) -> np.ndarray:
        """New decisions (B, 4) 1..6 where `decided`; returns the (B, 4) mask of episodes
        that started (a changed action, or no episode before)."""
        new = decided & (actions != self.action)
        self.action = np.where(decided, actions, self.action)
        self.touched &= ~new
        self.succeeded &= ~new
        self.ball_x0 = np.where(new, ball_x[:, None], self.ball_x0)
        self.owner0 = np.where(new, owner[:, None], self.owner0)
        return new

    def stop(self, mask: np.ndarray) -> None:
        """End the episodes in `mask` (B, 4) (no decision: a referee situation)."""
        self.action = np.where(mask, 0, self.action)

    def judge(self, ev: Evidence) -> np.ndarray:
        """(B, 4) bool: the running episode succeeded for the first time in this interval."""
        touched_now = ev.touched[:, 1:5]
        self.touched |= touched_now
        us_now = ev.owner_end == OWNER_US
        x_end = ev.ball_end[:, 0][:, None]
        shoot = self.touched & ((ev.goals_for > 0) | on_target(ev.ball_end, ev.ball_vel_end))[
            :, None]
        dribble = touched_now & us_now[:, None] & (x_end - self.ball_x0 >= DRIBBLE_ADVANCE)
        passed = ev.pass_from[:, 1:5]
        intercept = (self.owner0 != OWNER_US) & self.touched & us_now[:, None]
        clear = (self.ball_x0 < 0.0) & self.touched & (x_end >= 0.0)
        mark = np.zeros_like(self.touched)
        for i in range(4):
            ok, target = marking_in_place(ev.ours_end[:, i + 1], ev.theirs_end)
            mark[:, i] = ok & ~ev.opponent_touched[np.arange(target.size), target]
        a = self.action
        ok = ((a == SHOOT) & shoot | (a == DRIBBLE) & dribble | (a == PASS) & passed
              | (a == INTERCEPT) & intercept | (a == CLEAR) & clear | (a == MARK) & mark)
        first = ok & ~self.succeeded
        self.succeeded |= ok
        return first
