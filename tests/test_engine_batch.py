"""Batch entry points for the trainer: C vs golden bit for bit, zero-copy outputs, and the
same numbers as the per-player functions the step uses."""

from __future__ import annotations

import numpy as np
import pytest
from engine_strategies import INT32, Q, frames, pinned_world, table_bytes
from hypothesis import given, settings
from hypothesis import strategies as st

import engine_c
from engine_c.golden import batch as gbatch
from engine_c.golden import tables as gt
from engine_c.golden.engine import mirosot_engine_init


@pytest.fixture(scope="module")
def pair() -> tuple[engine_c.Engine, object]:
    data = table_bytes("full1")
    _, view = gt.mirosot_tables_load(data)
    return engine_c.Engine(data), mirosot_engine_init(view)


def _arrays(fs: list, speeds: list) -> tuple[np.ndarray, ...]:
    ball = np.array([[f.ball_seen, f.ball_x, f.ball_y] for f in fs], dtype=np.int64)
    ours = np.array([[[r.seen, r.x, r.y, r.theta] for r in f.ours] for f in fs], dtype=np.int64)
    theirs = np.array([[[r.seen, r.x, r.y, r.theta] for r in f.theirs] for f in fs],
                      dtype=np.int64)
    v = np.array(speeds, dtype=np.int64).reshape(len(fs), 2)
    return tuple(a.astype(np.int32) for a in (ball, v, ours, theirs))


SPEEDS = st.tuples(st.one_of(st.integers(-3000 * Q, 3000 * Q), INT32),
                   st.one_of(st.integers(-3000 * Q, 3000 * Q), INT32))


@settings(max_examples=40)
@given(st.lists(st.tuples(frames(), SPEEDS), min_size=1, max_size=6))
def test_batch_features_c_equals_golden(pair, worlds: list) -> None:  # noqa: ANN001
    e, g = pair
    ball, v, ours, theirs = _arrays([w[0] for w in worlds], [w[1] for w in worlds])
    out = np.full((len(worlds), 4, 6), -7, dtype=np.int32)
    res = e.batch_features_q16(ball, v, ours, theirs, out=out)
    assert res is out  # written in place: zero copy
    assert out.tolist() == gbatch.mirosot_batch_features(g, ball, v, ours, theirs)
    assert ((out >= 0) & (out <= Q)).all()


@settings(max_examples=30)
@given(st.lists(st.lists(st.one_of(st.integers(0, Q), INT32), min_size=6, max_size=6),
                min_size=1, max_size=5))
def test_batch_rule_strengths_c_equals_golden(pair, s: list) -> None:  # noqa: ANN001
    e, g = pair
    arr = np.array(s, dtype=np.int64).astype(np.int32)
    out = e.batch_rule_strengths_q16(arr)
    assert out.tolist() == gbatch.mirosot_batch_rule_strengths(g, arr.tolist())
    assert (out >= 0).all() and abs(int(out.astype(np.int64).sum(axis=1).max()) - (1 << 30)) < 1024


ACTIONS = st.lists(st.one_of(st.integers(0, 6), INT32), min_size=5, max_size=5)
STATES = st.one_of(st.just(1), st.integers(-2, 13))


@settings(max_examples=40)
@given(st.lists(st.tuples(frames(), SPEEDS, ACTIONS, STATES,
                          st.lists(st.integers(-3000, 3000), min_size=10, max_size=10)),
                min_size=1, max_size=5), st.booleans(), st.booleans())
def test_batch_skill_commands_c_equals_golden(pair, worlds: list, with_state: bool,  # noqa: ANN001
                                              with_prev: bool) -> None:
    e, g = pair
    ball, v, ours, theirs = _arrays([w[0] for w in worlds], [w[1] for w in worlds])
    actions = np.array([w[2] for w in worlds], dtype=np.int64).astype(np.int32)
    states = np.array([w[3] for w in worlds], dtype=np.int32) if with_state else None
    prev = np.array([w[4] for w in worlds], dtype=np.int32).reshape(-1, 5, 2) if with_prev else None
    out = e.batch_skill_commands_q16(ball, v, ours, theirs, actions, states, prev)
    ref = gbatch.mirosot_batch_skill_commands(g, ball, v, ours, theirs, actions, states, prev)
    assert out.tolist() == ref
    assert np.abs(out).max() <= e.wheel_limit_mm_s
    if prev is not None:
        # the acceleration limit (200 mm/s per frame in the default table) per wheel: from
        # a previous command within the wheel limit at most 200 away; from one beyond it
        # (prev is drawn up to 3000, the limit is 2000) straight to the limit; stop: 0
        limit, accel = e.wheel_limit_mm_s, 200
        step = np.abs(out.astype(np.int64) - prev)
        allowed = np.maximum(accel, np.abs(prev).astype(np.int64) - limit)
        stopped = np.zeros(out.shape, dtype=bool)
        if states is not None:  # stop, and a code outside 0..11 (sanitised to stop)
            stopped[(states <= 0) | (states >= 12)] = True
        assert (step[~stopped] <= allowed[~stopped]).all()
        assert not out[stopped].any()


