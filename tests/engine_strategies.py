"""Shared hypothesis strategies and C <-> golden converters for the engine pipeline tests.

Worlds are drawn as raw int32 Q16 values (what the C engine reads), so the
equivalence tests also cover values the Python wrapper would never produce.
"""

from __future__ import annotations

from functools import cache

import numpy as np
from hypothesis import strategies as st

from engine_c.golden.features import Ball, FeatureParams
from engine_c.golden.frame import Frame, Robot
from engine_c.tables import build_tables, read_tables

Q = 65536
INT32 = st.integers(-(2**31), 2**31 - 1)

# A few shared points make robots land on each other and on the ball.
HOT_POINTS = [(0, 0), (100 * Q, 50 * Q), (-1100 * Q, 0), (1100 * Q, 0), (-500 * Q, -300 * Q)]


def _coord(limit_mm: int) -> st.SearchStrategy[int]:
    return st.integers(-limit_mm * Q, limit_mm * Q)


# in the field (most), beyond it, anywhere in int32
COORD = st.one_of(_coord(1150), _coord(1150), _coord(1150), _coord(8000), INT32)
ANGLE = st.one_of(st.integers(-4 * 205887, 4 * 205887), INT32)
SEEN = st.sampled_from([1, 1, 1, 1, 0, 7, -1])


@st.composite
def points(draw: st.DrawFn) -> tuple[int, int]:
    if draw(st.integers(0, 5)) == 0:
        return draw(st.sampled_from(HOT_POINTS))
    return draw(COORD), draw(COORD)


@st.composite
def robots(draw: st.DrawFn) -> Robot:
    x, y = draw(points())
    return Robot(draw(SEEN), x, y, draw(ANGLE))


GAME_STATES = st.one_of(
    st.just(1), st.just(1), st.just(1), st.integers(0, 11), st.sampled_from([-1, 12, 99, 2**31 - 1])
)


@st.composite
def frames(draw: st.DrawFn, game_state: st.SearchStrategy[int] | None = None) -> Frame:
    bx, by = draw(points())
    return Frame(
        ball_seen=draw(SEEN), ball_x=bx, ball_y=by,
        ours=[draw(robots()) for _ in range(5)], theirs=[draw(robots()) for _ in range(5)],
        game_state=draw(game_state if game_state is not None else GAME_STATES),
        frame=draw(st.integers(0, 2**32 - 1)),
    )  # fmt: skip


SPEED = st.one_of(st.integers(-3000 * Q, 3000 * Q), st.just(0), INT32)


@st.composite
def balls(draw: st.DrawFn) -> Ball:
    x, y = draw(points())
    return Ball(x, y, draw(SPEED), draw(SPEED))


@st.composite
def sequences(draw: st.DrawFn, max_len: int = 12) -> list[Frame]:
    """Frame sequences: the ball at rest or moving (up to top speed and beyond), frame
    counters that mostly step by one but repeat, jump, go backwards and wrap."""
    n = draw(st.integers(1, max_len))
    first = draw(frames())
    counter = draw(st.sampled_from([0, 1000, 2**32 - 3]))
    vx, vy = draw(st.sampled_from([(0, 0), (5 * Q, 0), (-100 * Q, 30 * Q), (200 * Q, -200 * Q)]))
    out = []
    for _ in range(n):
        f = draw(frames())
        if draw(st.integers(0, 2)):  # keep the world coherent most of the time
            f.ours, f.theirs = first.ours, first.theirs
        f.ball_x = (first.ball_x + vx * len(out)) if draw(st.booleans()) else f.ball_x
        f.ball_y = (first.ball_y + vy * len(out)) if draw(st.booleans()) else f.ball_y
        f.ball_x = max(-(2**31), min(2**31 - 1, f.ball_x))
        f.ball_y = max(-(2**31), min(2**31 - 1, f.ball_y))
        counter = (counter + draw(st.sampled_from([1, 1, 1, 1, 0, 2, 3, 25, -5, 2**31]))) % 2**32
        f.frame = counter
        out.append(f)
    return out


# --- tables ------------------------------------------------------------------


