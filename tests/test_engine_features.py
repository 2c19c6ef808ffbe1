"""State variables s1..s6 (Eq 20-25), the OFI and the ball filter: C vs golden bit for bit,
and the fixed-point values against a float reference of the paper's formulas."""

from __future__ import annotations

import math
from dataclasses import dataclass

import pytest
from engine_strategies import (
    COORD,
    Q,
    balls,
    c_ball,
    c_feature_params,
    c_frame,
    frames,
    points,
    robots,
)
from hypothesis import example, given, settings
from hypothesis import strategies as st

import engine_c.field as field
from engine_c._ffi import ffi, lib
from engine_c.golden import ballfilter as gb
from engine_c.golden import features as gf
from engine_c.golden import geom as gg
from engine_c.golden.features import Ball, FeatureParams
from engine_c.golden.frame import Frame, Robot

TAU = st.integers(0, 8 * Q)
PARAMS = st.builds(
    FeatureParams,
    tau1=TAU, tau2=st.integers(0, 2 * Q), tau31=TAU, tau32=TAU, tau41=TAU, tau42=TAU, tau5=TAU,
    tau6=TAU, ofi_kappa=st.integers(1, 4 * Q), ofi_mindis=st.integers(1, 500 * Q),
    ofi_maxden=st.integers(1, 2000 * Q), rest_speed=st.integers(0, 100 * Q),
    posture_w=st.integers(0, 300 * Q),
)  # fmt: skip
DEFAULT_PARAMS = FeatureParams(Q, Q, Q, Q, Q, Q, Q, Q, Q, 150 * Q, 600 * Q, 30 * Q, 100 * Q)


def test_field_copy_matches_sim_field() -> None:
    """The engine's own field constants (geom.h, golden/geom.py) are engine_c/field.py's."""
    pairs = {
        "HALF_LENGTH": field.HALF_LENGTH, "HALF_WIDTH": field.HALF_WIDTH,
        "GOAL_HALF_WIDTH": field.GOAL_HALF_WIDTH, "GOAL_AREA_DEPTH": field.GOAL_AREA_DEPTH,
        "GOAL_AREA_HALF_WIDTH": field.GOAL_AREA_WIDTH / 2,
        "PENALTY_AREA_DEPTH": field.PENALTY_AREA_DEPTH,
        "PENALTY_AREA_HALF_WIDTH": field.PENALTY_AREA_WIDTH / 2,
        "CENTRE_CIRCLE_RADIUS": field.CENTRE_CIRCLE_RADIUS,
        "PENALTY_MARK_DISTANCE": field.PENALTY_MARK_DISTANCE,
        "FREE_BALL_MARK_X": field.FREE_BALL_MARK_X, "FREE_BALL_MARK_Y": field.FREE_BALL_MARK_Y,
        "FREE_BALL_DISTANCE": field.FREE_BALL_ROBOT_DISTANCE, "ROBOT_HALF": field.ROBOT_HALF,
        "BALL_RADIUS": field.BALL_RADIUS,
    }  # fmt: skip
    for name, mm in pairs.items():
        assert getattr(gg, name) == round(mm * Q), name
        assert getattr(lib, f"MIROSOT_{name}") == getattr(gg, name), name


@settings(max_examples=300)
@given(PARAMS, frames(), balls(), st.integers(-1, 5))
@example(DEFAULT_PARAMS, Frame(ball_seen=1), Ball(), 1)  # everything on the centre spot
def test_features_c_equals_golden(p: FeatureParams, f: Frame, b: Ball, player: int) -> None:
    from engine_c.golden.frame import mirosot_frame_sanitize

    f = mirosot_frame_sanitize(f)  # the engine only ever passes sanitised frames
    out = ffi.new("mirosot_features_t *")
    lib.mirosot_features_player(c_feature_params(ffi, p), c_frame(ffi, f), c_ball(ffi, b),
                                player, out)
    g = gf.mirosot_features_player(p, f, b, player)
    assert list(out.s) == g.s
    assert (out.valid, out.ofi_goal, out.ofi_pass, out.pass_mate, out.best_opponent,
            out.best_mate) == (g.valid, g.ofi_goal, g.ofi_pass, g.pass_mate, g.best_opponent,
                               g.best_mate)
    assert all(0 <= s <= Q for s in g.s)
    if 1 <= player <= 4:  # the all-players pass (shared terms once) gives the same
        every = ffi.new("mirosot_features_t[4]")
        lib.mirosot_features_all(c_feature_params(ffi, p), c_frame(ffi, f), c_ball(ffi, b), every)
        assert list(every[player - 1].s) == g.s
        assert every[player - 1].pass_mate == g.pass_mate
        assert gf.mirosot_features_all(p, f, b)[player - 1] == g


