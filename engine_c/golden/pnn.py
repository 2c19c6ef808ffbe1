"""Golden model of csrc/pnn.c: PNN pattern layer, class densities, priors, posteriors.

The pattern layer is relative to the nearest sample of a contributing class (h_K l_K > 0):
g = exp(-(d2 - d2_min) / 2 sigma^2) in Q30; the common factor cancels in Eq 8.
"""

from __future__ import annotations

from engine_c.golden.fixed import Q16_ONE, q16_clamp
from engine_c.golden.tables import (
    N_ACTIONS,
    N_AGENTS,
    N_INPUTS,
    PNN_DIM,
    PNN_LOSS_MAX,
    TablesView,
    mirosot_tables_sample_row,
)

PARAM_PNN_SIGMA = 26
SIGMA_CAP = 1 << 26
NORM_BITS = 46
Q30_ONE = 1 << 30
EXP_ZERO_WHOLE = 22
# round(exp(-i) * 2^30), i = 0..21, and round(exp(-j/16) * 2^30), j = 0..15 (as pnn.c)
EXP_INT_Q30 = [1073741824, 395007542, 145315154, 53458458, 19666268, 7234816, 2661540,
               979126, 360200, 132510, 48748, 17933, 6597, 2427, 893, 328, 121, 44, 16, 6,
               2, 1]  # fmt: skip
EXP_SIXTEENTH_Q30 = [1073741824, 1008687096, 947573834, 890163238, 836230973, 785566300,
                     737971244, 693259826, 651257337, 611799650, 574732583, 539911296,
                     507199724, 476470046, 447602185, 420483340]  # fmt: skip


def pnn_joint_state(s_all: list[int], agent: int) -> list[int]:
    self_ = min(max(agent, 0), N_AGENTS - 1)
    joint = list(s_all[self_ * N_INPUTS : (self_ + 1) * N_INPUTS])
    for p in range(N_AGENTS):
        if p != self_:
            joint.extend(s_all[p * N_INPUTS : (p + 1) * N_INPUTS])
    return joint


def _unit(v: int) -> int:
    return q16_clamp(v, 0, Q16_ONE)


def pnn_sq_distance(s: list[int], w: list[int], dim: int) -> int:
    n = min(max(dim, 0), PNN_DIM)
    return sum((_unit(s[i]) - _unit(w[i])) ** 2 for i in range(n))


def _mul_q30(x: int, y: int) -> int:
    return (x * y + (1 << 29)) >> 30  # non-negative: >> equals C's shift


def pnn_exp_neg_q30(x_q24: int) -> int:
    if x_q24 <= 0:
        return Q30_ONE
    whole = x_q24 >> 24
    if whole >= EXP_ZERO_WHOLE:
        return 0
    j = (x_q24 >> 20) & 15
    r = (x_q24 & 0xFFFFF) << 6
    # Taylor series of exp(-r) to r^5, Horner; non-negative terms: // equals C's /
    e = Q30_ONE - (r + 2) // 5
    e = Q30_ONE - (_mul_q30(r, e) + 2) // 4
    e = Q30_ONE - (_mul_q30(r, e) + 1) // 3
    e = Q30_ONE - (_mul_q30(r, e) + 1) // 2
    e = Q30_ONE - _mul_q30(r, e)
    return _mul_q30(EXP_INT_Q30[whole], _mul_q30(EXP_SIXTEENTH_Q30[j], e))


