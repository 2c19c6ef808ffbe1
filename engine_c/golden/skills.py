"""Golden model of csrc/skills.{h,c}: the six skills as motion targets."""

from __future__ import annotations

from dataclasses import dataclass, field

from engine_c.golden.features import Ball, FeatureParams, mirosot_ofi
from engine_c.golden.fixed import (
    INT32_MAX,
    Q16_HALF_PI,
    Q16_ONE,
    Q16_PI,
    c_div,
    q16_abs,
    q16_add,
    q16_atan2,
    q16_clamp,
    q16_cos,
    q16_div,
    q16_from_int,
    q16_mul,
    q16_neg,
    q16_sin,
    q16_sub,
    q16_wrap_angle,
)
from engine_c.golden.frame import ROBOTS, Frame, Robot
from engine_c.golden.geom import (
    GOAL_AREA_DEPTH,
    GOAL_AREA_HALF_WIDTH,
    GOAL_HALF_WIDTH,
    HALF_LENGTH,
    HALF_WIDTH,
    PENALTY_AREA_DEPTH,
    PENALTY_AREA_HALF_WIDTH,
    ROBOT_HALF,
    geom_dist,
    geom_unit,
)
from engine_c.golden.motion import (
    MotionParams,
    Target,
    mirosot_motion_avoid,
    mirosot_motion_drive,
    mirosot_motion_round_point,
)

ACTION_NONE, SHOOT, DRIBBLE, PASS, INTERCEPT, CLEAR, MARK = range(7)

# Slot indices (MIROSOT_PARAM_SKILL0 + index), as the enum in skills.h.
(
    POSTURE_W, MOTION_K_RHO, MOTION_K_ALPHA, MOTION_HALF_BASE, MOTION_ARRIVE, MOTION_K_HEADING,
    KICK_BEHIND, KICK_ALIGN, APPROACH_SPEED, SHOOT_SPEED, SHOOT_POST_MARGIN, DRIBBLE_SPEED,
    DRIBBLE_AVOID, DRIBBLE_AHEAD, PASS_LEAD, PASS_SPEED, INTERCEPT_SPEED, INTERCEPT_HORIZON,
    CLEAR_SPEED, CLEAR_REACH, MARK_FRACTION, MARK_SPEED, MARK_TAKEN, KEEPER_ARC_BACK,
    KEEPER_ARC_RADIUS, KEEPER_SPEED, KEEPER_Y_LIMIT, KEEPER_CLEAR_SPEED, SETPLAY_SPEED,
    SETPLAY_KICK_GAP, KICK_THROUGH, BALL_DECEL, STUCK_FRAMES, STUCK_MOVE, RECOVER_FRAMES,
    RECOVER_SPEED, AVOID_CLEARANCE, KEEPER_HOLD_FRAMES, KICK_HEADING, KEEPER_K_RHO,
    KEEPER_CLEAR_MARGIN,
) = range(41)  # fmt: skip
SKILL_USED = 41

SLOT_NAMES = (
    "posture_w", "motion_k_rho", "motion_k_alpha", "motion_half_base", "motion_arrive",
    "motion_k_heading", "kick_behind", "kick_align", "approach_speed", "shoot_speed",
    "shoot_post_margin", "dribble_speed", "dribble_avoid", "dribble_ahead", "pass_lead",
    "pass_speed", "intercept_speed", "intercept_horizon", "clear_speed", "clear_reach",
    "mark_fraction", "mark_speed", "mark_taken", "keeper_arc_back", "keeper_arc_radius",
    "keeper_speed", "keeper_y_limit", "keeper_clear_speed", "setplay_speed", "setplay_kick_gap",
    "kick_through", "ball_decel", "stuck_frames", "stuck_move", "recover_frames",
    "recover_speed", "avoid_clearance", "keeper_hold_frames", "kick_heading", "keeper_k_rho",
    "keeper_clear_margin",
)  # fmt: skip

_DEFAULT_VALUES = (
    100, 4, 10, 33, 15, 6, 90, 25, 1200, 2000, 60, 900, 250, 250, 0, 1500, 1500, 2, 2000, 400,
    None, 1500, 150, 300, 300, 1500, 170, 1500, 1300, 60, 250, 400, 20, 20, 30, 800, 110, 300,
)  # fmt: skip
SKILL_DEFAULTS = ([39322 if v is None else v * 65536 for v in _DEFAULT_VALUES]  # mark_fraction 0.6
                  + [19661, 12 * 65536, 130 * 65536]  # kick_heading 0.3 rad, keeper_k_rho 12,
                  + [0] * 7)  # keeper_clear_margin 130 mm


@dataclass
class SkillParams:
    v: list[int] = field(default_factory=lambda: [0] * 48)
    motion: MotionParams = field(default_factory=MotionParams)


