"""Golden model of csrc/tables.c: the validating loader and the accessors."""

from __future__ import annotations

from dataclasses import dataclass, field

from engine_c.golden.crc32 import mirosot_crc32

MAGIC = 0x544F534D  # b"MSOT" little-endian
VERSION = 1
HEADER_SIZE = 32
N_INPUTS = 6
N_TERMS = 3
N_MF = 18
N_RULES = 729
N_ACTIONS = 6
N_AGENTS = 4
MAX_JOINT_TEAMMATES = 3
PNN_DIM = 24
PNN_MAX_PER_CLASS = 64
MF_B_MAX = 4
PNN_LOSS_MAX = 1 << 26
PNN_CLASS_COUNT_MAX = 1 << 24
FLAG_Q = 1
PARAM_COUNT = 77
N_RANGED_PARAMS = 29
N_SKILL_PARAMS = 48
PARAM_SKILL0 = 29

OFF_MF = 32
MF_RECORD = 12
OFF_PARAMS = OFF_MF + N_MF * MF_RECORD
OFF_CONSEQUENTS = OFF_PARAMS + 4 * PARAM_COUNT
OFF_Q = OFF_CONSEQUENTS + N_RULES
PNN_CLASS_HEADER = 12
MAX_TOTAL_LENGTH = 8 * 1024 * 1024

OK = 0
ERR_NULL = -1
ERR_TRUNCATED = -2
ERR_MAGIC = -3
ERR_VERSION = -4
ERR_SIZES = -5
ERR_QFORMAT = -6
ERR_FLAGS = -7
ERR_TRAILING = -8
ERR_CRC = -9
ERR_MEMBERSHIP = -10
ERR_PARAM = -11
ERR_CONSEQUENT = -12
ERR_PNN = -13
ERR_TOO_LARGE = -14
ERR_SKILL = -15

# Same numbers as PARAM_LO / PARAM_HI / PARAM_INTEGER of tables.c.
_L16 = 1 << 30  # 16384 mm
_T = 1 << 26  # 1024.0
PARAM_LO = [1] * 6 + [1] * 8 + [1, 1, 1] + [1, 0] + [65536, 0, 0, 0] + [1, 1, 1] + [1024, 0, 0]
PARAM_HI = (
    [_L16] * 6 + [_T] * 8 + [_T, _L16, _L16] + [65536, _L16]
    + [65536000, _L16, 65535, 65536] + [655360000, 655360000, 65536] + [_T, _T, _T]
)  # fmt: skip
PARAM_INTEGER = [0] * 19 + [1, 0, 0, 1] + [0] * 6

# Same numbers as SKILL_LO / SKILL_HI of tables.c: each skill slot is 0 (the skill's
# default) or within [lo, hi] (raw Q16); a reserved slot (41..47) has lo > hi: only 0.
_MM = 65536
_SPEED = 10000 * _MM  # mm/s: the wheel speed limit's own maximum
SKILL_LO = [1] * 32 + [_MM, 1, _MM, 1, 1, _MM] + [1] * 10
SKILL_HI = [
    1000 * _MM, 100 * _MM, 100 * _MM, 100 * _MM, 500 * _MM,  # posture_w .. arrive
    100 * _MM, 1000 * _MM, 500 * _MM, _SPEED, _SPEED,  # k_heading .. shoot_speed
    200 * _MM, _SPEED, 2000 * _MM, 2000 * _MM, 1000 * _MM,  # post_margin .. pass_lead
    _SPEED, _SPEED, 10 * _MM, _SPEED, 2000 * _MM,  # pass_speed .. clear_reach
    65536, _SPEED, 1000 * _MM, 1000 * _MM, 1000 * _MM,  # mark_fraction .. arc_radius
    _SPEED, 900 * _MM, _SPEED, _SPEED, 1000 * _MM,  # keeper_speed .. kick_gap
    2000 * _MM, _SPEED, 10000 * _MM, 1000 * _MM, 10000 * _MM,  # kick_through .. recover_frames
    _SPEED, 1000 * _MM, 30000 * _MM, 102944, 100 * _MM,  # recover_speed .. keeper_k_rho
    1000 * _MM, 0, 0, 0, 0, 0, 0, 0,  # clear_margin, reserved
]  # fmt: skip