@cache
def table_bytes(kind: str) -> bytes:
    """compact: the packaged default; full1 / full3: joint q values for 1 / 3 teammates with
    PNN samples; qmax1: full1 selected by q-max; noprune1: full1 without pruning."""
    import engine_c

    if kind == "compact":
        return engine_c.default_tables()
    m = 3 if kind == "full3" else 1
    rng = np.random.default_rng(1234 + m)
    base = read_tables(engine_c.default_tables())
    params = {"selection_mode": 1.0 if kind == "qmax1" else 0.0,
              "rule_prune": 0.0 if kind == "noprune1" else 0.02}
    samples = [rng.uniform(0, 1, size=(int(rng.integers(1, 6)), 24)) for _ in range(6)]
    return build_tables(
        base.consequents,
        q_values=rng.uniform(-5, 5, size=(729, 6 ** (1 + m))),
        n_joint_teammates=m,
        params=params,
        pnn_samples=samples,
        pnn_class_counts=[int(rng.integers(1, 50)) for _ in range(6)],
        pnn_losses=[float(rng.uniform(0.5, 2)) for _ in range(6)],
    )


# --- converters ----------------------------------------------------------------


def c_frame(ffi, f: Frame):  # noqa: ANN001, ANN201 - cffi objects
    c = ffi.new("mirosot_frame_t *")
    c.ball_seen, c.ball_x, c.ball_y = f.ball_seen, f.ball_x, f.ball_y
    for i in range(5):
        for side, src in ((c.ours, f.ours), (c.theirs, f.theirs)):
            side[i].seen, side[i].x, side[i].y, side[i].theta = (
                src[i].seen, src[i].x, src[i].y, src[i].theta)
    c.game_state, c.frame = f.game_state, f.frame
    return c


def c_ball(ffi, b: Ball):  # noqa: ANN001, ANN201
    c = ffi.new("mirosot_ball_t *")
    c.x, c.y, c.vx, c.vy = b.x, b.y, b.vx, b.vy
    return c


def c_feature_params(ffi, p: FeatureParams):  # noqa: ANN001, ANN201
    c = ffi.new("mirosot_feature_params_t *")
    for name in FeatureParams.__dataclass_fields__:
        setattr(c, name, getattr(p, name))
    return c


def golden_frame_from_c(c) -> Frame:  # noqa: ANN001
    def rob(r) -> Robot:  # noqa: ANN001
        return Robot(r.seen, r.x, r.y, r.theta)

    return Frame(c.ball_seen, c.ball_x, c.ball_y, [rob(c.ours[i]) for i in range(5)],
                 [rob(c.theirs[i]) for i in range(5)], c.game_state, c.frame)


def pinned_world():  # noqa: ANN201 - sim World
    """One match in play: robot 1 facing into the top-right corner, the ball wedged
    there in front of it (the stuck-recovery tests)."""
    from sim.referee import Situation
    from sim.world import World

    w = World(batch=1, seed=0)
    w.situation[:] = int(Situation.PLAY)
    w.robots[0, 0] = [[-1040, 0, np.pi / 2], [1010, 790, np.pi / 4], [-600, -850, 0],
                      [-300, -850, 0], [0, -850, 0]]
    w.robots[0, 1] = [[1040, 0, np.pi / 2], [-600, 850, 0], [-300, 850, 0], [0, 850, 0],
                      [300, 850, 0]]
    w.ball_pos[0] = [1060, 845]  # in the corner, in front of robot 1
    w.ball_vel[:] = 0.0
    w.wheels[:] = 0.0
    return w


class CTables:
    """Tables loaded by the C engine and by the golden model, with an initialised engine
    on each side (`e` in C, `g` in golden), kept alive together."""

    def __init__(self, data: bytes) -> None:
        from engine_c._ffi import ffi, lib
        from engine_c.golden import engine as ge
        from engine_c.golden import tables as gt

        self.data = data
        self.buf = ffi.from_buffer("uint8_t[]", self.data)
        self.t = ffi.new("mirosot_tables_t *")
        assert lib.mirosot_tables_load(self.t, self.buf, len(self.data)) == 0
        self.e = ffi.new("engine_t *")
        assert lib.mirosot_engine_init(self.e, self.t) == 0
        code, self.view = gt.mirosot_tables_load(self.data)
        assert code == 0
        self.g = ge.mirosot_engine_init(self.view)


@cache
def c_tables(kind: str) -> CTables:
    """CTables of one `table_bytes` kind, loaded once per test session."""
    return CTables(table_bytes(kind))
