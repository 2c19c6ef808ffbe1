"""Scripted teams of four strengths, `tier1` (weak) to `tier4` (strong).

All of them are vectorised over the batch (no Python loop over matches or
robots), see only their own vision frame (own goal at -x), and drive to the
referee's placement poses (`sim.referee.default_placements`) in referee
situations. Robot 0 is the keeper. tier3 and tier4 keep the area rules
(no field player in the own goal area, only the ball chaser in the own
penalty area or their goal area); tier1 and tier2 do not care.

- tier1: wanders slowly (30 % of the wheel speed limit) between random waypoints; the
  keeper wanders in its goal area.
- tier2: the four field players all chase the ball straight on at 55 % speed, pushing it
  wherever they hit it; the keeper follows the ball's y on its goal line.
- tier3 (90 % speed): a keeper on the goal line, two defenders that hold the own half
  and clear a ball that comes into it, two attackers of which the nearer goes round
  the ball and pushes it at the goal half away from their keeper, the other trails.
- tier4 (full speed): roles by cost every frame: the best-placed player lines up a
  shot at the spot of their goal with the clearest path (or steps past a blocker),
  leading the ball by its predicted path; the next supports; the others mark the most
  dangerous opponents in the own half; the keeper moves to where the ball's path
  crosses the goal mouth.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from engine_c import field
from sim.drive import DriveLimits, go_to_point, go_to_pose, turn_to, wrap_angle
from sim.streams import MatchStreams
from sim.team import STATE_PLAY, Team

if TYPE_CHECKING:
    from sim.vision import VisionFrame

# Action labels of docs/contracts.md, shown in the replay.
SHOOT, DRIBBLE, PASS, INTERCEPT, CLEAR, MARK = 1, 2, 3, 4, 5, 6

# Where a robot centre may go: inside the walls with a small margin.
X_LIMIT = field.HALF_LENGTH - field.ROBOT_HALF - 5.0
Y_LIMIT = field.HALF_WIDTH - field.ROBOT_HALF - 5.0
OWN_GOAL = np.array([-field.HALF_LENGTH, 0.0])
THEIR_GOAL = np.array([field.HALF_LENGTH, 0.0])
KEEPER_X = -field.HALF_LENGTH + field.ROBOT_HALF + 15.0
KEEPER_Y_LIMIT = field.GOAL_HALF_WIDTH - 10.0
# Centre-to-centre distance of a robot just touching the ball.
CONTACT = field.ROBOT_HALF + field.BALL_RADIUS
FIRST_SITUATION_CODE, LAST_SITUATION_CODE = 2, 11  # kick-off us .. goal kick them
BALL_SPEED_SMOOTHING = 0.5  # weight of the newest frame in the ball-velocity estimate
KICKER_SECONDS = 1.5  # how long the placed kicker owns the ball after our restart


def clip_to_field(point: np.ndarray) -> np.ndarray:
    """Target points `(..., 2)` clipped to where a robot centre fits."""
    return np.stack(
        (np.clip(point[..., 0], -X_LIMIT, X_LIMIT), np.clip(point[..., 1], -Y_LIMIT, Y_LIMIT)),
        axis=-1,
    )


def unit(vector: np.ndarray) -> np.ndarray:
    """Unit vectors `(..., 2)`; a zero vector becomes +x."""
    norm = np.hypot(vector[..., 0], vector[..., 1])[..., None]
    safe = np.where(norm > 1e-9, vector / np.maximum(norm, 1e-9), 0.0)
    return np.where(norm > 1e-9, safe, np.array([1.0, 0.0]))


ORBIT_RADIUS = CONTACT + 50.0  # mm from the ball's centre while going round it
ORBIT_STEP = 0.8  # rad of the orbit the target leads the robot by
STRIKE_ALIGNMENT = 0.35  # rad: a robot turned further from the shot line turns before it pushes
WALL_BAND = 70.0  # a ball this close to a wall cannot be pushed off it from the wall side


def wall_aware_aim(ball: np.ndarray, aim: np.ndarray) -> np.ndarray:
    """The aim `(B, 2)`, changed for a ball against a wall: along the wall instead.

    Against a side wall the ball is pushed along it toward their end (the corner
    triangle then turns it inward); against their end wall, along it toward
    the goal mouth; against our end wall, along it away from our goal.
    """
    x, y = ball[:, 0], ball[:, 1]
    ahead = np.stack((x + 400.0, y), axis=-1)
    to_middle = np.stack((x, y - np.sign(y) * 400.0), axis=-1)
    away_from_goal = np.stack((x, y + np.where(y >= 0.0, 1.0, -1.0) * 400.0), axis=-1)
    side = np.abs(y) > field.HALF_WIDTH - WALL_BAND
    their_end = (x > field.HALF_LENGTH - WALL_BAND) & (np.abs(y) > field.GOAL_HALF_WIDTH)
    our_end = (x < -field.HALF_LENGTH + WALL_BAND) & (np.abs(y) > field.GOAL_HALF_WIDTH)
    out = np.where(side[:, None], ahead, aim)
    out = np.where(their_end[:, None], to_middle, out)
    return np.where(our_end[:, None], away_from_goal, out)


def push_target(
    pose: np.ndarray, ball: np.ndarray, aim: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Where to drive to push the ball toward `aim`, and whether that is the strike.

    `pose (..., 3)`, `ball` and `aim` broadcast to `(..., 2)`. Behind the ball and
    lined up: drive through it (strike, no braking). Nearly behind: the staging
    point behind the ball. Elsewhere: orbit the ball at a distance, a bounded
    angle per frame toward the staging side, so the robot never pushes the
    ball the wrong way on its way round.
    """
    ball = np.broadcast_to(ball, pose[..., :2].shape)
    direction = unit(aim - ball)
    normal = np.stack((-direction[..., 1], direction[..., 0]), axis=-1)
    rel = pose[..., :2] - ball
    along = np.sum(rel * direction, axis=-1)  # < 0: behind the ball
    lateral = np.sum(rel * normal, axis=-1)
    behind = along < -0.6 * CONTACT
    on_line = behind & (np.abs(lateral) < 15.0 + 0.25 * -along)
    # facing along the line either way (a cube robot drives as well backward)
    line_angle = np.arctan2(direction[..., 1], direction[..., 0])
    aligned = np.abs(wrap_angle(2.0 * (pose[..., 2] - line_angle))) < 2.0 * STRIKE_ALIGNMENT
    strike = on_line & aligned
    staging = ball - direction * (CONTACT + 45.0)
    robot_angle = np.arctan2(rel[..., 1], rel[..., 0])
    behind_angle = np.arctan2(-direction[..., 1], -direction[..., 0])
    gap = wrap_angle(behind_angle - robot_angle)
    orbit_angle = robot_angle + np.clip(gap, -ORBIT_STEP, ORBIT_STEP)
    orbit = ball + ORBIT_RADIUS * np.stack((np.cos(orbit_angle), np.sin(orbit_angle)), axis=-1)
    through = ball + direction * 200.0
    near_line = behind & (np.abs(gap) < ORBIT_STEP)
    # on the line but turned away: aim at the ball itself, so the robot turns in place
    target = np.where(
        strike[..., None], through,
        np.where(on_line[..., None], ball, np.where(near_line[..., None], staging, orbit)),
    )
    return target, strike