@dataclass
class TablesView:
    """The fields of mirosot_tables_t."""

    data: bytes = b""
    length: int = 0
    n_joint_teammates: int = 0
    n_joint: int = 0
    pnn_max_per_class: int = 0
    flags: int = 0
    mf_a: list[int] = field(default_factory=lambda: [0] * N_MF)
    mf_b: list[int] = field(default_factory=lambda: [0] * N_MF)
    mf_c: list[int] = field(default_factory=lambda: [0] * N_MF)
    params: list[int] = field(default_factory=lambda: [0] * PARAM_COUNT)
    consequents: bytes = b""
    q_offset: int = 0
    pnn_class_count: list[int] = field(default_factory=lambda: [0] * N_ACTIONS)
    pnn_loss: list[int] = field(default_factory=lambda: [0] * N_ACTIONS)
    pnn_n: list[int] = field(default_factory=lambda: [0] * N_ACTIONS)
    pnn_offset: list[int] = field(default_factory=lambda: [0] * N_ACTIONS)
    crc: int = 0


def mirosot_rd_u16le(b: bytes, off: int) -> int:
    return b[off] | (b[off + 1] << 8)


def mirosot_rd_u32le(b: bytes, off: int) -> int:
    return b[off] | (b[off + 1] << 8) | (b[off + 2] << 16) | (b[off + 3] << 24)


def mirosot_rd_i32le(b: bytes, off: int) -> int:
    u = mirosot_rd_u32le(b, off)
    return u - (1 << 32) if u >= 1 << 31 else u  # two's complement narrowing, as C's int32_t


def _check_header(b: bytes) -> int:
    if mirosot_rd_u32le(b, 0) != MAGIC:
        return ERR_MAGIC
    if mirosot_rd_u16le(b, 4) != VERSION:
        return ERR_VERSION
    if (
        mirosot_rd_u16le(b, 6) != HEADER_SIZE
        or b[8] != N_INPUTS
        or b[9] != N_TERMS
        or mirosot_rd_u16le(b, 10) != N_RULES
        or b[12] != N_ACTIONS
        or b[13] != N_AGENTS
        or b[14] > MAX_JOINT_TEAMMATES
        or b[15] != PNN_DIM
        or mirosot_rd_u16le(b, 16) > PNN_MAX_PER_CLASS
        or mirosot_rd_u16le(b, 18) != PARAM_COUNT
    ):
        return ERR_SIZES
    if b[20] != 16 or b[21] != 30:
        return ERR_QFORMAT
    if mirosot_rd_u16le(b, 22) != 0 or (mirosot_rd_u32le(b, 24) & ~FLAG_Q) != 0:
        return ERR_FLAGS
    return OK


def _check_params(t: TablesView) -> int:
    for i in range(N_RANGED_PARAMS):
        v = t.params[i]
        if v < PARAM_LO[i] or v > PARAM_HI[i] or (PARAM_INTEGER[i] and (v & 0xFFFF) != 0):
            return ERR_PARAM
    return OK


def mirosot_tables_check_skills(slots: list[int]) -> int:
    """The first skill slot outside its range, or -1 (tables.c)."""
    for i in range(N_SKILL_PARAMS):
        v = slots[i]
        if v != 0 and (v < SKILL_LO[i] or v > SKILL_HI[i]):
            return i
    return -1


