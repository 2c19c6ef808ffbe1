"""Batched kinematic physics: differential drive, walls, robot and ball contacts.

All functions work on whole batches: robots as `(B, N, 3)` poses (x, y, theta;
N = 10, both teams together), the ball as `(B, 2)`. Nothing loops over matches
or robots; the only Python loops run over a fixed, small number of sub-steps
or resolution passes. docs/sim.md describes the model and its choices.

Speed: `step_physics` copies the state once into robot-major work arrays
((3, N, B) poses, (2, N, B) wheels, (2, B) ball; x and y go through each numpy
call together) and runs expensive work only where it can matter, found by
cheap conservative tests: wall projection for robots near a wall, exact
pair separation for matches with two centres closer than the contact
distance, ball contacts for matches whose ball can reach a robot (per frame,
then per sub-step by the triangle inequality), unblocking for trapped
matches. Each shortcut skips only work whose result is known (a body in free
space stays where it is; a ball out of reach has depth < -1 mm), and the kept
work uses the same operations in the same order, so the results are bit for
bit those of the plain full-batch code run one match at a time (tested).

The free space of a body is the field rectangle (shrunk by the body's extent,
cut by the four 45-degree corner triangles) united with the two goal boxes
(open mouths in the goal-line walls, GOAL_DEPTH deep). A body outside both
is projected onto the nearer of the two, which is exact along the walls and
conservative at the goal posts (the body meets a post as its bounding box).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from engine_c import field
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
TWO_PI = 2.0 * np.pi
# np.sinc's stand-in for 0 (it evaluates sin(y)/y at y = eps there).
_SINC_EPS = float(np.finfo(float).eps)
# Cheap "clear of the walls" tests use the largest extents a body can have plus this
# margin (far above float rounding), so that they never pass a body the exact test fails.
_SCREEN_MARGIN_MM = 1e-6
_ROBOT_REACH_WALL = field.ROBOT_HALF * SQRT2 + _SCREEN_MARGIN_MM  # max of h(|c|+|s|)
_ROBOT_REACH_CORNER = 2.0 * field.ROBOT_HALF + _SCREEN_MARGIN_MM  # max of sqrt2 * support
# A ball centre farther than this from a robot centre cannot touch its square.
_TOUCH_REACH = field.BALL_RADIUS + field.ROBOT_HALF * SQRT2 + TOUCH_DISTANCE_MM + 1e-6
# Pairs of robots closer than this (squared) are checked for overlap exactly.
_PAIR_SCREEN_SQ = (ROBOT_PAIR_DISTANCE + 1e-3) ** 2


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


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angle(s) wrapped into [-pi, pi)."""
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def _wrap_in_place(angle: np.ndarray) -> None:
    """`wrap_angle` in place, bit for bit: the float remainder is only evaluated where the
    shifted angle leaves [0, 2 pi) (elsewhere it is the identity), which is rare and slow."""
    np.add(angle, np.pi, out=angle)
    outside = (angle < 0.0) | (angle >= TWO_PI)
    if outside.any():
        np.remainder(angle, TWO_PI, out=angle, where=outside)
    np.subtract(angle, np.pi, out=angle)


def drive(
    poses: np.ndarray, wheels: np.ndarray, commands: np.ndarray, config: SimConfig
) -> None:
    """Advance robots one frame in place: wheel speeds ramp toward the (clamped) commands
    within the acceleration limit, then the pose follows the exact arc of each sub-step.

    poses (B, N, 3), wheels (B, N, 2), commands (B, N, 2) finite.
    """
    bots = _Robots(poses, wheels)
    _drive(bots, commands, config)
    bots.store(poses, wheels)