def push_ball(
    pose: np.ndarray, ball: np.ndarray, aim: np.ndarray, limits: DriveLimits
) -> np.ndarray:
    """Wheel speeds that push the ball toward `aim` (see `push_target`)."""
    target, strike = push_target(pose, ball, aim)
    return go_to_point(pose, clip_to_field(target), limits, slow_down=~strike)


# Areas a field player keeps out of, grown by a robot's reach (the referee counts a
# robot whose square touches an area) and a margin: (x_min, x_max, half width).
# The margin covers the braking distance of a fast robot (v^2 / 2a is about 200 mm at
# full speed; robots rarely run full speed straight at an area).
AREA_REACH = field.ROBOT_HALF * np.sqrt(2.0) + 60.0
OWN_GOAL_AREA = (-np.inf, -field.HALF_LENGTH + field.GOAL_AREA_DEPTH + AREA_REACH,
                 field.GOAL_AREA_WIDTH / 2.0 + AREA_REACH)
OWN_PENALTY_AREA = (-np.inf, -field.HALF_LENGTH + field.PENALTY_AREA_DEPTH + AREA_REACH,
                    field.PENALTY_AREA_WIDTH / 2.0 + AREA_REACH)
THEIR_GOAL_AREA = (field.HALF_LENGTH - field.GOAL_AREA_DEPTH - AREA_REACH, np.inf,
                   field.GOAL_AREA_WIDTH / 2.0 + AREA_REACH)
