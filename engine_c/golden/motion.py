"""Golden model of csrc/motion.{h,c}: the pose controller and the wheel limits."""

from __future__ import annotations

from dataclasses import dataclass

from engine_c.golden.fixed import (
    Q16_HALF_PI,
    Q16_PI,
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
from engine_c.golden.frame import Robot


@dataclass
class Target:
    x: int = 0
    y: int = 0
    heading: int = 0
    use_heading: int = 0
    speed: int = 0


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
