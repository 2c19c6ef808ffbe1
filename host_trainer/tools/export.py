"""Export a training run to the engine's tables (docs/tables.md, docs/training.md).

`mirosot export runs/NAME --out team.bin [--compact | --vote | --safe] [--c-source FILE.c]`

From the run's checkpoint (its latest state) the tables carry:

- **q values** (full form): one 729 x 6^(1+m) block, the mean of the four agents'
  q tables. Policy sharing (Eq 34) makes the four equal right after a sharing
  step; when the run ended between two sharing steps (or sharing is off) the mean
  is exactly one more application of Eq 34, which is what the method would have
  done next. The largest difference between the agents is reported.
- **consequents**: per rule the own action of the joint action with the maximum q
  (the paper's Sect. 2.3, last paragraph: "the action of the learning agent in the
  joint-action with the maximum q value serves as the consequent part"); ties go
  to the lower action, as the engine's argmax. A rule whose q block is constant
  (never updated in learning) keeps the consequent of the expert rule base
  (engine_c/data/expert.rules): an untrained rule has no preferred action of its own. With
  `--compact` these consequents are the whole policy (no q values), combined by
  Eq 15 and Eq 26. With `--vote` they are played as the expert rule base is
  (engine_c/make_default.py): one-hot q values with q-max selection, i.e. the action
  with the largest summed strength of the rules that choose it, no teammates in the
  joint action (the PNN is not consulted). The learned rule base is then judged by its
  consequents alone, without the q-max sum's mixing of the actions' values across
  neighbouring rules (docs/training.md "Which decisions did learning change").
  With `--safe` the consequents are the expert rule base's, each changed only where the
  run's probes show another action better at a family-wise confidence
  (`--confidence`, default 0.95; host_trainer/training/action_stats.py), played as `--vote`.
  `--balance` weighs the opponents equally (runs grouped by the opponents they played),
  `--guard RUN` blocks a change that RUN's probes show harmful, and `--confirm RUN`
  tests on RUN's probes only the changes the others screened.
- **q scale**: the engine only ranks q values (per-rule argmax of the marginal q,
  Eq 12-13, and q-max's argmax of sum_j alpha_bar_j q_j), and every one of these is
  linear in q, so multiplying all q by one c > 0 leaves every decision unchanged.
  The export scales the block so that max |q| = Q_TARGET (2^13), which spends the
  Q16 format's range on resolution: a short run's q of ~1e-5 would otherwise round
  to a handful of LSBs and turn most rules into ties. `summary["q_scale"]` is c;
  `--raw-q` (scale_q=False) writes the values unscaled.
- **PNN**: the stored samples per class, the class counts v_K (Eq 9) and the
  losses l_K (Eq 10) of the checkpoint, sigma and lambda1/lambda2 of the config.
- **parameters**: the packaged default tables' parameters and membership terms
  (the ones the trainer's rollouts ran with: the trainer computes features and
  skills through `engine_c.Engine()` on the default tables), with the run's
  decision period (`decision_frames`), rule_prune, selection mode (eq26 = 0,
  qmax = 1) and PNN sigma / lambdas.

`--c-source FILE.c` writes the same bytes as `const uint8_t NAME[]` and its length
(`NAME_len`) in FILE.c and a matching FILE.h, for a build without a file system.
"""

from __future__ import annotations

import copy
import hashlib
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from host_trainer.evaluation.float_policy import FloatPolicy
from host_trainer.method.config import TrainConfig
from host_trainer.method.pnn import PNN
from host_trainer.training.action_stats import BASELINE, ActionStats, Comparison, safe_consequents
from host_trainer.training.tables import greedy_consequents, tables_from_state
from sim.engine_team import expert_consequents  # the fallback and the gate's baseline

CHECKPOINT = "checkpoint.npz"


