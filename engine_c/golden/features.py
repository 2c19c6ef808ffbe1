"""Golden model of csrc/features.{h,c}: s1..s6 (Eq 20-25), the OFI and the posture measure."""

from __future__ import annotations

from dataclasses import dataclass, field

from engine_c.golden.fixed import (
    INT32_MAX,
    Q16_HALF_PI,
    Q16_ONE,
    Q16_PI,
    q16_abs,
    q16_add,
    q16_atan2,
    q16_clamp,
    q16_div,
    q16_exp_neg,
    q16_hypot,
    q16_mul,
    q16_neg,
    q16_sub,
    q16_wrap_angle,
)
from engine_c.golden.frame import ROBOTS, Frame, Robot
from engine_c.golden.geom import (
    EPS_MM,
    EPS_RAD,
    HALF_LENGTH,
    geom_dist,
    geom_fold_angle,
    geom_ratio,
    geom_unit,
)


@dataclass
class FeatureParams:
    tau1: int = 0
    tau2: int = 0
    tau31: int = 0
    tau32: int = 0
    tau41: int = 0
    tau42: int = 0
    tau5: int = 0
    tau6: int = 0
    ofi_kappa: int = 0
    ofi_mindis: int = 0
    ofi_maxden: int = 0
    rest_speed: int = 0
    posture_w: int = 0


@dataclass
class Ball:
    x: int = 0
    y: int = 0
    vx: int = 0
    vy: int = 0


@dataclass
class Features:
    valid: int = 0
    s: list[int] = field(default_factory=lambda: [0] * 6)
    ofi_goal: int = 0
    ofi_pass: int = 0
    pass_mate: int = -1
    best_opponent: int = -1
    best_mate: int = -1


def facing_angle(r: Robot, bx: int, by: int) -> int:
    bearing = q16_atan2(q16_sub(by, r.y), q16_sub(bx, r.x))
    return geom_fold_angle(q16_sub(bearing, r.theta))


def mirosot_posture_cost(r: Robot, bx: int, by: int, posture_w: int) -> int:
    d = geom_dist(r.x, r.y, bx, by)
    return q16_add(d, q16_mul(posture_w, facing_angle(r, bx, by)))


def mirosot_ofi(
    p: FeatureParams, theirs: list[Robot], px: int, py: int, tx: int, ty: int
) -> int:
    ofi = p.ofi_kappa  # step 1
    length, ux, uy = geom_unit(q16_sub(tx, px), q16_sub(ty, py))
    if length == 0:
        return ofi
    for o in theirs:
        if not o.seen:
            continue
        rx = q16_sub(o.x, px)
        ry = q16_sub(o.y, py)
        dy = q16_add(q16_mul(rx, ux), q16_mul(ry, uy))  # step 2: along the line
        if dy <= 0 or dy >= length:
            continue
        dx = q16_abs(q16_sub(q16_mul(rx, uy), q16_mul(ry, ux)))  # step 2: off the line
        if dx > p.ofi_mindis:
            continue
        dy = min(dy, p.ofi_maxden)  # step 3
        dy = max(dy, EPS_MM)
        o_ofi = q16_div(dx, dy)  # step 4
        if o_ofi < ofi:
            ofi = o_ofi
    return ofi  # step 5


def exp_ratio(tau: int, ratio: int) -> int:
    return q16_exp_neg(q16_mul(tau, ratio))


def relation(tau_d: int, tau_a: int, d: int, a: int, has_rival: bool, d_o: int, a_o: int) -> int:
    if not has_rival:
        return Q16_ONE
    e1 = exp_ratio(tau_d, geom_ratio(d, d_o, EPS_MM))
    e2 = exp_ratio(tau_a, geom_ratio(a, a_o, EPS_RAD))
    return (e1 + e2 + 1) >> 1  # non-negative: >> equals C's int64 shift


@dataclass
class Shared:
    """shared_t of features.c: the per-frame terms every player's state uses."""

    s1: int = 0
    s2: int = 0
    d_ours: list[int] = field(default_factory=lambda: [0] * ROBOTS)
    a_ours: list[int] = field(default_factory=lambda: [0] * ROBOTS)
    cost_ours: list[int] = field(default_factory=lambda: [0] * ROBOTS)
    d_opp: int = 0
    a_opp: int = 0
    best_opponent: int = -1
    ofi_goal: int = 0
    ofi_to: list[int] = field(default_factory=lambda: [0] * ROBOTS)