ROUTE_SAMPLES = np.linspace(0.0, 1.0, 9)


def in_box(points: np.ndarray, box: tuple[float, float, float]) -> np.ndarray:
    x_min, x_max, half_y = box
    x, y = points[..., 0], points[..., 1]
    return (x > x_min) & (x < x_max) & (np.abs(y) < half_y)


def avoid_box(points: np.ndarray, box: tuple[float, float, float]) -> np.ndarray:
    """Points `(..., 2)` inside the box moved to its nearest edge."""
    x_min, x_max, half_y = box
    x, y = points[..., 0], points[..., 1]
    inside = in_box(points, box)
    to_low, to_high, to_side = x - x_min, x_max - x, half_y - np.abs(y)
    exit_x = np.where(to_low < to_high, x_min, x_max)
    use_x = np.minimum(to_low, to_high) < to_side
    new_x = np.where(inside & use_x, exit_x, x)
    new_y = np.where(inside & ~use_x, np.where(y >= 0.0, half_y, -half_y), y)
    return np.stack((new_x, new_y), axis=-1)


def route_around(position: np.ndarray, target: np.ndarray,
                 box: tuple[float, float, float]) -> np.ndarray:
    """A target `(..., 2)` that keeps the robot at `position` out of the box on its way.

    The target itself is moved out of the box; a robot inside leaves by the
    nearest edge; a straight path through the box goes by the box's front
    corner on the target's side first.
    """
    x_min, x_max, half_y = box
    low = np.minimum(position, target)
    high = np.maximum(position, target)
    if not np.any((low[..., 0] < x_max) & (high[..., 0] > x_min) & (low[..., 1] < half_y)
                  & (high[..., 1] > -half_y)):
        return target  # no path's bounding box meets the area: nothing to change (fast path)
    target = avoid_box(target, box)
    path = position[..., None, :] + ROUTE_SAMPLES[:, None] * (target - position)[..., None, :]
    crosses = np.any(in_box(path, box), axis=-1)
    front_x = x_max + 10.0 if np.isfinite(x_max) else x_min - 10.0
    side = np.where(target[..., 1] >= 0.0, 1.0, -1.0)
    corner = np.stack((np.full_like(side, front_x), side * (half_y + 10.0)), axis=-1)
    out = np.where(crosses[..., None], corner, target)
    inside = in_box(position, box)
    return np.where(inside[..., None], avoid_box(position, box), out)


def keep_rules(position: np.ndarray, target: np.ndarray, chaser: np.ndarray) -> np.ndarray:
    """Field-player targets `(B, 4, 2)` that keep the referee's area rules.

    No field player enters the own goal area (the keeper's alone); only the
    ball chaser enters the own penalty area or their goal area, so neither the
    defenders' limit (3 in the penalty area) nor the attackers' (1 in their
    goal area) is broken by the team's own plan (pushing by others still can).
    """
    target = clip_to_field(target)
    out = route_around(position, target, OWN_GOAL_AREA)
    others = route_around(position, out, OWN_PENALTY_AREA)
    others = route_around(position, others, THEIR_GOAL_AREA)
    return clip_to_field(np.where(chaser[..., None], out, others))


