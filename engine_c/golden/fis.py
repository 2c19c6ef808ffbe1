"""Golden model of csrc/fis.c: bell memberships, rule strengths, Eq 15, 16, 26, q-max."""

from __future__ import annotations

from dataclasses import dataclass, field

from engine_c.golden.fixed import Q16_HALF, Q16_ONE, Q30_ONE, q16_clamp, q16_from_int, q16_sat
from engine_c.golden.tables import N_ACTIONS, N_INPUTS, N_RULES, N_TERMS, TablesView

BELL_U_CAP = 1 << 24
BELL_P_CAP = 1 << 38


@dataclass
class FisResult:
    """The fields of fis_result_t."""

    mu: list[int] = field(default_factory=lambda: [0] * 18)
    alpha: list[int] = field(default_factory=lambda: [0] * N_RULES)
    alpha_bar: list[int] = field(default_factory=lambda: [0] * N_RULES)
    sum: int = 0
    winner: int = 0
    fallback: int = 0


def fis_bell(x: int, a: int, b: int, c: int) -> int:
    if a <= 0 or b < 1:
        return 0
    d = abs(x - c)
    u = min((d * Q16_ONE + a // 2) // a, BELL_U_CAP)  # non-negative: // equals C's /
    p = u
    for _ in range(1, 2 * b):
        p = min((p * u + Q16_HALF) >> 16, BELL_P_CAP)
    den = Q16_ONE + p
    return ((1 << 32) + den // 2) // den


def fis_memberships(t: TablesView, s: list[int]) -> list[int]:
    return [
        fis_bell(s[i], t.mf_a[i * 3 + k], t.mf_b[i * 3 + k], t.mf_c[i * 3 + k])
        for i in range(N_INPUTS)
        for k in range(N_TERMS)
    ]


def _triple_q30(m1: int, m2: int, m3: int) -> int:
    return (m1 * m2 * m3 + (1 << 17)) >> 18


def fis_rule_strengths(mu: list[int]) -> list[int]:
    left = [0] * 27
    right = [0] * 27
    for t1 in range(3):
        for t2 in range(3):
            for t3 in range(3):
                j = t1 * 9 + t2 * 3 + t3
                left[j] = _triple_q30(mu[t1], mu[3 + t2], mu[6 + t3])
                right[j] = _triple_q30(mu[9 + t1], mu[12 + t2], mu[15 + t3])
    return [(lv * rv + (1 << 29)) >> 30 for lv in left for rv in right]


def fis_winner_rule(mu: list[int]) -> int:
    rule = 0
    for i in range(N_INPUTS):
        best = 0
        for k in range(1, N_TERMS):
            if mu[i * 3 + k] > mu[i * 3 + best]:
                best = k
        rule = rule * 3 + best
    return rule


def fis_fire(t: TablesView, s: list[int], threshold_q16: int) -> FisResult:
    r = FisResult()
    r.mu = fis_memberships(t, s)
    alpha = fis_rule_strengths(r.mu)
    r.winner = fis_winner_rule(r.mu)
    threshold = threshold_q16 * (1 << 14)
    alpha = [0 if a < threshold else a for a in alpha]
    total = sum(alpha)
    if total == 0:
        r.alpha = [0] * N_RULES
        r.alpha_bar = [0] * N_RULES
        r.alpha[r.winner] = Q30_ONE
        r.alpha_bar[r.winner] = Q30_ONE
        r.sum = Q30_ONE
        r.fallback = 1
        return r
    r.alpha = alpha
    r.sum = total
    inv = (1 << 62) // total
    r.alpha_bar = [(a * inv + (1 << 31)) >> 32 for a in alpha]  # uint64 in C, no wrap: < 2^63
    return r


def _weighted_action(alpha: list[int], total: int, consequents: bytes) -> int:
    num = sum(a * c for a, c in zip(alpha, consequents, strict=True))
    return (num * Q16_ONE + total // 2) // total


def fis_defuzzify(r: FisResult, consequents: bytes) -> int:
    if r.sum <= 0:
        return q16_from_int(consequents[r.winner])
    return _weighted_action(r.alpha, r.sum, consequents)  # Eq 15


def fis_nearest_action(a_bar_q16: int) -> int:
    a = q16_clamp(a_bar_q16, Q16_ONE, 6 * Q16_ONE)
    k = a >> 16
    if (a & 0xFFFF) > Q16_HALF:
        k += 1  # Eq 26, exact tie to the lower action
    return min(k, N_ACTIONS)


def _q46_to_q16(v: int) -> int:
    half = 1 << 29
    return q16_sat((v + half) >> 30 if v >= 0 else -((-v + half) >> 30))


def fis_q_value(r: FisResult, q_rule: list[int]) -> int:
    return _q46_to_q16(sum(a * q for a, q in zip(r.alpha_bar, q_rule, strict=True)))  # Eq 16


def fis_qmax_action(r: FisResult, q_rule_action: list[int]) -> tuple[int, int]:
    """Returns (action, q): C returns the action and writes q through q_out."""
    acc = [0] * N_ACTIONS
    for j, w in enumerate(r.alpha_bar):
        if w:
            for k in range(N_ACTIONS):
                acc[k] += w * q_rule_action[j * N_ACTIONS + k]
    best = 0
    for k in range(1, N_ACTIONS):
        if acc[k] > acc[best]:
            best = k
    return best + 1, _q46_to_q16(acc[best])


def fis_infer_full(t: TablesView, s: list[int]) -> int:
    mu = fis_memberships(t, s)
    alpha = fis_rule_strengths(mu)
    total = sum(alpha)
    if total == 0:
        return q16_from_int(t.consequents[fis_winner_rule(mu)])
    return _weighted_action(alpha, total, t.consequents)  # Eq 15


def fis_batch(
    t: TablesView, s: list[list[int]], threshold_q16: int
) -> tuple[list[list[int]], list[int]]:
    """Returns (alpha_bar per state, a_bar per state)."""
    bars, abars = [], []
    for state in s:
        r = fis_fire(t, state, threshold_q16)
        bars.append(r.alpha_bar)
        abars.append(fis_defuzzify(r, t.consequents))
    return bars, abars
