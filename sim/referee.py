"""The referee, vectorised over a batch: goals, halves, fouls, stalemates, placements.

Situations are kept in absolute terms (which situation, for which team). Each
situation is described once, in the frame of the team it is for (its own goal
at -x): where the ball goes, a legal default pose for every robot, and what
makes a robot's pose illegal. docs/sim.md states the rules as read here.
"""

from __future__ import annotations

from enum import IntEnum
from functools import lru_cache

import numpy as np

from engine_c import field
from sim.config import SimConfig
from sim.physics import (
    ROBOT_PAIR_DISTANCE,
    Geometry,
    ball_robot_contact,
    contact_depth,
    robot_extents,
    robot_pair_overlaps,
    robots_clear_of_walls,
)


class Situation(IntEnum):
    """A referee situation (absolute; `situation_team` says whose it is)."""

    PLAY = 0
    KICKOFF = 1
    PENALTY = 2
    FREE_KICK = 3
    FREE_BALL = 4
    GOAL_KICK = 5


# docs/contracts.md codes: situation -> code "for us"; "for them" is one more.
STATE_STOP = 0
STATE_PLAY = 1
_US_CODE = np.array([STATE_PLAY, 2, 4, 6, 8, 10], dtype=np.int64)

# Fouls reported in StepInfo.fouls (-1 = none).
FOUL_NONE = -1
FOUL_DEFENDERS_GOAL_AREA = 0
FOUL_DEFENDERS_PENALTY_AREA = 1
FOUL_ATTACKERS_GOAL_AREA = 2
FOUL_KEEPER_HOLDING = 3
FOUL_NAMES = {
    FOUL_DEFENDERS_GOAL_AREA: "too many defenders in own goal area",
    FOUL_DEFENDERS_PENALTY_AREA: "too many defenders in own penalty area",
    FOUL_ATTACKERS_GOAL_AREA: "too many attackers in the opponent goal area",
    FOUL_KEEPER_HOLDING: "goalkeeper holding the ball",
}

# A keeper whose square is this close to the ball, with the ball in its goal area, holds it.
KEEPER_HOLD_DISTANCE_MM = 20.0
# Slack for "exactly at the required distance" in legality checks.
LEGAL_TOL_MM = 1e-3
_KEEPER_LINE_OFFSET = 60.0  # keeper's default distance in front of its goal line, mm
_GOAL_KICK_BALL_OFFSET = 120.0  # goal-kick ball spot in front of the goal line, mm
_BEHIND_BALL = 80.0  # a kicker's default centre behind the ball, mm
# The largest half size of a robot's bounding box (any heading), with a rounding margin.
_ROBOT_BOX_REACH = field.ROBOT_HALF * np.sqrt(2.0) + 1e-6
_OWN = np.array([0, 3])  # area-count columns 2 g + t with g = t
_THEIRS = np.array([2, 1])  # g = 1 - t


def code_for(situation: np.ndarray, situation_team: np.ndarray, team: int) -> np.ndarray:
    """Team-relative game-state codes (B,) of docs/contracts.md (no STOP here)."""
    codes = _US_CODE[situation]
    them = (situation != Situation.PLAY) & (situation_team != team)
    return codes + them.astype(np.int64)


def ball_mark(situation: Situation | int, geom: Geometry) -> tuple[float, float]:
    """Where the ball is placed, in the frame of the team the situation is for (free ball:
    the mark with y > 0 of that team's own half; mirror y for the other quadrant)."""
    hl = geom.half_length
    marks = {
        Situation.KICKOFF: (0.0, 0.0),
        Situation.PENALTY: (hl - field.PENALTY_MARK_DISTANCE, 0.0),
        Situation.FREE_KICK: (field.FREE_BALL_MARK_X, 0.0),
        Situation.FREE_BALL: (-field.FREE_BALL_MARK_X, field.FREE_BALL_MARK_Y),
        Situation.GOAL_KICK: (-hl + _GOAL_KICK_BALL_OFFSET, 0.0),
    }
    if Situation(situation) == Situation.PLAY:
        raise ValueError("PLAY has no ball mark")
    return marks[Situation(situation)]