def test_batch_features_equal_the_steps_features() -> None:
    """A world of the batch gives the same s1..s6 as the engine's step on the same frame once
    the ball filter has the same velocity (here: a ball at rest)."""
    e = engine_c.Engine()
    rng = np.random.default_rng(3)
    ours = np.column_stack([np.ones(5), rng.uniform(-1000, 1000, (5, 2)), rng.uniform(-3, 3, 5)])
    theirs = np.column_stack([np.ones(5), rng.uniform(-1000, 1000, (5, 2)),
                              rng.uniform(-3, 3, 5)])
    ball = (1.0, 123.0, -45.0)
    e.step(ball, ours, theirs, "play")
    s = e.batch_features(np.array([ball]), np.zeros((1, 2)), ours[None], theirs[None])
    assert (s[0] == e.last_features).all()


def test_batch_float_wrappers_shapes() -> None:
    e = engine_c.Engine()
    b = 7
    rng = np.random.default_rng(0)
    ball = np.column_stack([np.ones(b), rng.uniform(-1000, 1000, (b, 2))])
    ours = np.concatenate([np.ones((b, 5, 1)), rng.uniform(-1000, 1000, (b, 5, 2)),
                           np.zeros((b, 5, 1))], axis=2)
    s = e.batch_features(ball, rng.uniform(-500, 500, (b, 2)), ours, ours[:, ::-1])
    assert s.shape == (b, 4, 6) and ((s >= 0) & (s <= 1)).all()
    alpha = e.batch_rule_strengths(s.reshape(-1, 6))
    assert alpha.shape == (4 * b, 729) and np.allclose(alpha.sum(axis=1), 1.0, atol=1e-5)
    w = e.batch_skill_commands(ball, np.zeros((b, 2)), ours, ours[:, ::-1],
                               np.tile(np.arange(5), (b, 1)), ["play"] * b)
    assert w.shape == (b, 5, 2) and np.abs(w).max() <= e.wheel_limit_mm_s
    stop = e.batch_skill_commands(ball, np.zeros((b, 2)), ours, ours[:, ::-1],
                                  np.ones((b, 5), int), ["stop"] * b)
    assert not stop.any()


def test_golden_engine_batch_methods_match_engine() -> None:
    e, g = engine_c.Engine(table_bytes("full1")), engine_c.GoldenEngine(table_bytes("full1"))
    rng = np.random.default_rng(8)
    b = 3
    ball = np.column_stack([np.ones(b), rng.uniform(-1000, 1000, (b, 2))])
    ours = np.concatenate([np.ones((b, 5, 1)), rng.uniform(-1000, 1000, (b, 5, 2)),
                           rng.uniform(-3, 3, (b, 5, 1))], axis=2)
    v = rng.uniform(-900, 900, (b, 2))
    assert (e.batch_features(ball, v, ours, ours[:, ::-1])
            == g.batch_features(ball, v, ours, ours[:, ::-1])).all()
    s = e.batch_features_q16(*(x.astype(np.int32) for x in (
        engine_c._quantize_ball(ball), engine_c.quantize_speed(v),
        engine_c._quantize_robots(ours), engine_c._quantize_robots(ours[:, ::-1])))).reshape(-1, 6)
    assert (e.batch_rule_strengths_q16(s) == g.batch_rule_strengths_q16(s)).all()
    args = [x.astype(np.int32) for x in (
        engine_c._quantize_ball(ball), engine_c.quantize_speed(v),
        engine_c._quantize_robots(ours), engine_c._quantize_robots(ours[:, ::-1]))]
    acts = rng.integers(0, 7, (b, 5)).astype(np.int32)
    states = np.array([1, 2, 7], dtype=np.int32)
    assert (e.batch_skill_commands_q16(*args, acts, states)
            == g.batch_skill_commands_q16(*args, acts, states)).all()


@settings(max_examples=25)
@given(st.lists(st.tuples(frames(), SPEEDS, ACTIONS, STATES), min_size=1, max_size=4),
       st.integers(1, 40), st.booleans())
