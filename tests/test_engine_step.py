"""Roles, policy, motion, skills, keeper, set plays and the whole-team step: C vs golden bit
for bit; the policy's selection against a float reference; the step's behaviour."""

from __future__ import annotations

import math

import numpy as np
import pytest
from engine_strategies import (
    ANGLE,
    COORD,
    INT32,
    CTables,
    Q,
    TableShape,
    accepted_ctables,
    balls,
    c_ball,
    c_frame,
    frames,
    golden_view,
    sequences,
    table_shapes,
)
from engine_strategies import c_tables as tables
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import engine_c
from engine_c._ffi import ffi, lib
from engine_c.golden import engine as ge
from engine_c.golden import keeper as gk
from engine_c.golden import motion as gm
from engine_c.golden import policy as gp
from engine_c.golden import roles as gr
from engine_c.golden import setplay as gs
from engine_c.golden import skills as gsk
from engine_c.golden.features import Ball
from engine_c.golden.frame import Frame, Robot, mirosot_frame_sanitize
from engine_c.golden.motion import MotionParams, Target
from engine_c.golden.tables import TablesView

TABLE_KINDS = ["compact", "full1", "qmax1", "noprune1"]


def test_engine_init_matches_golden() -> None:
    for kind in TABLE_KINDS + ["full3"]:
        ct = tables(kind)
        assert (ct.e.wheel_limit, ct.e.accel_limit, ct.e.period, ct.e.hysteresis) == (
            ct.g.wheel_limit, ct.g.accel_limit, ct.g.period, ct.g.hysteresis)
        assert list(ct.e.sp.v) == ct.g.sp.v
        assert ct.e.fp.posture_w == ct.g.fp.posture_w == 100 * Q


# --- roles and cadence -----------------------------------------------------------


@given(frames(), balls(), st.integers(-1, 6), st.integers(0, 1), st.integers(0, 2**32 - 1),
       st.integers(0, 300 * Q), st.integers(-2, 50))
def test_roles_c_equals_golden(f: Frame, b: Ball, active: int, decided: int, last: int,
                               hyst: int, period: int) -> None:
    f = mirosot_frame_sanitize(f)
    cr = ffi.new("mirosot_roles_t *")
    cr.active, cr.decided, cr.last_decision = active, decided, last
    g = gr.Roles(active, decided, last)
    due = gr.mirosot_decision_due(g, f.frame, period)
    assert lib.mirosot_decision_due(cr, f.frame, period) == due
    lib.mirosot_roles_update(cr, c_frame(ffi, f), c_ball(ffi, b), 100 * Q, hyst)
    gr.mirosot_roles_update(g, f, b, 100 * Q, hyst)
    assert (cr.active, cr.decided, cr.last_decision) == (g.active, g.decided, g.last_decision)
    assert g.active == 0 or f.ours[g.active].seen
    for robot in range(5):
        assert lib.mirosot_role_of(cr, robot) == gr.mirosot_role_of(g, robot)


def test_role_hysteresis_keeps_the_active_player() -> None:
    ball = Ball(0, 0, 0, 0)
    ours = [Robot(1, -1000 * Q, 0, 0), Robot(1, -100 * Q, 0, 0), Robot(1, -130 * Q, 0, 0),
            Robot(), Robot()]
    r = gr.Roles()
    gr.mirosot_roles_update(r, Frame(ours=ours), ball, 100 * Q, 50 * Q)
    assert r.active == 1
    ours[2] = Robot(1, -70 * Q, 0, 0)  # 30 mm better: inside the 50 mm hysteresis
    gr.mirosot_roles_update(r, Frame(ours=ours), ball, 100 * Q, 50 * Q)
    assert r.active == 1
    ours[2] = Robot(1, -20 * Q, 0, 0)  # 80 mm better: switch
    gr.mirosot_roles_update(r, Frame(ours=ours), ball, 100 * Q, 50 * Q)
    assert r.active == 2


# --- policy --------------------------------------------------------------------------