@dataclass
class World:
    frame: Frame
    ball: Ball
    fp: FeatureParams
    sp: SkillParams


def mirosot_skill_params_resolve(slots: list[int], wheel_limit: int) -> SkillParams:
    v = []
    for i in range(48):
        s = slots[i] if slots[i] != 0 else SKILL_DEFAULTS[i]
        v.append(max(s, 0))
    m = MotionParams(
        k_rho=v[MOTION_K_RHO],
        k_alpha=v[MOTION_K_ALPHA],
        k_heading=v[MOTION_K_HEADING],
        half_base=v[MOTION_HALF_BASE],
        arrive=v[MOTION_ARRIVE],
        wheel_limit=max(wheel_limit, 0),
    )
    return SkillParams(v=v, motion=m)


def set_target(x: int, y: int, speed: int) -> Target:
    return Target(x=x, y=y, heading=0, use_heading=0, speed=speed, avoid=1)


def along(p: int, k: int, u: int) -> int:
    return q16_add(p, q16_mul(k, u))


def kick_within(w: World, me: Robot, ax: int, ay: int, kick_speed: int, align: int,
                facing: int, behind: int) -> Target:
    v = w.sp.v
    bx, by = w.ball.x, w.ball.y
    _, ux, uy = geom_unit(q16_sub(ax, bx), q16_sub(ay, by))
    rx, ry = q16_sub(me.x, bx), q16_sub(me.y, by)
    proj = q16_add(q16_mul(rx, ux), q16_mul(ry, uy))
    lateral = q16_sub(q16_mul(rx, uy), q16_mul(ry, ux))
    face = q16_wrap_angle(q16_sub(q16_atan2(uy, ux), me.theta))
    if face > Q16_HALF_PI:
        face = face - Q16_PI
    elif face < -Q16_HALF_PI:
        face = face + Q16_PI
    if proj < 0 and q16_abs(lateral) <= align and q16_abs(face) <= facing:
        through = v[KICK_THROUGH]
        t = set_target(along(bx, through, ux), along(by, through, uy), kick_speed)
        t.avoid = 0  # pushing the ball: go through whatever contests it
        return t
    if proj < 0:
        t = set_target(
            along(bx, q16_neg(behind), ux), along(by, q16_neg(behind), uy), v[APPROACH_SPEED]
        )
        t.heading = q16_atan2(uy, ux)
        t.use_heading = 1
    else:
        side = q16_neg(behind) if lateral < 0 else behind
        half = q16_neg(c_div(behind, 2))  # C / truncates toward zero
        t = set_target(
            along(along(bx, side, uy), half, ux),
            along(along(by, q16_neg(side), ux), half, uy),
            v[APPROACH_SPEED],
        )
    mirosot_motion_round_point(me, bx, by, behind, t)
    return t


def mirosot_kick_target(w: World, me: Robot, ax: int, ay: int, kick_speed: int) -> Target:
    return kick_within(w, me, ax, ay, kick_speed, w.sp.v[KICK_ALIGN], w.sp.v[KICK_HEADING],
                       w.sp.v[KICK_BEHIND])


def shoot(w: World, me: Robot) -> Target:
    g = max(q16_sub(GOAL_HALF_WIDTH, w.sp.v[SHOOT_POST_MARGIN]), 0)
    best_y, best_ofi = 0, -1
    for y in (0, q16_neg(g), g):
        o = mirosot_ofi(w.fp, w.frame.theirs, w.ball.x, w.ball.y, HALF_LENGTH, y)
        if o > best_ofi:
            best_ofi, best_y = o, y
    return mirosot_kick_target(w, me, HALF_LENGTH, best_y, w.sp.v[SHOOT_SPEED])


def dribble(w: World, me: Robot) -> Target:
    v = w.sp.v
    bx, by = w.ball.x, w.ball.y
    steer, nearest = 0, INT32_MAX
    y_room = q16_sub(HALF_WIDTH, 6553600)
    for o in w.frame.theirs:
        if not o.seen or o.x <= bx:
            continue
        d = geom_dist(o.x, o.y, bx, by)
        if d < v[DRIBBLE_AVOID] and d < nearest:
            nearest = d
            steer = q16_neg(v[DRIBBLE_AVOID]) if o.y > by else v[DRIBBLE_AVOID]
    ax = q16_clamp(q16_add(bx, v[DRIBBLE_AHEAD]), -HALF_LENGTH, HALF_LENGTH)
    ay = q16_clamp(q16_add(by, steer), q16_neg(y_room), y_room)
    return mirosot_kick_target(w, me, ax, ay, v[DRIBBLE_SPEED])


