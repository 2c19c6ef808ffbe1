"""Shared hypothesis strategies and C <-> golden converters for the engine pipeline tests.

Worlds are drawn as raw int32 Q16 values (what the C engine reads), so the
equivalence tests also cover values the Python wrapper would never produce.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
from hypothesis import strategies as st

from engine_c.golden.features import Ball, FeatureParams
from engine_c.golden.frame import Frame, Robot
from engine_c.golden.tables import TablesView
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


@cache
def golden_view(kind: str) -> TablesView:
    """The golden model's view of one `table_bytes` kind (no C), loaded once per session."""
    from engine_c.golden import tables as gt

    code, view = gt.mirosot_tables_load(table_bytes(kind))
    assert code == 0
    return view


# --- any table the loader accepts ------------------------------------------------------

INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1


@dataclass(frozen=True)
class TableShape:
    """The drawn choices of one accepted table; `seed` fills the bulk (memberships, q
    values, PNN samples) with numpy, so a shape is the whole table and a failing example
    prints everything needed to rebuild it: accepted_table_bytes(TableShape(...))."""

    teammates: int  # m = 0..3
    has_q: bool
    q_scale: int  # raw bound of the q values: 5 (tests of old), 8192 (the export scale), int32
    per_class: int  # the header's PNN maximum per class
    fill: str  # "empty" | "full" | "random": stored samples per class
    memberships: str  # "default" | "random" | "extreme"
    params: str  # "default" | "random" | "ends": parameters 0-28
    skills: str  # "default" | "random" | "ends": the 48 skill slots
    consequents: str  # "default" | "random" | "one"
    seed: int


