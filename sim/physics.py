"""Batched kinematic physics: differential drive, walls, robot and ball contacts.

All functions work on whole batches: robots as `(B, N, 3)` poses (x, y, theta;
N = 10, both teams together), the ball as `(B, 2)`. Nothing loops over matches
or robots; the only Python loops run over a fixed, small number of sub-steps
or resolution passes. docs/sim.md describes the model and its choices.

The free space of a body is the field rectangle (shrunk by the body's extent,
cut by the four 45-degree corner triangles) united with the two goal boxes
(open mouths in the goal-line walls, GOAL_DEPTH deep). A body outside both
is projected onto the nearer of the two, which is exact along the walls and
conservative at the goal posts (the body meets a post as its bounding box).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim import field
from sim.config import SimConfig

SQRT2 = float(np.sqrt(2.0))
# Robot-robot contact uses the circle around the square (documented in
# docs/sim.md): circles that do not overlap guarantee squares that do not.
ROBOT_CONTACT_RADIUS = field.ROBOT_HALF * SQRT2
ROBOT_PAIR_DISTANCE = 2.0 * ROBOT_CONTACT_RADIUS
# A ball this close to a robot's square counts as touching it (possession, keeper holding).
TOUCH_DISTANCE_MM = 1.0
# Slack added to every separation so that float rounding leaves no overlap behind.
SEPARATION_SLACK_MM = 1e-6
ROBOT_RESOLVE_PASSES = 4
BALL_CONTACT_PASSES = 2
REVERT_PASSES = 10


@dataclass(frozen=True)
class Geometry:
    """Wall geometry of a field (half sizes measured from the centre), mm."""

    half_length: float
    half_width: float
    goal_half_width: float = field.GOAL_HALF_WIDTH
    goal_depth: float = field.GOAL_DEPTH
    corner: float = field.CORNER_TRIANGLE

    @classmethod
    def from_config(cls, config: SimConfig) -> Geometry:
        return cls(config.field_length_mm / 2.0, config.field_width_mm / 2.0)


def robot_extents(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Half size of a robot's axis-aligned bounding box and its support along a 45-degree wall."""
    c = np.abs(np.cos(theta))
    s = np.abs(np.sin(theta))
    # Support of a square of half side h along (1, 1)/sqrt2 is h*sqrt2*max(|c|, |s|).
    return field.ROBOT_HALF * (c + s), field.ROBOT_HALF * SQRT2 * np.maximum(c, s)


