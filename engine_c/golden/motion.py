"""Golden model of csrc/motion.{h,c}: the pose controller and the wheel limits."""

from __future__ import annotations

from dataclasses import dataclass

from engine_c.golden.fixed import (
    INT32_MAX,
    Q16_HALF_PI,
    Q16_PI,
    c_div,
    q16_abs,
    q16_add,
    q16_atan2,
    q16_clamp,
    q16_cos,
    q16_div,
    q16_hypot,
    q16_mul,
    q16_neg,
    q16_round_to_int,
    q16_sub,
    q16_wrap_angle,
)
from engine_c.golden.frame import ROBOTS, Frame, Robot
from engine_c.golden.geom import HALF_LENGTH, HALF_WIDTH, ROBOT_HALF, geom_dist, geom_unit


@dataclass
class Target:
    x: int = 0
    y: int = 0
    heading: int = 0
    use_heading: int = 0
    speed: int = 0
    avoid: int = 1


STUCK_PUSH = 150  # mm/s of mean wheel command that counts as pushing


@dataclass
class Stuck:
    ax: int = 0
    ay: int = 0
    still: int = 0
    recover: int = 0
    dir: int = 1


@dataclass
class MotionParams:
    k_rho: int = 0
    k_alpha: int = 0
    k_heading: int = 0
    half_base: int = 0
    arrive: int = 0
    wheel_limit: int = 0


def mirosot_motion_drive(p: MotionParams, r: Robot, t: Target) -> tuple[int, int]:
    dx, dy = q16_sub(t.x, r.x), q16_sub(t.y, r.y)
    rho = q16_hypot(dx, dy)
    v = w = 0
    if rho > p.arrive:
        alpha = q16_wrap_angle(q16_sub(q16_atan2(dy, dx), r.theta))
        backwards = q16_abs(alpha) > Q16_HALF_PI
        if backwards:
            alpha = q16_wrap_angle(q16_add(alpha, Q16_PI))
        v = q16_mul(min(t.speed, q16_mul(p.k_rho, rho)), q16_cos(alpha))
        if backwards:
            v = q16_neg(v)
        w = q16_mul(p.k_alpha, alpha)
    elif t.use_heading:
        e = q16_wrap_angle(q16_sub(t.heading, r.theta))
        if e > Q16_HALF_PI:
            e = e - Q16_PI
        elif e < -Q16_HALF_PI:
            e = e + Q16_PI
        w = q16_mul(p.k_heading, e)
    left = q16_sub(v, q16_mul(w, p.half_base))
    right = q16_add(v, q16_mul(w, p.half_base))
    m = q16_abs(left) if q16_abs(left) > q16_abs(right) else q16_abs(right)
    if m > p.wheel_limit:
        k = q16_div(p.wheel_limit, m)
        left = q16_mul(left, k)
        right = q16_mul(right, k)
    lim = p.wheel_limit
    return q16_clamp(left, q16_neg(lim), lim), q16_clamp(right, q16_neg(lim), lim)


def mirosot_motion_limit(wheel: int, previous: int, limit: int, accel: int) -> int:
    v = q16_round_to_int(wheel)
    lo, hi = previous - accel, previous + accel  # int64 in C
    v = max(lo, min(hi, v))
    v = min(v, limit)
    return max(v, -limit)


def mirosot_motion_avoid(f: Frame, self_: int, clearance: int, t: Target) -> None:
    me = f.ours[self_]
    rho, ux, uy = geom_unit(q16_sub(t.x, me.x), q16_sub(t.y, me.y))
    if rho <= clearance:
        return
    best, found, wx, wy = INT32_MAX, False, 0, 0
    for i in range(2 * ROBOTS):
        o = f.ours[i] if i < ROBOTS else f.theirs[i - ROBOTS]
        if i == self_ or not o.seen:
            continue
        rx, ry = q16_sub(o.x, me.x), q16_sub(o.y, me.y)
        proj = q16_add(q16_mul(rx, ux), q16_mul(ry, uy))
        lat = q16_sub(q16_mul(rx, uy), q16_mul(ry, ux))
        if (proj <= 0 or proj >= q16_sub(rho, clearance) or q16_abs(lat) >= clearance
                or proj >= best):
            continue
        best = proj
        side = q16_neg(clearance) if lat >= 0 else clearance
        if proj < clearance:
            side = q16_add(side, side)
        wx = q16_add(q16_add(o.x, q16_mul(side, uy)), q16_mul(clearance, ux))
        wy = q16_add(q16_sub(o.y, q16_mul(side, ux)), q16_mul(clearance, uy))
        found = True
    if not found:
        return
    xlim = q16_sub(HALF_LENGTH, ROBOT_HALF)
    ylim = q16_sub(HALF_WIDTH, ROBOT_HALF)
    t.x = q16_clamp(wx, q16_neg(xlim), xlim)
    t.y = q16_clamp(wy, q16_neg(ylim), ylim)
    t.use_heading = 0


def mirosot_motion_round_point(me: Robot, px: int, py: int, clearance: int, t: Target) -> None:
    rho, ux, uy = geom_unit(q16_sub(t.x, me.x), q16_sub(t.y, me.y))
    rx, ry = q16_sub(px, me.x), q16_sub(py, me.y)
    xlim = q16_sub(HALF_LENGTH, ROBOT_HALF)
    ylim = q16_sub(HALF_WIDTH, ROBOT_HALF)
    if rho <= clearance:
        return
    proj = q16_add(q16_mul(rx, ux), q16_mul(ry, uy))
    lat = q16_sub(q16_mul(rx, uy), q16_mul(ry, ux))
    if proj <= 0 or proj >= rho or q16_abs(lat) >= clearance:
        return
    side = q16_add(clearance, clearance)
    if lat >= 0:
        side = q16_neg(side)
    wx = q16_clamp(q16_add(q16_add(px, q16_mul(side, uy)), q16_mul(clearance, ux)),
                   q16_neg(xlim), xlim)
    wy = q16_clamp(q16_add(q16_sub(py, q16_mul(side, ux)), q16_mul(clearance, uy)),
                   q16_neg(ylim), ylim)
    if geom_dist(wx, wy, me.x, me.y) <= c_div(clearance, 2):
        return
    t.x, t.y, t.use_heading = wx, wy, 0


def mirosot_stuck_apply(s: Stuck, r: Robot, prev: list[int], frames: int, move: int,
                        recover_frames: int, recover_speed: int, wheels: list[int]) -> None:
    """Updates s and, during a recovery, overwrites wheels [left, right] in place."""
    push = c_div(prev[0] + prev[1], 2)  # int64 in C, / truncates toward zero
    if not r.seen:
        return
    if s.recover == 0:
        if geom_dist(r.x, r.y, s.ax, s.ay) > move:
            s.ax, s.ay, s.still = r.x, r.y, 0
        elif push >= STUCK_PUSH or push <= -STUCK_PUSH:
            s.still += 1
        else:
            s.still = 0
        if s.still < frames:
            return
        s.still = 0
        s.recover = recover_frames
        s.dir = 1 if push > 0 else -1
    if s.recover > 0:
        back = q16_neg(recover_speed) if s.dir > 0 else recover_speed
        s.recover -= 1
        s.ax, s.ay = r.x, r.y
        wheels[0] = back
        wheels[1] = c_div(back, 4)  # C / truncates toward zero