S_VALUE = st.one_of(st.integers(0, Q), st.sampled_from([0, Q // 2, Q]), INT32)
POSTERIOR = st.lists(st.integers(0, Q), min_size=6, max_size=6)


@settings(max_examples=200)
@given(table_shapes(), st.lists(S_VALUE, min_size=6, max_size=6),
       st.lists(POSTERIOR, min_size=3, max_size=3))
def test_policy_c_equals_golden(shape: TableShape, s: list[int], post: list[list[int]]) -> None:
    """Eq 12-16 and 26 / q-max over any accepted table: q values up to all of int32 (the
    saturating sums), memberships anywhere, m = 0..3, either selection mode."""
    ct = accepted_ctables(shape)
    flat = [v for row in post for v in row]
    scratch = ffi.new("mirosot_policy_scratch_t *")
    got = lib.mirosot_policy_decide(ct.t, s, flat, scratch)
    assert got == gp.mirosot_policy_decide(ct.view, s, flat)
    assert 1 <= got <= 6


@settings(max_examples=30)
@given(table_shapes(teammates=st.just(3)), st.lists(S_VALUE, min_size=6, max_size=6),
       st.lists(POSTERIOR, min_size=3, max_size=3))
def test_policy_three_joint_teammates_c_equals_golden(shape: TableShape, s: list[int],
                                                      post: list[list[int]]) -> None:
    ct = accepted_ctables(shape)
    flat = [v for row in post for v in row]
    w = ffi.new("q16_t[216]")
    assert lib.mirosot_policy_weights(flat, 3, w) == 216
    assert list(w) == gp.mirosot_policy_weights(flat, 3)
    scratch = ffi.new("mirosot_policy_scratch_t *")
    assert lib.mirosot_policy_decide(ct.t, s, flat, scratch) == gp.mirosot_policy_decide(
        ct.view, s, flat)


def _float_policy(v: TablesView, s: list[float], post: list[list[float]]) -> tuple[int, float]:
    """Float reference of Eq 12-13, 15 and 26 (or q-max) on tables `v`; returns (action,
    margin), the margin being the distance of the decisive quantity from its nearest decision
    boundary."""
    a, b, c = (np.array(x, dtype=float).reshape(6, 3) for x in (v.mf_a, v.mf_b, v.mf_c))
    a, c = a / Q, c / Q
    mu = 1.0 / (1.0 + np.abs((np.array(s)[:, None] - c) / a) ** (2 * b))
    alpha = np.ones(729)
    for i in range(6):
        alpha *= np.repeat(np.tile(mu[i], 3**i), 3 ** (5 - i))
    alpha[alpha < v.params[gp.PARAM_RULE_PRUNE] / Q] = 0.0
    alpha_bar = alpha / alpha.sum()
    cons = np.frombuffer(v.consequents, np.uint8).astype(float)
    m = v.n_joint_teammates
    if not v.q_offset:
        a_bar = float(alpha_bar @ cons)
        margin = abs(a_bar - math.floor(a_bar) - 0.5)
        return int(np.clip(np.floor(a_bar + 0.5 - 1e-12), 1, 6)), margin
    q = np.frombuffer(v.data, "<i4", 729 * v.n_joint, v.q_offset).reshape(729, 6, 6**m) / Q
    w = np.ones(1)
    for i in range(m):
        w = np.outer(w, post[i]).reshape(-1)
    qa = q @ w  # Eq 13: (729, 6)
    if v.params[gp.PARAM_SELECTION_MODE]:
        tot = alpha_bar @ qa
        order = np.sort(tot)
        return int(np.argmax(tot)) + 1, float(order[-1] - order[-2])
    chosen = np.argmax(qa, axis=1) + 1
    srt = np.sort(qa, axis=1)
    rule_margin = np.where(alpha > 0, srt[:, -1] - srt[:, -2], np.inf).min()
    a_bar = float(alpha_bar @ chosen)
    return int(np.clip(np.floor(a_bar + 0.5 - 1e-12), 1, 6)), min(
        abs(a_bar - math.floor(a_bar) - 0.5), rule_margin)


# Documented margin (docs/engine.md): the fixed-point selection equals the float selection
# unless the float decision lies within DECISION_MARGIN of a boundary (a half-integer of
# Eq 15's A, a tie of two q values, or a tie of two q-max sums).
DECISION_MARGIN = 0.01


@pytest.mark.no_c_engine
@pytest.mark.parametrize("kind", ["compact", "full1", "qmax1"])
@settings(max_examples=100, suppress_health_check=[HealthCheck.filter_too_much])
@given(st.lists(st.integers(0, Q), min_size=6, max_size=6),
       st.lists(st.lists(st.integers(0, Q), min_size=6, max_size=6).filter(lambda r: sum(r) > 0),
                min_size=3, max_size=3))
def test_policy_selection_matches_float(kind: str, s: list[int], post: list[list[int]]) -> None:
    view = golden_view(kind)  # the golden model against the float formulas: no C here
    post = [[round(v * Q / sum(row)) for v in row] for row in post]  # rows that sum to ~1
    ref, margin = _float_policy(view, [v / Q for v in s], [[v / Q for v in row] for row in post])
    assume(margin > DECISION_MARGIN)
    got = gp.mirosot_policy_decide(view, s, [v for row in post for v in row])
    assert got == ref


# --- motion ----------------------------------------------------------------------------


@st.composite
def motion_params(draw: st.DrawFn) -> MotionParams:
    g = st.integers(0, 20 * Q)
    return MotionParams(draw(g), draw(g), draw(g), draw(st.integers(0, 60 * Q)),
                        draw(st.integers(0, 50 * Q)), draw(st.integers(0, 5000 * Q)))


@st.composite
def poses(draw: st.DrawFn) -> Robot:
    lim = 6000 * Q
    return Robot(1, max(-lim, min(lim, draw(COORD))), max(-lim, min(lim, draw(COORD))),
                 draw(st.integers(-205886, 205887)))


@settings(max_examples=300)
@given(motion_params(), poses(), poses(), ANGLE, st.integers(0, 1), st.integers(0, 5000 * Q),
       st.integers(-5000, 5000), st.integers(0, 500))
def test_motion_c_equals_golden_and_within_limits(p: MotionParams, r: Robot, t: Robot, heading: int,
                                                  use_heading: int, speed: int, prev: int,
                                                  accel: int) -> None:
    cp = ffi.new("mirosot_motion_params_t *")
    for name in MotionParams.__dataclass_fields__:
        setattr(cp, name, getattr(p, name))
    cr = ffi.new("mirosot_robot_t *", (1, r.x, r.y, r.theta))
    ct = ffi.new("mirosot_target_t *", (t.x, t.y, heading, use_heading, speed))
    w = ffi.new("q16_t[2]")
    lib.mirosot_motion_drive(cp, cr, ct, w)
    g = gm.mirosot_motion_drive(p, r, Target(t.x, t.y, heading, use_heading, speed))
    assert tuple(w) == g
    assert all(abs(v) <= p.wheel_limit for v in g)
    limit = p.wheel_limit // Q
    out = lib.mirosot_motion_limit(g[0], prev, limit, accel)
    assert out == gm.mirosot_motion_limit(g[0], prev, limit, accel)
    assert abs(out) <= limit and (abs(out - prev) <= accel or abs(prev) > limit)


def test_motion_drives_backwards_when_shorter() -> None:
    p = MotionParams(4 * Q, 10 * Q, 6 * Q, 33 * Q, 15 * Q, 2000 * Q)
    behind = gm.mirosot_motion_drive(p, Robot(1, 0, 0, 0), Target(-500 * Q, 0, 0, 0, 1000 * Q))
    assert behind[0] < 0 and behind[1] < 0 and behind[0] == behind[1]  # straight back
    ahead = gm.mirosot_motion_drive(p, Robot(1, 0, 0, 0), Target(500 * Q, 0, 0, 0, 1000 * Q))
    assert ahead[0] == ahead[1] == 1000 * Q
    left = gm.mirosot_motion_drive(p, Robot(1, 0, 0, 0), Target(300 * Q, 300 * Q, 0, 0, 1000 * Q))
    assert left[1] > left[0]  # turns counter-clockwise toward +y


# --- skills, keeper, set plays -------------------------------------------------------

SLOT = st.one_of(st.just(0), st.just(0), st.integers(-100 * Q, 3000 * Q), INT32)


def _c_world(ct: CTables, f: Frame, b: Ball, sp_c, fp_c):  # noqa: ANN001, ANN202
    keep = [c_frame(ffi, f), c_ball(ffi, b)]
    w = ffi.new("mirosot_world_t *")
    w.frame, w.ball, w.fp, w.sp = keep[0], keep[1], fp_c, sp_c
    return w, keep


@settings(max_examples=250)
@given(frames(), balls(), st.integers(-1, 8), st.integers(0, 5), st.integers(1, 11),
       st.lists(SLOT, min_size=48, max_size=48))
def test_skills_keeper_setplay_c_equal_golden(f: Frame, b: Ball, action: int, robot: int,
                                              state: int, slots: list[int]) -> None:
    ct = tables("compact")
    f = mirosot_frame_sanitize(f)
    b = Ball(max(-6000 * Q, min(6000 * Q, b.x)), max(-6000 * Q, min(6000 * Q, b.y)), b.vx, b.vy)
    sp_c = ffi.new("mirosot_skill_params_t *")
    lib.mirosot_skill_params_resolve(slots, 2000 * Q, sp_c)
    sp_g = gsk.mirosot_skill_params_resolve(slots, 2000 * Q)
    assert list(sp_c.v) == sp_g.v
    w, keep = _c_world(ct, f, b, sp_c, ffi.addressof(ct.e.fp))
    gw = gsk.World(frame=f, ball=b, fp=ct.g.fp, sp=sp_g)
    wheels = ffi.new("q16_t[2]")
    if 1 <= robot <= 4:
        if f.ours[robot].seen:
            t = ffi.new("mirosot_target_t *")
            lib.mirosot_skill_target(w, robot, action, t)
            g = gsk.mirosot_skill_target(gw, robot, action)
            assert (t.x, t.y, t.heading, t.use_heading, t.speed) == (
                g.x, g.y, g.heading, g.use_heading, g.speed)
        lib.mirosot_skill_wheels(w, robot, action, wheels)
        assert tuple(wheels) == gsk.mirosot_skill_wheels(gw, robot, action)
        assert all(abs(v) <= 2000 * Q for v in wheels)
    lib.mirosot_keeper_wheels(w, wheels)
    assert tuple(wheels) == gk.mirosot_keeper_wheels(gw)
    lib.mirosot_setplay_wheels(w, state, robot, wheels)
    assert tuple(wheels) == gs.mirosot_setplay_wheels(gw, state, robot)
    assert all(abs(v) <= 2000 * Q for v in wheels)


LEGAL_CHECKS = {
    "kickoff_them": lambda r, x, y: r == 0 or (x < 0 and math.hypot(x, y) > 250),
    "kickoff_us": lambda r, x, y: x < 0 or r == 1,
    "penalty_them": lambda r, x, y: (r == 0 and x < -1000) or (r > 0 and x > 0),
    "penalty_us": lambda r, x, y: r in (0, 1) or x < 0,
    "goal_kick_them": lambda r, x, y: r == 0 or x < 1100 - 350,
    "goal_kick_us": lambda r, x, y: r == 0 or not (x < -1100 + 350 and abs(y) < 400),
    "free_ball_us": lambda r, x, y: r != 1 or abs(math.hypot(x + 550, y - 600) - 250) < 1,
}


@pytest.mark.parametrize("state", sorted(LEGAL_CHECKS))
def test_setplay_placements_are_legal(state: str) -> None:
    ct = tables("compact")
    ball = Ball(-550 * Q, 600 * Q, 0, 0) if state == "free_ball_us" else Ball()
    if state == "goal_kick_us":
        ball = Ball(-1000 * Q, 0, 0, 0)
    f = Frame(ball_seen=1, ball_x=ball.x, ball_y=ball.y, ours=[Robot(1, 0, 0, 0)] * 5)
    w = gsk.World(frame=f, ball=ball, fp=ct.g.fp, sp=ct.g.sp)
    for r in range(5):
        t = gs.mirosot_setplay_target(w, engine_c.GAME_STATES[state], r)
        assert abs(t.x) <= 1100 * Q and abs(t.y) <= 900 * Q
        assert LEGAL_CHECKS[state](r, t.x / Q, t.y / Q), (state, r, t.x / Q, t.y / Q)


def test_keeper_follows_the_predicted_crossing() -> None:
    ct = tables("compact")
    f = Frame(ball_seen=1, ours=[Robot(1, -1050 * Q, 0, 0)] + [Robot()] * 4)
    ball = Ball(0, 0, -1000 * Q, -100 * Q)  # crosses x = -1100 at y = -110 mm
    t = gk.mirosot_keeper_target(gsk.World(frame=f, ball=ball, fp=ct.g.fp, sp=ct.g.sp))
    # the arc (radius = arc_back) touches the goal line at the centre, off it the keeper
    # stands a little inside the goal mouth
    assert t.y < -80 * Q and -1150 * Q < t.x < -1000 * Q
    t2 = gk.mirosot_keeper_target(gsk.World(frame=f, ball=Ball(0, 800 * Q, 0, 0), fp=ct.g.fp,
                                            sp=ct.g.sp))
    # on the arc toward (goal line, y_limit 170): y = 300 * 170 / hypot(300, 170) = 148 mm
    assert 120 * Q < t2.y < 200 * Q and t2.x > -1200 * Q  # on the arc, inside the posts


# --- the whole step ---------------------------------------------------------------------


def _run_c(ct: CTables, seq: list[Frame]) -> list[tuple]:
    lib.mirosot_engine_reset(ct.e)
    out = []
    cmd = ffi.new("mirosot_commands_t *")
    for f in seq:
        assert lib.mirosot_engine_step(ct.e, c_frame(ffi, f), cmd) == 0
        out.append(([list(cmd.wheel[i]) for i in range(5)], list(ct.e.actions),
                    [list(ct.e.features[i].s) for i in range(4)]))
    return out


def _run_golden(ct: CTables, seq: list[Frame]) -> list[tuple]:
    ge.mirosot_engine_reset(ct.g)
    out = []
    for f in seq:
        wheels = ge.mirosot_engine_step(ct.g, f)
        out.append((wheels, list(ct.g.actions), [list(x.s) for x in ct.g.features]))
    return out


@settings(max_examples=200)
@given(table_shapes(), sequences(max_len=4))
def test_step_sequences_c_equal_golden(shape: TableShape, seq: list[Frame]) -> None:
    """The whole-team step, C == golden bit for bit, over any table the loader accepts
    (engine_strategies.table_shapes: m = 0..3, q values up to all of int32, PNN classes
    empty to full, memberships, parameters and skill slots anywhere in their ranges);
    every wheel within the table's limit, every action 0..6, the keeper's always 0."""
    ct = accepted_ctables(shape)
    c_out, g_out = _run_c(ct, seq), _run_golden(ct, seq)
    assert c_out == g_out
    for wheels, actions, _ in c_out:
        assert all(abs(v) <= ct.g.wheel_limit for row in wheels for v in row)
        assert actions[0] == 0 and all(0 <= a <= 6 for a in actions)


def test_stop_gives_zero_at_once_and_play_obeys_acceleration() -> None:
    e = engine_c.Engine()
    ours = np.array([[1, -1000, 0, 0], [1, -300, 0, 0], [1, -300, 300, 0], [1, -300, -300, 0],
                     [1, -600, 0, 0]], float)
    theirs = np.array([[1, 1000, 0, math.pi]] + [[1, 300 + 100 * i, 0, math.pi] for i in range(4)])
    prev = np.zeros((5, 2), dtype=np.int64)
    for _ in range(10):
        w = e.step((1, 0, 0), ours, theirs, "play")
        assert np.abs(w - prev).max() <= 200  # the default table's accel limit, per frame
        prev = w
    assert np.abs(prev).max() > 0
    assert not e.step((1, 0, 0), ours, theirs, "stop").any()
    assert not e.step((1, 0, 0), ours, theirs, 12).any()  # invalid code: stop
    assert (e.last_actions == 0).all()


def test_decisions_are_held_between_decision_frames() -> None:
    """K = 3 in the default table: actions change only on decision frames."""
    e = engine_c.Engine()
    rng = np.random.default_rng(5)
    ours = np.column_stack([np.ones(5), rng.uniform(-1000, 1000, (5, 2)), np.zeros(5)])
    theirs = np.column_stack([np.ones(5), rng.uniform(-1000, 1000, (5, 2)), np.zeros(5)])
    history = []
    for k in range(30):
        ball = (1, float(rng.uniform(-1000, 1000)), float(rng.uniform(-800, 800)))
        e.step(ball, ours, theirs, "play", frame=k)
        history.append(e.last_actions.copy())
    for k in range(30):
        if k % 3:
            assert (history[k] == history[k - 1]).all(), k


def test_wrapper_matches_golden_engine() -> None:
    e, g = engine_c.Engine(), engine_c.GoldenEngine()
    rng = np.random.default_rng(9)
    for k in range(12):
        ours = np.column_stack([rng.integers(0, 2, 5), rng.uniform(-1200, 1200, (5, 2)),
                                rng.uniform(-4, 4, 5)])
        theirs = np.column_stack([rng.integers(0, 2, 5), rng.uniform(-1200, 1200, (5, 2)),
                                  rng.uniform(-4, 4, 5)])
        ball = (1, 20.0 * k, -10.0 * k)
        state = ["play", "play", "kickoff_us", "free_ball_them"][k % 4]
        assert (e.step(ball, ours, theirs, state) == g.step(ball, ours, theirs, state)).all()
        assert (e.last_actions == g.last_actions).all()
        assert (e.last_features == g.last_features).all()
    assert e.wheel_limit_mm_s == g.wheel_limit_mm_s == 2000
    e.reset()
    g.reset()
    assert (e.last_actions == 0).all() and (g.last_actions == 0).all()


@settings(max_examples=8)
@given(st.integers(0, 3), sequences(max_len=4))
def test_step_sequences_three_joint_teammates_c_equal_golden(seed: int, seq: list[Frame]) -> None:
    """Full tables with 3 joint teammates, q values at the export scale and full PNN
    classes (4 tables, loaded once; the random-table test draws its own pool of them)."""
    ct = accepted_ctables(TableShape(3, True, 8192 * Q, 64, "full", "random", "random",
                                     "random", "random", seed))
    assert _run_c(ct, seq) == _run_golden(ct, seq)


SPARSE_POSTERIOR = st.lists(st.sampled_from([0, 0, 0, 1, Q // 3, Q // 2, Q]), min_size=6,
                            max_size=6)


@pytest.mark.parametrize("kind", ["full1", "full3"])
@settings(max_examples=15)
@given(st.lists(S_VALUE, min_size=6, max_size=6),
       st.lists(SPARSE_POSTERIOR, min_size=3, max_size=3), st.integers(0, 728))
def test_policy_sparse_weights_same_as_dense(kind: str, s: list[int], post: list[list[int]],
                                             rule: int) -> None:
    """Peaked posteriors (many zero weights) take the sparse path: same q values, same
    decision as the golden model's dense sum."""
    ct = tables(kind)
    flat = [v for row in post for v in row]
    m = ct.view.n_joint_teammates
    w = gp.mirosot_policy_weights(flat, m)
    nz = [k for k, v in enumerate(w) if v]
    dense, sparse = ffi.new("q16_t[6]"), ffi.new("q16_t[6]")
    lib.mirosot_policy_rule_q(ct.t, rule, w, len(w), dense)
    lib.mirosot_policy_rule_q_sparse(ct.t, rule, nz, [w[k] for k in nz], len(nz), len(w), sparse)
    assert list(dense) == list(sparse) == gp.mirosot_policy_rule_q(ct.view, rule, w)
    scratch = ffi.new("mirosot_policy_scratch_t *")
    assert lib.mirosot_policy_decide(ct.t, s, flat, scratch) == gp.mirosot_policy_decide(
        ct.view, s, flat)
