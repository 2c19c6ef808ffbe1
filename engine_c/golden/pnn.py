"""Golden model of csrc/pnn.c: PNN pattern layer, class densities, priors, posteriors."""

from __future__ import annotations

from engine_c.golden.fixed import Q16_ONE, q16_clamp, q16_exp_neg, q16_sat
from engine_c.golden.tables import (
    N_ACTIONS,
    N_AGENTS,
    N_INPUTS,
    PNN_DIM,
    PNN_LOSS_MAX,
    TablesView,
    mirosot_tables_sample,
)

PARAM_PNN_SIGMA = 26
SIGMA_CAP = 1 << 26
NORM_BITS = 46


def pnn_joint_state(s_all: list[int], agent: int) -> list[int]:
    self_ = min(max(agent, 0), N_AGENTS - 1)
    joint = list(s_all[self_ * N_INPUTS : (self_ + 1) * N_INPUTS])
    for p in range(N_AGENTS):
        if p != self_:
            joint.extend(s_all[p * N_INPUTS : (p + 1) * N_INPUTS])
    return joint


def _unit(v: int) -> int:
    return q16_clamp(v, 0, Q16_ONE)


def pnn_pattern(s: list[int], w: list[int], dim: int, sigma: int) -> int:
    n = min(max(dim, 0), PNN_DIM)
    d2 = sum((_unit(s[i]) - _unit(w[i])) ** 2 for i in range(n))
    sig = min(max(sigma, 1), SIGMA_CAP)
    den = 2 * sig * sig
    x = (d2 * Q16_ONE + den // 2) // den  # non-negative: // equals C's /
    return q16_exp_neg(q16_sat(x))  # Eq 4


def pnn_class_densities(t: TablesView, joint: list[int]) -> list[int]:
    sigma = t.params[PARAM_PNN_SIGMA]
    f = []
    for k in range(N_ACTIONS):
        n = t.pnn_n[k]
        if n == 0:
            f.append(0)
            continue
        total = 0
        for j in range(n):
            w = [mirosot_tables_sample(t, k, j, i) for i in range(PNN_DIM)]
            total += pnn_pattern(joint, w, PNN_DIM, sigma)  # Eq 5
        f.append((total + n // 2) // n)  # Eq 7
    return f


def pnn_priors(t: TablesView) -> list[int]:
    v = sum(t.pnn_class_count)
    return [0 if v == 0 else (c * Q16_ONE + v // 2) // v for c in t.pnn_class_count]  # Eq 9


def pnn_posteriors(t: TablesView, joint: list[int]) -> list[int]:
    h = pnn_priors(t)
    f = pnn_class_densities(t, joint)
    p = [h[k] * q16_clamp(t.pnn_loss[k], 0, PNN_LOSS_MAX) * f[k] for k in range(N_ACTIONS)]
    total = sum(p)
    if total == 0:
        if sum(h) == 0:
            return [(Q16_ONE + 3) // 6] * N_ACTIONS
        return list(h)
    shift = 0
    while (total >> shift) >= (1 << NORM_BITS):
        shift += 1
    p = [v >> shift for v in p]
    scaled = sum(p)
    return [(v * Q16_ONE + scaled // 2) // scaled for v in p]  # Eq 8


def pnn_predict(post: list[int]) -> int:
    best = 0
    for k in range(1, N_ACTIONS):
        if post[k] > post[best]:
            best = k
    return best + 1
