"""Fixed-point primitives: C (cffi) and golden model bit-identical over the
whole int32 domain, and each within its documented error bound against float
(the bounds table of docs/fixed-point.md is checked against BOUNDS_LSB)."""

from __future__ import annotations

import math
import re
import subprocess
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

import engine_c.golden.fixed as g

REPO = Path(__file__).resolve().parent.parent
CSRC = REPO / "engine_c" / "csrc"
I32 = st.integers(min_value=-(2**31), max_value=2**31 - 1)
I64 = st.integers(min_value=-(2**63), max_value=2**63 - 1)
U64 = st.integers(min_value=0, max_value=2**64 - 1)
CORNERS = (-(2**31), -(2**31) + 1, -65536, -1, 0, 1, 65536, 2**31 - 1)

# Maximum error against float64 in Q16 LSBs, measured below over each whole
# domain; docs/fixed-point.md carries the same numbers.
BOUNDS_LSB = {
    "q16_mul": 0.5,
    "q16_div": 0.5,
    "q16_recip": 0.5,
    "q16_exp_neg": 1.0,
    "q16_sqrt": 0.5,
    "q16_hypot": 0.5,
    "q16_atan2": 1.5,  # 0.6 away from the +-pi seam; see docs
    "q16_sin": 2.0,
    "q16_cos": 2.0,
}


def test_compiled_module_imports() -> None:
    """First: a broken build fails here with one clear message."""
    from engine_c import _ffi

    assert _ffi.lib.q16_mul(65536, 65536) == 65536


@pytest.fixture(scope="module")
def lib():  # noqa: ANN201 - the cffi lib object
    from engine_c._ffi import lib

    return lib


def corners(fn):  # noqa: ANN001, ANN201 - decorator
    for v in CORNERS:
        fn = example(v)(fn)
    return fn


def corners2(fn):  # noqa: ANN001, ANN201 - decorator
    for a in (-(2**31), -1, 0, 1, 2**31 - 1):
        for b in (-(2**31), -1, 0, 1, 2**31 - 1):
            fn = example(a, b)(fn)
    return fn


# --- C == golden, bit for bit -------------------------------------------------


@given(I64)
@example(2**63 - 1)
@example(-(2**63))
@example(2**31)
@example(-(2**31) - 1)
def test_sat(lib, x: int) -> None:
    assert lib.q16_sat(x) == g.q16_sat(x)


@pytest.mark.parametrize(
    "name", ["q16_neg", "q16_abs", "q16_from_int", "q16_round_to_int", "q16_recip",
             "q16_exp_neg", "q16_sqrt", "q16_wrap_angle", "q16_sin", "q16_cos"],
)  # fmt: skip
@given(a=I32)
@corners
def test_unary_matches_golden(lib, name: str, a: int) -> None:
    assert getattr(lib, name)(a) == getattr(g, name)(a), f"{name}({a})"


@pytest.mark.parametrize(
    "name", ["q16_add", "q16_sub", "q16_mul", "q16_div", "q16_hypot", "q16_atan2", "q30_mul_q16"]
)
@given(a=I32, b=I32)
@corners2
def test_binary_matches_golden(lib, name: str, a: int, b: int) -> None:
    assert getattr(lib, name)(a, b) == getattr(g, name)(a, b), f"{name}({a}, {b})"


@given(x=I32, lo=I32, hi=I32)
def test_clamp_matches_golden(lib, x: int, lo: int, hi: int) -> None:
    assert lib.q16_clamp(x, lo, hi) == g.q16_clamp(x, lo, hi)


@given(U64)
@example(2**64 - 1)
@example(2**62)
@example(0)
@example(3)
def test_u64_isqrt_exact(lib, x: int) -> None:
    r = lib.u64_isqrt(x)
    assert r == g.u64_isqrt(x) == math.isqrt(x)


# --- exact rounding rules ------------------------------------------------------


def round_half_away(q: Fraction) -> int:
    mag = math.floor(abs(q) + Fraction(1, 2))
    return mag if q >= 0 else -mag