@given(PARAMS, st.lists(robots(), min_size=5, max_size=5), points(), points())
def test_ofi_c_equals_golden_and_bounded(p: FeatureParams, theirs: list[Robot],
                                         a: tuple[int, int], t: tuple[int, int]) -> None:
    from engine_c.golden.frame import sanitize_robot

    theirs = [sanitize_robot(r) for r in theirs]
    c_theirs = ffi.new("mirosot_robot_t[5]")
    for i, r in enumerate(theirs):
        c = c_theirs[i]
        c.seen, c.x, c.y, c.theta = r.seen, r.x, r.y, r.theta
    ax, ay = (max(-6000 * Q, min(6000 * Q, v)) for v in a)
    tx, ty = (max(-6000 * Q, min(6000 * Q, v)) for v in t)
    o = lib.mirosot_ofi(c_feature_params(ffi, p), c_theirs, ax, ay, tx, ty)
    assert o == gf.mirosot_ofi(p, theirs, ax, ay, tx, ty)
    assert 0 <= o <= p.ofi_kappa


def _ofi_world(opponents: list[tuple[float, float]]) -> list[Robot]:
    rs = [Robot(1, round(x * Q), round(y * Q), 0) for x, y in opponents]
    return rs + [Robot() for _ in range(5 - len(rs))]


def test_ofi_steps_on_known_cases() -> None:
    """The five steps: kappa when free; d_x / d_y for an opponent within mindis; d_y capped
    at maxdenominator; opponents behind the ball or past the target do not count."""
    p = DEFAULT_PARAMS  # kappa 1, mindis 150 mm, maxden 600 mm
    ball, goal = (0, 0), (1000 * Q, 0)
    assert gf.mirosot_ofi(p, _ofi_world([]), *ball, *goal) == Q
    assert gf.mirosot_ofi(p, _ofi_world([(400, 100)]), *ball, *goal) == Q // 4  # 100 / 400
    assert gf.mirosot_ofi(p, _ofi_world([(900, 60)]), *ball, *goal) == round(Q / 10)  # 60 / 600
    assert gf.mirosot_ofi(p, _ofi_world([(400, 200)]), *ball, *goal) == Q  # farther than mindis
    assert gf.mirosot_ofi(p, _ofi_world([(-100, 0), (1100, 0)]), *ball, *goal) == Q
    assert gf.mirosot_ofi(p, _ofi_world([(400, 0), (200, 100)]), *ball, *goal) == 0  # on the line
    assert gf.mirosot_ofi(p, _ofi_world([(400, 100)]), *ball, *ball) == Q  # target at the ball


def test_guards_ball_at_rest_zero_and_equal_distances() -> None:
    """Every division guarded: a ball in the opponent goal centre (d_B2OG = 0), a robot on the
    ball (d_R2B = 0) with a rival also on it (0 / 0), a ball at rest (theta_Bv undefined)."""
    p = DEFAULT_PARAMS
    on_ball = Robot(1, 1100 * Q, 0, 0)
    f = Frame(ball_seen=1, ball_x=1100 * Q, ours=[Robot(), on_ball, on_ball, Robot(), Robot()],
              theirs=[on_ball] + [Robot()] * 4)
    g = gf.mirosot_features_player(p, f, Ball(1100 * Q, 0, 0, 0), 1)
    assert g.s[0] == 0  # d_B2HG / 0: the ratio cap, exp(-64) = 0
    assert g.s[1] == Q // 2  # at rest: theta_Bv = pi / 2
    assert g.s[2] == g.s[3] == lib.q16_exp_neg(Q)  # 0 / 0 counts as equal: exp(-1)
    assert g.s[5] == lib.q16_exp_neg(Q)  # OFI_R = OFI_G = kappa


