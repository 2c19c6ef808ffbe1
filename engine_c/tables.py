"""The table format from Python: the writer ``build_tables``, the reader
``read_tables`` and ``TableError`` with one message per C error code.

Byte layout: docs/tables.md. Validation is the golden loader's
(engine_c/golden/tables.py), bit for bit the C loader's, so a table this
module writes is exactly a table the C engine accepts.
"""

from __future__ import annotations

import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from engine_c.golden import tables as g
from engine_c.golden.crc32 import mirosot_crc32
from engine_c.golden.skills import SLOT_NAMES


class TableError(ValueError):
    """Tables refused: the message says what is wrong; ``code`` is the C error code."""

    def __init__(self, message: str, code: int | None = None) -> None:
        super().__init__(message)
        self.code = code


ERROR_MESSAGES: dict[int, str] = {
    g.ERR_NULL: "no table bytes given",
    g.ERR_TRUNCATED: "tables truncated: fewer bytes than the header's total length",
    g.ERR_MAGIC: "not a MiroSot table file (bad magic, expected b'MSOT')",
    g.ERR_VERSION: f"unsupported table format version (this engine reads version {g.VERSION})",
    g.ERR_SIZES: "wrong sizes: inputs/terms/rules/actions/agents/PNN dimension or section "
    "lengths differ from this engine's",
    g.ERR_QFORMAT: "wrong Q formats (expected Q16 values and Q30 strengths)",
    g.ERR_FLAGS: "unknown flags or non-zero reserved bytes in the header",
    g.ERR_TRAILING: "trailing bytes after the table's total length",
    g.ERR_CRC: "bad CRC-32: the table bytes are corrupted",
    g.ERR_MEMBERSHIP: "membership parameter out of range (a must be > 0, b in 1..4)",
    g.ERR_PARAM: "a parameter is out of its allowed range (see docs/tables.md)",
    g.ERR_CONSEQUENT: "a rule consequent is not an action number 1..6",
    g.ERR_PNN: "PNN block out of range (samples per class above the maximum, negative or "
    "too large loss, or class count above 2^24)",
    g.ERR_TOO_LARGE: "table larger than the 8 MiB limit",
    g.ERR_SKILL: "a skill slot is out of its allowed range (see docs/tables.md, Skill slots)",
}


def error_message(code: int) -> str:
    return ERROR_MESSAGES.get(code, f"unknown table error code {code}")


def skill_slot_error(data: bytes) -> str | None:
    """For table bytes the loader refused with ERR_SKILL: which slot, its value and its
    range (the parameter block is read straight from the bytes; None if all slots pass)."""
    if len(data) < g.OFF_PARAMS + 4 * g.PARAM_COUNT:
        return None
    slots = [g.mirosot_rd_i32le(data, g.OFF_PARAMS + 4 * (g.PARAM_SKILL0 + i))
             for i in range(g.N_SKILL_PARAMS)]  # fmt: skip
    i = g.mirosot_tables_check_skills(slots)
    if i < 0:
        return None
    name = SKILL_SLOT_NAMES[i]
    lo, hi = g.SKILL_LO[i], g.SKILL_HI[i]
    low = "(0" if lo == 1 else f"[{lo / 65536.0:g}"
    allowed = "0 only (reserved)" if lo > hi else f"0 (the default) or {low}, {hi / 65536.0:g}]"
    return (f"skill slot {i} ({name}, parameter skill{i}) = {slots[i] / 65536.0:g} is "
            f"outside its range: {allowed}")


def raise_for_code(code: int, data: bytes | None = None) -> None:
    """Raise TableError for a non-zero loader code (C or golden); with the refused
    ``data``, an ERR_SKILL message names the slot."""
    if code != g.OK:
        detail = skill_slot_error(bytes(data)) if code == g.ERR_SKILL and data else None
        message = error_message(code) if detail is None else f"{error_message(code)}: {detail}"
        raise TableError(f"{message} (code {code})", code)


