"""Golden model of csrc/policy.{h,c}: Eq 12-13 marginalisation, per-rule choice, selection."""

from __future__ import annotations

from engine_c.golden.fis import (
    fis_defuzzify,
    fis_fire,
    fis_nearest_action,
    fis_qmax_action,
)
from engine_c.golden.fixed import Q16_ONE, q16_mul, q16_sat
from engine_c.golden.tables import (
    MAX_JOINT_TEAMMATES,
    N_ACTIONS,
    N_RULES,
    TablesView,
    mirosot_tables_has_q,
)

PARAM_RULE_PRUNE = 21
PARAM_SELECTION_MODE = 22


def round_q32(acc: int) -> int:
    half = 1 << 15
    return q16_sat((acc + half) >> 16 if acc >= 0 else -((-acc + half) >> 16))  # abs form: C >>


def mirosot_policy_weights(posteriors: list[int], m: int) -> list[int]:
    """W over the 6^m teammate joint actions, teammate 1 most significant."""
    m = min(max(m, 0), MAX_JOINT_TEAMMATES)
    w = [Q16_ONE]
    for i in range(m):
        row = posteriors[i * N_ACTIONS : (i + 1) * N_ACTIONS]
        w = [q16_mul(wk, row[a]) for wk in w for a in range(N_ACTIONS)]
    return w


def mirosot_policy_rule_q(t: TablesView, rule: int, weights: list[int]) -> list[int]:
    """Eq 13 for one rule: the marginal q of each own action."""
    n = len(weights)
    base = t.q_offset + 4 * rule * t.n_joint
    data = t.data
    out = []
    for a in range(N_ACTIONS):
        p = base + 4 * a * n
        acc = 0
        for k in range(n):
            u = int.from_bytes(data[p + 4 * k : p + 4 * k + 4], "little", signed=True)  # rd_i32
            acc += weights[k] * u
        out.append(round_q32(acc))
    return out


def argmax6(q: list[int]) -> int:
    best = 0
    for a in range(1, N_ACTIONS):
        if q[a] > q[best]:
            best = a
    return best + 1


def action_of_numerator(num: int, total: int) -> int:
    """Eq 15 from raw strengths (as fis_defuzzify) then Eq 26."""
    return fis_nearest_action((num * Q16_ONE + total // 2) // total)  # non-negative: // is C's /


def mirosot_policy_decide(t: TablesView, s: list[int], posteriors: list[int],
                          stats: dict[str, int] | None = None) -> int:
    """The player's action; `stats` (optional) receives n_fired and n_evaluated."""
    qmax = t.params[PARAM_SELECTION_MODE] != 0
    fis = fis_fire(t, s, t.params[PARAM_RULE_PRUNE])
    weights = mirosot_policy_weights(posteriors, t.n_joint_teammates)
    if not mirosot_tables_has_q(t) or len(weights) * N_ACTIONS != t.n_joint:
        return fis_nearest_action(fis_defuzzify(fis, t.consequents))
    chosen = bytearray(t.consequents)
    q_rule_action = [0] * (N_RULES * N_ACTIONS)
    fired = [j for j in range(N_RULES) if fis.alpha[j] != 0]
    evaluated = 0

    def marginalise(j: int) -> None:
        nonlocal evaluated
        q = mirosot_policy_rule_q(t, j, weights)
        q_rule_action[j * N_ACTIONS : (j + 1) * N_ACTIONS] = q
        chosen[j] = argmax6(q)
        evaluated += 1

    def report(action: int) -> int:
        if stats is not None:
            stats.update(n_fired=len(fired), n_evaluated=evaluated)
        return action

    if qmax or fis.sum <= 0:
        for j in fired:
            marginalise(j)
        if qmax:
            return report(fis_qmax_action(fis, q_rule_action)[0])
        return report(fis_nearest_action(fis_defuzzify(fis, bytes(chosen))))  # Eq 15, Eq 26
    rest = sum(fis.alpha[j] for j in fired)
    known = 0
    for j in sorted(fired, key=lambda r: (-fis.alpha[r], r)):  # strongest first
        # exact early exit: the rules left move the numerator within [known + R, known + 6R]
        lo = action_of_numerator(known + rest, fis.sum)
        if lo == action_of_numerator(known + N_ACTIONS * rest, fis.sum):
            return report(lo)
        marginalise(j)
        known += fis.alpha[j] * chosen[j]
        rest -= fis.alpha[j]
    return report(action_of_numerator(known, fis.sum))  # Eq 15, Eq 26
