"""The paper's evaluation protocol inside training (TrainConfig.eval_games, Sect. 4):
at each evaluation period the current tables play greedy games on the C engine against
the period's opponent, seeded by (seed, trial), and the Fig. 7-11 plots draw from them."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from host_trainer.evaluation.evaluate import play_evaluation
from host_trainer.evaluation.plots import plotted_key
from host_trainer.method.config import TrainConfig
from host_trainer.tools.export import tables_from_state
from host_trainer.training.checkpoint import load_checkpoint
from host_trainer.training.run import run_training
from host_trainer.training.train import CHECKPOINT, Trainer

TINY = dict(seed=3, matches=2, trials=2, trial_seconds=3.0, n_joint_teammates=1,
            eval_period=1, checkpoint_period=1, sharing_period=1, pnn_relabel_period=1,
            pnn_add_threshold=-100.0, promote_min_trials=1, promote_win_rate=0.0,
            curriculum=["tier1", "tier2"], eval_games=2, eval_game_seconds=4.0, workers=1)


def test_rows_hold_the_games_of_the_tables_of_that_moment(tmp_path: Path) -> None:
    trainer = Trainer(TrainConfig(**TINY), tmp_path)
    trainer.step_trial()
    row = trainer.rows[-1]
    # the same games played outside the trainer on the tables exported from its state
    tables, _ = tables_from_state(trainer.cfg, trainer.learner.fq.q, trainer.learner.pnn)
    direct = play_evaluation(tables, "tier1", 2, row["eval_seed"], 4.0).metrics
    assert row["eval_opponent"] == "tier1" and row["eval_games"] == 2
    assert row["eval_goal_diff_per_match"] == direct["goal_diff_per_match"]
    assert row["eval_possession"] == direct["possession"]
    assert row["eval_ball_in_opponent_half"] == direct["ball_in_opponent_half"]
    assert row["eval_decisions"] == direct["decisions"] > 0
    acc = direct["prediction_accuracy"]
    assert (math.isnan(row["eval_prediction_accuracy"]) if acc is None
            else row["eval_prediction_accuracy"] == acc)
    assert {k for k in row if k.startswith("eval_success_")} == {
        f"eval_success_{n}" for n in direct["success"]}
    # the next period's games are other seeds, against the next tier
    trainer.step_trial()
    assert trainer.rows[-1]["eval_seed"] != row["eval_seed"]
    assert trainer.rows[-1]["eval_opponent"] == trainer.rows[-1]["tier"]


@pytest.mark.slow
def test_resume_replays_the_same_games(tmp_path: Path) -> None:
    cfg = TrainConfig(**TINY)
    straight, split = tmp_path / "straight", tmp_path / "split"
    run_training(cfg, straight, progress=False)
    run_training(cfg, split, progress=False, stop_after=1)
    run_training(cfg, split, resume=True, progress=False)
    a, b = (json.loads((d / "metrics.json").read_text()) for d in (straight, split))
    assert a == b and all("eval_goal_diff_ci95" in r for r in a)
    qa, qb = (load_checkpoint(d / CHECKPOINT)[0]["q"] for d in (straight, split))
    assert np.array_equal(qa, qb)


def test_plots_follow_the_games_when_played() -> None:
    assert plotted_key([{"eval_games": 5}], "possession") == "eval_possession"
    assert plotted_key([{"trial": 1}], "possession") == "possession"


@pytest.mark.parametrize("bad, match", [
    (dict(curriculum=["tier1", "self"]), "needs scripted or expert opponents"),
    (dict(sharing_period=2, eval_period=3), "multiple of 2"),
    (dict(sharing_period=0, checkpoint_period=4, eval_period=2), "multiple of 4"),
    (dict(eval_game_seconds=0.0), "eval_game_seconds"),
    (dict(eval_game_seconds=601.0), "eval_game_seconds"),
    (dict(eval_games=-1), "eval_games"),
    (dict(eval_games=1.5), "eval_games"),
])
def test_config_refuses_games_it_cannot_play(bad: dict[str, object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        TrainConfig(**{**TINY, **bad})


@pytest.mark.slow
def test_parallel_run_plays_its_merged_tables(tmp_path: Path) -> None:
    from host_trainer.training.parallel import ParallelTrainer, ProcessPool

    cfg = TrainConfig(**{**TINY, "matches": 4, "workers": 2})
    trainer = ParallelTrainer(cfg, tmp_path, ProcessPool(cfg, 2))
    try:
        trainer.step_trial()
    finally:
        trainer.close()
    row = trainer.rows[-1]
    tables, _ = tables_from_state(cfg, trainer.learner.fq.q, trainer.learner.pnn)
    direct = play_evaluation(tables, "tier1", 2, row["eval_seed"], 4.0).metrics
    assert row["eval_goals_for"] == direct["goals_for"]
    assert row["eval_possession"] == direct["possession"]
    assert row["eval_decisions"] == direct["decisions"]
