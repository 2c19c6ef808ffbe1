"""Golden model of csrc/geom.{h,c}: field constants and guarded plane geometry."""

from __future__ import annotations

from engine_c.golden.fixed import (
    Q16_HALF_PI,
    Q16_ONE,
    Q16_PI,
    q16_abs,
    q16_div,
    q16_hypot,
    q16_sub,
    q16_wrap_angle,
)

HALF_LENGTH = 72089600
HALF_WIDTH = 58982400
GOAL_HALF_WIDTH = 13107200
GOAL_AREA_DEPTH = 9830400
GOAL_AREA_HALF_WIDTH = 16384000
PENALTY_AREA_DEPTH = 22937600
PENALTY_AREA_HALF_WIDTH = 26214400
CENTRE_CIRCLE_RADIUS = 16384000
PENALTY_MARK_DISTANCE = 24576000
FREE_BALL_MARK_X = 36044800
FREE_BALL_MARK_Y = 39321600
FREE_BALL_DISTANCE = 16384000
ROBOT_HALF = 2457600
BALL_RADIUS = 1399194
RATIO_MAX = 4194304
EPS_MM = 65536
EPS_RAD = 655


def geom_dist(ax: int, ay: int, bx: int, by: int) -> int:
    return q16_hypot(q16_sub(bx, ax), q16_sub(by, ay))


def geom_ratio(num: int, den: int, eps: int) -> int:
    if num < 0:
        num = 0
    if den < eps:
        return Q16_ONE if num < eps else RATIO_MAX
    r = q16_div(num, den)
    return RATIO_MAX if r > RATIO_MAX else r


def geom_fold_angle(a: int) -> int:
    m = q16_abs(q16_wrap_angle(a))
    return Q16_PI - m if m > Q16_HALF_PI else m


def geom_unit(dx: int, dy: int) -> tuple[int, int, int]:
    """Returns (length, ux, uy): C returns the length and writes ux, uy through pointers."""
    length = q16_hypot(dx, dy)
    if length < EPS_MM:
        return 0, Q16_ONE, 0
    return length, q16_div(dx, length), q16_div(dy, length)