@dataclass
class RunState:
    """What a run's checkpoint holds that the tables need."""

    run_dir: Path
    config: TrainConfig
    trial: int
    q: np.ndarray  # (4, 729, 6, 6^m)
    pnn: PNN
    action_stats: ActionStats | None = None
    """The run's probe statistics (host_trainer/training/action_stats.py), None if it has none."""

    @property
    def shared_q(self) -> np.ndarray:
        """(729, 6, 6^m): the mean of the four agents' tables (Eq 34 applied once more)."""
        return self.q.mean(axis=0)

    @property
    def agent_spread(self) -> float:
        """Largest |q_i - mean| over agents and entries (0 right after policy sharing)."""
        return float(np.abs(self.q - self.shared_q[None]).max())

    @property
    def memberships(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        from host_trainer.method.fql import default_memberships

        return default_memberships()

    def consequents(self) -> np.ndarray:
        return greedy_consequents(self.shared_q, expert_consequents())


def load_run(run_dir: str | Path) -> RunState:
    """The run's checkpoint; ValueError naming the problem if there is none usable."""
    from host_trainer.training.checkpoint import load_checkpoint

    d = Path(run_dir)
    if not d.is_dir():
        raise ValueError(f"run directory {d} does not exist")
    arrays, meta = load_checkpoint(d / CHECKPOINT)
    cfg = TrainConfig.from_dict(meta["config"])
    q = np.asarray(arrays.get("q"), dtype=np.float64)
    want = (4, 729, 6, 6**cfg.n_joint_teammates)
    if q.shape != want:
        raise ValueError(f"{d / CHECKPOINT}: q has shape {q.shape}, the config needs {want}")
    if not np.isfinite(q).all():
        raise ValueError(f"{d / CHECKPOINT}: q holds NaN or infinite values")
    pnn = PNN.from_config(cfg)
    pnn.load_arrays(arrays)
    stats = ActionStats.from_arrays(arrays)
    if stats is not None and not all(np.isfinite(v).all() for v in stats.arrays().values()):
        raise ValueError(f"{d / CHECKPOINT}: the action statistics hold NaN or infinite values")
    return RunState(d, cfg, int(meta.get("trial", 0)), q, pnn, stats)


def policy_pnn(run: RunState, rounds: int = 5) -> tuple[PNN, int, bool]:
    """(the PNN as exported, samples moved, whether a round moved none).

    Every stored sample of the run's PNN is moved to the class of the action the exported
    policy (the shared q, greedy) takes in its state, repeated until a round moves none
    (at most `rounds`: a move changes the posteriors the policy marginalises over, so
    with teammates in the joint action samples near a boundary can swap back and forth).
    The paper's "moved to another class when Q changes the preferred action", applied
    once more at the end, so that the engine's PNN describes the policy the tables run
    rather than the one of the last relabelling period. The run is not changed."""
    cfg = run.config
    pnn = copy.deepcopy(run.pnn)
    if cfg.teammate_prediction != "pnn" or int(pnn.n.sum()) == 0:
        return pnn, 0, True
    from host_trainer.training.rollout import Learner

    learner = Learner(cfg)
    learner.fq.q[:] = run.shared_q[None]
    learner.pnn = pnn
    moved, settled = pnn.relabel_until_settled(learner.preferred, rounds)
    return pnn, moved, settled


def float_policy(run: RunState | str | Path, compact: bool = False,
                 pnn: PNN | None = None) -> FloatPolicy:
    """The float decision rule of a run (a run directory or a loaded run): its float q,
    before quantisation, the consequents of the export and `pnn`, by default the PNN the
    export writes (`policy_pnn`): what `mirosot export` of the run approximates in fixed
    point (host_trainer/evaluation/float_policy.py). `compact`: the consequents alone."""
    if not isinstance(run, RunState):
        run = load_run(run)
    if pnn is None:
        pnn = policy_pnn(run)[0]
    a, b, c, _ = run.memberships
    cfg = run.config
    # the unscaled float q: the export's positive scale changes no decision
    return FloatPolicy(a, b, c, cfg.rule_prune, cfg.selection, run.consequents(),
                       None if compact else run.shared_q, cfg.n_joint_teammates, pnn)


def export_tables(run_dir: str | Path, compact: bool = False, scale_q: bool = True,
                  vote: bool = False) -> tuple[bytes, dict[str, Any]]:
    """(table bytes, a summary of what was exported) for a run's checkpoint."""
    data, summary, _ = export_state(load_run(run_dir), compact, scale_q, vote)
    return data, summary


def export_state(run: RunState, compact: bool = False, scale_q: bool = True,
                 vote: bool = False) -> tuple[bytes, dict[str, Any], PNN]:
    """(table bytes, summary, the relabelled PNN they hold) for a loaded run; the PNN is
    returned so a caller building the float policy too relabels only once."""
    cfg = run.config
    pnn, moved, settled = policy_pnn(run)
    data, scale = tables_from_state(cfg, run.q, pnn, compact, scale_q, vote)
    constant = run.shared_q.reshape(729, -1)
    form = "compact" if compact else "vote" if vote else "full"
    fallback = expert_consequents()
    cons = greedy_consequents(run.shared_q, fallback)
    summary = {
        "run": str(run.run_dir), "trial": run.trial, "form": form,
        "rules_changed_from_default": int((cons != fallback).sum()),
        "bytes": len(data), "sha256": hashlib.sha256(data).hexdigest(),
        "n_joint_teammates": 0 if vote else cfg.n_joint_teammates,
        "q_source": "mean of the 4 agents' q tables (Eq 34)",
        "agent_spread": run.agent_spread, "q_scale": scale,
        "learned_rules": int((constant.max(axis=1) != constant.min(axis=1)).sum()),
        "pnn_samples": [int(v) for v in pnn.n], "pnn_relabelled": moved,
        "pnn_relabel_settled": settled,
        "selection": cfg.selection, "decision_period": cfg.decision_frames,
    }
    return data, summary, pnn


POOL_FIELDS = ("decision_frames", "explore_hold", "action_stats_gamma", "selection",
               "initial_policy", "rule_prune")
"""Config fields that must agree for runs' probe statistics to be pooled: they set what a
probe and its return are, and the rules the strengths refer to."""


def _probe_stats(run: RunState) -> ActionStats:
    if run.action_stats is None:
        raise ValueError(f"{run.run_dir / CHECKPOINT} holds no action statistics: --safe needs "
                         "a run with probes (probe_rate > 0) past its warm start")
    if int(run.action_stats.units[:, :BASELINE].sum()) == 0:
        raise ValueError(f"{run.run_dir}: no probes recorded (probe_rate = "
                         f"{run.config.probe_rate}); --safe needs probe_rate > 0")
    return run.action_stats


def _opponent_groups(runs: list[RunState]) -> dict[str, tuple[ActionStats, list[str]]]:
    """The runs' statistics pooled per set of opponents played (their curricula):
    {"tier3+tier4": (stats, run dirs)}, in the order first met."""
    groups: dict[str, tuple[ActionStats, list[str]]] = {}
    for run in runs:
        label = "+".join(run.config.curriculum)
        stats = _probe_stats(run)
        if label in groups:
            pooled, dirs = groups[label]
            groups[label] = (pooled.pooled(stats), [*dirs, str(run.run_dir)])
        else:
            groups[label] = (stats, [str(run.run_dir)])
    return groups


def _pool_all(groups: dict[str, tuple[ActionStats, list[str]]]) -> ActionStats:
    """Every group's units together (the groups are not empty)."""
    parts = [s for s, _ in groups.values()]
    stats = parts[0]
    for other in parts[1:]:
        stats = stats.pooled(other)
    return stats


def _combined(comparisons: list[Comparison], pooled: ActionStats, balance: bool,
              min_units: int) -> Comparison:
    """The groups' comparison: each group weighing the same (balance), or pooled."""
    if balance:
        return Comparison.balanced(comparisons)
    return Comparison.of(pooled, min_units)


def _group_summary(groups: dict[str, tuple[ActionStats, list[str]]]) -> dict[str, Any]:
    return {label: {"runs": dirs, "probes_weight": float(s.w[:, :BASELINE].sum())}
            for label, (s, dirs) in groups.items()}


def _finite(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None  # JSON has no nan


def export_safe(run_dir: str | Path, confidence: float = 0.95, min_units: int = 20,
                pool: list[str | Path] | None = None, balance: bool = False,
                guard: list[str | Path] | None = None, confirm: list[str | Path] | None = None,
                candidates: int = 10, t_min: float | None = None,
                guard_t: float | None = None) -> tuple[bytes, dict[str, Any]]:
    """(table bytes, summary): the expert consequents, each changed only where the run's
    probes (with those of the `pool` runs added) show another action better with the
    given family-wise confidence (action_stats.safe_consequents), played as a one-hot
    q-max vote like the expert rules. Pooled runs must agree on POOL_FIELDS.

    balance: the runs are grouped by the opponents they played and each group weighs
    the same (Comparison.balanced); else all their units are pooled. guard: runs whose
    probes (grouped the same way) must not show a change harmful. confirm: runs (grouped
    and combined the same way) that test the `candidates` pairs the others screened.
    t_min, guard_t: fixed thresholds instead of the confidence (no family-wise claim)."""
    run = load_run(run_dir)
    runs = [run]
    others = [*(pool or []), *(guard or []), *(confirm or [])]
    dirs = [Path(d).resolve() for d in [run_dir, *others]]
    if len(set(dirs)) != len(dirs):
        raise ValueError("a run is given twice (as RUN, --pool, --guard or --confirm): its "
                         "units would count twice")
    for other_dir in others:
        other = load_run(other_dir)
        differ = [f for f in POOL_FIELDS
                  if getattr(other.config, f) != getattr(run.config, f)]
        if differ:
            raise ValueError(f"cannot pool {other.run_dir} with {run.run_dir}: their configs "
                             f"differ in {differ}")
        runs.append(other)
    n_gated, n_guard = 1 + len(pool or []), len(guard or [])
    gated, guards = runs[:n_gated], runs[n_gated:n_gated + n_guard]
    confirming = runs[n_gated + n_guard:]
    groups = _opponent_groups(gated)
    guard_groups = _opponent_groups(guards)
    confirm_groups = _opponent_groups(confirming)
    shared = set(groups) & set(guard_groups)
    if shared:
        raise ValueError(f"--guard runs played the same opponents as gated runs ({sorted(shared)}):"
                         " pool them instead")
    stats = _pool_all(groups)
    # per-group comparisons: the guards, and every group's t in the summary
    by_group = {label: Comparison.of(s, min_units)
                for label, (s, _) in [*groups.items(), *guard_groups.items()]}
    by_group.update({f"confirm:{label}": Comparison.of(s, min_units)
                     for label, (s, _) in confirm_groups.items()})
    expert = expert_consequents()
    gate_input = _combined([by_group[label] for label in groups], stats, balance, min_units)
    confirm_input = (_combined([by_group[f"confirm:{label}"] for label in confirm_groups],
                               _pool_all(confirm_groups), balance, min_units)
                     if confirm_groups else None)
    gate = safe_consequents(gate_input, expert, confidence, min_units,
                            guards=[by_group[label] for label in guard_groups],
                            confirm=confirm_input, candidates=candidates, t_min=t_min,
                            guard_t=guard_t)
    data, _ = tables_from_state(run.config, run.q, run.pnn, vote=True,
                                consequents=gate.consequents)
    summary: dict[str, Any] = {
        "run": str(run.run_dir), "trial": run.trial, "form": "safe",
        "rules_changed_from_default": int((gate.consequents != expert).sum()),
        "bytes": len(data), "sha256": hashlib.sha256(data).hexdigest(),
        "n_joint_teammates": 0, "selection": "qmax", "decision_period": run.config.decision_frames,
        "safe": {"confidence": confidence, "min_units": min_units, "tested": gate.tested,
                 "pooled_runs": [str(p) for p in pool or []],
                 "z": gate.z, "null_t": dict(zip(("count", "mean", "sd"), gate.null_t,
                                                   strict=True)),
                 "probes_weight": float(stats.w[:, :BASELINE].sum()),
                 "baseline_weight": float(stats.w[:, BASELINE].sum()),
                 "balance": balance, "t_min": t_min, "guard_t": guard_t,
                 "groups": _group_summary(groups), "guards": _group_summary(guard_groups),
                 "guarded": [{"rule": j, "to": a} for j, a in gate.guarded],
                 "confirm": {"runs": [str(r.run_dir) for r in confirming],
                             "candidates": candidates,
                             "screened": [{"rule": j, "to": a, "screen_t": t,
                                           "confirm_t": _finite(gate.advantage[j, a - 1]
                                                                / gate.stderr[j, a - 1])}
                                          for j, a, t in gate.screened]},
                 "changes": gate.changes(expert), "strongest": gate.strongest(expert)},
    }
    t_by_group = {label: c.t() for label, c in by_group.items()}
    for entry in [*summary["safe"]["changes"], *summary["safe"]["strongest"]]:
        entry["t_by_group"] = {label: _finite(t[entry["rule"], entry["to"] - 1])
                               for label, t in t_by_group.items()}
    return data, summary


# --- generated C ----------------------------------------------------------------

def c_identifier(path: str | Path) -> str:
    """A C identifier from a file name: 'team-1.c' -> 'team_1_tables'."""
    stem = re.sub(r"[^0-9A-Za-z_]", "_", Path(path).stem) or "mirosot"
    if stem[0].isdigit():
        stem = "t_" + stem
    return f"{stem}_tables"


def c_source(data: bytes, name: str, header_name: str) -> tuple[str, str]:
    """(FILE.c, FILE.h) texts holding `data` as `const uint8_t name[]` and `name_len`."""
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise ValueError(f"{name!r} is not a C identifier")
    digest = hashlib.sha256(data).hexdigest()
    guard = f"{name.upper()}_H"
    header = (
        f"/* Generated by `mirosot export`: MiroSot engine tables ({len(data)} bytes,\n"
        f" * sha256 {digest}). Do not edit; load with mirosot_tables_load(). */\n"
        f"#ifndef {guard}\n#define {guard}\n\n#include <stdint.h>\n\n"
        f"extern const uint8_t {name}[{len(data)}];\n"
        f"extern const uint32_t {name}_len;\n\n#endif\n")
    rows = []
    for i in range(0, len(data), 16):
        rows.append("    " + ", ".join(f"0x{b:02x}" for b in data[i:i + 16]) + ",")
    source = (
        f"/* Generated by `mirosot export` (sha256 {digest}). Do not edit. */\n"
        f'#include "{header_name}"\n\n'
        f"const uint8_t {name}[{len(data)}] = {{\n" + "\n".join(rows) + "\n};\n\n"
        f"const uint32_t {name}_len = {len(data)}u;\n")
    return source, header


def write_c_source(data: bytes, path: str | Path) -> tuple[Path, Path]:
    """Write FILE.c and FILE.h (same stem); returns both paths."""
    c_path = Path(path)
    if c_path.suffix != ".c":
        raise ValueError(f"--c-source wants a .c file name, got {c_path}")
    h_path = c_path.with_suffix(".h")
    source, header = c_source(data, c_identifier(c_path), h_path.name)
    c_path.write_text(source, encoding="ascii")
    h_path.write_text(header, encoding="ascii")
    return c_path, h_path


def atomic_write(path: Path, data: bytes) -> None:
    import os

    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