def _drive(bots: _Robots, commands: np.ndarray, config: SimConfig) -> None:
    """`drive` on the robot-major work arrays, in place. The wheel ramp runs sub-step by
    sub-step; the arc of every sub-step (sinc, mid headings, cos/sin) is then evaluated for
    all sub-steps in one call each, and the sums are taken in the sub-steps' order, so the
    result has the bits of the plain sub-step loop (tested)."""
    vmax = config.wheel_speed_max_mm_s
    target = np.empty_like(bots.wheels)
    np.maximum(commands.transpose(2, 1, 0), -vmax, out=target)  # np.clip, without its
    np.minimum(target, vmax, out=target)  # wrapper's cost
    dt = config.sub_dt
    dv = config.wheel_accel_max_mm_s2 * dt
    # v dt = 0.5 (vl + vr) dt; scaling by 0.5 is exact, so one constant gives the same bits.
    v_scale = 0.5 * dt
    turn_scale = dt / config.wheel_base_mm
    wheels, wl, wr = bots.wheels, bots.wheels[0], bots.wheels[1]
    xy, th = bots.state[:2], bots.state[2]
    steps = config.substeps
    change = np.empty_like(wheels)
    chord = np.empty((steps,) + th.shape)
    dtheta = np.empty_like(chord)
    for k in range(steps):
        np.subtract(target, wheels, out=change)
        np.maximum(change, -dv, out=change)
        np.minimum(change, dv, out=change)
        wheels += change
        np.add(wl, wr, out=chord[k])
        np.subtract(wr, wl, out=dtheta[k])
    chord *= v_scale
    dtheta *= turn_scale
    half = dtheta * 0.5
    # Exact arc: chord v dt sin(h)/h along the mid heading, h = dtheta / 2. The sinc is
    # evaluated as np.sinc(h / pi) does (same operations, so the same bits): no branch and
    # no cancellation at h = 0.
    arg = half / np.pi
    arg *= np.pi
    np.copyto(arg, _SINC_EPS, where=arg == 0.0)
    sinc = np.sin(arg)
    sinc /= arg
    chord *= sinc
    mid = arg  # reused: the mid heading of each sub-step, theta accumulated in order
    for k in range(steps):
        np.add(th, half[k], out=mid[k])
        th += dtheta[k]
    trig = np.empty((steps, 2) + th.shape)
    np.cos(mid, out=trig[:, 0])
    np.sin(mid, out=trig[:, 1])
    trig *= chord[:, None]
    for k in range(steps):
        xy += trig[k]
    _wrap_in_place(th)