def project_to_free_space(
    x: np.ndarray, y: np.ndarray, extent: np.ndarray | float, corner_support: np.ndarray | float,
    geom: Geometry,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nearest legal centre for bodies of the given extents; returns (x, y, moved mask)."""
    ax = np.abs(x)
    ay = np.abs(y)
    fx = geom.half_length - extent
    fy = geom.half_width - extent
    fc = geom.half_length + geom.half_width - geom.corner - SQRT2 * corner_support
    gx = geom.half_length + geom.goal_depth - extent
    gy = geom.goal_half_width - extent
    in_field = (ax <= fx) & (ay <= fy) & (ax + ay <= fc)
    in_goal = (ax <= gx) & (ay <= gy)
    moved = ~(in_field | in_goal)
    # Onto the field: clamp to the rectangle, then slide back off the corner triangle.
    px = np.minimum(ax, fx)
    py = np.minimum(ay, fy)
    excess = np.maximum(px + py - fc, 0.0) * 0.5
    px = px - excess
    py = py - excess
    # Onto the goal box.
    qx = np.minimum(ax, gx)
    qy = np.minimum(ay, gy)
    to_goal = (qx - ax) ** 2 + (qy - ay) ** 2 < (px - ax) ** 2 + (py - ay) ** 2
    nx = np.where(moved, np.where(to_goal, qx, px), ax)
    ny = np.where(moved, np.where(to_goal, qy, py), ay)
    return np.copysign(nx, x), np.copysign(ny, y), moved


def in_free_space(
    x: np.ndarray, y: np.ndarray, extent: np.ndarray | float, corner_support: np.ndarray | float,
    geom: Geometry, tol: float = 1e-6,
) -> np.ndarray:
    """True where a body of the given extents stands clear of every wall (within `tol` mm)."""
    ax = np.abs(x)
    ay = np.abs(y)
    fc = geom.half_length + geom.half_width - geom.corner - SQRT2 * corner_support
    in_field = (
        (ax <= geom.half_length - extent + tol)
        & (ay <= geom.half_width - extent + tol)
        & (ax + ay <= fc + tol)
    )
    in_goal = (ax <= geom.half_length + geom.goal_depth - extent + tol) & (
        ay <= geom.goal_half_width - extent + tol
    )
    return in_field | in_goal


def drive(
    poses: np.ndarray, wheels: np.ndarray, commands: np.ndarray, config: SimConfig
) -> None:
    """Advance robots one frame in place: wheel speeds ramp toward the (clamped) commands
    within the acceleration limit, then the pose follows the exact arc of each sub-step.

    poses (B, N, 3), wheels (B, N, 2), commands (B, N, 2) finite.
    """
    vmax = config.wheel_speed_max_mm_s
    target = np.clip(commands, -vmax, vmax)
    dt = config.sub_dt
    dv_max = config.wheel_accel_max_mm_s2 * dt
    base = config.wheel_base_mm
    for _ in range(config.substeps):
        wheels += np.clip(target - wheels, -dv_max, dv_max)
        v = 0.5 * (wheels[..., 0] + wheels[..., 1])
        dtheta = (wheels[..., 1] - wheels[..., 0]) * (dt / base)
        half = 0.5 * dtheta
        # Exact arc: chord length v*dt*sin(half)/half along the mid heading (np.sinc is
        # sin(pi x)/(pi x), so it handles the straight line half = 0 without a branch).
        chord = v * dt * np.sinc(half / np.pi)
        heading = poses[..., 2] + half
        poses[..., 0] += chord * np.cos(heading)
        poses[..., 1] += chord * np.sin(heading)
        poses[..., 2] += dtheta
    poses[..., 2] = wrap_angle(poses[..., 2])


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angle(s) wrapped into [-pi, pi)."""
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def _pairs(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Index arrays of the n(n-1)/2 robot pairs and their incidence matrix (pairs, n)."""
    first, second = np.triu_indices(n, k=1)
    incidence = np.zeros((first.size, n))
    incidence[np.arange(first.size), first] = -1.0
    incidence[np.arange(first.size), second] = 1.0
    return first, second, incidence


_PAIRS = {10: _pairs(10)}


def _pair_geometry(poses: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per pair (B, P): offset x, offset y from the first robot to the second, distance,
    overlap of the contact circles (positive = overlapping)."""
    n = poses.shape[1]
    if n not in _PAIRS:
        _PAIRS[n] = _pairs(n)
    first, second, _ = _PAIRS[n]
    x = poses[..., 0]
    y = poses[..., 1]
    dx = x[:, second] - x[:, first]
    dy = y[:, second] - y[:, first]
    dist = np.sqrt(dx * dx + dy * dy)
    return dx, dy, dist, ROBOT_PAIR_DISTANCE - dist


def robot_pair_overlaps(poses: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """(B, N) True for robots whose contact circle overlaps another's by more than `tol` mm."""
    _, _, _, overlap = _pair_geometry(poses)
    bad = (overlap > tol).astype(float)
    _, _, incidence = _PAIRS[poses.shape[1]]
    return (bad @ np.abs(incidence)) > 0.0


def robots_clear_of_walls(poses: np.ndarray, geom: Geometry, tol: float = 1e-6) -> np.ndarray:
    """(B, N) True for robots whose square stands clear of every wall."""
    extent, support = robot_extents(poses[..., 2])
    return in_free_space(poses[..., 0], poses[..., 1], extent, support, geom, tol)


def _push_robots_to_walls(poses: np.ndarray, geom: Geometry) -> None:
    extent, support = robot_extents(poses[..., 2])
    x, y, _ = project_to_free_space(poses[..., 0], poses[..., 1], extent, support, geom)
    poses[..., 0] = x
    poses[..., 1] = y


def _separate_robots(poses: np.ndarray, dx: np.ndarray, dy: np.ndarray, dist: np.ndarray,
                     overlap: np.ndarray) -> None:
    """One Jacobi pass: every overlapping pair moves apart by half the overlap each."""
    push = np.where(overlap > 0.0, 0.5 * overlap + SEPARATION_SLACK_MM, 0.0)
    apart = dist > 1e-9
    safe = np.where(apart, dist, 1.0)
    # Coincident centres separate along x (second robot to +x) so the pass is deterministic.
    ux = np.where(apart, dx / safe, 1.0)
    uy = np.where(apart, dy / safe, 0.0)
    _, _, incidence = _PAIRS[poses.shape[1]]
    # Each pair pushes its second robot along u and its first against u.
    poses[..., 0] += (push * ux) @ incidence
    poses[..., 1] += (push * uy) @ incidence


def resolve_robots(poses: np.ndarray, previous: np.ndarray, geom: Geometry) -> np.ndarray:
    """Push robots out of walls and each other in place; a robot that still overlaps after
    the passes goes back to its previous (legal) pose. Returns the (B, N) reverted mask."""
    reverted = np.zeros(poses.shape[:2], dtype=bool)
    for _ in range(ROBOT_RESOLVE_PASSES):
        _push_robots_to_walls(poses, geom)
        dx, dy, dist, overlap = _pair_geometry(poses)
        if not (overlap > 1e-6).any():
            return reverted
        _separate_robots(poses, dx, dy, dist, overlap)
    _push_robots_to_walls(poses, geom)
    for _ in range(REVERT_PASSES):
        bad = robot_pair_overlaps(poses) & ~reverted
        if not bad.any():
            break
        poses[bad] = previous[bad]
        reverted |= bad
    return reverted


def ball_robot_contact(
    ball: np.ndarray, poses: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Contact of the ball with every robot's square.

    Returns depth (B, N) (positive = overlap, mm), outward normal (B, N, 2) from the
    robot to the ball in the world frame, and the closest point of the square (B, N, 2).
    """
    c = np.cos(poses[..., 2])
    s = np.sin(poses[..., 2])
    depth, nx, ny, qx, qy = _contact(ball[:, 0:1], ball[:, 1:2], poses[..., 0], poses[..., 1],
                                     c, s)
    return depth, np.stack((nx, ny), axis=-1), np.stack((qx, qy), axis=-1)


def _contact(
    bx: np.ndarray, by: np.ndarray, px: np.ndarray, py: np.ndarray, c: np.ndarray,
    s: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Ball (bx, by) against squares at (px, py) turned by (c, s) = (cos, sin) theta.

    Returns depth (positive = overlap), the outward normal (nx, ny) and the closest point
    (qx, qy) of the square, all in the world frame and of the broadcast shape.
    """
    h = field.ROBOT_HALF
    dx = bx - px
    dy = by - py
    lx = c * dx + s * dy
    ly = c * dy - s * dx
    cx = np.clip(lx, -h, h)
    cy = np.clip(ly, -h, h)
    ox = lx - cx
    oy = ly - cy
    dist = np.sqrt(ox * ox + oy * oy)
    outside = dist > 1e-9
    safe = np.where(outside, dist, 1.0)
    # Centre inside the square: leave through the nearest face.
    pen_x = h - np.abs(lx)
    pen_y = h - np.abs(ly)
    along_x = pen_x <= pen_y
    nlx = np.where(outside, ox / safe, np.where(along_x, np.where(lx >= 0.0, 1.0, -1.0), 0.0))
    nly = np.where(outside, oy / safe, np.where(along_x, 0.0, np.where(ly >= 0.0, 1.0, -1.0)))
    depth = np.where(
        outside, field.BALL_RADIUS - dist, field.BALL_RADIUS + np.minimum(pen_x, pen_y)
    )
    return (depth, c * nlx - s * nly, s * nlx + c * nly, px + c * cx - s * cy,
            py + s * cx + c * cy)


def contact_depth(bx: np.ndarray, by: np.ndarray, px: np.ndarray, py: np.ndarray,
                   c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Depth only (see `_contact`): the cheap test run against every robot."""
    h = field.ROBOT_HALF
    dx = bx - px
    dy = by - py
    lx = np.abs(c * dx + s * dy)
    ly = np.abs(c * dy - s * dx)
    ox = np.maximum(lx - h, 0.0)
    oy = np.maximum(ly - h, 0.0)
    dist = np.sqrt(ox * ox + oy * oy)
    inside_depth = field.BALL_RADIUS + h - np.maximum(lx, ly)
    return np.where(dist > 1e-9, field.BALL_RADIUS - dist, inside_depth)


def _bounce(vel: np.ndarray, normal: np.ndarray, surface_vel: np.ndarray | None,
            restitution: float, active: np.ndarray) -> None:
    """Reflect the normal part of the ball's velocity relative to a surface, in place."""
    rel = vel if surface_vel is None else vel - surface_vel
    vn = np.sum(rel * normal, axis=-1)
    hit = active & (vn < 0.0)
    vel -= np.where(hit, (1.0 + restitution) * vn, 0.0)[:, None] * normal


def _move_ball(ball_pos: np.ndarray, ball_vel: np.ndarray, dt: float, decel: float) -> None:
    """Rolling friction: constant deceleration, integrated exactly over dt, in place."""
    speed = np.sqrt(np.sum(ball_vel * ball_vel, axis=1))
    moving = speed > 0.0
    unit = ball_vel / np.where(moving, speed, 1.0)[:, None]
    stops = speed <= decel * dt
    stop_travel = speed * speed / (2.0 * decel) if decel > 0 else speed * dt
    travel = np.where(stops, stop_travel, speed * dt - 0.5 * decel * dt * dt)
    ball_pos += unit * travel[:, None]
    ball_vel[:] = unit * np.where(stops, 0.0, speed - decel * dt)[:, None]


def _ball_off_walls(ball_pos: np.ndarray, ball_vel: np.ndarray, restitution: float,
                    geom: Geometry) -> None:
    """Ball back into free space with a bounce off the wall it hit, in place."""
    r = field.BALL_RADIUS
    x, y, moved = project_to_free_space(ball_pos[:, 0], ball_pos[:, 1], r, r, geom)
    if not moved.any():
        return
    shift = np.stack((x, y), axis=1) - ball_pos
    norm = np.sqrt(np.sum(shift * shift, axis=1))
    wall_n = shift / np.where(norm > 0.0, norm, 1.0)[:, None]
    ball_pos[:, 0] = x
    ball_pos[:, 1] = y
    _bounce(ball_vel, wall_n, None, restitution, moved)


def ball_step(
    ball_pos: np.ndarray,
    ball_vel: np.ndarray,
    poses: np.ndarray,
    robot_vel: np.ndarray,
    robot_omega: np.ndarray,
    config: SimConfig,
    geom: Geometry,
) -> tuple[np.ndarray, np.ndarray]:
    """Advance the ball one frame in place against robots standing at `poses`.

    robot_vel (B, N, 2) and robot_omega (B, N) are the robots' velocities over the
    frame (what a pushed ball is given). Returns (touch (B, N) bool, trapped (B,) bool):
    trapped marks matches where the ball still overlaps a robot after the frame (the
    caller then stalls the robots in its way).
    """
    dt = config.sub_dt
    decel = config.ball_rolling_decel_mm_s2
    vmax = config.ball_speed_max_mm_s
    b, n = poses.shape[:2]
    touch = np.zeros((b, n), dtype=bool)
    trapped = np.zeros(b, dtype=bool)
    # Broad phase: only matches with a robot the ball can reach this frame need contacts.
    reach = field.BALL_RADIUS + ROBOT_CONTACT_RADIUS + vmax * config.dt + TOUCH_DISTANCE_MM
    gap_x = poses[..., 0] - ball_pos[:, 0:1]
    gap_y = poses[..., 1] - ball_pos[:, 1:2]
    near = np.flatnonzero(np.any(gap_x * gap_x + gap_y * gap_y < reach * reach, axis=1))
    if near.size:
        px = poses[near, :, 0]
        py = poses[near, :, 1]
        c = np.cos(poses[near, :, 2])
        s = np.sin(poses[near, :, 2])
        rvel = robot_vel[near]
        romega = robot_omega[near]
        rows = np.arange(near.size)
        near_touch = np.zeros((near.size, n), dtype=bool)
    for _ in range(config.substeps):
        _move_ball(ball_pos, ball_vel, dt, decel)
        if near.size:
            bp = ball_pos[near]
            bv = ball_vel[near]
            for _ in range(BALL_CONTACT_PASSES):
                depth = contact_depth(bp[:, 0:1], bp[:, 1:2], px, py, c, s)
                near_touch |= depth > -TOUCH_DISTANCE_MM
                k = np.argmax(depth, axis=1)
                hit = depth[rows, k] > 0.0
                if not hit.any():
                    break
                d, nx, ny, qx, qy = _contact(bp[:, 0], bp[:, 1], px[rows, k], py[rows, k],
                                             c[rows, k], s[rows, k])
                normal = np.stack((nx, ny), axis=1)
                bp += np.where(hit, d + SEPARATION_SLACK_MM, 0.0)[:, None] * normal
                # Velocity of the robot's surface at the contact point: v + omega x r.
                w = romega[rows, k]
                surface = rvel[rows, k] + np.stack(
                    (-w * (qy - py[rows, k]), w * (qx - px[rows, k])), axis=1
                )
                _bounce(bv, normal, surface, config.robot_restitution, hit)
            ball_pos[near] = bp
            ball_vel[near] = bv
        _ball_off_walls(ball_pos, ball_vel, config.wall_restitution, geom)
        speed = np.sqrt(np.sum(ball_vel * ball_vel, axis=1))
        over = speed > vmax
        if over.any():
            ball_vel *= np.where(over, vmax / np.where(over, speed, 1.0), 1.0)[:, None]
    if near.size:
        touch[near] = near_touch
        bp = ball_pos[near]
        depth = contact_depth(bp[:, 0:1], bp[:, 1:2], px, py, c, s)
        trapped[near] = np.any(depth > 1e-6, axis=1)
    return touch, trapped


def ball_clear(ball_pos: np.ndarray, poses: np.ndarray, geom: Geometry,
               tol: float = 1e-6) -> np.ndarray:
    """(B,) True where the ball overlaps no robot and no wall."""
    depth, _, _ = ball_robot_contact(ball_pos, poses)
    r = field.BALL_RADIUS
    walls_ok = in_free_space(ball_pos[:, 0], ball_pos[:, 1], r, r, geom, tol)
    return walls_ok & ~np.any(depth > tol, axis=1)


def step_physics(
    poses: np.ndarray,
    wheels: np.ndarray,
    ball_pos: np.ndarray,
    ball_vel: np.ndarray,
    commands: np.ndarray,
    config: SimConfig,
    geom: Geometry,
    hold_ball: np.ndarray | None = None,
) -> np.ndarray:
    """One frame of physics in place for all matches.

    poses (B, N, 3), wheels (B, N, 2), commands (B, N, 2) finite. Robots drive and are
    resolved against walls and each other first, then the ball moves in sub-steps
    against them. Where `hold_ball` (B,) is set the ball stays where it is (a referee
    holds it at its mark). A robot that the ball cannot get clear of stalls at its pose
    of the start of the frame; if that still fails the whole match's frame is undone
    (ball stopped). Returns the (B, N) mask of robots that touched the ball.
    """
    start_poses = poses.copy()
    start_ball = ball_pos.copy()
    drive(poses, wheels, commands, config)
    reverted = resolve_robots(poses, start_poses, geom)
    wheels[reverted] = 0.0
    dt = config.dt
    robot_vel = (poses[..., :2] - start_poses[..., :2]) / dt
    robot_omega = wrap_angle(poses[..., 2] - start_poses[..., 2]) / dt
    touch, trapped = ball_step(ball_pos, ball_vel, poses, robot_vel, robot_omega, config, geom)
    if hold_ball is not None and hold_ball.any():
        ball_pos[hold_ball] = start_ball[hold_ball]
        ball_vel[hold_ball] = 0.0
        c = np.cos(poses[..., 2])
        s = np.sin(poses[..., 2])
        depth = contact_depth(ball_pos[:, 0:1], ball_pos[:, 1:2], poses[..., 0], poses[..., 1],
                              c, s)
        trapped = np.any(depth > 1e-6, axis=1)
    if trapped.any():
        unblock_ball(ball_pos, ball_vel, poses, wheels, start_poses, start_ball, trapped, geom)
    return touch


def unblock_ball(
    ball_pos: np.ndarray,
    ball_vel: np.ndarray,
    poses: np.ndarray,
    wheels: np.ndarray,
    start_poses: np.ndarray,
    start_ball: np.ndarray,
    matches: np.ndarray,
    geom: Geometry,
) -> None:
    """Clear the ball of robots in the given matches, in place.

    The robots overlapping the ball go back to `start_poses` (and stall), then any robot
    those now overlap does too; if a match is still not clear, all of it goes back to
    its start (robots and ball, the ball stopped). The start state must be legal.
    """
    depth, _, _ = ball_robot_contact(ball_pos, poses)
    blocking = matches[:, None] & (depth > 1e-6)
    poses[blocking] = start_poses[blocking]
    wheels[blocking] = 0.0
    for _ in range(REVERT_PASSES):
        bad = robot_pair_overlaps(poses) & ~blocking & matches[:, None]
        if not bad.any():
            break
        poses[bad] = start_poses[bad]
        wheels[bad] = 0.0
        blocking |= bad
    still = matches & (
        ~ball_clear(ball_pos, poses, geom) | np.any(robot_pair_overlaps(poses), axis=1)
    )
    if still.any():
        poses[still] = start_poses[still]
        wheels[still] = 0.0
        ball_pos[still] = start_ball[still]
        ball_vel[still] = 0.0