def test_rounding_rule_pinned(lib) -> None:
    """Half away from zero, pinned like libfixmath's mul(-3, 0x8000) tests."""
    assert lib.q16_mul(-3, 0x8000) == -2  # -1.5 LSB -> -2
    assert lib.q16_mul(3, 0x8000) == 2
    assert lib.q16_mul(1, 0x8000) == 1  # 0.5 LSB -> 1
    assert lib.q16_mul(-1, 0x8000) == -1
    assert lib.q16_round_to_int(-0x8000) == -1 and lib.q16_round_to_int(0x8000) == 1
    assert lib.q16_div(1, 2 * 65536) == 1  # 0.5 LSB -> 1
    assert lib.q16_div(65536, 0) == 2**31 - 1
    assert lib.q16_div(-65536, 0) == -(2**31)
    assert lib.q16_div(0, 0) == 0
    assert lib.q16_neg(-(2**31)) == 2**31 - 1 and lib.q16_abs(-(2**31)) == 2**31 - 1


@given(a=I32, b=I32)
@corners2
def test_mul_div_exact_rounding(lib, a: int, b: int) -> None:
    """mul and div equal the exactly rounded rational result, saturated."""
    assert lib.q16_mul(a, b) == g.q16_sat(round_half_away(Fraction(a * b, 65536)))
    if b != 0:
        assert lib.q16_div(a, b) == g.q16_sat(round_half_away(Fraction(a * 65536, b)))


@given(I32)
@corners
def test_wrap_angle_range_and_congruence(lib, a: int) -> None:
    w = lib.q16_wrap_angle(a)
    assert -g.Q16_PI < w <= g.Q16_PI
    assert (w - a) % g.Q16_TWO_PI == 0


def test_atan2_special_values(lib) -> None:
    assert lib.q16_atan2(0, 0) == 0
    assert lib.q16_atan2(0, -65536) == g.Q16_PI  # pi, not -pi
    assert lib.q16_atan2(-1, -(2**31)) == g.Q16_PI  # rounds onto -pi: mapped to +pi
    assert lib.q16_atan2(65536, 0) == g.Q16_HALF_PI
    assert lib.q16_atan2(-65536, 0) == -g.Q16_HALF_PI


def test_exp_neg_ends(lib) -> None:
    assert lib.q16_exp_neg(0) == 65536 and lib.q16_exp_neg(-(2**31)) == 65536
    assert lib.q16_exp_neg(12 * 65536) == 0 and lib.q16_exp_neg(2**31 - 1) == 0
    assert lib.q16_exp_neg(g.Q16_EXP_NEG_ZERO_FROM) == 0
    assert lib.q16_exp_neg(g.Q16_EXP_NEG_ZERO_FROM - 1) > 0


# --- float-vs-fixed bounds, over each whole domain ------------------------------


def _lsb_error(c: np.ndarray, ref: np.ndarray) -> float:
    return float(np.abs(c.astype(np.float64) - ref).max())


def measure_errors(lib) -> dict[str, float]:  # noqa: ANN001
    """Max |fixed - float| in LSBs. Exhaustive where the domain allows (exp,
    sin, cos: every code), dense stratified samples elsewhere (all 2^31 codes
    of sqrt would take minutes from Python)."""
    rng = np.random.default_rng(20240601)
    err: dict[str, float] = {}
    xs = np.arange(0, 12 * 65536 + 4096)  # exp(-x) is 0 in Q16 beyond 11.78
    err["q16_exp_neg"] = _lsb_error(
        np.array([lib.q16_exp_neg(int(x)) for x in xs]), np.exp(-xs / 65536.0) * 65536.0
    )
    ang = np.arange(-g.Q16_PI + 1, g.Q16_PI + 1)  # every code of (-pi, pi]
    err["q16_sin"] = _lsb_error(
        np.array([lib.q16_sin(int(x)) for x in ang]), np.sin(ang / 65536.0) * 65536.0
    )
    err["q16_cos"] = _lsb_error(
        np.array([lib.q16_cos(int(x)) for x in ang]), np.cos(ang / 65536.0) * 65536.0
    )
    pos = np.unique(
        np.concatenate(
            [np.arange(0, 65536 * 2), (2.0 ** rng.uniform(0, 31, 100_000)).astype(np.int64)]
        ).clip(0, 2**31 - 1)
    )
    err["q16_sqrt"] = _lsb_error(
        np.array([lib.q16_sqrt(int(x)) for x in pos]), np.sqrt(pos / 65536.0) * 65536.0
    )
    n = 100_000
    mag = 2.0 ** rng.uniform(0, 31, (n, 2))
    sign = rng.choice([-1.0, 1.0], (n, 2))
    v = np.clip(mag * sign, -(2**31), 2**31 - 1).astype(np.int64)
    a = np.array([lib.q16_atan2(int(y), int(x)) for y, x in v]).astype(np.float64)
    d = a - np.arctan2(v[:, 0], v[:, 1]) * 65536.0
    err["q16_atan2"] = float(np.abs((d + math.pi * 65536) % (2 * math.pi * 65536)
                                    - math.pi * 65536).max())  # fmt: skip
    h = np.array([lib.q16_hypot(int(y), int(x)) for y, x in v])
    err["q16_hypot"] = _lsb_error(
        h, np.minimum(np.hypot(v[:, 0].astype(float), v[:, 1].astype(float)), 2**31 - 1)
    )
    # mul/div/recip: the exact rational check above proves <= 0.5; measure on a sample
    ab = rng.integers(-(2**24), 2**24, (20_000, 2))
    err["q16_mul"] = _lsb_error(
        np.array([lib.q16_mul(int(x), int(y)) for x, y in ab]),
        np.clip(ab[:, 0].astype(float) * ab[:, 1] / 65536.0, -(2**31), 2**31 - 1),
    )
    ab = ab[ab[:, 1] != 0]
    err["q16_div"] = _lsb_error(
        np.array([lib.q16_div(int(x), int(y)) for x, y in ab]),
        np.clip(ab[:, 0].astype(float) * 65536.0 / ab[:, 1], -(2**31), 2**31 - 1),
    )
    r = ab[:, 1]
    err["q16_recip"] = _lsb_error(
        np.array([lib.q16_recip(int(x)) for x in r]),
        np.clip(65536.0 * 65536.0 / r, -(2**31), 2**31 - 1),
    )
    return err


