"""Golden model of csrc/ballfilter.{h,c}: the frame-to-frame ball velocity filter."""

from __future__ import annotations

from dataclasses import dataclass

from engine_c.golden.fixed import (
    Q16_ONE,
    q16_add,
    q16_clamp,
    q16_div,
    q16_from_int,
    q16_mul,
    q16_sub,
)

MAX_GAP = 10
SPEED_LIMIT = 655360000
U32 = (1 << 32) - 1


@dataclass
class BallFilter:
    valid: int = 0
    x: int = 0
    y: int = 0
    vx: int = 0
    vy: int = 0
    frame: int = 0
    has_velocity: int = 0


def mirosot_ballfilter_reset(bf: BallFilter) -> None:
    bf.valid = bf.x = bf.y = bf.vx = bf.vy = bf.frame = bf.has_velocity = 0


def clamp_speed(v: int) -> int:
    return q16_clamp(v, -SPEED_LIMIT, SPEED_LIMIT)


def filter_step(v: int, measured: int, gain: int) -> int:
    return clamp_speed(q16_add(v, q16_mul(gain, q16_sub(clamp_speed(measured), v))))


def mirosot_ballfilter_update(
    bf: BallFilter, seen: int, x: int, y: int, frame: int, gain: int, period_s: int
) -> None:
    gap = (frame - bf.frame) & U32  # uint32_t subtraction wraps
    if not seen:
        if bf.valid and gap > MAX_GAP:
            bf.vx = bf.vy = 0
            bf.has_velocity = 0
        return
    gain = q16_clamp(gain, 0, Q16_ONE)
    if bf.valid and 1 <= gap <= MAX_GAP and period_s > 0:
        dt = q16_mul(q16_from_int(gap), period_s)
        mx = q16_div(q16_sub(x, bf.x), dt)
        my = q16_div(q16_sub(y, bf.y), dt)
        if bf.has_velocity:
            bf.vx = filter_step(bf.vx, mx, gain)
            bf.vy = filter_step(bf.vy, my, gain)
        else:
            bf.vx = clamp_speed(mx)
            bf.vy = clamp_speed(my)
            bf.has_velocity = 1
    elif not bf.valid or gap != 0:
        bf.vx = bf.vy = 0
        bf.has_velocity = 0
    bf.valid = 1
    bf.x = x
    bf.y = y
    bf.frame = frame & U32