def pass_(w: World, player: int, me: Robot) -> Target:
    v = w.sp.v
    best_ofi, mate, lead = -1, -1, v[PASS_LEAD]
    for i in range(1, ROBOTS):
        m = w.frame.ours[i]
        if i == player or not m.seen:
            continue
        o = mirosot_ofi(w.fp, w.frame.theirs, w.ball.x, w.ball.y, m.x, m.y)
        if o > best_ofi:
            best_ofi, mate = o, i
    if mate < 0:
        return shoot(w, me)
    m = w.frame.ours[mate]
    return kick_within(  # a pass must be accurate: half the push tolerances
        w, me, along(m.x, lead, q16_cos(m.theta)), along(m.y, lead, q16_sin(m.theta)),
        v[PASS_SPEED], c_div(v[KICK_ALIGN], 2), c_div(v[KICK_HEADING], 2), v[KICK_BEHIND],
    )


def intercept(w: World, me: Robot) -> Target:
    v = w.sp.v
    xlim = q16_sub(HALF_LENGTH, ROBOT_HALF)
    ylim = q16_sub(HALF_WIDTH, ROBOT_HALF)
    speed = v[INTERCEPT_SPEED]
    step = c_div(v[INTERCEPT_HORIZON], 20)  # C / truncates toward zero
    decel = v[BALL_DECEL]
    s, ux, uy = geom_unit(w.ball.vx, w.ball.vy)
    t_stop = q16_div(s, decel) if decel > 0 else INT32_MAX
    px, py = w.ball.x, w.ball.y
    for k in range(21):
        tk = q16_mul(q16_from_int(k), step)
        te = min(tk, t_stop)
        # distance rolled by te: s te - a te^2 / 2 (C / truncates toward zero)
        d = q16_sub(q16_mul(s, te), c_div(q16_mul(decel, q16_mul(te, te)), 2))
        px = q16_clamp(along(w.ball.x, d, ux), q16_neg(xlim), xlim)
        py = q16_clamp(along(w.ball.y, d, uy), q16_neg(ylim), ylim)
        if geom_dist(me.x, me.y, px, py) <= q16_mul(speed, tk):
            break
    return set_target(px, py, speed)


CLEAR_COS = (Q16_ONE, 53684, 53684, 22415, 22415)  # 0, +-35, +-70 degrees
CLEAR_SIN = (0, 37590, -37590, 61584, -61584)


def clear(w: World, me: Robot, speed: int) -> Target:
    bx, by = w.ball.x, w.ball.y
    reach = w.sp.v[CLEAR_REACH]
    behind = c_div(w.sp.v[KICK_BEHIND], 3) * 2  # a clear lines up nearer: 2/3 of kick_behind
    ylim = q16_sub(HALF_WIDTH, ROBOT_HALF)
    _, ux, uy = geom_unit(q16_add(bx, HALF_LENGTH), by)
    ax = along(bx, reach, ux)
    ay = q16_clamp(along(by, reach, uy), q16_neg(ylim), ylim)
    cands = []  # (ofi, px, py) of the turns that still go up the field
    for c, s in zip(CLEAR_COS, CLEAR_SIN, strict=True):
        cx = q16_sub(q16_mul(ux, c), q16_mul(uy, s))
        cy = q16_add(q16_mul(ux, s), q16_mul(uy, c))
        if cx < 0:
            continue
        px = along(bx, reach, cx)
        py = q16_clamp(along(by, reach, cy), q16_neg(ylim), ylim)
        cands.append((mirosot_ofi(w.fp, w.frame.theirs, bx, by, px, py), px, py))
    best_ofi = max((o for o, _, _ in cands), default=-1)
    nearest = INT32_MAX
    # of those at least half as open as the most open, the nearest line-up point
    for o, px, py in cands:
        if o < c_div(best_ofi, 2):
            continue
        _, cx, cy = geom_unit(q16_sub(px, bx), q16_sub(py, by))
        d = geom_dist(me.x, me.y, along(bx, q16_neg(behind), cx), along(by, q16_neg(behind), cy))
        if d < nearest:
            nearest, ax, ay = d, px, py
    align, heading = w.sp.v[KICK_ALIGN], w.sp.v[KICK_HEADING]
    return kick_within(w, me, ax, ay, speed, q16_add(align, align), q16_add(heading, heading),
                       behind)