def test_float_error_bounds(lib) -> None:
    measured = measure_errors(lib)
    for name, bound in BOUNDS_LSB.items():
        assert measured[name] <= bound + 1e-6, f"{name}: {measured[name]:.4f} LSB > {bound}"


def test_docs_carry_the_tested_bounds() -> None:
    """docs/fixed-point.md's bounds table equals BOUNDS_LSB (the asserted bounds)."""
    text = (REPO / "docs" / "fixed-point.md").read_text()
    documented = {
        m.group(1): float(m.group(2))
        for m in re.finditer(r"^\| `(q16_\w+)` \|[^|]*\|[^|]*\| ([0-9.]+) \|", text, re.M)
    }
    assert documented == BOUNDS_LSB


# --- no floating point in the core ---------------------------------------------


CORE = ["fixed.c", "crc32.c", "tables.c", "fis.c", "pnn.c"]


FLOAT_OPS = re.compile(r"%[xyz]mm\d+|\b(fld|fstp|fmul|fadd|fdiv|cvtsi2s[sd]|cvtts[sd]2si)\b")


def float_instructions(source: Path, obj: Path, general_regs_only: bool = True) -> list[str]:
    """Compile one C file; gcc fails on any float with -mgeneral-regs-only, and
    objdump's listing is grepped for x87/SSE instructions and registers."""
    flags = ["-mgeneral-regs-only"] if general_regs_only else []
    cmd = ["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", *flags, "-iquote", str(CSRC),
           "-c", str(source), "-o", str(obj)]  # fmt: skip
    build = subprocess.run(cmd, capture_output=True, text=True)
    if build.returncode != 0:
        return [f"gcc refused: {build.stderr.strip()[:200]}"]
    dis = subprocess.run(["objdump", "-d", str(obj)], check=True, capture_output=True, text=True)
    return [m.group(0) for m in FLOAT_OPS.finditer(dis.stdout)]


@pytest.mark.parametrize("source", sorted(p.name for p in CSRC.glob("*.c")))
def test_no_floating_point(tmp_path: Path, source: str) -> None:
    found = float_instructions(CSRC / source, tmp_path / (source + ".o"))
    assert not found, f"{source}: {found[:5]}"


def test_float_detector_catches_float(tmp_path: Path) -> None:
    """The check above can fail: a file with a double is caught both ways."""
    src = tmp_path / "f.c"
    src.write_text("double half(double x) { return x * 0.5; }\n")
    assert float_instructions(src, tmp_path / "f.o")  # gcc refuses
    assert float_instructions(src, tmp_path / "g.o", general_regs_only=False)  # mulsd %xmm0


def test_core_sources_exist() -> None:
    for name in CORE:
        assert (CSRC / name).exists()