def pnn_pattern(d2: int, d2_min: int, sigma: int) -> int:
    sig = min(max(sigma, 1), SIGMA_CAP)
    den = 2 * sig * sig
    rel = d2 - d2_min
    if rel <= 0:
        return Q30_ONE
    if rel >= EXP_ZERO_WHOLE * den:
        return 0  # x >= 22: the result is 0 (as pnn.c, which skips the division)
    rel = min(rel, 1 << 37)
    return pnn_exp_neg_q30((rel * (1 << 24) + den // 2) // den)  # Eq 4; non-negative //


def _prior_loss(t: TablesView, k: int) -> int:
    return t.pnn_class_count[k] * q16_clamp(t.pnn_loss[k], 0, PNN_LOSS_MAX)


def _class_means(d2: dict[int, list[int]], d2_min: int, sigma: int) -> list[int]:
    """Pass 2 (pnn.c's class_means): Eq 4 relative to the nearest sample, Eq 5, Eq 7."""
    f = [0] * N_ACTIONS
    for k, row in d2.items():
        total = sum(pnn_pattern(v, d2_min, sigma) for v in row)  # Eq 4, Eq 5
        f[k] = (total + len(row) // 2) // len(row)  # Eq 7
    return f


def pnn_class_densities(t: TablesView, joint: list[int]) -> tuple[list[int], int]:
    """(f_K Q30, whether some class contributes)."""
    sigma = t.params[PARAM_PNN_SIGMA]
    contributing = [t.pnn_n[k] > 0 and _prior_loss(t, k) > 0 for k in range(N_ACTIONS)]
    d2 = {k: [pnn_sq_distance(joint, mirosot_tables_sample_row(t, k, j), PNN_DIM)
              for j in range(t.pnn_n[k])] for k in range(N_ACTIONS) if contributing[k]}  # fmt: skip
    d2_min = min((v for row in d2.values() for v in row), default=0)
    return _class_means(d2, d2_min, sigma), int(any(contributing))


def pnn_priors(t: TablesView) -> list[int]:
    v = sum(t.pnn_class_count)
    return [0 if v == 0 else (c * Q16_ONE + v // 2) // v for c in t.pnn_class_count]  # Eq 9


def _posteriors_from_densities(t: TablesView, f: list[int], any_class: int) -> list[int]:
    p = [_prior_loss(t, k) * f[k] for k in range(N_ACTIONS)]  # Eq 8 numerator, exact (C: 128 bits)
    total = sum(p)
    if not any_class or total == 0:
        h = pnn_priors(t)
        if sum(h) == 0:
            return [(Q16_ONE + 3) // 6] * N_ACTIONS
        return h
    shift = max(total.bit_length() - NORM_BITS, 0)
    p = [v >> shift for v in p]
    scaled = sum(p)
    return [(v * Q16_ONE + scaled // 2) // scaled for v in p]  # Eq 8


def pnn_posteriors(t: TablesView, joint: list[int]) -> list[int]:
    f, any_class = pnn_class_densities(t, joint)
    return _posteriors_from_densities(t, f, any_class)


def _team_row_distances(s: list[int], row: list[int]) -> list[int]:
    """d2 of each agent's joint state to one row: D[p][b] = ||s_p - w_b||^2, agent a's
    blocks are s_a, then the others in index order (as pnn.c's team_row_distances)."""
    w = [_unit(v) for v in row]
    dist = [[sum((s[p * N_INPUTS + i] - w[b * N_INPUTS + i]) ** 2 for i in range(N_INPUTS))
             for b in range(N_AGENTS)] for p in range(N_AGENTS)]  # fmt: skip
    return [dist[a][0] + sum(dist[p][p + 1 if p < a else p] for p in range(N_AGENTS) if p != a)
            for a in range(N_AGENTS)]  # fmt: skip


def pnn_posteriors_team(t: TablesView, s_all: list[int]) -> list[list[int]]:
    """pnn_posteriors(t, pnn_joint_state(s_all, a)) for a = 0..3, from one pass over the rows."""
    sigma = t.params[PARAM_PNN_SIGMA]
    s = [_unit(v) for v in s_all[:PNN_DIM]]
    contributing = [t.pnn_n[k] > 0 and _prior_loss(t, k) > 0 for k in range(N_ACTIONS)]
    d2 = {k: [_team_row_distances(s, mirosot_tables_sample_row(t, k, j)) for j in range(t.pnn_n[k])]
          for k in range(N_ACTIONS) if contributing[k]}  # fmt: skip
    out = []
    for a in range(N_AGENTS):
        mine = {k: [v[a] for v in rows] for k, rows in d2.items()}
        d2_min = min((v for row in mine.values() for v in row), default=0)
        f = _class_means(mine, d2_min, sigma)
        out.append(_posteriors_from_densities(t, f, int(any(contributing))))
    return out


def pnn_predict(post: list[int]) -> int:
    best = 0
    for k in range(1, N_ACTIONS):
        if post[k] > post[best]:
            best = k
    return best + 1