def mark(w: World, player: int) -> Target:
    v = w.sp.v
    ox, oy = w.ball.x, w.ball.y
    best_free = best_any = INT32_MAX
    fx = fy = 0
    have_free = 0
    frac = q16_clamp(v[MARK_FRACTION], 0, Q16_ONE)
    for o in w.frame.theirs:
        if not o.seen:
            continue
        danger = geom_dist(o.x, o.y, -HALF_LENGTH, 0)
        taken = 0
        for j in range(1, ROBOTS):
            m = w.frame.ours[j]
            if j != player and m.seen and geom_dist(m.x, m.y, o.x, o.y) < v[MARK_TAKEN]:
                taken = 1
        if danger < best_any:
            best_any, ox, oy = danger, o.x, o.y
        if not taken and danger < best_free:
            best_free, fx, fy, have_free = danger, o.x, o.y, 1
    if have_free:
        ox, oy = fx, fy
    t = set_target(
        along(ox, frac, q16_sub(-HALF_LENGTH, ox)), along(oy, frac, q16_neg(oy)), v[MARK_SPEED]
    )
    t.heading = q16_atan2(q16_neg(oy), q16_sub(-HALF_LENGTH, ox))
    t.use_heading = 1
    # out of the grown penalty area along the line goal -> opponent (skills.c)
    reach = q16_add(ROBOT_HALF, 100 * 65536)
    depth = q16_add(PENALTY_AREA_DEPTH, reach)
    hw = q16_add(PENALTY_AREA_HALF_WIDTH, reach)
    rx, ry, s = q16_add(ox, HALF_LENGTH), oy, -1
    if t.x < q16_add(-HALF_LENGTH, depth) and q16_abs(t.y) < hw:
        if rx > 65536:
            s = q16_div(depth, rx)
        if q16_abs(ry) > 65536 and (s < 0 or q16_div(hw, q16_abs(ry)) < s):
            s = q16_div(hw, q16_abs(ry))
        if s < 0:  # the opponent on the goal centre: straight out
            t.x, t.y = q16_add(-HALF_LENGTH, depth), 0
        else:
            t.x, t.y = q16_add(-HALF_LENGTH, q16_mul(s, rx)), q16_mul(s, ry)
    return t


def mirosot_skill_target(w: World, player: int, action: int) -> Target:
    me = w.frame.ours[player]
    if action == SHOOT:
        return shoot(w, me)
    if action == DRIBBLE:
        return dribble(w, me)
    if action == PASS:
        return pass_(w, player, me)
    if action == INTERCEPT:
        return intercept(w, me)
    if action == CLEAR:
        return clear(w, me, w.sp.v[CLEAR_SPEED])
    if action == MARK:
        return mark(w, player)
    return set_target(me.x, me.y, 0)


def keep_out_of_area(me: Robot, t: Target, depth: int, half_width: int, margin: int) -> None:
    reach = q16_add(ROBOT_HALF, margin)
    edge = q16_add(q16_add(-HALF_LENGTH, depth), reach)
    hw = q16_add(half_width, reach)
    if (t.x < edge and q16_abs(t.y) < hw) or (me.x < edge and q16_abs(me.y) < hw):
        t.x = max(t.x, edge)


def near_penalty_area(r: Robot) -> bool:
    reach = q16_add(ROBOT_HALF, 20 * 65536)
    return bool(r.seen) and r.x < q16_add(q16_add(-HALF_LENGTH, PENALTY_AREA_DEPTH), reach) \
        and q16_abs(r.y) < q16_add(PENALTY_AREA_HALF_WIDTH, reach)


def keep_out(w: World, player: int, t: Target, action: int) -> None:
    me = w.frame.ours[player]
    keep_out_of_area(me, t, GOAL_AREA_DEPTH, GOAL_AREA_HALF_WIDTH, 100 * 65536)
    mine = geom_dist(me.x, me.y, w.ball.x, w.ball.y)
    inside, nearer_out, nearer_in, me_in = 0, False, False, near_penalty_area(me)
    for i in range(ROBOTS):
        o = w.frame.ours[i]
        if i == player:
            continue
        is_in = near_penalty_area(o)
        inside += is_in
        nearer = i > 0 and bool(o.seen) and geom_dist(o.x, o.y, w.ball.x, w.ball.y) < mine
        if nearer and is_in:
            nearer_in = True
        elif nearer:
            nearer_out = True
    if (action == MARK or (not me_in and (inside >= 2 or nearer_out))
            or (me_in and inside >= 2 and nearer_in)):
        keep_out_of_area(me, t, PENALTY_AREA_DEPTH, PENALTY_AREA_HALF_WIDTH, 100 * 65536)


def mirosot_skill_wheels(w: World, player: int, action: int) -> tuple[int, int]:
    if player < 1 or player >= ROBOTS or not w.frame.ours[player].seen:
        return 0, 0
    t = mirosot_skill_target(w, player, action)
    keep_out(w, player, t, action)
    if t.avoid:
        mirosot_motion_avoid(w.frame, player, w.sp.v[AVOID_CLEARANCE], t)
        keep_out(w, player, t, action)
    return mirosot_motion_drive(w.sp.motion, w.frame.ours[player], t)