PARAM_NAMES: tuple[str, ...] = (
    "field_length", "field_width", "goal_width", "goal_depth", "robot_size", "ball_radius",
    "tau1", "tau2", "tau31", "tau32", "tau41", "tau42", "tau5", "tau6",
    "ofi_kappa", "ofi_mindis", "ofi_maxden",
    "ball_filter_gain", "ball_rest_speed",
    "decision_period", "role_hysteresis", "rule_prune", "selection_mode",
    "wheel_speed_limit", "wheel_accel_limit", "frame_period",
    "pnn_sigma", "pnn_lambda1", "pnn_lambda2",
) + tuple(f"skill{i}" for i in range(g.N_SKILL_PARAMS))  # fmt: skip
PARAM_INDEX: dict[str, int] = {name: i for i, name in enumerate(PARAM_NAMES)}
# Names of the 48 skill slots (skills.h); 41..47 are reserved.
SKILL_SLOT_NAMES: tuple[str, ...] = SLOT_NAMES + tuple(
    f"reserved{i}" for i in range(len(SLOT_NAMES), g.N_SKILL_PARAMS))

# The engine's own copy of the field (engine_c cannot import sim; a test
# checks these against engine_c/field.py).
DEFAULT_PARAMS: dict[str, float] = {
    "field_length": 2200.0,
    "field_width": 1800.0,
    "goal_width": 400.0,
    "goal_depth": 150.0,
    "robot_size": 75.0,
    "ball_radius": 42.7 / 2.0,
    "tau1": 1.0,
    "tau2": 1.0,
    "tau31": 1.0,
    "tau32": 1.0,
    "tau41": 1.0,
    "tau42": 1.0,
    "tau5": 1.0,
    "tau6": 1.0,
    "ofi_kappa": 1.0,
    "ofi_mindis": 150.0,
    "ofi_maxden": 600.0,
    "ball_filter_gain": 0.5,
    "ball_rest_speed": 30.0,
    "decision_period": 3.0,
    "role_hysteresis": 50.0,
    "rule_prune": 0.001,
    "selection_mode": 0.0,
    "wheel_speed_limit": 2000.0,
    "wheel_accel_limit": 200.0,
    "frame_period": 1.0 / 60.0,
    "pnn_sigma": 0.3,
    "pnn_lambda1": 1.0,
    "pnn_lambda2": 1.0,
}

# Default terms S/M/B over [0, 1]: centres 0, 0.5, 1; width 0.25; b = 2.
DEFAULT_MF_A = np.full((6, 3), 0.25)
DEFAULT_MF_B = np.full((6, 3), 2, dtype=np.int64)
DEFAULT_MF_C = np.tile(np.array([0.0, 0.5, 1.0]), (6, 1))


def quantize_q16(values: np.ndarray | float) -> np.ndarray:
    """Float -> Q16 ints: round half away from zero, saturate to int32 (NaN refused)."""
    x = np.asarray(values, dtype=np.float64)
    if np.isnan(x).any():
        raise TableError("NaN in a table value")
    mag = np.floor(np.abs(x) * 65536.0 + 0.5)
    raw = np.where(x < 0, -mag, mag)
    return np.clip(raw, -(2**31), 2**31 - 1).astype(np.int64)


def _params_array(params: Mapping[str, float] | Sequence[float] | np.ndarray | None) -> np.ndarray:
    if params is None or isinstance(params, Mapping):
        merged = {name: 0.0 for name in PARAM_NAMES} | DEFAULT_PARAMS
        for name, value in (params or {}).items():
            if name not in PARAM_INDEX:
                raise TableError(f"unknown parameter {name!r}")
            merged[name] = float(value)
        return quantize_q16(np.array([merged[n] for n in PARAM_NAMES]))
    arr = np.asarray(params, dtype=np.float64)
    if arr.shape != (g.PARAM_COUNT,):
        raise TableError(f"params must have {g.PARAM_COUNT} values, got shape {arr.shape}")
    return quantize_q16(arr)