def _in_range(rng: np.random.Generator, lo: int, hi: int, mode: str, default: int,
              integer: bool = False) -> int:
    if mode == "default":
        return default
    pick = int(rng.integers(0, 4)) if mode == "random" else int(rng.integers(1, 3))
    if pick == 0:
        v = default
    elif pick == 1:
        v = lo
    elif pick == 2:
        v = hi
    else:  # log-uniform within the range, so small values are drawn too
        top = max(1, hi - lo)
        v = lo + int(min(top, np.exp(rng.uniform(0, np.log(top + 1)))))
    if integer:
        v = max(lo, min(hi, (v + Q // 2) // Q * Q))
    return v


def _raw_params(rng: np.random.Generator, shape: TableShape) -> list[int]:
    from engine_c.golden import tables as gt
    from engine_c.tables import DEFAULT_PARAMS, PARAM_NAMES

    out = []
    for i in range(gt.N_RANGED_PARAMS):
        default = int(round(DEFAULT_PARAMS[PARAM_NAMES[i]] * Q))
        out.append(_in_range(rng, gt.PARAM_LO[i], gt.PARAM_HI[i], shape.params, default,
                             bool(gt.PARAM_INTEGER[i])))
    for i in range(gt.N_SKILL_PARAMS):
        lo, hi = gt.SKILL_LO[i], gt.SKILL_HI[i]
        keep_default = shape.skills == "default" or (
            shape.skills == "random" and rng.random() < 0.3)
        if lo > hi or keep_default:
            out.append(0)  # reserved, or the skill's default
        else:
            out.append(_in_range(rng, lo, hi, "ends" if shape.skills == "ends" else "random",
                                 lo + (hi - lo) // 2))
    return out


def _memberships(rng: np.random.Generator, kind: str) -> list[tuple[int, int, int]]:
    if kind == "default":
        return [(Q // 4, 2, (t * Q) // 2) for _ in range(6) for t in range(3)]
    if kind == "extreme":
        return [(int(rng.choice([1, 2, Q // 100, INT32_MAX])), int(rng.integers(1, 5)),
                 int(rng.choice([INT32_MIN, -Q, 0, Q // 2, Q, INT32_MAX])))
                for _ in range(18)]  # fmt: skip
    return [(int(np.exp(rng.uniform(0, np.log(INT32_MAX)))), int(rng.integers(1, 5)),
             int(rng.integers(-Q // 2, 3 * Q // 2)) if rng.random() < 0.8
             else int(rng.integers(INT32_MIN, INT32_MAX, endpoint=True)))
            for _ in range(18)]  # fmt: skip


def accepted_table_bytes(shape: TableShape) -> bytes:
    """Table bytes written field by field (docs/tables.md), every field drawn over what the
    loader accepts; the CRC by zlib (the same CRC-32, tests/test_engine_tables.py)."""
    import struct
    import zlib

    from engine_c.golden import tables as gt

    rng = np.random.default_rng(shape.seed)
    m, n_joint = shape.teammates, 6 ** (1 + shape.teammates)
    body = [b"".join(struct.pack("<iii", *abc) for abc in _memberships(rng, shape.memberships))]
    body.append(struct.pack("<77i", *_raw_params(rng, shape)))
    if shape.consequents == "default":
        cons = read_tables(table_bytes("compact")).consequents
    elif shape.consequents == "one":
        cons = np.full(729, int(rng.integers(1, 7)))
    else:
        cons = rng.integers(1, 7, 729)
    body.append(bytes(np.asarray(cons, np.uint8)))
    if shape.has_q:
        q = rng.integers(-shape.q_scale, shape.q_scale, (729, n_joint), endpoint=True)
        hot = rng.random(q.shape) < 0.01  # a few at the very ends of int32
        q[hot] = rng.choice([INT32_MIN, INT32_MAX], int(hot.sum()))
        body.append(q.astype("<i4").tobytes())
    for _ in range(6):
        n = {"empty": 0, "full": shape.per_class}.get(shape.fill)
        n = int(rng.integers(0, shape.per_class + 1)) if n is None else n
        count = int(rng.choice([0, 1, int(rng.integers(0, 2**24)), 2**24]))
        loss = int(rng.choice([0, 1, Q, int(rng.integers(0, gt.PNN_LOSS_MAX)), gt.PNN_LOSS_MAX]))
        s = rng.integers(0, Q, (n, 24), endpoint=True)
        wild = rng.random(s.shape) < 0.05  # outside [0, 1]: the engine clamps them
        s[wild] = rng.integers(INT32_MIN, INT32_MAX, int(wild.sum()), endpoint=True)
        body.append(struct.pack("<Iii", count, loss, n) + s.astype("<i4").tobytes())
    rest = b"".join(body)
    total = gt.HEADER_SIZE + len(rest) + 4
    header = struct.pack(
        "<IHHBBHBBBBHHBBHII", gt.MAGIC, gt.VERSION, gt.HEADER_SIZE, 6, 3, 729, 6, 4, m, 24,
        shape.per_class, gt.PARAM_COUNT, 16, 30, 0, gt.FLAG_Q if shape.has_q else 0, total)
    data = header + rest
    return data + struct.pack("<I", zlib.crc32(data))


BIG_POOL = {2: 8, 3: 4}  # m -> how many distinct big tables (q values and m >= 2)


def _big_shape(m: int, seed: int) -> TableShape:
    """One of the few big tables (m >= 2 with q values: 0.6 MB / 3.8 MB, whose golden
    load alone takes 0.3 s / 2 s): every knob follows from the seed, so each is built
    and loaded once per session and then drawn again at no cost."""
    import random

    r = random.Random(1000 * m + seed)
    return TableShape(
        teammates=m, has_q=True, q_scale=r.choice([5 * Q, 8192 * Q, INT32_MAX]),
        per_class=r.choice([0, 1, 5, 64]), fill=r.choice(["empty", "full", "random"]),
        memberships=r.choice(["default", "random", "extreme"]),
        params=r.choice(["default", "random", "ends"]),
        skills=r.choice(["default", "random", "ends"]),
        consequents=r.choice(["default", "random", "one"]), seed=seed)


@st.composite
def table_shapes(draw: st.DrawFn, teammates: st.SearchStrategy[int] | None = None) -> TableShape:
    """Any accepted table: m = 0..3, q values absent or up to +-5, the export scale or all
    of int32, PNN classes empty to full (maximum 0..64), random / extreme memberships,
    parameters and skill slots anywhere in their ranges. The big tables (m >= 2 with q
    values) come from a fixed pool (_big_shape), each loaded once per session."""
    m = draw(teammates if teammates is not None else st.sampled_from([0, 1, 1, 2, 2, 3]))
    has_q = draw(st.booleans())
    if has_q and m in BIG_POOL:
        return _big_shape(m, draw(st.integers(0, BIG_POOL[m] - 1)))
    return TableShape(
        teammates=m, has_q=has_q,
        q_scale=draw(st.sampled_from([5 * Q, 8192 * Q, INT32_MAX])),
        per_class=draw(st.sampled_from([0, 1, 5, 64])),
        fill=draw(st.sampled_from(["empty", "full", "random"])),
        memberships=draw(st.sampled_from(["default", "random", "extreme"])),
        params=draw(st.sampled_from(["default", "random", "ends"])),
        skills=draw(st.sampled_from(["default", "random", "ends"])),
        consequents=draw(st.sampled_from(["default", "random", "one"])),
        seed=draw(st.integers(0, 2**32 - 1)),
    )  # fmt: skip


_ACCEPTED: dict[TableShape, CTables] = {}


def accepted_ctables(shape: TableShape) -> CTables:
    """CTables of an accepted table; the big ones (the _big_shape pool) stay cached."""
    if shape in _ACCEPTED:
        return _ACCEPTED[shape]
    ct = CTables(accepted_table_bytes(shape))
    if shape.teammates in BIG_POOL and shape.has_q:
        _ACCEPTED[shape] = ct
    return ct
