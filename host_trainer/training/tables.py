"""A learning state as the engine's tables: the one conversion every table goes through.

`tables_from_state(cfg, q, pnn)` turns the four agents' q tables and the PNN into the
bytes of docs/tables.md, in the forms `mirosot export` offers (full q values, `compact`
consequents, a one-hot `vote`); host_trainer/tools/export.py documents them and reads a
run's checkpoint into them. The training loop uses it too: the frozen tables of a
self-play opponent and the tables the paper's evaluation games play (train.py), which is
why it lives with the loop rather than with the `mirosot export` verb.

- consequents: per rule the own action of the maximum-q joint action (Sect. 2.3), a rule
  whose q block is constant keeping the expert rule base's (`greedy_consequents`);
- q scale: all q multiplied by one c > 0 so that max |q| = Q_TARGET (`q_scale`: the
  engine only ranks q values, so no decision changes);
- parameters: the packaged default tables' with the run's decision period, rule_prune,
  selection mode and PNN sigma / lambdas (`table_params`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from host_trainer.method.config import TrainConfig
from host_trainer.method.pnn import PNN
from sim.engine_team import expert_consequents  # the fallback of an untrained rule

Q_TARGET = 8192.0  # max |q| after scaling: headroom below Q16's 32768 for rounding sums


def greedy_consequents(q_shared: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """(729,) own action 1..6 of each rule's maximum-q joint action (Sect. 2.3); a rule
    whose q block is constant keeps `fallback`."""
    flat = q_shared.reshape(q_shared.shape[0], -1)  # own action major: index // 6^m
    k = q_shared.shape[-1]
    own = np.argmax(flat, axis=1) // k + 1  # first maximum: the lower action on ties
    constant = flat.max(axis=1) == flat.min(axis=1)
    return np.where(constant, fallback, own).astype(np.int64)


def table_params(cfg: TrainConfig) -> np.ndarray:
    """The 77 parameter floats: the default tables' with the run's overrides."""
    import engine_c
    from engine_c.tables import PARAM_INDEX, read_tables

    params = read_tables(engine_c.default_tables()).params_raw / 65536.0  # exact in float64
    overrides = {"decision_period": float(cfg.decision_frames), "rule_prune": cfg.rule_prune,
                 "selection_mode": 1.0 if cfg.selection == "qmax" else 0.0,
                 "pnn_sigma": cfg.pnn_sigma, "pnn_lambda1": cfg.pnn_lambda1,
                 "pnn_lambda2": cfg.pnn_lambda2}
    for name, value in overrides.items():
        params[PARAM_INDEX[name]] = value
    return params


def q_scale(q: np.ndarray) -> float:
    """c > 0 with max |c q| = Q_TARGET (1 for an all-zero block)."""
    top = float(np.abs(q).max()) if q.size else 0.0
    return Q_TARGET / top if top > 0.0 else 1.0


def tables_from_state(cfg: TrainConfig, q: np.ndarray, pnn: PNN, compact: bool = False,
                      scale_q: bool = True, vote: bool = False,
                      consequents: np.ndarray | None = None) -> tuple[bytes, float]:
    """(table bytes, q scale) of a learning state: the four agents' q (4, 729, 6, 6^m)
    and the PNN, as the module docstring describes (also the self-play snapshot).
    `consequents` (vote only) replaces the greedy consequents of q."""
    import engine_c
    from engine_c.make_default import one_hot_votes
    from engine_c.tables import PARAM_INDEX, build_tables, read_tables

    if compact and vote:
        raise ValueError("choose one of compact (Eq 15, 26) and vote (one-hot q-max)")
    base = read_tables(engine_c.default_tables())
    shared = q.mean(axis=0)
    if consequents is not None and not vote:
        raise ValueError("given consequents are exported as a vote only")
    cons = (greedy_consequents(shared, expert_consequents()) if consequents is None
            else np.asarray(consequents, dtype=np.int64))
    params = table_params(cfg)
    if vote:  # as the expert rule base: q-max over one-hot q, no teammates, no PNN
        params[PARAM_INDEX["selection_mode"]] = 1.0
        form: dict[str, Any] = {"q_values": one_hot_votes(cons), "n_joint_teammates": 0}
        scale = 1.0
    else:
        scale = q_scale(shared) if scale_q and not compact else 1.0
        form = {"q_values": None if compact else (scale * shared).reshape(729, -1),
                "n_joint_teammates": cfg.n_joint_teammates, "pnn_samples": pnn.stored(),
                "pnn_class_counts": [int(v) for v in pnn.class_count],
                "pnn_losses": [float(v) for v in pnn.losses()],
                "pnn_max_per_class": cfg.pnn_max_per_class}
    data = build_tables(cons, mf_a=base.mf_a, mf_b=base.mf_b, mf_c=base.mf_c, params=params,
                        **form)
    return data, scale