# --- float reference of Eq 20-25 ---------------------------------------------
#
# The paper's formulas in double precision on the engine's own quantised inputs. Where the
# two part, which one is right (robots and the ball stacked within a few mm, robots facing
# the ball almost exactly: most of what hypothesis draws in a field):
#
# - Values: the float formula is the reference. Each s_i is within FLOAT_LSB_BOUND of it,
#   plus what the inputs' own rounding carries through an ill-conditioned ratio: every
#   angle the engine uses is a Q16 number within ANGLE_ERR_LSB of the true angle and every
#   distance within DIST_ERR_LSB (docs/fixed-point.md), and a ratio num / den moves by up
#   to err * (1 + r) / den under those errors. With two robots facing the ball almost
#   exactly (a_RB = 40 LSB against a_HRB = 786 LSB) that alone can move s4 by 126 LSB
#   (36 seen); it is not the engine's error, so the bound grows by it (`Term.tol`, from
#   the float formula's derivative, per example). The fresh-seed failures left when the
#   test was unpinned were of this kind (s4 25-36 LSB off, a mate facing the ball to 0.012
#   rad).
# - Choices: the engine is the reference within its own resolution. The best-placed
#   opponent / teammate is an argmin of posture costs d + w * a that the engine knows to
#   within DIST_ERR_LSB + w * ANGLE_ERR_LSB + 0.5 LSB each; costs within twice that of
#   the least (`tie_mm`, 0.0046 mm at w = 100) are a tie of the formula itself, so the
#   test accepts the engine's pick of any of them (it must be one of them) and checks
#   s3 / s4 against the float value for the robot the engine picked.
# - Branches: within 1 mm (1 mrad, 1 mm/s) of a threshold where a formula jumps (a guard
#   eps, the rest speed, an OFI step) the component that branch decides is not checked in
#   that example; the other components are.

DIST_ERR_LSB = 0.5  # q16_hypot
# q16_atan2 1.5, a wrap by Q16_TWO_PI (0.83 LSB short of 2 pi), a fold by Q16_PI (0.42)
ANGLE_ERR_LSB = 3.0
MM, MRAD = 1.0, 1e-3  # a branch this close decides nothing in the test (see above)


@dataclass
class Term:
    """One component's float value, the LSBs the inputs' rounding may add to the bound,
    and the distance (in MM / MRAD units) from the nearest branch that decides it."""

    value: float
    tol: float = 0.0
    margin: float = math.inf


def _fold(a: float) -> float:
    a = abs(math.remainder(a, 2 * math.pi))
    return math.pi - a if a > math.pi / 2 else a


def _exp_ratio(tau: float, num: float, den: float, eps: float, err: float, unit: float) -> Term:
    """exp(-tau * geom_ratio(num, den, eps)) for num, den known to within err each."""
    if den < eps:  # geom_ratio's guard: 1 for two quantities below eps, else the cap 64
        near = min(eps - den, abs(num - eps)) / unit
        return Term(math.exp(-tau * (1.0 if num < eps else 64.0)), 0.0, near)
    r = num / den
    dr = err * (1.0 + r) / (den - err)
    return Term(math.exp(-tau * min(r, 64.0)),
                tau * math.exp(-tau * max(min(r, 64.0) - dr, 0.0)) * dr * Q, (den - eps) / unit)


def _mean(a: Term, b: Term) -> Term:
    return Term(0.5 * (a.value + b.value), 0.5 * (a.tol + b.tol), min(a.margin, b.margin))


def _posture(r: Robot, bx: float, by: float, w: float) -> tuple[float, float, float]:
    x, y, th = r.x / Q, r.y / Q, r.theta / Q
    d = math.hypot(bx - x, by - y)
    a = _fold(math.atan2(by - y, bx - x) - th)
    return d + w * a, d, a


def _ofi_float(p: FeatureParams, theirs: list[Robot], px: float, py: float, tx: float,
               ty: float, margins: list[float]) -> float:
    kappa, mindis, maxden = p.ofi_kappa / Q, p.ofi_mindis / Q, p.ofi_maxden / Q
    length = math.hypot(tx - px, ty - py)
    ofi = kappa
    if length < 1.0:
        margins.append(abs(length - 1.0))
        return ofi
    ux, uy = (tx - px) / length, (ty - py) / length
    for o in theirs:
        if not o.seen:
            continue
        rx, ry = o.x / Q - px, o.y / Q - py
        dy = rx * ux + ry * uy
        dx = abs(rx * uy - ry * ux)
        margins += [abs(dy), abs(dy - length), abs(dx - mindis), abs(dy - maxden)]
        if dy <= 0 or dy >= length or dx > mindis:
            continue
        ofi = min(ofi, dx / max(min(dy, maxden), 1.0))
    return ofi


