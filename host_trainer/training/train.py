"""The training loop: trials, sharing, PNN relabelling, curriculum, metrics, checkpoints.

`run_training(config, out_dir, resume=False)` (run.py, beside this module) writes into
out_dir:
- `config.json` - the run's TrainConfig;
- `checkpoint.npz` - the learning state at the last trial boundary (checkpoint.py);
- `metrics.csv`, `metrics.json` - one row per evaluation period (docs/training.md).

Seeds: trial t's world, vision and opponent draw from SeedSequence([seed, t]); the
action-selection generator runs across trials and is saved in the checkpoint, so a
resumed run is bit-identical to an uninterrupted one.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from host_trainer.method.config import TrainConfig
from host_trainer.method.curriculum import Curriculum
from host_trainer.method.rewards import TERM_NAMES
from host_trainer.method.sharing import share_q, sharing_due
from host_trainer.training.action_stats import ActionStats
from host_trainer.training.checkpoint import (
    load_checkpoint,
    rng_from_state,
    rng_state,
    save_checkpoint,
)
from host_trainer.training.rollout import Learner, TrialStats, run_trial

ACTION_NAMES = ("shoot", "dribble", "pass", "intercept", "clear", "mark")
CHECKPOINT = "checkpoint.npz"


def trial_seeds(seed: int, trial: int) -> list[int]:
    return [int(v) for v in np.random.SeedSequence([seed, trial]).generate_state(3)]


def _sum_stats(total: dict[str, Any], s: TrialStats) -> None:
    for key, value in asdict(s).items():
        if isinstance(value, list):
            total[key] = [a + b for a, b in zip(total.get(key, [0] * len(value)), value,
                                                strict=True)]
        else:
            total[key] = total.get(key, 0) + value


def metrics_row(period: dict[str, Any], trial: int, tier: str, lr: float, t: float,
                trials_in_period: int) -> dict[str, Any]:
    """One evaluation-period row from the summed trial stats."""
    m = max(period.get("matches", 0), 1)
    held = sum(period.get("possession_frames", [0, 0]))
    row: dict[str, Any] = {
        "trial": trial, "tier": tier, "trials": trials_in_period,
        "matches": period.get("matches", 0),
        "win_rate": period.get("wins", 0) / m,
        "draw_rate": period.get("draws", 0) / m,
        "goal_diff_per_match": (period.get("goals_for", 0) - period.get("goals_against", 0)) / m,
        "goals_for": period.get("goals_for", 0), "goals_against": period.get("goals_against", 0),
        "possession": period["possession_frames"][0] / held if held else 0.5,
        "ball_in_opponent_half": period.get("opponent_half_frames", 0)
        / max(period.get("frames", 0), 1),
        "prediction_accuracy": (period.get("pnn_correct", 0) / period["pnn_predicted"]
                                if period.get("pnn_predicted", 0) else float("nan")),
        "mean_reward": period.get("reward_sum", 0.0) / max(period.get("decisions", 0), 1),
        "decisions": period.get("decisions", 0), "pnn_added": period.get("pnn_added", 0),
        "learning_rate": lr, "temperature": t,
    }
    for name, total in zip(TERM_NAMES, period.get("reward_terms", [0.0] * 5), strict=True):
        row[f"reward_{name}"] = total / max(period.get("decisions", 0), 1)  # per decision
    for a, name in enumerate(ACTION_NAMES):
        ep = period.get("episodes", [0] * 6)[a]
        row[f"success_{name}"] = period.get("successes", [0] * 6)[a] / ep if ep else float("nan")
        row[f"episodes_{name}"] = ep
    return row


def _atomic_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def write_metrics(out: Path, rows: list[dict[str, Any]]) -> None:
    clean = [{k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()}
             for r in rows]
    _atomic_text(out / "metrics.json", json.dumps(clean, indent=1, sort_keys=True))
    if rows:
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=sorted(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
        _atomic_text(out / "metrics.csv", buf.getvalue())


class Trainer:
    """A run's whole state; `step_trial` advances it by one trial."""

    def __init__(self, cfg: TrainConfig, out_dir: str | Path) -> None:
        import engine_c

        self.cfg = cfg
        self.out = Path(out_dir)
        self.learner = Learner(cfg)
        if cfg.probe_rate > 0.0:
            self.learner.action_stats = ActionStats.empty()
        self.engine = engine_c.Engine()
        self.rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([cfg.seed, 1 << 20])))
        self.curriculum = Curriculum(list(cfg.curriculum), cfg.promote_win_rate,
                                     cfg.promote_min_trials, cfg.final_tier_fraction, cfg.trials)
        self.trial = 0
        self.period: dict[str, Any] = {}
        self.period_trials = 0
        self.rows: list[dict[str, Any]] = []
        self.last_tier = self.curriculum.opponent(0)
        self.selfplay_tables: bytes | None = None
        self.selfplay_trial = -1

    # --- self-play ------------------------------------------------------------------

    def opponent_tables(self, opponent: str) -> bytes | None:
        """The frozen tables a 'self' opponent plays in the trial about to start: the
        snapshot of the current tables (the merged ones of a parallel run), re-taken when
        there is none or it is `selfplay_period` or more trials old. None for the others."""
        if opponent != "self":
            return None
        if (self.selfplay_tables is None
                or self.trial - self.selfplay_trial >= self.cfg.selfplay_period):
            from host_trainer.training.tables import tables_from_state

            self.selfplay_tables, _ = tables_from_state(self.cfg, self.learner.fq.q,
                                                        self.learner.pnn)
            self.selfplay_trial = self.trial
        return self.selfplay_tables

    # --- state ----------------------------------------------------------------------

    def arrays(self) -> dict[str, np.ndarray]:
        out = {"q": self.learner.fq.q, **self.learner.pnn.state_arrays()}
        if self.learner.action_stats is not None:
            out.update(self.learner.action_stats.arrays())
        if self.selfplay_tables is not None:  # the self-play snapshot, as table bytes
            out["selfplay_tables"] = np.frombuffer(self.selfplay_tables, dtype=np.uint8)
        return out

    def rng_meta(self) -> dict[str, Any]:
        """The random-number state a checkpoint records (the parallel runner's is per worker)."""
        return {"rng": rng_state(self.rng)}

    def save(self) -> None:
        meta = {"config": self.cfg.to_dict(), "trial": self.trial, **self.rng_meta(),
                "curriculum": self.curriculum.state(), "period": self.period,
                "period_trials": self.period_trials, "selfplay_trial": self.selfplay_trial,
                "rows": json.loads(json.dumps(self.rows, allow_nan=True))}
        save_checkpoint(self.out / CHECKPOINT, self.arrays(), meta)

    def load(self) -> None:
        arrays, meta = load_checkpoint(self.out / CHECKPOINT)
        saved = TrainConfig.from_dict(meta["config"])
        if saved.to_dict() != self.cfg.to_dict():
            diff = sorted(k for k, v in self.cfg.to_dict().items() if saved.to_dict()[k] != v)
            raise ValueError(f"checkpoint was written with another config (fields {diff})")
        if arrays["q"].shape != self.learner.fq.q.shape:
            raise ValueError(f"checkpoint q has shape {arrays['q'].shape}, "
                             f"expected {self.learner.fq.q.shape}")
        self.learner.fq.q[:] = arrays["q"]
        self.learner.pnn.load_arrays(arrays)
        if self.learner.action_stats is not None:  # a checkpoint without them starts empty
            self.learner.action_stats = ActionStats.from_arrays(arrays) or ActionStats.empty()
        self.rng = rng_from_state(meta["rng"])
        self.curriculum.load_state(meta["curriculum"])
        self.trial = int(meta["trial"])
        self.learner.warming = self.trial < self.cfg.warm_start_trials
        self.period = meta["period"]
        self.period_trials = int(meta["period_trials"])
        self.rows = meta["rows"]
        snapshot = arrays.get("selfplay_tables")
        self.selfplay_tables = None if snapshot is None else snapshot.tobytes()
        self.selfplay_trial = int(meta.get("selfplay_trial", -1))

    # --- loop -----------------------------------------------------------------------

    def trial_plan(self) -> tuple[int, str, float, float]:
        """The next trial's number, opponent tier (kept as `last_tier`), rate and temperature."""
        t = self.trial
        self.last_tier = self.curriculum.opponent(t)
        return t, self.last_tier, self.cfg.learning_rate(t), self.cfg.temperature(t)

    def step_trial(self) -> TrialStats:
        cfg = self.cfg
        t, tier, lr, temp = self.trial_plan()
        stats = run_trial(self.learner, self.engine, tier, trial_seeds(cfg.seed, t), lr, temp,
                          self.rng, self.opponent_tables(tier))
        self.trial += 1
        self.curriculum.trial_done()
        _sum_stats(self.period, stats)
        self.period_trials += 1
        if sharing_due(self.trial, cfg.sharing_period):
            share_q(self.learner.fq.q)  # Eq 34
        if cfg.warm_start_trials and self.trial == cfg.warm_start_trials:
            self.learner.release_warm_start()
        if cfg.pnn_relabel_period and self.trial % cfg.pnn_relabel_period == 0:
            self.learner.pnn.relabel(self.learner.preferred)
        if self.trial % cfg.eval_period == 0 or self.trial == cfg.trials:
            self.close_period(tier, lr, temp)
        if self.trial % cfg.checkpoint_period == 0 or self.trial == cfg.trials:
            self.save()
        return stats

    def close_period(self, tier: str, lr: float, temp: float) -> None:
        """The evaluation period's metrics row (with the paper's evaluation games when
        `eval_games` > 0), the promotion check on its training win rate, metrics files."""
        row = metrics_row(self.period, self.trial, tier, lr, temp, self.period_trials)
        if self.cfg.eval_games:
            row.update(self.evaluation_games(tier))
        row["promoted"] = self.curriculum.evaluate(row["win_rate"])
        self.rows.append(row)
        self.period, self.period_trials = {}, 0
        write_metrics(self.out, self.rows)

    def evaluation_games(self, tier: str) -> dict[str, Any]:
        """The paper's protocol (Sect. 4): the current tables, exported as `mirosot export`
        does, play `eval_games` games of `eval_game_seconds` against `tier` on the C engine,
        greedy; seeded by (seed, trial), so a resumed run plays the same games."""
        from host_trainer.evaluation.evaluate import play_evaluation
        from host_trainer.training.tables import tables_from_state

        cfg = self.cfg
        tables, _ = tables_from_state(cfg, self.learner.fq.q, self.learner.pnn)
        seed = int(np.random.SeedSequence([cfg.seed, self.trial, 7]).generate_state(1)[0])
        m = play_evaluation(tables, tier, cfg.eval_games, seed, cfg.eval_game_seconds,
                            workers=cfg.workers).metrics
        out: dict[str, Any] = {"eval_opponent": tier, "eval_games": cfg.eval_games,
                               "eval_game_seconds": cfg.eval_game_seconds, "eval_seed": seed}
        for key in ("goals_for", "goals_against", "goal_diff_per_match", "goal_diff_ci95",
                    "win_rate", "possession", "ball_in_opponent_half", "decisions"):
            out[f"eval_{key}"] = m[key]
        acc = m["prediction_accuracy"]
        out["eval_prediction_accuracy"] = float("nan") if acc is None else acc
        for name, rate in m["success"].items():
            out[f"eval_success_{name}"] = float("nan") if rate is None else rate
            out[f"eval_attempts_{name}"] = m["attempts"][name]
        return out

    def close(self) -> None:
        """Release the run's resources (worker processes of a parallel run)."""
