"""Golden model of csrc/keeper.{h,c}: the goalkeeper on its arc."""

from __future__ import annotations

import dataclasses

from engine_c.golden.fixed import (
    Q16_HALF_PI,
    q16_abs,
    q16_add,
    q16_clamp,
    q16_div,
    q16_hypot,
    q16_mul,
    q16_neg,
    q16_sub,
)
from engine_c.golden.geom import (
    GOAL_AREA_DEPTH,
    GOAL_AREA_HALF_WIDTH,
    HALF_LENGTH,
    ROBOT_HALF,
    geom_dist,
    geom_unit,
)
from engine_c.golden.motion import Target, mirosot_motion_drive
from engine_c.golden.skills import (
    CLEAR_REACH,
    KEEPER_ARC_BACK,
    KEEPER_ARC_RADIUS,
    KEEPER_CLEAR_MARGIN,
    KEEPER_CLEAR_SPEED,
    KEEPER_K_RHO,
    KEEPER_SPEED,
    KEEPER_Y_LIMIT,
    World,
    mirosot_kick_target,
)


def ball_in_goal_area(bx: int, by: int) -> bool:
    return bx <= q16_add(-HALF_LENGTH, GOAL_AREA_DEPTH) and q16_abs(by) <= GOAL_AREA_HALF_WIDTH


def mirosot_keeper_target(w: World) -> Target:
    v = w.sp.v
    b = w.ball
    speed = q16_hypot(b.vx, b.vy)
    y_star = b.y
    ylim = v[KEEPER_Y_LIMIT]
    margin = v[KEEPER_CLEAR_MARGIN]
    # at rest in the goal area or just outside it, where the field players may not go
    if (b.x <= q16_add(q16_add(-HALF_LENGTH, GOAL_AREA_DEPTH), margin)
            and q16_abs(b.y) <= q16_add(GOAL_AREA_HALF_WIDTH, margin)
            and speed < w.fp.rest_speed):
        _, ux, uy = geom_unit(q16_add(b.x, HALF_LENGTH), b.y)
        ax = q16_add(b.x, q16_mul(v[CLEAR_REACH], ux))
        ay = q16_add(b.y, q16_mul(v[CLEAR_REACH], uy))
        return mirosot_kick_target(w, w.frame.ours[0], ax, ay, v[KEEPER_CLEAR_SPEED])
    if b.vx < 0 and speed >= w.fp.rest_speed:
        time = q16_div(q16_sub(-HALF_LENGTH, b.x), b.vx)
        y_star = q16_add(b.y, q16_mul(b.vy, time))
    y_star = q16_clamp(y_star, q16_neg(ylim), ylim)
    cx = q16_sub(-HALF_LENGTH, v[KEEPER_ARC_BACK])
    _, ux, uy = geom_unit(v[KEEPER_ARC_BACK], y_star)
    r = v[KEEPER_ARC_RADIUS]
    return Target(
        x=q16_add(cx, q16_mul(r, ux)),
        y=q16_mul(r, uy),
        heading=Q16_HALF_PI,
        use_heading=1,
        speed=v[KEEPER_SPEED],
        avoid=0,
    )


def mirosot_keeper_wheels(w: World) -> tuple[int, int]:
    if not w.frame.ours[0].seen:
        return 0, 0
    t = mirosot_keeper_target(w)
    # the keeper's own distance gain (keeper.c)
    m = dataclasses.replace(w.sp.motion, k_rho=w.sp.v[KEEPER_K_RHO])
    return mirosot_motion_drive(m, w.frame.ours[0], t)


KEEPER_HOLD_REACH = 100 * 65536
KEEPER_RELEASE_DISTANCE = 180 * 65536
INT32_MAX = 2**31 - 1


def mirosot_keeper_hold_update(hold: int, w: World) -> int:
    k = w.frame.ours[0]
    if not k.seen:
        return hold
    if (not ball_in_goal_area(w.ball.x, w.ball.y)
            or geom_dist(k.x, k.y, w.ball.x, w.ball.y) > KEEPER_HOLD_REACH):
        return 0
    return hold + 1 if hold < INT32_MAX else hold


def mirosot_keeper_release_wheels(w: World) -> tuple[int, int]:
    k = w.frame.ours[0]
    side = KEEPER_RELEASE_DISTANCE if k.y >= w.ball.y else q16_neg(KEEPER_RELEASE_DISTANCE)
    if not k.seen:
        return 0, 0
    t = Target(
        x=q16_clamp(k.x, q16_add(-HALF_LENGTH, ROBOT_HALF), 0),
        y=q16_add(w.ball.y, side),
        heading=Q16_HALF_PI,
        use_heading=0,
        speed=w.sp.v[KEEPER_SPEED],
        avoid=0,
    )
    return mirosot_motion_drive(w.sp.motion, k, t)