def build_tables(
    consequents: np.ndarray | Sequence[int],
    *,
    mf_a: np.ndarray | None = None,
    mf_b: np.ndarray | None = None,
    mf_c: np.ndarray | None = None,
    params: Mapping[str, float] | Sequence[float] | np.ndarray | None = None,
    q_values: np.ndarray | None = None,
    n_joint_teammates: int = 0,
    pnn_samples: Sequence[np.ndarray] | None = None,
    pnn_class_counts: Sequence[int] | None = None,
    pnn_losses: Sequence[float] | None = None,
    pnn_max_per_class: int = g.PNN_MAX_PER_CLASS,
) -> bytes:
    """Table bytes from floats (quantised to Q16 by ``quantize_q16``).

    consequents: (729,) actions 1..6. mf_a, mf_c: (6, 3) floats, mf_b: (6, 3)
    ints (default terms when omitted). params: a mapping name -> float over
    DEFAULT_PARAMS (skill slots default 0) or all 77 floats. q_values:
    (729, 6^(1+n_joint_teammates)) floats or None (compact greedy form).
    pnn_samples: six (n_K, 24) arrays in [0, 1]; pnn_class_counts v_K (Eq 9);
    pnn_losses l_K (Eq 10). Raises TableError if the result would be refused.
    """
    cons = np.asarray(consequents)
    if cons.shape != (g.N_RULES,):
        raise TableError(f"consequents must have shape (729,), got {cons.shape}")
    if not (0 <= n_joint_teammates <= g.MAX_JOINT_TEAMMATES):
        raise TableError(f"n_joint_teammates must be 0..3, got {n_joint_teammates}")
    if not (0 <= pnn_max_per_class <= g.PNN_MAX_PER_CLASS):
        raise TableError(f"pnn_max_per_class must be 0..{g.PNN_MAX_PER_CLASS}")
    a = quantize_q16(DEFAULT_MF_A if mf_a is None else mf_a).reshape(-1)
    b = np.asarray(DEFAULT_MF_B if mf_b is None else mf_b, dtype=np.int64).reshape(-1)
    c = quantize_q16(DEFAULT_MF_C if mf_c is None else mf_c).reshape(-1)
    if not (a.shape == b.shape == c.shape == (g.N_MF,)):
        raise TableError("membership arrays must have shape (6, 3)")
    n_joint = 6 ** (1 + n_joint_teammates)
    flags = 0
    q_raw = None
    if q_values is not None:
        q = np.asarray(q_values, dtype=np.float64)
        if q.shape != (g.N_RULES, n_joint):
            raise TableError(f"q_values must have shape (729, {n_joint}), got {q.shape}")
        q_raw = quantize_q16(q)
        flags |= g.FLAG_Q
    samples = list(pnn_samples) if pnn_samples is not None else [np.zeros((0, 24))] * 6
    counts = list(pnn_class_counts) if pnn_class_counts is not None else [0] * 6
    losses = quantize_q16(np.asarray(pnn_losses if pnn_losses is not None else [1.0] * 6))
    if len(samples) != 6 or len(counts) != 6 or losses.shape != (6,):
        raise TableError("PNN samples, class counts and losses need one entry per action (6)")

    parts = [b""]  # header filled in below
    parts.append(b"".join(struct.pack("<iii", a[i], b[i], c[i]) for i in range(g.N_MF)))
    parts.append(struct.pack(f"<{g.PARAM_COUNT}i", *_params_array(params).tolist()))
    parts.append(bytes(np.clip(cons, 0, 255).astype(np.uint8)))
    if q_raw is not None:
        parts.append(q_raw.astype("<i4").tobytes())
    for k in range(6):
        s = quantize_q16(np.asarray(samples[k], dtype=np.float64).reshape(-1, g.PNN_DIM))
        if not (0 <= int(counts[k]) < 2**32):
            raise TableError(f"class count of class {k} out of range")
        parts.append(struct.pack("<Iii", int(counts[k]), int(losses[k]), s.shape[0]))
        parts.append(s.astype("<i4").tobytes())
    total = g.HEADER_SIZE + sum(len(p) for p in parts) + 4
    parts[0] = struct.pack(
        "<IHHBBHBBBBHHBBHII",
        g.MAGIC, g.VERSION, g.HEADER_SIZE, g.N_INPUTS, g.N_TERMS, g.N_RULES, g.N_ACTIONS,
        g.N_AGENTS, n_joint_teammates, g.PNN_DIM, pnn_max_per_class, g.PARAM_COUNT, 16, 30,
        0, flags, total,
    )  # fmt: skip
    body = b"".join(parts)
    data = body + struct.pack("<I", mirosot_crc32(body))
    code, _ = g.mirosot_tables_load(data)
    raise_for_code(code, data)
    return data


