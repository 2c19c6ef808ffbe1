"""The match-time engine from Python: ``Engine`` (the C engine through cffi),
``GoldenEngine`` (the bit-exact pure-Python model), ``default_tables`` and
``TableError``.

Quantisation rule of the wrapper (docs/engine.md): every float becomes Q16 by
rounding half away from zero. Before that, coordinates are clamped to
+-6000 mm (the engine's own input range), angles are reduced to [-pi, pi),
and a row holding NaN or an infinity anywhere counts as unseen (so does
``seen == 0``). The game state is a name of docs/contracts.md or an integer
code; integers that are not a code (and codes beyond int32) reach the engine
as stop.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from engine_c.tables import TableError, raise_for_code

__all__ = ["Engine", "GoldenEngine", "TableError", "default_tables", "GAME_STATES",
           "quantize_frame", "game_state_code"]

GAME_STATES: dict[str, int] = {
    "stop": 0, "play": 1, "kickoff_us": 2, "kickoff_them": 3, "penalty_us": 4,
    "penalty_them": 5, "free_kick_us": 6, "free_kick_them": 7, "free_ball_us": 8,
    "free_ball_them": 9, "goal_kick_us": 10, "goal_kick_them": 11,
}  # fmt: skip
COORD_LIMIT_MM = 6000.0
FRAME_WORDS = 45  # int32 words of mirosot_frame_t: ball 3, ours 20, theirs 20, state, counter
_Q = 65536.0
_INT32_MIN, _INT32_MAX = -(2**31), 2**31 - 1


def default_tables() -> bytes:
    """The packaged default tables (engine_c/data/default.bin)."""
    return resources.files("engine_c").joinpath("data/default.bin").read_bytes()


def _table_bytes(tables: bytes | bytearray | memoryview | str | Path | None) -> bytes:
    if tables is None:
        return default_tables()
    if isinstance(tables, bytes | bytearray | memoryview):
        return bytes(tables)
    if isinstance(tables, str | Path):
        return Path(tables).read_bytes()
    raise TypeError(f"tables must be None, bytes or a path, not {type(tables).__name__}")


def game_state_code(game_state: str | int) -> int:
    """A contracts.md name or an int; ints outside int32 become -1 (the engine's stop)."""
    if isinstance(game_state, str):
        try:
            return GAME_STATES[game_state]
        except KeyError:
            raise ValueError(
                f"unknown game state {game_state!r}; expected one of {sorted(GAME_STATES)}"
            ) from None
    code = int(game_state)
    return code if _INT32_MIN <= code <= _INT32_MAX else -1


def _q16(x: np.ndarray) -> np.ndarray:
    """Round half away from zero to Q16 (x already finite and in range)."""
    mag = np.floor(np.abs(x) * _Q + 0.5)
    return np.where(x < 0, -mag, mag).astype(np.int64)


def _rows(values: Any, shape: tuple[int, ...], name: str) -> np.ndarray:
    a = np.asarray(values, dtype=np.float64)
    if a.shape[-len(shape):] != shape:
        dims = ", ".join(map(str, shape))
        raise ValueError(f"{name} must have shape (..., {dims}), got {a.shape}")
    return a


def _quantize_robots(r: np.ndarray) -> np.ndarray:
    """(..., 5, 4) float rows (seen, x, y, theta) -> int64 Q16 rows (seen 0/1)."""
    ok = np.isfinite(r).all(axis=-1) & (r[..., 0] != 0)
    xy = np.clip(np.nan_to_num(r[..., 1:3]), -COORD_LIMIT_MM, COORD_LIMIT_MM)
    theta = np.nan_to_num(r[..., 3])
    theta = np.remainder(theta + math.pi, 2 * math.pi) - math.pi  # exact in binary floats
    out = np.zeros(r.shape, dtype=np.int64)
    out[..., 0] = ok
    out[..., 1:3] = np.where(ok[..., None], _q16(xy), 0)
    out[..., 3] = np.where(ok, _q16(theta), 0)
    return out


def _quantize_ball(b: np.ndarray) -> np.ndarray:
    ok = np.isfinite(b).all(axis=-1) & (b[..., 0] != 0)
    xy = np.clip(np.nan_to_num(b[..., 1:3]), -COORD_LIMIT_MM, COORD_LIMIT_MM)
    out = np.zeros(b.shape, dtype=np.int64)
    out[..., 0] = ok
    out[..., 1:3] = np.where(ok[..., None], _q16(xy), 0)
    return out


def quantize_frame(ball: Any, ours: Any, theirs: Any, game_state: str | int,
                   frame: int) -> np.ndarray:
    """The (45,) int64 words of mirosot_frame_t for one vision frame."""
    b = _quantize_ball(_rows(ball, (3,), "ball"))
    o = _quantize_robots(_rows(ours, (5, 4), "ours"))
    t = _quantize_robots(_rows(theirs, (5, 4), "theirs"))
    words = np.empty(FRAME_WORDS, dtype=np.int64)
    words[0:3] = b.reshape(3)
    words[3:23] = o.reshape(20)
    words[23:43] = t.reshape(20)
    words[43] = game_state_code(game_state)
    words[44] = int(frame) & 0xFFFFFFFF
    return words


def quantize_speed(v: Any, name: str = "ball_v") -> np.ndarray:
    """(..., 2) mm/s floats -> Q16 int64 (NaN/inf -> 0, clamped to +-10000 mm/s)."""
    a = _rows(v, (2,), name)
    a = np.clip(np.nan_to_num(a, nan=0.0, posinf=0.0, neginf=0.0), -10000.0, 10000.0)
    return _q16(a)


class _EngineBase:
    """What Engine and GoldenEngine share: the frame counter and the interface."""

    def __init__(self) -> None:
        self._frame = 0

    def step(self, ball: Any, ours: Any, theirs: Any, game_state: str | int = "play",
             frame: int | None = None) -> np.ndarray:
        """(5, 2) int wheel commands (mm/s) for one vision frame; ``frame`` defaults to a
        counter the engine object keeps (one more each step)."""
        if frame is None:
            frame = self._frame
        self._frame = (int(frame) + 1) & 0xFFFFFFFF
        return self._step_words(quantize_frame(ball, ours, theirs, game_state, int(frame)))

    def _step_words(self, words: np.ndarray) -> np.ndarray:
        raise NotImplementedError


class Engine(_EngineBase):
    """The C engine. ``tables``: None (the packaged default), bytes, or a path."""

    def __init__(self, tables: bytes | str | Path | None = None) -> None:
        super().__init__()
        from engine_c._ffi import ffi, lib

        self._ffi, self._lib = ffi, lib
        self._data = _table_bytes(tables)  # kept alive: the tables view points into it
        self._bytes = ffi.from_buffer("uint8_t[]", self._data)
        self._tables = ffi.new("mirosot_tables_t *")
        raise_for_code(lib.mirosot_tables_load(self._tables, self._bytes, len(self._data)),
                       self._data)
        self._engine = ffi.new("engine_t *")
        if lib.mirosot_engine_init(self._engine, self._tables) != 0:
            raise TableError("engine init refused the tables")
        self._cframe = ffi.new("mirosot_frame_t *")
        self._frame_words = np.frombuffer(ffi.buffer(self._cframe), dtype=np.int32)
        self._cmd = ffi.new("mirosot_commands_t *")
        self._cmd_words = np.frombuffer(ffi.buffer(self._cmd), dtype=np.int32).reshape(5, 2)
        self._host = _host_quantizer(int(ffi.cast("uintptr_t", self._cframe)))

    def step(self, ball: Any, ours: Any, theirs: Any, game_state: str | int = "play",
             frame: int | None = None) -> np.ndarray:
        if self._host is None:
            return super().step(ball, ours, theirs, game_state, frame)
        if frame is None:
            frame = self._frame
        self._frame = (int(frame) + 1) & 0xFFFFFFFF
        hffi, hlib, words = self._host
        b = _doubles(ball, (3,), "ball")
        o = _doubles(ours, (5, 4), "ours")
        t = _doubles(theirs, (5, 4), "theirs")
        gs = GAME_STATES.get(game_state) if isinstance(game_state, str) else None
        if gs is None:
            gs = game_state_code(game_state)
        hlib.mirosot_host_quantize(hffi.from_buffer("double[]", b), hffi.from_buffer("double[]", o),
                                   hffi.from_buffer("double[]", t), gs, int(frame) & 0xFFFFFFFF,
                                   words)
        self._lib.mirosot_engine_step(self._engine, self._cframe, self._cmd)
        return self._cmd_words.copy()

    @property
    def wheel_limit_mm_s(self) -> int:
        return int(self._engine.wheel_limit)

    def reset(self) -> None:
        self._lib.mirosot_engine_reset(self._engine)
        self._frame = 0

    def _step_words(self, words: np.ndarray) -> np.ndarray:
        self._frame_words[:] = words.astype(np.uint32).view(np.int32)  # frame is uint32_t
        self._lib.mirosot_engine_step(self._engine, self._cframe, self._cmd)
        return self._cmd_words.copy()

    @property
    def last_actions(self) -> np.ndarray:
        return np.array(list(self._engine.actions), dtype=np.int64)

    @property
    def last_features(self) -> np.ndarray:
        f = self._engine.features
        return np.array([[f[i].s[k] for k in range(6)] for i in range(4)]) / _Q

    # -- batch entry points (zero-copy on int32 Q16 arrays) ------------------
    def _ptr(self, ctype: str, a: np.ndarray) -> Any:
        return self._ffi.cast(ctype, self._ffi.from_buffer(a))

    def batch_features_q16(self, ball: np.ndarray, ball_v: np.ndarray, ours: np.ndarray,
                           theirs: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """int32 Q16 arrays ball (B,3), ball_v (B,2), ours/theirs (B,5,4) -> s (B,4,6) int32."""
        arrs = [_c_int32(a, s, n) for a, s, n in
                ((ball, (3,), "ball"), (ball_v, (2,), "ball_v"), (ours, (5, 4), "ours"),
                 (theirs, (5, 4), "theirs"))]
        n = _batch_size(arrs)
        if out is None:
            out = np.empty((n, 4, 6), dtype=np.int32)
        _check_out(out, (n, 4, 6))
        rc = self._lib.mirosot_batch_features(
            self._engine, n, *(self._ptr("int32_t *", a) for a in arrs), self._ptr("q16_t *", out))
        if rc != 0:
            raise ValueError("mirosot_batch_features refused its arguments")
        return out

    def batch_features(self, ball: Any, ball_v: Any, ours: Any, theirs: Any) -> np.ndarray:
        """Floats (mm, rad, mm/s; the step's quantisation) -> s (B,4,6) float."""
        q = self.batch_features_q16(
            _quantize_ball(_rows(ball, (3,), "ball")).astype(np.int32),
            quantize_speed(ball_v).astype(np.int32),
            _quantize_robots(_rows(ours, (5, 4), "ours")).astype(np.int32),
            _quantize_robots(_rows(theirs, (5, 4), "theirs")).astype(np.int32))
        return q / _Q

    def batch_rule_strengths_q16(self, s: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """s (N,6) int32 Q16 -> normalised rule strengths (N,729) int32 Q1.30."""
        sa = _c_int32(s, (6,), "s")
        n = sa.shape[0]
        if out is None:
            out = np.empty((n, 729), dtype=np.int32)
        _check_out(out, (n, 729))
        if self._lib.mirosot_batch_rule_strengths(
                self._engine, n, self._ptr("q16_t *", sa), self._ptr("q30_t *", out)) != 0:
            raise ValueError("mirosot_batch_rule_strengths refused its arguments")
        return out

    def batch_rule_strengths(self, s: Any) -> np.ndarray:
        """s (N,6) floats in [0,1] -> (N,729) float normalised strengths."""
        a = np.asarray(s, dtype=np.float64)
        q = _q16(np.clip(np.nan_to_num(a), -1.0, 2.0)).astype(np.int32)
        return self.batch_rule_strengths_q16(q) / float(1 << 30)

    def batch_skill_commands_q16(self, ball: np.ndarray, ball_v: np.ndarray, ours: np.ndarray,
                                 theirs: np.ndarray, actions: np.ndarray,
                                 game_state: np.ndarray | None = None,
                                 prev: np.ndarray | None = None,
                                 out: np.ndarray | None = None,
                                 stuck: np.ndarray | None = None) -> np.ndarray:
        """int32 arrays as batch_features_q16 plus actions (B,5), game_state (B,) or None,
        prev (B,5,2) int mm/s or None -> wheels (B,5,2) int32 mm/s. stuck: None, or the
        stuck detector's state (B,5,5) int32 C-contiguous (zeros = fresh; csrc/batch.h),
        updated in place."""
        arrs = [_c_int32(a, s, n) for a, s, n in
                ((ball, (3,), "ball"), (ball_v, (2,), "ball_v"), (ours, (5, 4), "ours"),
                 (theirs, (5, 4), "theirs"), (actions, (5,), "actions"))]
        n = _batch_size(arrs)
        gs = None if game_state is None else _c_int32(game_state, (), "game_state")
        pv = None if prev is None else _c_int32(prev, (5, 2), "prev")
        for extra in (gs, pv):
            if extra is not None and extra.shape[0] != n:
                raise ValueError("every batch array needs the same first dimension")
        if out is None:
            out = np.empty((n, 5, 2), dtype=np.int32)
        _check_out(out, (n, 5, 2))
        if stuck is not None and (stuck.dtype != np.int32 or stuck.shape != (n, 5, 5)
                                  or not stuck.flags.c_contiguous):
            raise ValueError(f"stuck must be a C-contiguous int32 array of shape {(n, 5, 5)}")
        null = self._ffi.NULL
        rc = self._lib.mirosot_batch_skill_commands_stuck(
            self._engine, n, *(self._ptr("int32_t *", a) for a in arrs),
            null if gs is None else self._ptr("int32_t *", gs),
            null if pv is None else self._ptr("int32_t *", pv),
            null if stuck is None else self._ptr("int32_t *", stuck),
            self._ptr("int32_t *", out))
        if rc != 0:
            raise ValueError("mirosot_batch_skill_commands refused its arguments")
        return out

    def batch_skill_commands(self, ball: Any, ball_v: Any, ours: Any, theirs: Any, actions: Any,
                             game_state: Any = None, prev: Any = None,
                             stuck: np.ndarray | None = None) -> np.ndarray:
        """Floats as batch_features, actions (B,5) ints, game_state (B,) codes or None,
        prev (B,5,2) mm/s or None -> wheels (B,5,2) int32 mm/s. stuck: None or the
        stuck detector's (B,5,5) int32 state, updated in place (batch_skill_commands_q16)."""
        act = np.asarray(actions)
        return self.batch_skill_commands_q16(
            _quantize_ball(_rows(ball, (3,), "ball")).astype(np.int32),
            quantize_speed(ball_v).astype(np.int32),
            _quantize_robots(_rows(ours, (5, 4), "ours")).astype(np.int32),
            _quantize_robots(_rows(theirs, (5, 4), "theirs")).astype(np.int32),
            np.clip(act, _INT32_MIN, _INT32_MAX).astype(np.int32),
            None if game_state is None else np.array(
                [game_state_code(g) for g in np.asarray(game_state).reshape(-1)], dtype=np.int32),
            None if prev is None else np.clip(np.asarray(prev), _INT32_MIN, _INT32_MAX).astype(
                np.int32), stuck=stuck)


class BallFilters:
    """The step's ball filter (csrc/ballfilter.c) for the B worlds of the batch entry points.

    The step estimates the ball from the vision frames - the last seen position, and the
    velocity filtered from its differences - while the batch entry points take a ball and
    a velocity as given. `update` runs the step's own filter function
    (`mirosot_ballfilter_update`, the table's gain and frame period) once per vision frame
    and returns that estimate, so a batch world sees the ball as an engine stepping those
    frames would: the last sighting through a drop-out, the filter's lag and noise.
    """

    _FIELDS = 7  # valid, x, y, vx, vy, frame, has_velocity: int32 / uint32 words

    def __init__(self, engine: Engine, batch: int) -> None:
        if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
            raise ValueError(f"batch must be a positive integer, got {batch!r}")
        self._ffi, self._lib = engine._ffi, engine._lib
        self._gain = int(engine._engine.filter_gain)
        self._period = int(engine._engine.frame_period)
        self._filters = self._ffi.new("mirosot_ballfilter_t[]", batch)
        if self._ffi.sizeof("mirosot_ballfilter_t") != 4 * self._FIELDS:
            raise RuntimeError("mirosot_ballfilter_t is not seven 32-bit words")
        self._words = np.frombuffer(self._ffi.buffer(self._filters),
                                    dtype=np.int32).reshape(batch, self._FIELDS)
        self.batch = batch
        self.reset()

    def reset(self) -> None:
        """Every world's filter as after an engine reset (nothing seen: centre, at rest)."""
        for i in range(self.batch):
            self._lib.mirosot_ballfilter_reset(self._filters + i)

    def update(self, ball: Any, frame: int) -> tuple[np.ndarray, np.ndarray]:
        """One vision frame: ball (B,3) (seen, x, y) mm as the frame reports it, `frame` the
        frame counter (the step's) -> (ball (B,3) (seen since reset, x, y) mm, ball_v (B,2)
        mm/s), the step's estimate, ready for batch_features / batch_skill_commands."""
        q = _quantize_ball(_rows(ball, (3,), "ball"))
        if q.shape[0] != self.batch:
            raise ValueError(f"ball has {q.shape[0]} rows, the filters {self.batch}")
        counter = int(frame) & 0xFFFFFFFF
        upd = self._lib.mirosot_ballfilter_update
        for i, (seen, x, y) in enumerate(q.tolist()):  # Python ints: one cffi call per world
            upd(self._filters + i, seen, x, y, counter, self._gain, self._period)
        w = self._words
        est = np.column_stack((w[:, 0] != 0, w[:, 1] / _Q, w[:, 2] / _Q))
        return est, w[:, 3:5] / _Q


def _host_quantizer(frame_address: int) -> tuple[Any, Any, Any] | None:
    """The C quantiser of engine_c/host (one call per step), writing straight into the
    engine's frame struct; None when that module is not built (numpy fallback)."""
    try:
        from engine_c._host import ffi as hffi
        from engine_c._host import lib as hlib
    except ImportError:
        return None
    return hffi, hlib, hffi.cast("int32_t *", frame_address)


def _doubles(values: Any, shape: tuple[int, ...], name: str) -> np.ndarray:
    """A C-contiguous float64 array of exactly `shape` (no copy when it already is one)."""
    a = values if type(values) is np.ndarray else np.asarray(values, dtype=np.float64)
    if a.dtype != np.float64 or not a.flags.c_contiguous:
        a = np.ascontiguousarray(a, dtype=np.float64)
    if a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    return a


def _c_int32(a: np.ndarray, shape: tuple[int, ...], name: str) -> np.ndarray:
    arr = np.ascontiguousarray(a, dtype=np.int32)  # no copy when already int32 C-contiguous
    if arr.ndim != 1 + len(shape) or arr.shape[1:] != shape:
        raise ValueError(f"{name} must have shape (B, {', '.join(map(str, shape))}), "
                         f"got {np.shape(a)}")
    return arr


def _batch_size(arrs: Sequence[np.ndarray]) -> int:
    n = arrs[0].shape[0]
    if any(a.shape[0] != n for a in arrs):
        raise ValueError("every batch array needs the same first dimension")
    if n > _INT32_MAX:
        raise ValueError("batch too large")
    return int(n)


def _check_out(out: np.ndarray, shape: tuple[int, ...]) -> None:
    if out.dtype != np.int32 or out.shape != shape or not out.flags.c_contiguous:
        raise ValueError(f"out must be a C-contiguous int32 array of shape {shape}")


class GoldenEngine(_EngineBase):
    """The same interface, executing the pure-Python golden model (slow; bit-exact)."""

    def __init__(self, tables: bytes | str | Path | None = None) -> None:
        super().__init__()
        from engine_c.golden import engine as ge
        from engine_c.golden import tables as gt

        data = _table_bytes(tables)
        code, view = gt.mirosot_tables_load(data)
        raise_for_code(code, data)
        self._ge = ge
        self.engine = ge.mirosot_engine_init(view)

    @property
    def wheel_limit_mm_s(self) -> int:
        return int(self.engine.wheel_limit)

    def reset(self) -> None:
        self._ge.mirosot_engine_reset(self.engine)
        self._frame = 0

    def _step_words(self, words: np.ndarray) -> np.ndarray:
        from engine_c.golden.frame import Frame, Robot

        w = [int(v) for v in words]

        def robots(base: int) -> list[Robot]:
            return [Robot(*w[base + 4 * i: base + 4 * i + 4]) for i in range(5)]

        f = Frame(w[0], w[1], w[2], robots(3), robots(23), w[43], w[44])
        return np.array(self._ge.mirosot_engine_step(self.engine, f), dtype=np.int64)

    @property
    def last_actions(self) -> np.ndarray:
        return np.array(self.engine.actions, dtype=np.int64)

    # -- batch entry points, golden (same arguments and results as Engine's) ----
    def batch_features_q16(self, ball: np.ndarray, ball_v: np.ndarray, ours: np.ndarray,
                           theirs: np.ndarray) -> np.ndarray:
        from engine_c.golden.batch import mirosot_batch_features

        arrs = [_c_int32(a, s, n) for a, s, n in
                ((ball, (3,), "ball"), (ball_v, (2,), "ball_v"), (ours, (5, 4), "ours"),
                 (theirs, (5, 4), "theirs"))]
        _batch_size(arrs)
        return np.array(mirosot_batch_features(self.engine, *arrs), dtype=np.int32).reshape(
            -1, 4, 6)

    def batch_features(self, ball: Any, ball_v: Any, ours: Any, theirs: Any) -> np.ndarray:
        return self.batch_features_q16(
            _quantize_ball(_rows(ball, (3,), "ball")).astype(np.int32),
            quantize_speed(ball_v).astype(np.int32),
            _quantize_robots(_rows(ours, (5, 4), "ours")).astype(np.int32),
            _quantize_robots(_rows(theirs, (5, 4), "theirs")).astype(np.int32)) / _Q

    def batch_rule_strengths_q16(self, s: np.ndarray) -> np.ndarray:
        from engine_c.golden.batch import mirosot_batch_rule_strengths

        sa = _c_int32(s, (6,), "s")
        return np.array(mirosot_batch_rule_strengths(self.engine, sa.tolist()),
                        dtype=np.int32).reshape(-1, 729)

    def batch_skill_commands_q16(self, ball: np.ndarray, ball_v: np.ndarray, ours: np.ndarray,
                                 theirs: np.ndarray, actions: np.ndarray,
                                 game_state: np.ndarray | None = None,
                                 prev: np.ndarray | None = None,
                                 stuck: np.ndarray | None = None) -> np.ndarray:
        from engine_c.golden.batch import mirosot_batch_skill_commands

        arrs = [_c_int32(a, s, n) for a, s, n in
                ((ball, (3,), "ball"), (ball_v, (2,), "ball_v"), (ours, (5, 4), "ours"),
                 (theirs, (5, 4), "theirs"), (actions, (5,), "actions"))]
        _batch_size(arrs)
        gs = None if game_state is None else _c_int32(game_state, (), "game_state")
        pv = None if prev is None else _c_int32(prev, (5, 2), "prev")
        rows = None if stuck is None else _c_int32(stuck, (5, 5), "stuck").tolist()
        out = np.array(mirosot_batch_skill_commands(self.engine, *arrs, gs, pv, rows),
                       dtype=np.int32).reshape(-1, 5, 2)
        if stuck is not None:
            stuck[...] = np.array(rows, dtype=np.int32).reshape(stuck.shape)
        return out

    @property
    def last_features(self) -> np.ndarray:
        return np.array([f.s for f in self.engine.features], dtype=np.float64) / _Q