def test_batch_stuck_detector_c_equals_golden(pair, worlds: list, steps: int,  # noqa: ANN001
                                              with_prev: bool) -> None:
    """Tried: each world frozen (nothing moves) for up to 40 calls, prev = the last output
    (or None), the stuck state carried from call to call: C and golden agree on every
    command and on every state word."""
    e, g = pair
    ball, v, ours, theirs = _arrays([w[0] for w in worlds], [w[1] for w in worlds])
    actions = np.array([w[2] for w in worlds], dtype=np.int64).astype(np.int32)
    states = np.array([w[3] for w in worlds], dtype=np.int32)
    n = len(worlds)
    stuck_c = np.zeros((n, 5, 5), dtype=np.int32)
    stuck_g = np.zeros((n, 5, 5), dtype=np.int32)
    prev = np.zeros((n, 5, 2), dtype=np.int32)
    for _ in range(steps):
        p = prev if with_prev else None
        out = e.batch_skill_commands_q16(ball, v, ours, theirs, actions, states, p,
                                         stuck=stuck_c)
        ref = engine_c.GoldenEngine.batch_skill_commands_q16(
            _golden_view(g), ball, v, ours, theirs, actions, states, p, stuck=stuck_g)
        assert out.tolist() == ref.tolist()
        assert stuck_c.tolist() == stuck_g.tolist()
        assert np.abs(out).max() <= e.wheel_limit_mm_s
        prev = out.copy()


def _golden_view(g):  # noqa: ANN001, ANN202 - a GoldenEngine-like holder of engine state g
    holder = engine_c.GoldenEngine.__new__(engine_c.GoldenEngine)
    holder.engine = g
    return holder


def test_batch_stuck_detector_starts_a_recovery_on_a_pinned_robot() -> None:
    """Tried: robot 1 shooting at a ball wedged in the top-right corner, the frame frozen
    for 120 calls, prev = the last output. With a stuck state the detector starts a
    recovery (recover > 0) within stuck_frames + 2 calls, and from then on the commands
    differ from the stateless ones; the other robots, which stand still, are never stuck."""
    ours = np.array([[1, -1040, 0, 1.57], [1, 1010, 790, 0.785], [1, -600, -850, 0],
                     [1, -300, -850, 0], [1, 0, -850, 0]], dtype=float)
    theirs = np.array([[1, 1040, 0, 1.57], [1, -600, 850, 0], [1, -300, 850, 0],
                       [1, 0, 850, 0], [1, 300, 850, 0]], dtype=float)
    ball = np.array([[1.0, 1060.0, 845.0]])
    e = engine_c.Engine()
    actions = np.array([[0, 1, 0, 0, 0]])
    stuck = np.zeros((1, 5, 5), dtype=np.int32)
    prev = plain_prev = np.zeros((1, 5, 2), dtype=np.int64)
    first, differs = None, False
    for k in range(120):
        out = e.batch_skill_commands(ball, np.zeros((1, 2)), ours[None], theirs[None], actions,
                                     None, prev, stuck=stuck)
        plain = e.batch_skill_commands(ball, np.zeros((1, 2)), ours[None], theirs[None],
                                       actions, None, plain_prev)
        prev, plain_prev = out.astype(np.int64), plain.astype(np.int64)
        if first is None and stuck[0, 1, 3] > 0:
            first = k
        differs |= first is not None and (out != plain).any()
        assert (stuck[0, 2:, 3] == 0).all()
    assert first is not None and first <= 20 + 2
    assert differs


def test_batch_stuck_recovery_frees_a_robot_pinned_in_a_corner() -> None:
    """Tried: the simulator, robot 1 facing into the top-right corner with the ball wedged
    there, driven for 240 frames (4 s) through the batch entry point with a stuck state
    (shoot): it gets more than 100 mm from where it was."""
    w = pinned_world()
    e = engine_c.Engine()
    stuck = np.zeros((1, 5, 5), dtype=np.int32)
    prev = np.zeros((1, 5, 2), dtype=np.int64)
    start = w.robots[0, 0, 1, :2].copy()
    moved = 0.0
    for _ in range(240):
        f = w.true_frame(0)
        cmd = e.batch_skill_commands(f.ball, w.ball_vel, f.ours, f.theirs,
                                     np.array([[0, 1, 0, 0, 0]]), None, prev, stuck=stuck)
        prev = cmd.astype(np.int64)
        w.step(np.stack((cmd.astype(float), np.zeros((1, 5, 2))), axis=1))
        moved = max(moved, float(np.hypot(*(w.robots[0, 0, 1, :2] - start))))
    assert moved > 100.0
