"""Policy sharing (the paper's Sect. 3.2, Eq 34): the agents' q tables averaged."""

from __future__ import annotations

import numpy as np


def share_q(q: np.ndarray) -> None:
    """Eq 34: q^k_jl = 1/4 sum_m q^m(j, l) for every agent k, in place on q (4, ...)."""
    q[:] = q.mean(axis=0, keepdims=True)


def sharing_due(trials_done: int, period: int) -> bool:
    """True after every `period`-th completed trial; period 0 switches sharing off."""
    if period < 0:
        raise ValueError(f"sharing period must be >= 0, got {period}")
    return period > 0 and trials_done > 0 and trials_done % period == 0
