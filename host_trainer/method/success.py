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
- clear (5), issue 4's definition "away from the home goal, toward a side wall or the
  opponent half, never across the home goal mouth": the ball was in our half (x < 0) at
  the episode start, the agent touched it in the episode, we have not sent the ball
  across our goal mouth since (from one side of y = 0 to the other, more sideways than
  up the field, within PENALTY_AREA_DEPTH of our goal line, along the straight path
  between the interval ends, from the interval of the first touch on, in an interval
  that ends with our team holding the ball and no opponent touch), no goal against in the
  episode, and now it is in the opponent half (x >= 0), or on a wing: beside our
  penalty area (|y| >= PENALTY_AREA_WIDTH / 2) and at least CLEAR_ADVANCE further up the
  field than at the episode start. The stricter old rule (opponent half only) is kept as
  `EpisodeState(clear_rule="half")` for comparison (benchmarks/skills.md reports both);
- mark (6): the agent stands within 150 mm of the segment from the marked opponent
  (the opponent field player nearest our goal) to our goal centre, on the goal side of
  that opponent, and the opponent did not touch the ball in this interval -- where the
  penalty-area rule allows: the agent outside our penalty area grown by half a robot's
  diagonal, near the part of the segment outside it; an opponent inside that grown area
  is marked from its edge, on the line goal -> opponent (`marking_in_place`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from engine_c import field

SHOOT, DRIBBLE, PASS, INTERCEPT, CLEAR, MARK = 1, 2, 3, 4, 5, 6
SHOT_MIN_SPEED = 300.0  # mm/s: slower balls are not shots
DRIBBLE_ADVANCE = 100.0  # mm toward the opponent goal line
MARK_DISTANCE = 150.0  # mm from the legal part of the opponent-to-goal segment
MARK_AREA_REACH = field.ROBOT_HALF * np.sqrt(2.0)  # a robot centre nearer the area touches it
CLEAR_ADVANCE = 200.0  # mm up the field a clear to the wing must carry the ball
CLEAR_RULES = ("away", "half")  # issue 4's definition (default); the old opponent-half rule
OWNER_NOBODY, OWNER_US, OWNER_THEM = -1, 0, 1


def next_owner(owner: np.ndarray, us_any: np.ndarray, them_any: np.ndarray,
               reset: np.ndarray) -> np.ndarray:
    """(B,) possession after a frame: the team whose robots alone touched the ball, else
    unchanged; nobody after a restart (`reset`) in which no robot touched it."""
    touched = np.where(us_any & ~them_any, OWNER_US,
                       np.where(them_any & ~us_any, OWNER_THEM, owner))
    return np.where(reset & ~(us_any | them_any), OWNER_NOBODY, touched)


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
    """(B,) the agent marks the opponent field player nearest our goal; and (B,) that
    opponent's index (1..4).

    Marking = standing on the line from our goal centre to the opponent, goal side, where
    the penalty-area rule lets a marker stand: the part of the segment opponent -> goal
    outside our penalty area grown by MARK_AREA_REACH (a robot there touches the area at
    no heading). The agent's centre must be outside that grown area and within
    MARK_DISTANCE of that part; when the opponent itself is inside the grown area no part
    of the segment is legal, and the mark point is where the line from the goal through
    the opponent leaves the grown area (its edge, beyond the opponent)."""
    goal = np.array([-field.HALF_LENGTH, 0.0])
    opp = theirs[:, 1:5]
    target = 1 + np.argmin(np.hypot(*(opp - goal).transpose(2, 0, 1)), axis=1)
    o = theirs[np.arange(theirs.shape[0]), target]
    ray = o - goal  # goal -> opponent
    depth = field.PENALTY_AREA_DEPTH + MARK_AREA_REACH
    half_w = field.PENALTY_AREA_WIDTH / 2.0 + MARK_AREA_REACH
    # where the ray goal -> opponent leaves the grown area: goal + t_exit * ray
    tx = np.where(ray[:, 0] > 0, depth / np.where(ray[:, 0] > 0, ray[:, 0], 1.0), np.inf)
    ty = np.where(ray[:, 1] != 0, half_w / np.where(ray[:, 1] != 0, np.abs(ray[:, 1]), 1.0),
                  np.inf)
    t_exit = np.minimum(tx, ty)
    on_goal = ~np.isfinite(t_exit)  # the opponent on the goal centre: straight out
    exit_pt = np.where(on_goal[:, None], goal + np.array([depth, 0.0]),
                       goal + np.where(on_goal, 0.0, t_exit)[:, None] * ray)
    # the legal part of the goal-side segment: [exit point, opponent]; the opponent
    # inside the grown area (t_exit >= 1): just the exit point
    far = np.where((t_exit >= 1.0)[:, None], exit_pt, o)
    seg = exit_pt - far
    length2 = np.maximum((seg**2).sum(axis=1), 1e-9)
    u = np.clip(((agent_xy - far) * seg).sum(axis=1) / length2, 0.0, 1.0)
    dist = np.hypot(*(agent_xy - (far + u[:, None] * seg)).T)
    outside = ~((agent_xy[:, 0] < -field.HALF_LENGTH + depth) & (np.abs(agent_xy[:, 1]) < half_w))
    # goal side of the opponent (not beyond it), unless the exit point itself is beyond it
    goal_side = (((agent_xy - o) * (goal - o)).sum(axis=1) > 0.0) | (t_exit >= 1.0)
    return goal_side & outside & (dist <= MARK_DISTANCE), target


def crossed_mouth(start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """(B,) the straight ball path start -> end (B, 2) crosses in front of our goal mouth:
    from one side of the goal's centre line (y = 0) to the other, more sideways than up
    the field (|dy| > dx), within the penalty area's depth of our goal line
    (x < -HALF_LENGTH + PENALTY_AREA_DEPTH)."""
    ys, ye = start[:, 1], end[:, 1]
    # across = more sideways than up the field (a ball hit away from the goal may cut y = 0)
    sides = (ys * ye < 0.0) & (np.abs(ye - ys) > end[:, 0] - start[:, 0])
    f = np.where(sides, ys / np.where(sides, ys - ye, 1.0), 0.0)
    x_cross = start[:, 0] + f * (end[:, 0] - start[:, 0])
    return sides & (x_cross < -field.HALF_LENGTH + field.PENALTY_AREA_DEPTH)


def cleared_away(ball: np.ndarray, ball_x0: np.ndarray) -> np.ndarray:
    """(B, 4) the ball (B, 2) is out of danger for episodes that started with the ball at
    x = ball_x0 (B, 4): in the opponent half, or on a wing beside our penalty area and
    CLEAR_ADVANCE further up the field."""
    x, y = ball[:, 0][:, None], ball[:, 1][:, None]
    wing = (np.abs(y) >= field.PENALTY_AREA_WIDTH / 2.0) & (x - ball_x0 >= CLEAR_ADVANCE)
    return (x >= 0.0) | wing


class EpisodeState:
    """Per (match, agent) memory of the current skill episode."""

    def __init__(self, batch: int, clear_rule: str = "away") -> None:
        if clear_rule not in CLEAR_RULES:
            raise ValueError(f"clear_rule must be one of {CLEAR_RULES}, got {clear_rule!r}")
        self.clear_rule = clear_rule
        self.mouth = np.zeros((batch, 4), dtype=bool)  # crossed our mouth / goal against
        self.last_ball: np.ndarray | None = None  # ball at the previous interval end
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
        self.mouth &= ~new
        self.ball_x0 = np.where(new, ball_x[:, None], self.ball_x0)
        self.owner0 = np.where(new, owner[:, None], self.owner0)
        return new

    def stop(self, mask: np.ndarray) -> None:
        """End the episodes in `mask` (B, 4) (no decision: a referee situation)."""
        self.action = np.where(mask, 0, self.action)

    def judge(self, ev: Evidence) -> np.ndarray:
        """(B, 4) bool: the running episode succeeded for the first time in this interval."""
        touched_now = ev.touched[:, 1:5]
        start = ev.ball_end if self.last_ball is None else self.last_ball
        # the path of this interval counts once the agent has touched the ball (before
        # this interval, or in it: then the whole interval path is judged, the stricter)
        # our doing only: our team holds the ball at the interval's end and no opponent
        # touched it in the interval (a deflection is not where we sent the ball)
        ours_moved = (ev.owner_end == OWNER_US) & ~ev.opponent_touched.any(axis=1)
        self.mouth |= ((self.touched | touched_now)
                       & (crossed_mouth(start, ev.ball_end) & ours_moved)[:, None])
        self.mouth |= (ev.goals_against > 0)[:, None]  # a goal against spoils a clear too
        self.last_ball = ev.ball_end.copy()
        self.touched |= touched_now
        us_now = ev.owner_end == OWNER_US
        x_end = ev.ball_end[:, 0][:, None]
        shoot = self.touched & ((ev.goals_for > 0) | on_target(ev.ball_end, ev.ball_vel_end))[
            :, None]
        dribble = touched_now & us_now[:, None] & (x_end - self.ball_x0 >= DRIBBLE_ADVANCE)
        passed = ev.pass_from[:, 1:5]
        intercept = (self.owner0 != OWNER_US) & self.touched & us_now[:, None]
        if self.clear_rule == "half":
            clear = (self.ball_x0 < 0.0) & self.touched & (x_end >= 0.0)
        else:
            clear = ((self.ball_x0 < 0.0) & self.touched & ~self.mouth
                     & cleared_away(ev.ball_end, self.ball_x0))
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