def float_features(p: FeatureParams, f: Frame, b: Ball, player: int) -> list[dict[int, Term]]:
    """Eq 20-25 in double precision with the engine's definitions: per s_i, the Term of
    each choice the engine may make within its resolution, keyed by the robot it picks
    (s3: best opponent, s4: best teammate, -1 when there is none; -1 for the others)."""
    tau = [v / Q for v in (p.tau1, p.tau2, p.tau31, p.tau32, p.tau41, p.tau42, p.tau5, p.tau6)]
    w = p.posture_w / Q
    eps_mm, eps_rad = gg.EPS_MM / Q, gg.EPS_RAD / Q
    d_err, a_err = DIST_ERR_LSB / Q, ANGLE_ERR_LSB / Q
    tie_mm = 2 * (DIST_ERR_LSB + w * ANGLE_ERR_LSB + 0.5) / Q  # two costs, each d + w * a
    bx, by, vx, vy = b.x / Q, b.y / Q, b.vx / Q, b.vy / Q
    me = f.ours[player]
    hl = field.HALF_LENGTH
    s1 = _exp_ratio(tau[0], math.hypot(bx + hl, by), math.hypot(bx - hl, by), eps_mm,
                    d_err, MM)  # Eq 20
    speed = math.hypot(vx, vy)
    rest = max(p.rest_speed / Q, eps_mm)
    if speed < rest:
        theta_bv = math.pi / 2
    else:
        theta_bv = abs(math.remainder(math.atan2(vy, vx) - math.atan2(-by, hl - bx), 2 * math.pi))
    s2 = Term(min(max(tau[1] * theta_bv / math.pi, 0.0), 1.0), 0.0, abs(speed - rest) / MM)
    _, d_rb, a_rb = _posture(me, bx, by, w)

    def rel(t_d: float, t_a: float, rivals: dict[int, Robot]) -> dict[int, Term]:
        if not rivals:
            return {-1: Term(1.0)}
        post = {i: _posture(r, bx, by, w) for i, r in rivals.items()}
        least = min(c for c, _, _ in post.values())
        return {i: _mean(_exp_ratio(t_d, d_rb, d, eps_mm, d_err, MM),
                         _exp_ratio(t_a, a_rb, a, eps_rad, a_err, MRAD))
                for i, (c, d, a) in post.items() if c <= least + tie_mm}  # Eq 22 / 23

    s3 = rel(tau[2], tau[3], {i: r for i, r in enumerate(f.theirs) if r.seen})
    mates = {i: r for i, r in enumerate(f.ours) if r.seen and i >= 1 and i != player}
    s4 = rel(tau[4], tau[5], mates)
    mx, my = me.x / Q, me.y / Q
    s5 = _exp_ratio(tau[6], math.hypot(mx + hl, my), math.hypot(mx - hl, my), eps_mm,
                    d_err, MM)  # Eq 24
    margins: list[float] = []
    ofi_g = _ofi_float(p, f.theirs, bx, by, hl, 0.0, margins)
    passes = [_ofi_float(p, f.theirs, bx, by, r.x / Q, r.y / Q, margins) for r in mates.values()]
    ofi_r = max(passes) if passes else 0.0
    # Eq 25's ratio of two small Q16 OFIs carries their relative rounding error (0.5 LSB in
    # each): below 2000 LSB (0.03) that alone can exceed the bound, so it counts as a boundary.
    # Without a pass candidate ofi_r is exactly 0 and the ratio turns on ofi_g alone: a
    # shot blocked to within 2000 LSB of 0 is the same boundary (s6 1.0 against 0.368 seen).
    margins.append((min(ofi_g, ofi_r) if passes else ofi_g) * Q - 2000.0)
    ratio = (1.0 if ofi_r < 1 / Q else 64.0) if ofi_g < 1 / Q else min(ofi_r / ofi_g, 64.0)
    s6 = Term(math.exp(-tau[7] * ratio), 0.0, min(margins))  # Eq 25
    return [{-1: s1}, {-1: s2}, s3, s4, {-1: s5}, {-1: s6}]


# Documented bound (docs/engine.md): every s_i is within FLOAT_LSB_BOUND Q16 LSBs (plus
# Term.tol, the inputs' own rounding through an ill-conditioned ratio) of the float formula
# computed from the same quantised inputs, away from its branches.
FLOAT_LSB_BOUND = 24  # measured worst case: 16.4 LSB over 5000 random in-field worlds
FIELD_COORD = st.integers(-1100 * Q, 1100 * Q)


@st.composite
def field_robots(draw: st.DrawFn) -> Robot:
    return Robot(draw(st.sampled_from([1, 1, 1, 0])), draw(FIELD_COORD),
                 draw(st.integers(-900 * Q, 900 * Q)), draw(st.integers(-205887, 205887)))