@lru_cache(maxsize=8)
def _formation_table(geom: Geometry) -> np.ndarray:
    """Default poses (6, 2, 5, 3): situation, [team it is for, other team], robot, pose,
    in the frame of the team the situation is for. Row PLAY holds the kick-off poses."""
    hl = geom.half_length
    k = hl - _KEEPER_LINE_OFFSET
    pi = np.pi
    bx, by = ball_mark(Situation.PENALTY, geom)
    gx, _ = ball_mark(Situation.GOAL_KICK, geom)
    fx, _ = ball_mark(Situation.FREE_KICK, geom)
    kickoff = [
        [(-k, 0, 0), (-_BEHIND_BALL, 0, 0), (-350, 350, 0), (-350, -350, 0), (-650, 0, 0)],
        [(k, 0, pi), (320, 0, pi), (350, 400, pi), (350, -400, pi), (650, 0, pi)],
    ]
    penalty = [
        [(-k, 0, 0), (bx - _BEHIND_BALL, by, 0), (-200, 450, 0), (-200, -450, 0),
         (-450, 0, 0)],
        [(hl - 40.0, 0, pi / 2), (-200, 150, pi), (-200, -150, pi), (-200, 750, pi),
         (-200, -750, pi)],
    ]
    free_kick = [
        [(-k, 0, 0), (fx - _BEHIND_BALL, 0, 0), (200, 350, 0), (200, -350, 0), (-400, 0, 0)],
        [(k, 0, pi), (850, 250, pi), (850, -250, pi), (550, 400, pi), (550, -400, pi)],
    ]
    free_ball = [
        [(-k, 0, 0), (-field.FREE_BALL_MARK_X - field.FREE_BALL_ROBOT_DISTANCE,
                      field.FREE_BALL_MARK_Y, 0), (-550, 250, 0), (-300, -300, 0),
         (-700, -250, 0)],
        [(k, 0, pi), (-field.FREE_BALL_MARK_X + field.FREE_BALL_ROBOT_DISTANCE,
                      field.FREE_BALL_MARK_Y, pi), (-200, 200, pi), (0, -400, pi),
         (300, 0, pi)],
    ]
    goal_kick = [
        [(gx - _BEHIND_BALL, 0, 0), (-500, 300, 0), (-500, -300, 0), (-250, 550, 0),
         (-250, -550, 0)],
        [(k, 0, pi), (-600, 0, pi), (-300, 150, pi), (-300, -150, pi), (100, 0, pi)],
    ]
    table = np.array([kickoff, kickoff, penalty, free_kick, free_ball, goal_kick], dtype=float)
    table.flags.writeable = False  # cached: shared by every call
    return table


@lru_cache(maxsize=8)
def _marks_table(geom: Geometry) -> np.ndarray:
    marks = np.array([(0.0, 0.0)] + [ball_mark(s, geom) for s in list(Situation)[1:]],
                     dtype=float)
    marks.flags.writeable = False  # cached: shared by every call
    return marks


def _to_absolute(xyt: np.ndarray, sign: np.ndarray) -> np.ndarray:
    """Poses (..., 3) from a team frame to absolute; sign (B,) broadcast on the first axis."""
    shape = (-1,) + (1,) * (xyt.ndim - 2)
    s = sign.reshape(shape)
    out = np.empty_like(xyt)
    out[..., 0] = s * xyt[..., 0]
    out[..., 1] = s * xyt[..., 1]
    out[..., 2] = np.where(s > 0, xyt[..., 2], xyt[..., 2] + np.pi)
    out[..., 2] = (out[..., 2] + np.pi) % (2.0 * np.pi) - np.pi
    return out


def team_sign(team: int | np.ndarray, half: np.ndarray) -> np.ndarray:
    """+1 where the team's own frame is the absolute frame, -1 where it is turned by pi.

    Team 0 defends -x in half 0 and +x in half 1; team 1 the opposite.
    """
    return np.where((np.asarray(half) + np.asarray(team)) % 2 == 0, 1.0, -1.0)