def shared_terms(p: FeatureParams, f: Frame, ball: Ball) -> Shared:
    sh = Shared()
    bx, by = ball.x, ball.y
    # Eq 20
    sh.s1 = exp_ratio(
        p.tau1,
        geom_ratio(
            geom_dist(bx, by, -HALF_LENGTH, 0), geom_dist(bx, by, HALF_LENGTH, 0), EPS_MM
        ),
    )
    # Eq 21
    speed = q16_hypot(ball.vx, ball.vy)
    if speed < p.rest_speed or speed < EPS_MM:
        theta_bv = Q16_HALF_PI
    else:
        to_goal = q16_atan2(q16_neg(by), q16_sub(HALF_LENGTH, bx))
        theta_bv = q16_abs(q16_wrap_angle(q16_sub(q16_atan2(ball.vy, ball.vx), to_goal)))
    sh.s2 = q16_clamp(q16_div(q16_mul(p.tau2, theta_bv), Q16_PI), 0, Q16_ONE)
    for i, r in enumerate(f.ours):
        sh.d_ours[i] = geom_dist(r.x, r.y, bx, by) if r.seen else 0
        sh.a_ours[i] = facing_angle(r, bx, by) if r.seen else 0
        sh.cost_ours[i] = q16_add(sh.d_ours[i], q16_mul(p.posture_w, sh.a_ours[i]))
        sh.ofi_to[i] = mirosot_ofi(p, f.theirs, bx, by, r.x, r.y) if i >= 1 and r.seen else 0
    best_cost = INT32_MAX
    for i, o in enumerate(f.theirs):
        if not o.seen:
            continue
        d = geom_dist(o.x, o.y, bx, by)
        a = facing_angle(o, bx, by)
        c = q16_add(d, q16_mul(p.posture_w, a))
        if sh.best_opponent < 0 or c < best_cost:
            sh.best_opponent, best_cost, sh.d_opp, sh.a_opp = i, c, d, a
    sh.ofi_goal = mirosot_ofi(p, f.theirs, bx, by, HALF_LENGTH, 0)
    return sh


def player_terms(p: FeatureParams, f: Frame, sh: Shared, player: int) -> Features:
    out = Features()
    if player < 1 or player >= ROBOTS or not f.ours[player].seen:
        return out
    me = f.ours[player]
    out.valid = 1
    out.s[0], out.s[1] = sh.s1, sh.s2
    d_rb, a_rb = sh.d_ours[player], sh.a_ours[player]
    # Eq 22
    out.best_opponent = sh.best_opponent
    out.s[2] = relation(p.tau31, p.tau32, d_rb, a_rb, sh.best_opponent >= 0, sh.d_opp, sh.a_opp)
    # Eq 23
    best_cost = INT32_MAX
    for i in range(1, ROBOTS):
        if i == player or not f.ours[i].seen:
            continue
        if out.best_mate < 0 or sh.cost_ours[i] < best_cost:
            out.best_mate, best_cost = i, sh.cost_ours[i]
    m = out.best_mate
    out.s[3] = (
        relation(p.tau41, p.tau42, d_rb, a_rb, True, sh.d_ours[m], sh.a_ours[m])
        if m >= 0
        else Q16_ONE
    )
    # Eq 24
    out.s[4] = exp_ratio(
        p.tau5,
        geom_ratio(
            geom_dist(me.x, me.y, -HALF_LENGTH, 0),
            geom_dist(me.x, me.y, HALF_LENGTH, 0),
            EPS_MM,
        ),
    )
    # Eq 25
    out.ofi_goal = sh.ofi_goal
    for i in range(1, ROBOTS):
        if i == player or not f.ours[i].seen:
            continue
        if out.pass_mate < 0 or sh.ofi_to[i] > out.ofi_pass:
            out.pass_mate, out.ofi_pass = i, sh.ofi_to[i]
    out.s[5] = exp_ratio(p.tau6, geom_ratio(out.ofi_pass, out.ofi_goal, 1))
    return out


def mirosot_features_all(p: FeatureParams, f: Frame, ball: Ball) -> list[Features]:
    sh = shared_terms(p, f, ball)
    return [player_terms(p, f, sh, i + 1) for i in range(4)]


def mirosot_features_player(p: FeatureParams, f: Frame, ball: Ball, player: int) -> Features:
    return player_terms(p, f, shared_terms(p, f, ball), player)