def check_float_bound(got: gf.Features, ref: list[dict[int, Term]]) -> int:
    """Asserts got against ref (see above); returns how many components it checked."""
    checked = 0
    for i, choices in enumerate(ref):
        pick = {2: got.best_opponent, 3: got.best_mate}.get(i, -1)
        assert pick in choices, (i + 1, "the engine picked a robot outside the tie", pick,
                                 sorted(choices))
        term = choices[pick]
        if term.margin <= 1.0:
            continue  # within 1 mm / 1 mrad / 1 mm/s of a branch of this s_i
        assert abs(got.s[i] - term.value * Q) <= FLOAT_LSB_BOUND + term.tol, (
            i + 1, got.s[i] / Q, term)
        checked += 1
    return checked


@pytest.mark.no_c_engine
@settings(max_examples=300, database=None)
@given(st.lists(field_robots(), min_size=5, max_size=5),
       st.lists(field_robots(), min_size=5, max_size=5), FIELD_COORD,
       st.integers(-900 * Q, 900 * Q), st.integers(-3000 * Q, 3000 * Q),
       st.integers(-3000 * Q, 3000 * Q), st.integers(1, 4))
def test_features_within_lsb_of_float_formulas(ours: list[Robot], theirs: list[Robot], bx: int,
                                               by: int, vx: int, vy: int, player: int) -> None:
    ours[player] = Robot(1, ours[player].x, ours[player].y, ours[player].theta)
    f = Frame(ball_seen=1, ball_x=bx, ball_y=by, ours=ours, theirs=theirs, game_state=1)
    b = Ball(bx, by, vx, vy)
    got = gf.mirosot_features_player(DEFAULT_PARAMS, f, b, player)
    check_float_bound(got, float_features(DEFAULT_PARAMS, f, b, player))


# --- ball filter ----------------------------------------------------------------


@settings(max_examples=200)
@given(st.lists(st.tuples(st.sampled_from([1, 1, 1, 0]), COORD, COORD,
                          st.sampled_from([0, 1, 1, 1, 2, 11, -3, 2**31])), min_size=1,
                max_size=15),
       st.integers(0, 2 * Q), st.integers(0, Q))
def test_ballfilter_c_equals_golden(steps: list[tuple[int, int, int, int]], gain: int,
                                    period: int) -> None:
    cb = ffi.new("mirosot_ballfilter_t *")
    lib.mirosot_ballfilter_reset(cb)
    g = gb.BallFilter()
    frame = 100
    for seen, x, y, dframe in steps:
        frame = (frame + dframe) % 2**32
        x, y = (max(-6000 * Q, min(6000 * Q, v)) for v in (x, y))
        lib.mirosot_ballfilter_update(cb, seen, x, y, frame, gain, period)
        gb.mirosot_ballfilter_update(g, seen, x, y, frame, gain, period)
        assert (cb.valid, cb.x, cb.y, cb.vx, cb.vy, cb.frame, cb.has_velocity) == (
            g.valid, g.x, g.y, g.vx, g.vy, g.frame, g.has_velocity)
        assert abs(g.vx) <= gb.SPEED_LIMIT and abs(g.vy) <= gb.SPEED_LIMIT


def test_ballfilter_tracks_constant_velocity_and_restarts_after_jumps() -> None:
    g = gb.BallFilter()
    period = round(Q / 60)
    for k in range(40):  # 10 mm per frame at 60 Hz: 600 mm/s along x
        gb.mirosot_ballfilter_update(g, 1, k * 10 * Q, 0, k, Q // 2, period)
    assert abs(g.vx / Q - 10 * Q / period) < 1.0 and g.vy == 0
    gb.mirosot_ballfilter_update(g, 1, 0, 0, 5, Q // 2, period)  # the counter went backwards
    assert (g.vx, g.vy, g.has_velocity) == (0, 0, 0)
    gb.mirosot_ballfilter_update(g, 0, 0, 0, 5 + gb.MAX_GAP + 1, Q // 2, period)  # long unseen
    assert (g.vx, g.vy, g.x) == (0, 0, 0)


@pytest.mark.parametrize("value", [0, 1, -1, 2**31 - 1, -(2**31)])
def test_geom_ratio_guards(value: int) -> None:
    for den in (0, 1, Q, value):
        r = lib.geom_ratio(abs(value) if value > -(2**31) else 2**31 - 1, den, Q)
        assert 0 <= r <= gg.RATIO_MAX