@dataclass
class Tables:
    """Parsed tables: raw Q16 integers and their float values."""

    n_joint_teammates: int
    pnn_max_per_class: int
    mf_a: np.ndarray  # (6, 3) float
    mf_b: np.ndarray  # (6, 3) int
    mf_c: np.ndarray  # (6, 3) float
    params_raw: np.ndarray  # (77,) int64 Q16
    consequents: np.ndarray  # (729,) uint8
    q_raw: np.ndarray | None  # (729, n_joint) int64 Q16
    pnn_samples_raw: list[np.ndarray]  # six (n_K, 24) int64 Q16
    pnn_class_counts: np.ndarray  # (6,) int64
    pnn_losses_raw: np.ndarray  # (6,) int64 Q16
    crc: int

    @property
    def params(self) -> dict[str, float]:
        return {n: float(v) / 65536.0 for n, v in zip(PARAM_NAMES, self.params_raw, strict=True)}

    @property
    def q_values(self) -> np.ndarray | None:
        return None if self.q_raw is None else self.q_raw / 65536.0

    @property
    def pnn_samples(self) -> list[np.ndarray]:
        return [s / 65536.0 for s in self.pnn_samples_raw]

    @property
    def pnn_losses(self) -> np.ndarray:
        return self.pnn_losses_raw / 65536.0


def read_tables(data: bytes) -> Tables:
    """Parse and validate table bytes (the loader's checks); TableError if refused."""
    code, v = g.mirosot_tables_load(bytes(data))
    raise_for_code(code, data)
    q_raw = None
    if v.q_offset:
        n = g.N_RULES * v.n_joint
        q_raw = np.frombuffer(v.data, "<i4", n, v.q_offset).astype(np.int64)
        q_raw = q_raw.reshape(g.N_RULES, v.n_joint)
    samples = [
        np.frombuffer(v.data, "<i4", v.pnn_n[k] * g.PNN_DIM, v.pnn_offset[k])
        .astype(np.int64)
        .reshape(v.pnn_n[k], g.PNN_DIM)
        for k in range(6)
    ]
    return Tables(
        n_joint_teammates=v.n_joint_teammates,
        pnn_max_per_class=v.pnn_max_per_class,
        mf_a=np.array(v.mf_a).reshape(6, 3) / 65536.0,
        mf_b=np.array(v.mf_b).reshape(6, 3),
        mf_c=np.array(v.mf_c).reshape(6, 3) / 65536.0,
        params_raw=np.array(v.params, dtype=np.int64),
        consequents=np.frombuffer(v.consequents, np.uint8).copy(),
        q_raw=q_raw,
        pnn_samples_raw=samples,
        pnn_class_counts=np.array(v.pnn_class_count, dtype=np.int64),
        pnn_losses_raw=np.array(v.pnn_loss, dtype=np.int64),
        crc=v.crc,
    )
