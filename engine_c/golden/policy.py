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


def mirosot_policy_decide(t: TablesView, s: list[int], posteriors: list[int]) -> int:
    qmax = t.params[PARAM_SELECTION_MODE] != 0
    fis = fis_fire(t, s, t.params[PARAM_RULE_PRUNE])
    weights = mirosot_policy_weights(posteriors, t.n_joint_teammates)
    if not mirosot_tables_has_q(t) or len(weights) * N_ACTIONS != t.n_joint:
        return fis_nearest_action(fis_defuzzify(fis, t.consequents))
    chosen = bytearray(t.consequents)
    q_rule_action = [0] * (N_RULES * N_ACTIONS)
    for j in range(N_RULES):
        if fis.alpha[j] == 0:
            continue
        q = mirosot_policy_rule_q(t, j, weights)
        q_rule_action[j * N_ACTIONS : (j + 1) * N_ACTIONS] = q
        chosen[j] = argmax6(q)
    if qmax:
        return fis_qmax_action(fis, q_rule_action)[0]
    return fis_nearest_action(fis_defuzzify(fis, bytes(chosen)))  # Eq 15, Eq 26