def mirosot_tables_load(b: bytes | None) -> tuple[int, TablesView]:
    """Returns (code, view); on an error the view is all zeros, as in C."""
    if b is None:
        return ERR_NULL, TablesView()
    if len(b) < HEADER_SIZE:
        return ERR_TRUNCATED, TablesView()
    code = _check_header(b)
    if code != OK:
        return code, TablesView()
    total = mirosot_rd_u32le(b, 28)
    if total > MAX_TOTAL_LENGTH:
        return ERR_TOO_LARGE, TablesView()
    if len(b) < total:
        return ERR_TRUNCATED, TablesView()
    if len(b) > total:
        return ERR_TRAILING, TablesView()
    if total < OFF_Q + 6 * PNN_CLASS_HEADER + 4:
        return ERR_SIZES, TablesView()
    body = total - 4
    if mirosot_crc32(b[:body]) != mirosot_rd_u32le(b, body):
        return ERR_CRC, TablesView()

    t = TablesView(data=b, length=total, crc=mirosot_rd_u32le(b, body))
    t.flags = mirosot_rd_u32le(b, 24)
    t.n_joint_teammates = b[14]
    t.n_joint = 6 ** (1 + t.n_joint_teammates)
    t.pnn_max_per_class = mirosot_rd_u16le(b, 16)
    off = OFF_Q
    if t.flags & FLAG_Q:
        t.q_offset = off
        off += N_RULES * t.n_joint * 4
    for k in range(N_ACTIONS):
        if off + PNN_CLASS_HEADER > body:
            return ERR_SIZES, TablesView()
        n_k = mirosot_rd_u32le(b, off + 8)
        if n_k > t.pnn_max_per_class:
            return ERR_PNN, TablesView()
        t.pnn_class_count[k] = mirosot_rd_u32le(b, off)
        t.pnn_loss[k] = mirosot_rd_i32le(b, off + 4)
        t.pnn_n[k] = n_k
        t.pnn_offset[k] = off + PNN_CLASS_HEADER
        off += PNN_CLASS_HEADER + n_k * PNN_DIM * 4
    if off != body:
        return ERR_SIZES, TablesView()

    for i in range(N_MF):
        p = OFF_MF + i * MF_RECORD
        t.mf_a[i] = mirosot_rd_i32le(b, p)
        t.mf_b[i] = mirosot_rd_i32le(b, p + 4)
        t.mf_c[i] = mirosot_rd_i32le(b, p + 8)
        if t.mf_a[i] <= 0 or t.mf_b[i] < 1 or t.mf_b[i] > MF_B_MAX:
            return ERR_MEMBERSHIP, TablesView()
    t.params = [mirosot_rd_i32le(b, OFF_PARAMS + 4 * i) for i in range(PARAM_COUNT)]
    if _check_params(t) != OK:
        return ERR_PARAM, TablesView()
    if mirosot_tables_check_skills(t.params[PARAM_SKILL0:]) >= 0:
        return ERR_SKILL, TablesView()
    t.consequents = bytes(b[OFF_CONSEQUENTS : OFF_CONSEQUENTS + N_RULES])
    if any(c < 1 or c > N_ACTIONS for c in t.consequents):
        return ERR_CONSEQUENT, TablesView()
    for k in range(N_ACTIONS):
        if (
            t.pnn_class_count[k] > PNN_CLASS_COUNT_MAX
            or t.pnn_loss[k] < 0
            or t.pnn_loss[k] > PNN_LOSS_MAX
        ):
            return ERR_PNN, TablesView()
    return OK, t


def mirosot_tables_param(t: TablesView, index: int) -> int:
    return t.params[index] if 0 <= index < PARAM_COUNT else 0


def mirosot_tables_consequent(t: TablesView, rule: int) -> int:
    return t.consequents[rule] if t.consequents and 0 <= rule < N_RULES else 0


def mirosot_tables_has_q(t: TablesView) -> int:
    return int(t.q_offset != 0)


def mirosot_tables_q(t: TablesView, rule: int, joint: int) -> int:
    if t.q_offset == 0 or not (0 <= rule < N_RULES) or not (0 <= joint < t.n_joint):
        return 0
    return mirosot_rd_i32le(t.data, t.q_offset + 4 * (rule * t.n_joint + joint))


def mirosot_tables_sample(t: TablesView, cls: int, idx: int, comp: int) -> int:
    if not t.data or not (0 <= cls < N_ACTIONS) or not (0 <= idx < t.pnn_n[cls]):
        return 0
    if not (0 <= comp < PNN_DIM):
        return 0
    return mirosot_rd_i32le(t.data, t.pnn_offset[cls] + 4 * (idx * PNN_DIM + comp))


def mirosot_tables_sample_row(t: TablesView, cls: int, idx: int) -> list[int]:
    """All PNN_DIM components of one stored sample; zeros when out of range."""
    if not t.data or not (0 <= cls < N_ACTIONS) or not (0 <= idx < t.pnn_n[cls]):
        return [0] * PNN_DIM
    start = t.pnn_offset[cls] + 4 * idx * PNN_DIM
    return [int.from_bytes(t.data[start + 4 * i : start + 4 * i + 4], "little", signed=True)
            for i in range(PNN_DIM)]  # fmt: skip
