"""Golden model of csrc/setplay.{h,c}: referee-situation placements."""

from __future__ import annotations

from engine_c.golden.fixed import (
    Q16_HALF_PI,
    Q16_ONE,
    q16_add,
    q16_atan2,
    q16_clamp,
    q16_mul,
    q16_neg,
    q16_sub,
)
from engine_c.golden.frame import (
    GS_COUNT,
    GS_FREE_BALL_THEM,
    GS_FREE_BALL_US,
    GS_FREE_KICK_THEM,
    GS_FREE_KICK_US,
    GS_GOAL_KICK_US,
    GS_KICKOFF_THEM,
    GS_KICKOFF_US,
    GS_PENALTY_US,
    ROBOTS,
)
from engine_c.golden.geom import (
    FREE_BALL_DISTANCE,
    HALF_LENGTH,
    HALF_WIDTH,
    PENALTY_MARK_DISTANCE,
    ROBOT_HALF,
    geom_unit,
)
from engine_c.golden.motion import (
    Target,
    mirosot_motion_avoid,
    mirosot_motion_drive,
    mirosot_motion_round_point,
)
from engine_c.golden.skills import AVOID_CLEARANCE, SETPLAY_KICK_GAP, SETPLAY_SPEED, World

FORMATION = [
    [(0, 0), (0, 0), (0, 0), (0, 0)],
    [(0, 0), (0, 0), (0, 0), (0, 0)],
    [(0, 0), (-300, 300), (-300, -300), (-600, 0)],
    [(-330, 0), (-300, 350), (-300, -350), (-600, 0)],
    [(0, 0), (-100, 300), (-100, -300), (-300, 0)],
    [(100, 300), (100, -300), (300, 300), (300, -300)],
    [(0, 0), (-300, 300), (-300, -300), (-600, 0)],
    [(0, 0), (0, 0), (0, 0), (-250, 350)],
    [(0, 0), (-500, 300), (-500, -300), (-800, 0)],
    [(0, 0), (-500, 300), (-500, -300), (-800, 0)],
    [(-400, 300), (-400, -300), (0, 300), (0, -300)],
    [(600, 300), (600, -300), (0, 0), (-500, 0)],
]


def mm(x: int) -> int:
    return x * 65536


def place(x: int, y: int, heading: int, speed: int) -> Target:
    xlim = q16_sub(HALF_LENGTH, ROBOT_HALF)
    ylim = q16_sub(HALF_WIDTH, ROBOT_HALF)
    return Target(
        x=q16_clamp(x, q16_neg(xlim), xlim),
        y=q16_clamp(y, q16_neg(ylim), ylim),
        heading=heading,
        use_heading=1,
        speed=speed,
        avoid=1,
    )


def placement(w: World, gs: int, robot: int) -> Target:
    v = w.sp.v
    speed, gap = v[SETPLAY_SPEED], v[SETPLAY_KICK_GAP]
    bx, by = w.ball.x, w.ball.y
    keeper_x = q16_add(-HALF_LENGTH, mm(40))
    if gs < GS_KICKOFF_US or gs >= GS_COUNT:
        gs = GS_KICKOFF_THEM
    if robot == 0:
        if gs == GS_GOAL_KICK_US:
            return place(q16_add(-HALF_LENGTH, mm(60)),
                         q16_add(by, mm(-120) if w.frame.ours[0].y < by else mm(120)), 0,
                         speed)
        return place(keeper_x, 0, Q16_HALF_PI, speed)
    if robot == 1:
        if gs == GS_KICKOFF_US:
            return place(q16_neg(gap), 0, 0, speed)
        if gs == GS_PENALTY_US:
            return place(q16_sub(q16_sub(HALF_LENGTH, PENALTY_MARK_DISTANCE), gap), 0, 0, speed)
        if gs == GS_FREE_KICK_US:
            _, ux, uy = geom_unit(q16_sub(HALF_LENGTH, bx), q16_neg(by))
            return place(
                q16_sub(bx, q16_mul(gap, ux)), q16_sub(by, q16_mul(gap, uy)),
                q16_atan2(uy, ux), speed,
            )
        if gs in (GS_FREE_BALL_US, GS_FREE_BALL_THEM):
            return place(q16_sub(bx, FREE_BALL_DISTANCE), by, 0, speed)
    if gs == GS_FREE_KICK_THEM and robot <= 3:
        off = mm(120) if robot == 2 else mm(-120) if robot == 3 else 0
        _, ux, uy = geom_unit(q16_sub(-HALF_LENGTH, bx), q16_neg(by))
        wx = q16_add(bx, q16_mul(mm(300), ux))
        wy = q16_add(by, q16_mul(mm(300), uy))
        return place(
            q16_add(wx, q16_mul(off, uy)), q16_sub(wy, q16_mul(off, ux)),
            q16_atan2(q16_neg(uy), q16_neg(ux)), speed,
        )
    fx, fy = FORMATION[gs][robot - 1]
    return place(mm(fx), mm(fy), 0, speed)


def keep_off_ball(w: World, gs: int, t: Target) -> Target:
    keep = q16_add(FREE_BALL_DISTANCE, mm(40))
    if gs not in (GS_FREE_KICK_THEM, GS_FREE_BALL_US, GS_FREE_BALL_THEM):
        return t
    d, ux, uy = geom_unit(q16_sub(t.x, w.ball.x), q16_sub(t.y, w.ball.y))
    if d >= keep:
        return t
    if d == 0:
        ux, uy = q16_neg(Q16_ONE), 0
    return place(q16_add(w.ball.x, q16_mul(keep, ux)), q16_add(w.ball.y, q16_mul(keep, uy)),
                 t.heading, t.speed)


def mirosot_setplay_target(w: World, gs: int, robot: int) -> Target:
    if gs < GS_KICKOFF_US or gs >= GS_COUNT:
        gs = GS_KICKOFF_THEM
    return placement(w, gs, robot)


def mirosot_setplay_wheels(w: World, gs: int, robot: int) -> tuple[int, int]:
    if robot < 0 or robot >= ROBOTS or not w.frame.ours[robot].seen:
        return 0, 0
    target = keep_off_ball(w, gs, mirosot_setplay_target(w, gs, robot))
    mirosot_motion_round_point(w.frame.ours[robot], w.ball.x, w.ball.y, w.sp.v[AVOID_CLEARANCE],
                               target)
    if target.avoid:
        mirosot_motion_avoid(w.frame, robot, w.sp.v[AVOID_CLEARANCE], target)
    return mirosot_motion_drive(w.sp.motion, w.frame.ours[robot], target)