def area_aware_aim(ball: np.ndarray, aim: np.ndarray) -> np.ndarray:
    """The aim `(B, 2)`, turned sideways where getting behind the ball would mean
    entering the own goal area (forbidden to field players): the ball is then
    pushed toward the nearer side wall, away from the goal, instead of waiting."""
    behind = ball - unit(aim - ball) * (CONTACT + 45.0)
    forbidden = in_box(behind, OWN_GOAL_AREA)
    sideways = ball + np.stack((np.zeros(len(ball)), np.where(ball[:, 1] >= 0.0, 400.0, -400.0)),
                               axis=-1)
    return np.where(forbidden[:, None], sideways, aim)


class ScriptedTeam:
    """Shared machinery of the scripted tiers: memory of the ball, stop and placement.

    Subclasses implement `_play`, which sees the last known ball position and
    velocity and all poses, and returns wheel speeds and action labels.
    """

    name = "scripted"
    speed_fraction = 1.0  # share of the wheel speed limit this tier uses

    def __init__(self, limits: DriveLimits | None = None, fps: float = 60.0) -> None:
        base = limits or DriveLimits()
        self.limits = DriveLimits(
            speed_max=base.speed_max * self.speed_fraction,
            wheel_base=base.wheel_base,
            turn_gain=base.turn_gain,
            distance_gain=base.distance_gain,
        )
        if not np.isfinite(fps) or fps <= 0:
            raise ValueError(f"fps must be positive, got {fps}")
        self.dt = 1.0 / fps
        self.reset(1, 0)

    def reset(self, batch: int, seed: int, match_ids: Sequence[int] | None = None) -> None:
        """`match_ids` (default 0..batch-1) name the matches: a tier that draws random
        numbers draws match m's from (seed, m), whatever batch it is in (sim/streams.py)."""
        if batch < 1:
            raise ValueError(f"batch must be at least 1, got {batch}")
        self.batch = batch
        self.seed = int(seed)
        self.match_ids = list(range(batch)) if match_ids is None else [int(m) for m in match_ids]
        if len(self.match_ids) != batch:
            raise ValueError(f"match_ids has {len(self.match_ids)} entries for a batch of {batch}")
        self.ball = np.zeros((batch, 2))
        self.ball_vel = np.zeros((batch, 2))
        self.theirs = np.zeros((batch, 5, 2))
        self.last_actions = np.zeros((batch, 5), dtype=np.int8)
        self._ball_known = np.zeros(batch, dtype=bool)
        self._previous_state = np.zeros(batch, dtype=np.int64)
        self.kicker_time = np.zeros(batch)  # s left for the placed kicker to take its kick

    def _remember(self, frame: VisionFrame) -> None:
        ball = np.asarray(frame.ball, dtype=float)
        seen = ball[:, 0] > 0.5
        new = ball[:, 1:3]
        measured = (new - self.ball) / self.dt
        update = seen & self._ball_known
        self.ball_vel = np.where(
            update[:, None],
            (1 - BALL_SPEED_SMOOTHING) * self.ball_vel + BALL_SPEED_SMOOTHING * measured,
            np.where(seen[:, None], 0.0, self.ball_vel),
        )
        self.ball = np.where(seen[:, None], new, self.ball)
        self._ball_known |= seen
        theirs = np.asarray(frame.theirs, dtype=float)
        self.theirs = np.where(theirs[:, :, :1] > 0.5, theirs[:, :, 1:3], self.theirs)

    def act(self, frame: VisionFrame) -> np.ndarray:
        state = np.asarray(frame.game_state)
        if state.shape != (self.batch,):
            raise ValueError(
                f"{self.name}: frame batch {state.shape} differs from reset {self.batch}"
            )
        ours = np.asarray(frame.ours, dtype=float)
        self._remember(frame)
        pose = ours[:, :, 1:4]
        # Just after our own restart (kick-off, penalty, free kick/ball, goal kick: even
        # codes), the robot the referee placed at the ball takes the kick.
        ours_restart = (self._previous_state >= FIRST_SITUATION_CODE) & (
            self._previous_state <= LAST_SITUATION_CODE) & (self._previous_state % 2 == 0)
        self.kicker_time = np.where(ours_restart & (state == STATE_PLAY), KICKER_SECONDS,
                                    np.maximum(self.kicker_time - self.dt, 0.0))
        self._previous_state = state.astype(np.int64)
        wheels, actions = self._play(pose)
        placing = (state >= FIRST_SITUATION_CODE) & (state <= LAST_SITUATION_CODE)
        if placing.any():
            placed = go_to_pose(pose, placement_targets(state, self.ball), self.limits)
            wheels = np.where(placing[:, None, None], placed, wheels)
            actions = np.where(placing[:, None], 0, actions)
        # stop, an unknown code, or an unseen robot: stand still (docs/contracts.md)
        moving = (state == STATE_PLAY) | placing
        seen = ours[:, :, 0] > 0.5
        keep = moving[:, None] & seen
        wheels = np.where(keep[:, :, None], wheels, 0.0)
        self.last_actions = np.where(keep, actions, 0).astype(np.int8)
        return wheels

    def _play(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    # --- skills shared by the tiers ----------------------------------------
    def _keeper(self, pose: np.ndarray, predict: bool) -> np.ndarray:
        """Keeper wheels `(B, 2)`: on the goal line at the ball's y (or its predicted crossing)."""
        ball_y = self.ball[:, 1]
        if predict:
            vx = self.ball_vel[:, 0]
            coming = vx < -50.0
            time_to_line = np.where(coming, (self.ball[:, 0] - KEEPER_X) / np.maximum(-vx, 1e-6), 0)
            crossing = ball_y + self.ball_vel[:, 1] * np.clip(time_to_line, 0.0, 1.5)
            ball_y = np.where(coming, crossing, ball_y)
        target = np.stack((np.full(self.batch, KEEPER_X), np.clip(ball_y, -KEEPER_Y_LIMIT,
                                                                 KEEPER_Y_LIMIT)), axis=-1)
        keeper = pose[:, 0]
        far = np.hypot(*(target - keeper[:, :2]).T) > 12.0
        moving = go_to_point(keeper, target, self.limits)
        facing = turn_to(keeper, np.full(self.batch, np.pi / 2.0), self.limits, symmetric=True)
        wheels = np.where(far[:, None], moving, facing)
        # A ball at rest in the goal area is cleared out, so the keeper never holds it 10 s.
        area = field.goal_area(-1)
        in_area = (
            (self.ball[:, 0] <= area.x_max + 20.0)
            & (np.abs(self.ball[:, 1]) <= area.y_max)
            & (np.hypot(*self.ball_vel.T) < 300.0)
        )
        clearing = push_ball(keeper, self.ball, THEIR_GOAL, self.limits)
        return np.where(in_area[:, None], clearing, wheels)


class Tier1(ScriptedTeam):
    """Wanders slowly between random waypoints; the keeper wanders in its goal area."""

    name = "tier1"
    speed_fraction = 0.3
    waypoint_seconds = 3.0

    def reset(self, batch: int, seed: int, match_ids: Sequence[int] | None = None) -> None:
        super().reset(batch, seed, match_ids)
        self.streams = MatchStreams(self.seed, self.match_ids, 0, 5 * 2)  # a waypoint a frame
        self.waypoints = self._draw(np.ones((batch, 5), dtype=bool), np.zeros((batch, 5, 2)))
        self.timer = np.zeros((batch, 5))

    def _draw(self, mask: np.ndarray, old: np.ndarray) -> np.ndarray:
        area = field.goal_area(-1)
        low = np.array([[-X_LIMIT, -Y_LIMIT]] + [[-X_LIMIT, -Y_LIMIT]] * 4)
        high = np.array([[X_LIMIT, Y_LIMIT]] + [[X_LIMIT, Y_LIMIT]] * 4)
        low[0] = (area.x_min + field.ROBOT_HALF, area.y_min)
        high[0] = (area.x_max, area.y_max)
        fresh = low + (high - low) * self.streams.next()[1].reshape(old.shape)
        return np.where(mask[:, :, None], fresh, old)

    def _play(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self.timer += self.dt
        arrived = np.hypot(*(self.waypoints - pose[:, :, :2]).transpose(2, 0, 1)) < 30.0
        due = arrived | (self.timer >= self.waypoint_seconds)
        self.waypoints = self._draw(due, self.waypoints)
        self.timer = np.where(due, 0.0, self.timer)
        wheels = go_to_point(pose, self.waypoints, self.limits)
        return wheels, np.zeros((self.batch, 5), dtype=np.int8)


class Tier2(ScriptedTeam):
    """All four field players chase the ball straight on; the keeper follows the ball's y."""

    name = "tier2"
    speed_fraction = 0.55

    def _play(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        wheels = go_to_point(pose, self.ball[:, None, :], self.limits, slow_down=False)
        wheels[:, 0] = self._keeper(pose, predict=False)
        actions = np.full((self.batch, 5), DRIBBLE, dtype=np.int8)
        actions[:, 0] = 0
        return wheels, actions


class Tier3(ScriptedTeam):
    """Keeper, two defenders holding the own half, two attackers (striker and support)."""

    name = "tier3"
    speed_fraction = 0.9

    def _play(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ball = self.ball
        players = pose[:, 1:5]
        target = np.zeros((self.batch, 4, 2))
        strike = np.zeros((self.batch, 4), dtype=bool)
        actions = np.zeros((self.batch, 5), dtype=np.int8)

        # Defenders 1, 2: the nearer clears a ball in the own half, the other holds.
        distance = np.hypot(*(players[..., :2] - ball[:, None, :]).transpose(2, 0, 1))
        in_own_half = ball[:, 0] < 0.0
        hold_x = np.where(in_own_half, -field.HALF_LENGTH + 400.0, -450.0)
        hold_y = np.clip(ball[:, 1] * 0.5, -300.0, 300.0)
        hold = np.stack((np.stack((hold_x, hold_y + 170.0), -1),
                         np.stack((hold_x, hold_y - 170.0), -1)), axis=1)
        # aim at the goal's half away from their keeper (a shot at its middle hits it)
        aim_y = np.where(self.theirs[:, 0, 1] > 0.0, -1.0, 1.0) * (field.GOAL_HALF_WIDTH - 70.0)
        shot = np.stack((np.full(self.batch, field.HALF_LENGTH + 50.0), aim_y), axis=-1)
        aim = area_aware_aim(ball, wall_aware_aim(ball, shot))[:, None, :]
        clear_target, clear_strike = push_target(players[:, :2], ball[:, None, :], aim)
        kicker = self.kicker_time > 0.0  # robot 1 was placed at the ball for our restart
        nearer = np.arange(2) == np.argmin(distance[:, :2], axis=1)[:, None]
        clearer = np.where(kicker[:, None], np.arange(2) == 0, nearer & in_own_half[:, None])
        target[:, :2] = np.where(clearer[..., None], clear_target, hold)
        strike[:, :2] = clearer & clear_strike
        actions[:, 1:3] = np.where(clearer, CLEAR, INTERCEPT)

        # Attackers 3, 4: the nearer pushes toward the goal, the other trails.
        support = np.stack((ball[:, 0] - 300.0, -np.sign(ball[:, 1]) * 250.0), axis=-1)
        shot_target, shot_strike = push_target(players[:, 2:], ball[:, None, :], aim)
        striker = np.arange(2) == np.argmin(distance[:, 2:], axis=1)[:, None]
        target[:, 2:] = np.where(striker[..., None], shot_target, support[:, None, :])
        strike[:, 2:] = striker & shot_strike
        actions[:, 3:5] = np.where(striker, SHOOT, DRIBBLE)

        chaser = np.concatenate((clearer, striker), axis=1)
        legal = keep_rules(players[..., :2], target, chaser)
        wheels = np.zeros((self.batch, 5, 2))
        wheels[:, 0] = self._keeper(pose, predict=False)
        wheels[:, 1:] = go_to_point(players, legal, self.limits, slow_down=~strike)
        return wheels, actions


class Tier4(ScriptedTeam):
    """Roles by cost: a shooter leading the ball, a support, two markers, a predicting keeper."""

    name = "tier4"
    speed_fraction = 1.0
    lead_seconds_max = 0.5

    def reset(self, batch: int, seed: int, match_ids: Sequence[int] | None = None) -> None:
        super().reset(batch, seed, match_ids)
        self.aim_choice = np.zeros(batch, dtype=np.int64)

    def _play(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        batch = self.batch
        players = pose[:, 1:5]
        rel = players[:, :, :2] - self.ball[:, None, :]
        distance = np.hypot(rel[..., 0], rel[..., 1])
        # Lead the ball by its predicted path over the time the nearest player needs to
        # get near it (no lead at the ball: the strike is at the ball, not ahead of it).
        reach = np.maximum(distance.min(axis=1) - LEAD_FREE_DISTANCE, 0.0)
        lead = np.clip(reach / self.limits.speed_max, 0.0, self.lead_seconds_max)
        future = clip_to_field(self.ball + self.ball_vel * lead[:, None])
        aim = area_aware_aim(future, wall_aware_aim(future, self._best_aim(future)))

        # Cost: distance to the ball plus a penalty for standing on the wrong side of it.
        shot_dir = unit(aim - future)
        offset = players[:, :, :2] - future[:, None]
        wrong_side = np.maximum(np.sum(offset * shot_dir[:, None], axis=-1), 0.0)
        cost = np.hypot(offset[..., 0], offset[..., 1]) + 2.0 * wrong_side
        rank = np.argsort(np.argsort(cost, axis=1), axis=1)  # 0 = shooter, 1 = support

        shot_target, shot_strike = push_target(players, future[:, None, :],
                                               aim[:, None, :])
        support = np.stack(
            (np.clip(future[:, 0] - 350.0, -X_LIMIT, 650.0),
             np.where(future[:, 1] > 0.0, -1.0, 1.0) * 300.0), axis=-1)
        target = np.where((rank == 0)[..., None], shot_target,
                          np.where((rank == 1)[..., None], support[:, None, :],
                                   self._marking(rank)))
        shooter = rank == 0
        legal = keep_rules(players[..., :2], target, shooter)
        wheels = np.zeros((batch, 5, 2))
        wheels[:, 0] = self._keeper(pose, predict=True)
        wheels[:, 1:] = go_to_point(players, legal, self.limits, slow_down=~(shooter & shot_strike))
        actions = np.zeros((batch, 5), dtype=np.int8)
        actions[:, 1:5] = np.where(shooter, SHOOT, np.where(rank == 1, INTERCEPT, MARK))
        return wheels, actions

    def _best_aim(self, ball: np.ndarray) -> np.ndarray:
        """The aim `(B, 2)` with the clearest path from the ball: a spot in their goal, or,
        when every shot is blocked, a side step past the blockers."""
        shots = np.stack(
            [np.broadcast_to([field.HALF_LENGTH + 50.0, y], ball.shape) for y in SHOT_SPOTS_Y],
            axis=1,
        )
        escapes = np.stack(
            [clip_to_field(ball + offset) for offset in ESCAPE_OFFSETS], axis=1
        )
        aims = np.concatenate((shots, escapes), axis=1)  # (B, K, 2)
        clearance = path_clearance(ball, aims, self.theirs)
        # a shot with room for the ball wins; escapes only when all shots are blocked
        bonus = np.where(np.arange(aims.shape[1]) < len(SHOT_SPOTS_Y), SHOT_PREFERENCE, 0.0)
        # the aim of the last frame is kept unless another is clearly better (no dithering)
        kept = np.where(np.arange(aims.shape[1]) == self.aim_choice[:, None], AIM_HYSTERESIS, 0.0)
        best = np.argmax(np.minimum(clearance, CLEARANCE_CAP) + bonus + kept, axis=1)
        self.aim_choice = best
        return np.take_along_axis(aims, best[:, None, None].repeat(2, -1), axis=1)[:, 0]

    def _marking(self, rank: np.ndarray) -> np.ndarray:
        """Targets `(B, 4, 2)` of the markers (ranks 2, 3): between the two opponents
        nearest our goal and the goal, or a zone in the own half when those are far up."""
        danger = np.hypot(*(self.theirs[:, 1:5] - OWN_GOAL).transpose(2, 0, 1))
        order = np.argsort(danger, axis=1)  # their field players, most dangerous first
        threat = np.take_along_axis(self.theirs[:, 1:5], order[:, :2, None], axis=1)  # (B,2,2)
        goal_side = threat + unit(OWN_GOAL - threat) * 130.0
        zone = np.array([[-500.0, 250.0], [-500.0, -250.0]])
        spots = np.where((threat[..., 0] > 200.0)[..., None], zone, goal_side)
        slot = np.clip(rank - 2, 0, 1)  # rank 2 marks the first threat, rank 3 the second
        return np.take_along_axis(spots, slot[..., None].repeat(2, -1), axis=1)


# Tier4's shot choice: spots across their goal mouth and side steps past a blocker.
SHOT_SPOTS_Y = (-140.0, -70.0, 0.0, 70.0, 140.0)
ESCAPE_OFFSETS = tuple(
    np.array(offset) for offset in ((250.0, 300.0), (250.0, -300.0), (0.0, 350.0), (0.0, -350.0))
)
CLEARANCE_CAP = 150.0  # mm; more room than this does not make a path better
SHOT_PREFERENCE = 60.0  # mm of clearance a shot is worth over a side step
AIM_HYSTERESIS = 30.0  # mm of clearance the aim of the last frame is worth
LEAD_FREE_DISTANCE = 150.0  # mm: nearer than this the shooter goes for the ball itself


def path_clearance(ball: np.ndarray, aims: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
    """`(B, K)` smallest distance of any obstacle `(B, M, 2)` to the segment ball -> aim.

    Obstacles behind the ball do not block (distance counted as infinite); this
    is the obstruction test of the OFI idea (Veloso et al. 1998) in its simplest form.
    """
    seg = aims - ball[:, None, :]  # (B, K, 2)
    length = np.maximum(np.hypot(seg[..., 0], seg[..., 1]), 1e-9)
    u = seg / length[..., None]
    rel = obstacles[:, None, :, :] - ball[:, None, None, :]  # (B, 1, M, 2)
    t = np.sum(rel * u[:, :, None, :], axis=-1)  # (B, K, M)
    closest = np.clip(t, 0.0, length[..., None])
    gap = rel - closest[..., None] * u[:, :, None, :]
    distance = np.hypot(gap[..., 0], gap[..., 1])
    distance = np.where(t < 0.0, np.inf, distance)
    return distance.min(axis=-1)


# --- referee placements ------------------------------------------------------
def placement_targets(state: np.ndarray, ball: np.ndarray) -> np.ndarray:
    """Team-frame placement poses `(B, 5, 3)` for the referee game-state codes `state (B,)`.

    The referee's default poses (`sim.referee.default_placements`) in the team's
    own frame: seen from the team, it is team 0 in the first half, and the
    situation is for team 0 when the code is "us" (even), for team 1 when "them".
    A code outside 2..11 gets the kick-off poses (it is not used: such states stop).
    """
    from sim.referee import default_placements

    state = np.asarray(state, dtype=np.int64)
    valid = (state >= 2) & (state <= 11)
    situation = np.where(valid, (state - 2) // 2 + 1, 1)
    for_them = np.where(valid, state % 2, 0)
    # the free-ball mark is on the side of the ball (held at the mark by the referee)
    mark_side = np.where(ball[:, 1] >= 0.0, 1.0, -1.0)
    poses, _ = default_placements(situation, for_them, np.zeros_like(state), mark_side)
    return poses[:, 0]


TIERS: dict[str, Callable[..., ScriptedTeam]] = {
    "tier1": Tier1,
    "tier2": Tier2,
    "tier3": Tier3,
    "tier4": Tier4,
}


def make_team(name: str, limits: DriveLimits | None = None, fps: float = 60.0) -> Team:
    """A scripted team by name (`tier1` .. `tier4`, or `still`)."""
    if name == "still":
        from sim.team import StillTeam

        return StillTeam()
    try:
        factory = TIERS[name]
    except KeyError:
        known = ", ".join([*TIERS, "still"])
        raise ValueError(f"unknown team {name!r}; known teams: {known}") from None
    return factory(limits=limits, fps=fps)