def _pairs(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Index arrays of the n(n-1)/2 robot pairs and their incidence matrix (pairs, n)."""
    first, second = np.triu_indices(n, k=1)
    incidence = np.zeros((first.size, n))
    incidence[np.arange(first.size), first] = -1.0
    incidence[np.arange(first.size), second] = 1.0
    return first, second, incidence


_PAIRS = {10: _pairs(10)}


def _pair_tables(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if n not in _PAIRS:
        _PAIRS[n] = _pairs(n)
    return _PAIRS[n]


def _pair_geometry(poses: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per pair (B, P): offset x, offset y from the first robot to the second, distance,
    overlap of the contact circles (positive = overlapping)."""
    first, second, _ = _pair_tables(poses.shape[1])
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
    _, _, incidence = _pair_tables(poses.shape[1])
    return (bad @ np.abs(incidence)) > 0.0


def robots_clear_of_walls(poses: np.ndarray, geom: Geometry, tol: float = 1e-6) -> np.ndarray:
    """(B, N) True for robots whose square stands clear of every wall."""
    extent, support = robot_extents(poses[..., 2])
    return in_free_space(poses[..., 0], poses[..., 1], extent, support, geom, tol)


class _Robots:
    """Robot-major work arrays of one frame: `state` (3, N, B) rows x, y, theta now,
    `start` the same at the frame's start, `wheels` (2, N, B) left/right, and cos/sin and
    the wall extents of the headings (constant while robots are only pushed). `x`, `y`,
    `th`, `x0`, ... are views of rows of these."""

    def __init__(self, poses: np.ndarray, wheels: np.ndarray) -> None:
        self.start = np.ascontiguousarray(poses.transpose(2, 1, 0))
        self.state = self.start.copy()
        self.wheels = np.ascontiguousarray(wheels.transpose(2, 1, 0))
        self.x0, self.y0, self.th0 = self.start
        self.x, self.y, self.th = self.state
        self.wl, self.wr = self.wheels
        # Set by `headings` (reading them before is an AttributeError, not stale data).
        self.c: np.ndarray
        self.s: np.ndarray
        self.extent: np.ndarray
        self.support: np.ndarray

    def headings(self) -> None:
        """cos, sin and the wall extents of the current headings (see `robot_extents`)."""
        cs = np.empty((2,) + self.th.shape)
        np.cos(self.th, out=cs[0])
        np.sin(self.th, out=cs[1])
        self.c, self.s = cs
        ac, as_ = np.abs(cs)
        self.extent = np.add(ac, as_)
        self.extent *= field.ROBOT_HALF
        self.support = np.maximum(ac, as_, out=ac)
        self.support *= field.ROBOT_HALF * SQRT2

    def store(self, poses: np.ndarray, wheels: np.ndarray) -> None:
        """Write the work arrays back into the (B, N, 3) poses and (B, N, 2) wheels."""
        poses[...] = self.state.transpose(2, 1, 0)
        wheels[...] = self.wheels.transpose(2, 1, 0)


def _robots_to_walls(bots: _Robots, geom: Geometry, cols: np.ndarray | None) -> None:
    """Project robots (of the match columns `cols`, or all) out of the walls, in place.

    A cheap test with the largest possible extents passes nearly every robot; only the
    rest go through `project_to_free_space` (which leaves a robot in free space exactly
    where it is, so skipping them changes no bit)."""
    x, y = bots.x, bots.y
    if cols is not None:
        x, y = x[:, cols], y[:, cols]
    ax = np.abs(x)
    ay = np.abs(y)
    clear = ax <= geom.half_length - _ROBOT_REACH_WALL
    clear &= ay <= geom.half_width - _ROBOT_REACH_WALL
    ax += ay
    clear &= ax <= geom.half_length + geom.half_width - geom.corner - _ROBOT_REACH_CORNER
    rows, sub = np.nonzero(~clear)
    if rows.size == 0:
        return
    idx = sub if cols is None else cols[sub]
    px, py, _ = project_to_free_space(bots.x[rows, idx], bots.y[rows, idx],
                                      bots.extent[rows, idx], bots.support[rows, idx], geom)
    bots.x[rows, idx] = px
    bots.y[rows, idx] = py


def _pair_offsets(xy: np.ndarray) -> np.ndarray:
    """(2, P, k) offsets from the first robot of each pair to the second, for positions
    (2, N, k). A product with the +-1 incidence matrix: each sum has two non-zero terms, so
    it is exactly x[second] - x[first] (the same bits), and far cheaper than two gathers."""
    _, _, incidence = _pair_tables(xy.shape[1])
    return incidence @ xy


def _overlapping_matches(xy: np.ndarray) -> np.ndarray:
    """Column indices of (2, N, B) robot positions where some pair of contact circles may
    overlap (centres closer than the contact distance plus a margin): a superset of the
    matches with an overlap, found without square roots."""
    d = _pair_offsets(xy)
    d *= d
    sq = np.add(d[0], d[1], out=d[0])
    return np.flatnonzero((sq < _PAIR_SCREEN_SQ).any(axis=0))


# Direction used for coincident centres (second robot to +x), per component.
_COINCIDENT_U = np.array([1.0, 0.0]).reshape(2, 1, 1)


def _separation_pass(bots: _Robots, cols: np.ndarray) -> np.ndarray:
    """In the match columns `cols`: find overlaps; where a match has one (> 1e-6 mm), every
    overlapping pair moves apart by half the overlap each (one Jacobi pass). Returns the
    columns that had an overlap (and so were pushed)."""
    _, _, incidence = _pair_tables(bots.x.shape[0])
    xy = bots.state[:2, :, cols]
    d = _pair_offsets(xy)
    sq = d * d
    dist = np.sqrt(sq[0] + sq[1])
    overlap = ROBOT_PAIR_DISTANCE - dist
    has = (overlap > 1e-6).any(axis=0)
    if not has.all():
        keep = np.flatnonzero(has)
        if keep.size == 0:
            return keep
        cols = cols[keep]
        xy, d = xy[:, :, keep], d[:, :, keep]
        dist, overlap = dist[:, keep], overlap[:, keep]
    push = np.where(overlap > 0.0, 0.5 * overlap + SEPARATION_SLACK_MM, 0.0)
    apart = dist > 1e-9
    safe = np.where(apart, dist, 1.0)
    # Coincident centres separate along x (second robot to +x) so the pass is deterministic.
    pushed = np.where(apart, d / safe, _COINCIDENT_U)
    pushed *= push
    # Each pair pushes its second robot along u and its first against u.
    bots.x[:, cols] = xy[0] + (pushed[0].T @ incidence).T
    bots.y[:, cols] = xy[1] + (pushed[1].T @ incidence).T
    return cols


def _resolve_robots(bots: _Robots, geom: Geometry) -> np.ndarray:
    """Push robots out of walls and each other in place (per match: up to
    ROBOT_RESOLVE_PASSES Jacobi passes while it has an overlap); a robot still overlapping
    after the passes goes back to its start-of-frame pose. Returns the (N, B) reverted mask.
    """
    n, b = bots.x.shape
    reverted = np.zeros((n, b), dtype=bool)
    _robots_to_walls(bots, geom, None)
    cols = _overlapping_matches(bots.state[:2])
    for k in range(ROBOT_RESOLVE_PASSES):
        if k > 0:
            _robots_to_walls(bots, geom, cols)
        if cols.size == 0:
            return reverted
        cols = _separation_pass(bots, cols)
    if cols.size == 0:
        return reverted
    _robots_to_walls(bots, geom, cols)
    # Matches still unresolved: revert robots that overlap until none does (at worst all
    # of them are back at their legal start poses).
    poses = bots.state[:, :, cols].transpose(2, 1, 0).copy()  # (k, N, 3)
    start = bots.start[:, :, cols].transpose(2, 1, 0)
    back = np.zeros(poses.shape[:2], dtype=bool)
    for _ in range(REVERT_PASSES):
        bad = robot_pair_overlaps(poses) & ~back
        if not bad.any():
            break
        poses[bad] = start[bad]
        back |= bad
    bots.state[:, :, cols] = poses.transpose(2, 1, 0)
    reverted[:, cols] = back.T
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


def _square_depth(ball: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """(B, N) depth of `ball_robot_contact` alone (the same operations, so the same bits,
    without the normals and closest points)."""
    h = field.ROBOT_HALF
    c = np.cos(poses[..., 2])
    s = np.sin(poses[..., 2])
    dx = ball[:, 0:1] - poses[..., 0]
    dy = ball[:, 1:2] - poses[..., 1]
    lx = c * dx + s * dy
    ly = c * dy - s * dx
    ox = lx - np.minimum(np.maximum(lx, -h), h)
    oy = ly - np.minimum(np.maximum(ly, -h), h)
    dist = np.sqrt(ox * ox + oy * oy)
    inside = field.BALL_RADIUS + np.minimum(h - np.abs(lx), h - np.abs(ly))
    return np.where(dist > 1e-9, field.BALL_RADIUS - dist, inside)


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


def _stacked_depth(ball_xy: np.ndarray, xy: np.ndarray, c: np.ndarray,
                   s: np.ndarray) -> np.ndarray:
    """`contact_depth` for a ball (2, n) against squares at xy (2, N, n) turned by (c, s)
    (N, n): the same operations in the same order (so the same bits), with x and y going
    through each call together (a third fewer numpy calls)."""
    h = field.ROBOT_HALF
    d = ball_xy[:, None, :] - xy  # (dx, dy)
    cd = c * d  # (c dx, c dy)
    sd = s * d  # (s dx, s dy)
    local = np.empty_like(d)
    np.add(cd[0], sd[1], out=local[0])  # c dx + s dy
    np.subtract(cd[1], sd[0], out=local[1])  # c dy - s dx
    np.abs(local, out=local)
    out = local - h
    np.maximum(out, 0.0, out=out)
    out *= out
    dist = np.sqrt(np.add(out[0], out[1], out=out[0]))
    inside_depth = field.BALL_RADIUS + h - np.maximum(local[0], local[1], out=local[0])
    return np.where(dist > 1e-9, field.BALL_RADIUS - dist, inside_depth)


def _bounce_gain(rx: np.ndarray, ry: np.ndarray, nx: np.ndarray, ny: np.ndarray,
                 restitution: float) -> np.ndarray:
    """A bounce on components: the velocity change along the normal (v -= gain n) for a
    relative velocity (rx, ry), with the same operations (so the same bits)."""
    vn = rx * nx + ry * ny
    return np.where(vn < 0.0, (1.0 + restitution) * vn, 0.0)


class _Ball:
    """Ball position `pos` and velocity `vel` of every match as contiguous (2, B) rows
    (`x`, `y`, `vx`, `vy` are views of them)."""

    def __init__(self, pos: np.ndarray, vel: np.ndarray) -> None:
        self.pos = np.ascontiguousarray(pos.T)
        self.vel = np.ascontiguousarray(vel.T)
        self.x, self.y = self.pos
        self.vx, self.vy = self.vel

    def store(self, pos: np.ndarray, vel: np.ndarray) -> None:
        pos[...] = self.pos.T
        vel[...] = self.vel.T

    def speed(self) -> np.ndarray:
        """(B,) |v| (the same operations as np.sqrt(np.sum(v * v, axis=1)) on (B, 2))."""
        sq = self.vel * self.vel
        return np.sqrt(np.add(sq[0], sq[1], out=sq[0]))


def _roll(ball: _Ball, dt: float, decel: float) -> None:
    """Rolling friction: constant deceleration, integrated exactly over dt, in place."""
    speed = ball.speed()
    unit = ball.vel / np.where(speed > 0.0, speed, 1.0)
    stops = speed <= decel * dt
    stop_travel = speed * speed / (2.0 * decel) if decel > 0 else speed * dt
    travel = np.where(stops, stop_travel, speed * dt - 0.5 * decel * dt * dt)
    ball.pos += unit * travel
    np.multiply(unit, np.where(stops, 0.0, speed - decel * dt), out=ball.vel)


def _ball_off_walls(ball: _Ball, restitution: float, geom: Geometry) -> None:
    """Ball back into free space with a bounce off the wall it hit, in place. Balls that a
    cheap test finds clear of every wall are left alone (the projection would not move
    them)."""
    r = field.BALL_RADIUS
    ax = np.abs(ball.x)
    ay = np.abs(ball.y)
    clear = ax <= geom.half_length - r - _SCREEN_MARGIN_MM
    clear &= ay <= geom.half_width - r - _SCREEN_MARGIN_MM
    ax += ay
    clear &= ax <= (geom.half_length + geom.half_width - geom.corner - SQRT2 * r
                    - _SCREEN_MARGIN_MM)
    idx = np.flatnonzero(~clear)
    if idx.size == 0:
        return
    bx = ball.x[idx]
    by = ball.y[idx]
    x, y, moved = project_to_free_space(bx, by, r, r, geom)
    if not moved.any():
        return
    idx, bx, by, x, y = idx[moved], bx[moved], by[moved], x[moved], y[moved]
    sx = x - bx
    sy = y - by
    norm = np.sqrt(sx * sx + sy * sy)
    norm = np.where(norm > 0.0, norm, 1.0)
    ball.x[idx] = x
    ball.y[idx] = y
    vx = ball.vx[idx]
    vy = ball.vy[idx]
    nx = sx / norm
    ny = sy / norm
    gain = _bounce_gain(vx, vy, nx, ny, restitution)
    ball.vx[idx] = vx - gain * nx
    ball.vy[idx] = vy - gain * ny


def _cap_speed(ball: _Ball, vmax: float) -> None:
    speed = ball.speed()
    over = np.flatnonzero(speed > vmax)
    if over.size:
        ball.vel[:, over] *= vmax / speed[over]


class _NearRobots:
    """The robots of the matches whose ball can reach one of them this frame, as (N, n)
    columns (broad phase: contact work is done only here)."""

    def __init__(self, bots: _Robots, cols: np.ndarray, ball: _Ball,
                 gap_sq: np.ndarray) -> None:
        self.cols = cols
        # Where the ball starts and how far its nearest robot centre is (robots stand still
        # while the ball moves): by the triangle inequality a ball that has since moved by
        # `disp` is at least `closest - disp` from every robot centre.
        self.ball_start = ball.pos[:, cols]
        self.closest = np.sqrt(gap_sq.min(axis=0))
        self.xy = bots.state[:2, :, cols]
        self.x, self.y = self.xy
        self.c = bots.c[:, cols]
        self.s = bots.s[:, cols]
        self.touch = np.zeros(self.x.shape, dtype=bool)
        self.bots = bots

    def within_touch(self, ball_xy: np.ndarray) -> np.ndarray:
        """Indices of the near columns whose ball (2, n) may be within the touch distance
        of a robot's square (centre closer than ball radius + the square's circumradius +
        TOUCH_DISTANCE_MM); elsewhere every depth is below -TOUCH_DISTANCE_MM, so the
        contact work can be skipped without changing a bit."""
        moved = ball_xy - self.ball_start
        moved *= moved
        disp = np.sqrt(np.add(moved[0], moved[1], out=moved[0]))
        return np.flatnonzero(self.closest - disp < _TOUCH_REACH)

    def depth(self, ball_xy: np.ndarray, sub: np.ndarray | None = None) -> np.ndarray:
        """(N, n) contact depths of the ball (2, n) of the columns `sub` (or all)."""
        if sub is None:
            return _stacked_depth(ball_xy, self.xy, self.c, self.s)
        return _stacked_depth(ball_xy, self.xy[:, :, sub], self.c[:, sub], self.s[:, sub])

    def surface_velocity(self, rows: np.ndarray, sub: np.ndarray, qx: np.ndarray,
                         qy: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Velocity of the robots' surface at contact points (qx, qy): v + omega x r, from
        the robots' motion over the frame."""
        b = self.bots
        col = self.cols[sub]
        px = self.x[rows, sub]
        py = self.y[rows, sub]
        vx = (px - b.x0[rows, col]) / dt
        vy = (py - b.y0[rows, col]) / dt
        w = wrap_angle(b.th[rows, col] - b.th0[rows, col]) / dt
        return vx + -w * (qy - py), vy + w * (qx - px)


def _ball_contacts(ball: _Ball, near: _NearRobots, config: SimConfig) -> None:
    """One sub-step of ball-robot contacts in the near matches: up to BALL_CONTACT_PASSES
    times, the deepest robot pushes the ball out and bounces it (only the matches hit in
    one pass are looked at again in the next)."""
    cols = near.cols
    bxy = ball.pos[:, cols]
    bx, by = bxy
    sub = near.within_touch(bxy)
    for _ in range(BALL_CONTACT_PASSES):
        if sub.size == 0:
            break
        depth = near.depth(bxy[:, sub], sub)
        near.touch[:, sub] |= depth > -TOUCH_DISTANCE_MM
        hit = np.flatnonzero(depth.max(axis=0) > 0.0)
        if hit.size == 0:
            break
        rows = np.argmax(depth[:, hit], axis=0)  # the deepest robot (the first on ties)
        sub = sub[hit]
        d, nx, ny, qx, qy = _contact(bx[sub], by[sub], near.x[rows, sub], near.y[rows, sub],
                                     near.c[rows, sub], near.s[rows, sub])
        push = d + SEPARATION_SLACK_MM
        bx[sub] += push * nx
        by[sub] += push * ny
        sx, sy = near.surface_velocity(rows, sub, qx, qy, config.dt)
        at = cols[sub]
        # The normal part of the velocity relative to the surface is reflected.
        gain = _bounce_gain(ball.vx[at] - sx, ball.vy[at] - sy, nx, ny,
                            config.robot_restitution)
        ball.vx[at] -= gain * nx
        ball.vy[at] -= gain * ny
    ball.pos[:, cols] = bxy


def _ball_step(
    ball: _Ball, bots: _Robots, config: SimConfig, geom: Geometry
) -> tuple[np.ndarray, np.ndarray, _NearRobots | None]:
    """Advance the ball one frame in place against the robots where they now stand.

    Returns (touch (N, B) bool, trapped (B,) bool, the broad phase's near robots or None):
    trapped marks matches where the ball still overlaps a robot after the frame (the
    caller then stalls the robots in its way).
    """
    dt = config.sub_dt
    decel = config.ball_rolling_decel_mm_s2
    vmax = config.ball_speed_max_mm_s
    n, b = bots.x.shape
    touch = np.zeros((n, b), dtype=bool)
    trapped = np.zeros(b, dtype=bool)
    # Broad phase: only matches with a robot the ball can reach this frame need contacts
    # (a ball set faster than the cap by hand gets the reach of its own speed).
    speed = ball.speed()
    reach = (field.BALL_RADIUS + ROBOT_CONTACT_RADIUS + TOUCH_DISTANCE_MM
             + np.maximum(speed, vmax) * config.dt)
    gap_x = bots.x - ball.x
    gap_y = bots.y - ball.y
    gap_x *= gap_x
    gap_y *= gap_y
    gap_x += gap_y
    reach *= reach
    cols = np.flatnonzero((gap_x < reach).any(axis=0))
    near = _NearRobots(bots, cols, ball, gap_x[:, cols]) if cols.size else None
    for _ in range(config.substeps):
        _roll(ball, dt, decel)
        if near is not None:
            _ball_contacts(ball, near, config)
        _ball_off_walls(ball, config.wall_restitution, geom)
        _cap_speed(ball, vmax)
    if near is not None:
        touch[:, cols] = near.touch
        bxy = ball.pos[:, cols]
        sub = near.within_touch(bxy)
        if sub.size:
            depth = near.depth(bxy[:, sub], sub)
            trapped[cols[sub]] = (depth > 1e-6).any(axis=0)
    return touch, trapped, near


def ball_clear(ball_pos: np.ndarray, poses: np.ndarray, geom: Geometry,
               tol: float = 1e-6) -> np.ndarray:
    """(B,) True where the ball overlaps no robot and no wall."""
    depth = _square_depth(ball_pos, poses)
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
) -> tuple[np.ndarray, np.ndarray]:
    """One frame of physics in place for all matches.

    poses (B, N, 3), wheels (B, N, 2), commands (B, N, 2) finite. Robots drive and are
    resolved against walls and each other first, then the ball moves in sub-steps
    against them. Where `hold_ball` (B,) is set the ball stays where it is (a referee
    holds it at its mark). A robot that the ball cannot get clear of stalls at its pose
    of the start of the frame; if that still fails the whole match's frame is undone
    (ball stopped). Returns the (B, N) mask of robots that touched the ball and the (B, N)
    bounding-box half sizes of the robots where they end (`robot_extents(theta)[0]`).

    Every match's result depends only on its own state and commands, never on the other
    matches of the batch. The work is done on robot-major (N, B) copies of the state.
    """
    bots = _Robots(poses, wheels)
    start_ball = ball_pos.copy()
    _drive(bots, commands, config)
    bots.headings()
    reverted = _resolve_robots(bots, geom)
    if reverted.any():
        bots.wl[reverted] = 0.0
        bots.wr[reverted] = 0.0
        bots.headings()  # the reverted robots are back at their start headings
    ball = _Ball(ball_pos, ball_vel)
    touch, trapped, near = _ball_step(ball, bots, config, geom)
    if hold_ball is not None:
        held = np.flatnonzero(hold_ball)
        if held.size:
            ball.x[held] = start_ball[held, 0]
            ball.y[held] = start_ball[held, 1]
            ball.vx[held] = 0.0
            ball.vy[held] = 0.0
            trapped[held] = False
            if near is not None:
                # Only a ball within reach of a robot centre at the frame's start can be
                # inside a square now (the robots do not move again).
                at = near.cols[hold_ball[near.cols] & (near.closest < _TOUCH_REACH)]
                if at.size:
                    depth = _stacked_depth(ball.pos[:, at], bots.state[:2, :, at],
                                           bots.c[:, at], bots.s[:, at])
                    trapped[at] = (depth > 1e-6).any(axis=0)
    bots.store(poses, wheels)
    ball.store(ball_pos, ball_vel)
    stuck = np.flatnonzero(trapped)
    if stuck.size:
        # Rare: done on the (k, N, 3) rows of the matches concerned only.
        start = bots.start[:, :, stuck].transpose(2, 1, 0)
        sub_poses = poses[stuck]
        sub_wheels = wheels[stuck]
        sub_pos = ball_pos[stuck]
        sub_vel = ball_vel[stuck]
        unblock_ball(sub_pos, sub_vel, sub_poses, sub_wheels, start, start_ball[stuck],
                     np.ones(stuck.size, dtype=bool), geom)
        poses[stuck] = sub_poses
        wheels[stuck] = sub_wheels
        ball_pos[stuck] = sub_pos
        ball_vel[stuck] = sub_vel
        extent = bots.extent.T.copy()
        extent[stuck] = robot_extents(sub_poses[..., 2])[0]
    else:
        extent = bots.extent.T
    return np.ascontiguousarray(touch.T), extent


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
    depth = _square_depth(ball_pos, poses)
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