def default_placements(
    situation: np.ndarray,
    situation_team: np.ndarray,
    half: np.ndarray,
    mark_y_sign: np.ndarray | None = None,
    geom: Geometry | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Legal robot poses (B, 2, 5, 3) and the ball spot (B, 2), absolute frame, batched.

    `situation` PLAY gives the kick-off placement. For FREE_BALL, `mark_y_sign` (B,)
    (+1/-1, absolute y of the ball's quadrant; default +1) picks the mark.
    """
    geom = geom or Geometry(field.HALF_LENGTH, field.HALF_WIDTH)
    situation = np.asarray(situation, dtype=np.int64)
    situation_team = np.asarray(situation_team, dtype=np.int64)
    half = np.asarray(half, dtype=np.int64)
    b = situation.shape[0]
    sign = team_sign(situation_team, half)
    table = _formation_table(geom)[situation]  # (B, 2, 5, 3): [for team, other team]
    ball = _marks_table(geom)[situation].copy()  # (B, 2) in the situation team's frame
    if mark_y_sign is None:
        mark_y_sign = np.ones(b)
    # The free-ball table is drawn for the mark at +y of the team frame; mirror it when
    # the absolute quadrant's y, seen from that team, is negative.
    flip = (situation == Situation.FREE_BALL) & (np.asarray(mark_y_sign) * sign < 0)
    table[flip, :, :, 1] *= -1.0
    table[flip, :, :, 2] *= -1.0
    ball[flip, 1] *= -1.0
    abs_table = _to_absolute(table.reshape(b, 10, 3), sign).reshape(b, 2, 5, 3)
    poses = np.empty_like(abs_table)
    first = situation_team == 0
    poses[:, 0] = np.where(first[:, None, None], abs_table[:, 0], abs_table[:, 1])
    poses[:, 1] = np.where(first[:, None, None], abs_table[:, 1], abs_table[:, 0])
    ball_abs = ball * sign[:, None]
    return poses, ball_abs


def default_placement(
    situation: Situation | int, team: int, half: int = 0, mark_y_sign: float = 1.0,
    geom: Geometry | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Legal poses (2, 5, 3) of both teams and the ball spot (2,) for one match, absolute
    frame: `situation` for `team` in `half` (see `default_placements`)."""
    if team not in (0, 1) or half not in (0, 1):
        raise ValueError(f"team and half must be 0 or 1, got team={team}, half={half}")
    poses, ball = default_placements(
        np.array([int(situation)]), np.array([team]), np.array([half]),
        np.array([mark_y_sign]), geom,
    )
    return poses[0], ball[0]


def _square_distance_to_point(poses: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Distance (B, ...) from each robot square to a point (B, 2) (0 when inside)."""
    depth, _, _ = ball_robot_contact(point, poses)
    return np.maximum(field.BALL_RADIUS - depth, 0.0)


def robot_legality(
    poses: np.ndarray, ball: np.ndarray, situation: np.ndarray, situation_team: np.ndarray,
    half: np.ndarray, geom: Geometry | None = None,
) -> np.ndarray:
    """(B, 2, 5) True where a robot's pose obeys the placement rule of the situation.

    Rules that limit a count (one kicker in the centre circle, one penalty kicker) allow
    the robot nearest the ball and mark the others illegal. Overlaps are not checked here.
    """
    geom = geom or Geometry(field.HALF_LENGTH, field.HALF_WIDTH)
    b = poses.shape[0]
    sign = team_sign(situation_team, half)  # frame of the team the situation is for
    s = sign[:, None, None]
    # Both teams' poses in that frame: index 0 = the team the situation is for.
    own = np.where((situation_team == 0)[:, None, None, None], poses,
                   poses[:, ::-1])
    x = s * own[..., 0]
    y = s * own[..., 1]
    theta = own[..., 2]
    ext, _ = robot_extents(theta)
    bx = sign * ball[:, 0]
    by = sign * ball[:, 1]
    ball_k = np.stack((bx, by), axis=1)
    legal = np.ones((b, 2, 5), dtype=bool)
    hl = geom.half_length
    sit = situation[:, None, None]
    dist_ball = np.sqrt((x - bx[:, None, None]) ** 2 + (y - by[:, None, None]) ** 2)
    nearest = dist_ball == np.min(dist_ball, axis=2, keepdims=True)
    nearest &= np.cumsum(nearest, axis=2) == 1  # one robot per team on ties
    team_is = np.arange(2)[None, :, None]
    # Kick-off: everybody in their own half; the other team outside the centre circle;
    # at most one robot (the one nearest the ball) of the kicking team inside it.
    own_half = np.where(team_is == 0, x + ext <= LEGAL_TOL_MM, x - ext >= -LEGAL_TOL_MM)
    centre = np.zeros((b, 2))
    circle_gap = _square_distance_to_point(own.reshape(b, 10, 3), centre).reshape(b, 2, 5)
    outside_circle = circle_gap >= field.CENTRE_CIRCLE_RADIUS - LEGAL_TOL_MM
    kickoff_ok = own_half & np.where(team_is == 0, outside_circle | nearest, outside_circle)
    # Penalty: the kicker (nearest the ball) behind the ball, the defending keeper in its
    # goal area, everybody else in the half away from the penalty.
    away_half = x + ext <= LEGAL_TOL_MM
    keeper_in_area = (x >= hl - field.GOAL_AREA_DEPTH) & (
        np.abs(y) <= field.GOAL_AREA_WIDTH / 2.0
    )
    robot_is = np.arange(5)[None, None, :]
    penalty_ok = np.where(
        team_is == 0,
        np.where(nearest, x < bx[:, None, None], away_half),
        np.where(robot_is == 0, keeper_in_area, away_half),
    )
    # Free kick: the other team keeps FREE_BALL_ROBOT_DISTANCE from the ball.
    keep_off = dist_ball >= field.FREE_BALL_ROBOT_DISTANCE - LEGAL_TOL_MM
    free_kick_ok = np.where(team_is == 0, True, keep_off)
    # Free ball: every robot keeps FREE_BALL_ROBOT_DISTANCE from the ball.
    free_ball_ok = keep_off
    # Goal kick: the kicking keeper in its goal area, no other robot of its team there,
    # the other team wholly outside the kicking team's penalty area.
    own_goal_area = (x - ext <= -hl + field.GOAL_AREA_DEPTH) & (
        np.abs(y) - ext <= field.GOAL_AREA_WIDTH / 2.0
    )
    in_own_keeper_area = (x <= -hl + field.GOAL_AREA_DEPTH) & (
        np.abs(y) <= field.GOAL_AREA_WIDTH / 2.0
    )
    outside_penalty = (x - ext > -hl + field.PENALTY_AREA_DEPTH) | (
        np.abs(y) - ext > field.PENALTY_AREA_WIDTH / 2.0
    )
    goal_kick_ok = np.where(
        team_is == 0,
        np.where(robot_is == 0, in_own_keeper_area, ~own_goal_area),
        outside_penalty,
    )
    legal = np.select(
        [sit == Situation.KICKOFF, sit == Situation.PENALTY, sit == Situation.FREE_KICK,
         sit == Situation.FREE_BALL, sit == Situation.GOAL_KICK],
        [kickoff_ok, penalty_ok, free_kick_ok, free_ball_ok, goal_kick_ok],
        default=legal,
    )
    # No robot may stand on the ball.
    ball_depth, _, _ = ball_robot_contact(ball_k, np.stack((x, y, theta), -1).reshape(b, 10, 3))
    legal &= (ball_depth <= 1e-6).reshape(b, 2, 5)
    # Back from the situation team's indexing to teams 0/1.
    return np.where((situation_team == 0)[:, None, None], legal, legal[:, ::-1])


def placement_is_legal(
    poses: np.ndarray, ball: np.ndarray, situation: np.ndarray, situation_team: np.ndarray,
    half: np.ndarray, geom: Geometry | None = None,
) -> np.ndarray:
    """(B,) True where every robot obeys the situation's placement rule, stands clear of the
    walls, of the ball and of every other robot. poses (B, 2, 5, 3), ball (B, 2)."""
    geom = geom or Geometry(field.HALF_LENGTH, field.HALF_WIDTH)
    b = poses.shape[0]
    rules_and_walls = _legal_poses(poses, ball, situation, situation_team, half, geom)
    apart = ~robot_pair_overlaps(poses.reshape(b, 10, 3))
    return np.all(rules_and_walls.reshape(b, 10) & apart, axis=1)


def enforce_placement(
    poses: np.ndarray, ball: np.ndarray, situation: np.ndarray, situation_team: np.ndarray,
    half: np.ndarray, mark_y_sign: np.ndarray, matches: np.ndarray, geom: Geometry,
) -> np.ndarray:
    """Move every robot of the given matches that stands illegally to its default pose,
    in place; a robot in the way of a moved one is moved too. Returns the (B, 2, 5) mask
    of robots moved. Only the rows of `matches` are looked at (the rest are untouched).

    A move can make a robot that stood legally illegal (a penalty's kicker is the robot
    nearest the ball: one moved to the kicker's spot turns the old nearest, legal behind
    the ball, into a robot that must be in the other half), so the check repeats on the
    new poses; a match still illegal after ENFORCE_PASSES goes wholly to its default
    placement, which is legal by construction (test_every_default_placement_is_legal)."""
    rows = np.flatnonzero(matches)
    moved = np.zeros(poses.shape[:3], dtype=bool)
    if rows.size == 0:
        return moved
    sub = poses[rows]
    k = rows.size
    situation, situation_team, half = situation[rows], situation_team[rows], half[rows]
    default, _ = default_placements(situation, situation_team, half, mark_y_sign[rows], geom)
    sub_moved = np.zeros((k, 2, 5), dtype=bool)
    for _ in range(ENFORCE_PASSES):
        illegal = ~_legal_poses(sub, ball[rows], situation, situation_team, half, geom)
        if not illegal.any():
            break
        sub_moved |= _move_to_default(sub, default, illegal)
    else:
        still = ~placement_is_legal(sub, ball[rows], situation, situation_team, half, geom)
        sub[still] = default[still]
        sub_moved[still] = True
    moved[rows] = sub_moved
    poses[rows] = sub
    return moved


ENFORCE_PASSES = 4
"""Rounds of 'move the illegal robots to their defaults' before a match is reset whole."""


def _legal_poses(poses: np.ndarray, ball: np.ndarray, situation: np.ndarray,
                 situation_team: np.ndarray, half: np.ndarray, geom: Geometry) -> np.ndarray:
    """(k, 2, 5) the situation's placement rule and the walls, per robot."""
    k = poses.shape[0]
    legal = robot_legality(poses, ball, situation, situation_team, half, geom)
    return legal & robots_clear_of_walls(poses.reshape(k, 10, 3), geom).reshape(k, 2, 5)


def move_off_ball(poses: np.ndarray, ball: np.ndarray, default: np.ndarray,
                  matches: np.ndarray) -> np.ndarray:
    """Robots of the given matches that the ball (just placed at its mark) overlaps go to
    their `default` poses (B, 2, 5, 3), in place, with the chain of `enforce_placement`.
    Returns the (B, 2, 5) mask of robots moved. Only the rows of `matches` are looked at."""
    rows = np.flatnonzero(matches)
    moved = np.zeros(poses.shape[:3], dtype=bool)
    if rows.size == 0:
        return moved
    sub = poses[rows]
    k = rows.size
    depth, _, _ = ball_robot_contact(ball[rows], sub.reshape(k, 10, 3))
    moved[rows] = _move_to_default(sub, default[rows], (depth > 1e-6).reshape(k, 2, 5))
    poses[rows] = sub
    return moved


def _move_to_default(poses: np.ndarray, default: np.ndarray, moved: np.ndarray) -> np.ndarray:
    """Move the `moved` robots to `default`, then every robot too close to another, until
    none is (all at default is legal, so this ends). Returns the final moved mask."""
    b = poses.shape[0]
    moved = moved.copy()
    for _ in range(12):
        poses[moved] = default[moved]
        flat = poses.reshape(b, 10, 3)
        extra = _pairs_too_close(flat).reshape(b, 2, 5) & ~moved
        if not extra.any():
            break
        moved |= extra
    return moved


def _pairs_too_close(flat: np.ndarray) -> np.ndarray:
    xy = flat[..., :2]
    diff = xy[:, None, :, :] - xy[:, :, None, :]
    dist = np.sqrt(np.sum(diff * diff, axis=-1))
    n = flat.shape[1]
    dist[:, np.arange(n), np.arange(n)] = np.inf
    return np.any(dist < ROBOT_PAIR_DISTANCE - 1e-6, axis=2)


class Referee:
    """Per-match referee memory (stalemate and keeper-hold timers) and the rules."""

    def __init__(self, config: SimConfig, batch: int) -> None:
        self.config = config
        self.geom = Geometry.from_config(config)
        self.stalemate_anchor = np.zeros((batch, 2))
        self.stalemate_time = np.zeros(batch)
        self.keeper_hold_time = np.zeros((batch, 2))
        self.since_restart = np.zeros(batch)
        self.mark_y_sign = np.ones(batch)

    def reset(self) -> None:
        self.stalemate_anchor[:] = 0.0
        self.stalemate_time[:] = 0.0
        self.keeper_hold_time[:] = 0.0
        self.since_restart[:] = 0.0
        self.mark_y_sign[:] = 1.0

    def goals(self, ball: np.ndarray, half: np.ndarray) -> np.ndarray:
        """(B, 2) int goals scored now: the ball wholly over a goal line inside the mouth."""
        r = field.BALL_RADIUS
        over = np.abs(ball[:, 0]) > self.geom.half_length + r
        inside = np.abs(ball[:, 1]) < self.geom.goal_half_width
        scored = over & inside
        out = np.zeros((ball.shape[0], 2), dtype=np.int64)
        if not scored.any():
            return out
        side = np.sign(ball[:, 0])
        # The team that defends that side concedes; team 0 defends -x in half 0.
        team0_defends = np.where(half == 0, -1.0, 1.0)
        out[:, 0] = scored & (side != team0_defends)
        out[:, 1] = scored & (side == team0_defends)
        return out

    def fouls(self, poses: np.ndarray, ball: np.ndarray, half: np.ndarray, dt: float,
              playing: np.ndarray, extent: np.ndarray | None = None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Fouls in play: returns (foul code (B,) or -1, situation (B,), team it is for (B,)).

        A robot is in an area when its bounding box touches it (the goal box behind the
        line counts as part of both areas). `extent` (B, 10), if given, is the robots'
        bounding-box half size `robot_extents(theta)[0]` (the physics has it already).
        """
        cfg = self.config
        b = poses.shape[0]
        hl = self.geom.half_length
        sign0 = team_sign(0, half)
        own_ga, own_pa, their_ga = self._area_counts(poses, sign0, extent)
        # Keeper holding: keeper next to the ball with the ball in its own goal area.
        ball_toward0 = ball[:, 0] * -sign0
        ball_toward = np.stack((ball_toward0, -ball_toward0), axis=1)
        ball_in_ga = (ball_toward >= hl - field.GOAL_AREA_DEPTH) & (
            np.abs(ball[:, 1:2]) <= field.GOAL_AREA_WIDTH / 2.0 + field.BALL_RADIUS
        )
        holding = playing[:, None] & ball_in_ga
        rows, teams = np.nonzero(holding)
        if rows.size:
            # The keeper's distance to the ball, only where it can matter (rare).
            keepers = poses[rows, teams, 0]
            gap = -contact_depth(ball[rows, 0], ball[rows, 1], keepers[:, 0], keepers[:, 1],
                                 np.cos(keepers[:, 2]), np.sin(keepers[:, 2]))
            holding[rows, teams] = gap <= KEEPER_HOLD_DISTANCE_MM
        self.keeper_hold_time = np.where(holding, self.keeper_hold_time + dt, 0.0)
        held = self.keeper_hold_time >= cfg.keeper_hold_seconds - 1e-9
        # Team t's defence fouls (column t) give a penalty to the other team; the first
        # rule broken names the foul.
        reason = np.where(
            own_ga > cfg.max_defenders_goal_area, FOUL_DEFENDERS_GOAL_AREA,
            np.where(own_pa > cfg.max_defenders_penalty_area, FOUL_DEFENDERS_PENALTY_AREA,
                     np.where(held, FOUL_KEEPER_HOLDING, FOUL_NONE)))
        # Area fouls wait out the grace after a restart; holding is timed on its own clock.
        self.since_restart = np.where(playing, self.since_restart + dt, self.since_restart)
        area_live = (playing & (self.since_restart >= cfg.area_foul_grace_seconds - 1e-9))[:, None]
        reason = np.where(area_live | (reason == FOUL_KEEPER_HOLDING), reason, FOUL_NONE)
        penalty_against = playing[:, None] & (reason != FOUL_NONE)
        # Team t's attackers in the other goal area give the other team a goal kick.
        goal_kick_against = area_live & (their_ga > cfg.max_attackers_goal_area)
        foul = np.full(b, FOUL_NONE, dtype=np.int64)
        sit = np.full(b, int(Situation.PLAY), dtype=np.int64)
        team_for = np.zeros(b, dtype=np.int64)
        if not (penalty_against.any() or goal_kick_against.any()):
            return foul, sit, team_for
        pen_any = penalty_against[:, 0] | penalty_against[:, 1]
        gk_any = (goal_kick_against[:, 0] | goal_kick_against[:, 1]) & ~pen_any
        # Two fouls at once cannot both be called: team 0's is called first (rare).
        pen_fouler = np.where(penalty_against[:, 0], 0, 1)
        gk_fouler = np.where(goal_kick_against[:, 0], 0, 1)
        foul[gk_any] = FOUL_ATTACKERS_GOAL_AREA
        foul[pen_any] = reason[pen_any, pen_fouler[pen_any]]
        sit[gk_any] = int(Situation.GOAL_KICK)
        sit[pen_any] = int(Situation.PENALTY)
        team_for[gk_any] = 1 - gk_fouler[gk_any]
        team_for[pen_any] = 1 - pen_fouler[pen_any]
        return foul, sit, team_for

    def _area_counts(self, poses: np.ndarray, sign0: np.ndarray, extent: np.ndarray | None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(B, 2) per team: robots touching its own goal area, its own penalty area, and
        the other team's goal area (bounding box overlaps the area; the goal box behind
        the line counts). Only robots near enough to a penalty area (which holds the goal
        area) for any heading are looked at; the rest touch no area."""
        b = poses.shape[0]
        hl = self.geom.half_length
        x = poses[..., 0].reshape(-1)
        y = poses[..., 1].reshape(-1)
        near = np.abs(x) >= hl - field.PENALTY_AREA_DEPTH - _ROBOT_BOX_REACH
        near &= np.abs(y) <= field.PENALTY_AREA_WIDTH / 2.0 + _ROBOT_BOX_REACH
        idx = np.flatnonzero(near)
        if extent is None:
            ext, _ = robot_extents(poses[..., 2].reshape(-1)[idx])
        else:
            ext = extent.reshape(-1)[idx]
        match = idx // 10
        # Position along the axis toward team 0's goal; team 1's goal is the other way.
        toward0 = x[idx] * -sign0[match]
        y_in = np.abs(y[idx]) - ext
        near0 = toward0 + ext
        near1 = ext - toward0
        key = match * 4 + (idx % 10) // 5  # (match, goal g, team t) -> 4 match + 2 g + t
        counts = []
        for depth, width in ((field.GOAL_AREA_DEPTH, field.GOAL_AREA_WIDTH),
                             (field.PENALTY_AREA_DEPTH, field.PENALTY_AREA_WIDTH)):
            width_ok = y_in <= width / 2.0
            keys = np.concatenate((key[(near0 >= hl - depth) & width_ok],
                                   key[(near1 >= hl - depth) & width_ok] + 2))
            counts.append(np.bincount(keys, minlength=4 * b).reshape(b, 4))
        ga_count, pa_count = counts  # columns: 2 g + t for goal g, team t
        # own area: goal t of team t (columns 0, 3); the other's goal area: 2 (1 - t) + t.
        return ga_count[:, _OWN], pa_count[:, _OWN], ga_count[:, _THEIRS]

    def stalemate(self, ball: np.ndarray, dt: float, playing: np.ndarray) -> np.ndarray:
        """Advance the stalemate clock; (B,) True where a free ball is due.

        The ball makes progress when it leaves the circle of `stalemate_radius_mm` around
        the anchor (where it was when the clock last restarted).
        """
        d = ball - self.stalemate_anchor
        d *= d
        moved = d[:, 0] + d[:, 1] > self.config.stalemate_radius_mm ** 2  # (the axis-1 sum)
        restart = moved | ~playing
        np.copyto(self.stalemate_anchor, ball, where=restart[:, None])
        self.stalemate_time = np.where(restart, 0.0, self.stalemate_time + dt)
        return playing & (self.stalemate_time >= self.config.stalemate_seconds - 1e-9)

    def restart_clocks(self, ball: np.ndarray, matches: np.ndarray) -> None:
        """Play resumes: the stalemate and keeper clocks start again."""
        self.stalemate_anchor[matches] = ball[matches]
        self.stalemate_time[matches] = 0.0
        self.keeper_hold_time[matches] = 0.0
        self.since_restart[matches] = 0.0
