"""Opponents beyond the tiers: the expert team and table files in `mirosot eval`, the
'expert' and 'self' curriculum entries (self-play snapshot, kill-and-resume equality),
and the warm start from the expert rule base."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from engine_c.tables import TableError
from host_trainer.evaluation.evaluate import TIERS, play_evaluation, resolve_opponents
from host_trainer.method.config import TrainConfig
from host_trainer.method.fql import qmax_action
from host_trainer.tools.export import export_tables, tables_from_state
from host_trainer.training.checkpoint import load_checkpoint
from host_trainer.training.rollout import Learner, release_warm_start, warm_start_expert
from host_trainer.training.run import run_training
from host_trainer.training.train import CHECKPOINT, Trainer
from mirosot.cli import main
from sim.engine_team import expert_consequents, expert_tables, opponent_team

KEYS = {"goals_for", "goals_against", "goal_diff_per_match", "win_rate", "possession",
        "ball_in_opponent_half", "prediction_accuracy", "success"}

TINY = dict(seed=7, matches=2, trials=4, trial_seconds=3.0, n_joint_teammates=1,
            eval_period=1, checkpoint_period=1, sharing_period=2, pnn_relabel_period=2,
            pnn_add_threshold=-100.0, promote_min_trials=1, promote_win_rate=0.0,
            final_tier_fraction=0.0, curriculum=["expert", "self"], selfplay_period=2,
            selection="qmax", initial_policy="expert", initial_q=-5.0, workers=1)


# --- mirosot eval --opponent expert | tables:PATH ----------------------------------------


def test_eval_expert_and_table_file_opponents(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    table = tmp_path / "expert.bin"
    table.write_bytes(expert_tables())
    spec = f"expert,tables:{table}"
    assert main(["eval", "--opponent", spec, "--matches", "2", "--seed", "1",
                 "--seconds", "4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert list(out["opponents"]) == ["expert", f"tables:{table}"]
    a, b = out["opponents"].values()
    for m in (a, b):
        assert KEYS <= set(m) and set(m["success"]) == {"clear", "intercept", "shoot", "pass"}
    assert a == b  # the same tables on the same seeds: the same matches
    assert resolve_opponents("all") == list(TIERS)  # 'all' stays the four tiers
    assert resolve_opponents("all,expert") == [*TIERS, "expert"]
    assert resolve_opponents("tier2, all") == ["tier2", "tier1", "tier3", "tier4"]


def test_eval_bad_opponents_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="does not exist"):
        resolve_opponents(f"tables:{tmp_path / 'missing.bin'}")
    junk = tmp_path / "junk.bin"
    junk.write_bytes(b"junk")
    with pytest.raises(TableError, match="truncated") as err:  # 4 bytes: not even a header
        resolve_opponents(f"tables:{junk}")
    assert err.value.code == -2
    with pytest.raises(ValueError, match="unknown opponent"):
        resolve_opponents("self")  # self-play is a training opponent only
    assert main(["eval", "--opponent", f"tables:{junk}", "--seconds", "1"]) == 2


def test_expert_opponent_plays_from_its_own_view() -> None:
    """The expert team on the away side scores against a team that stands still: it
    reads its own (mirrored) vision view and attacks the right goal."""
    from sim.config import SimConfig, VisionConfig
    from sim.drive import DriveLimits
    from sim.opponents import make_team
    from sim.vision import VisionModel
    from sim.world import World

    cfg = SimConfig()
    world, eyes = World(cfg, 2, 11), VisionModel(VisionConfig(), 2, 12)
    home, away = make_team("still"), opponent_team("expert", DriveLimits.from_config(cfg),
                                                   cfg.fps)
    home.reset(2, 0)
    away.reset(2, 0)  # type: ignore[attr-defined]
    for _ in range(30 * 60):
        f0, f1 = eyes.observe(world)
        world.step(np.stack((home.act(f0), away.act(f1)), axis=1))  # type: ignore[attr-defined]
    score = np.asarray(world.score)
    assert score[:, 0].sum() == 0 and score[:, 1].sum() >= 2, score


# --- warm start ---------------------------------------------------------------------------


def test_warm_start_values() -> None:
    q = np.full((4, 729, 6, 6), -3.0)
    cons = expert_consequents()
    warm_start_expert(q, cons, 2.5)
    assert np.all(q[:, np.arange(729), cons - 1, :] == 2.5)
    assert (q == 2.5).sum() == 4 * 729 * 6 and (q == -3.0).sum() == 4 * 729 * 5 * 6
    with pytest.raises(ValueError):
        warm_start_expert(q, np.zeros(729, dtype=np.int64), 1.0)
    learner = Learner(TrainConfig(initial_policy="expert", initial_q=-1.0, initial_expert_q=4.0,
                                  n_joint_teammates=1))
    assert np.array_equal(np.argmax(learner.fq.q[0, :, :, 0], axis=1) + 1, cons)
    assert np.all(Learner(TrainConfig(n_joint_teammates=1)).fq.q == 0.0)


@pytest.fixture(scope="module")
def expert_play() -> dict[str, np.ndarray]:
    """The expert team's decisions in the matches below (played once for both m)."""
    return play_evaluation(expert_tables(), "tier3", 2, 0, 15.0).log.arrays()


@pytest.mark.slow
@pytest.mark.parametrize("m", [1, 3])
def test_warm_start_exports_the_expert_team(tmp_path: Path, m: int,
                                            expert_play: dict[str, np.ndarray]) -> None:
    """At trial 0 the exported greedy policy (q-max, the expert decision period) takes
    exactly the expert team's decisions, match after match."""
    cfg = TrainConfig(seed=1, matches=2, decision_frames=3, n_joint_teammates=m,
                      selection="qmax", initial_policy="expert", initial_q=-20.0,
                      initial_expert_q=0.0, workers=1)
    Trainer(cfg, tmp_path).save()
    data, summary = export_tables(tmp_path)
    assert summary["trial"] == 0
    assert data != expert_tables()  # our own tables (joint q values), not the expert's
    ours = play_evaluation(data, "tier3", 2, 0, 15.0).log.arrays()
    expert = expert_play
    assert ours["actions"].shape == expert["actions"].shape and len(ours["actions"]) > 300
    assert np.array_equal(ours["actions"], expert["actions"])
    assert len(set(expert["actions"].ravel().tolist())) >= 3  # a real mix of skills


def test_release_warm_start_hand_case() -> None:
    """Two rules, m = 1 (K = 6): every non-expert entry becomes its own rule's expert
    value for the same teammate index minus the margin; expert entries are untouched."""
    q = np.full((4, 2, 6, 6), -50.0)
    cons = np.array([2, 5])
    q[:, 0, 1, :] = np.arange(6.0)  # rule 0, expert action 2: 0..5 over teammate index
    q[:, 1, 4, :] = 10.0
    q[1, 0, 3, 2] = 7.0  # a learned non-expert entry is overwritten too
    release_warm_start(q, cons, 1.5)
    assert np.array_equal(q[:, 0, 1, :], np.broadcast_to(np.arange(6.0), (4, 6)))
    for a in (0, 2, 3, 4, 5):
        assert np.array_equal(q[:, 0, a, :], np.broadcast_to(np.arange(6.0) - 1.5, (4, 6)))
    assert np.all(q[:, 1, 4, :] == 10.0)
    assert np.all(q[:, 1, [0, 1, 2, 3, 5], :] == 8.5)


def test_release_keeps_the_expert_decision_and_removes_the_value_vote() -> None:
    """Expert entries with very different learned values (as after the warm start): before
    the release the q-max vote follows the rules' values; after it, the expert's vote
    (each rule's weight the same margin) decides every state again."""
    rng = np.random.default_rng(3)
    cons = expert_consequents()
    q = np.full((4, 729, 6, 1), -20.0)
    warm_start_expert(q, cons, 0.0)
    q[:, np.arange(729), cons - 1, 0] = rng.uniform(-19.0, 200.0, size=(4, 729))
    alpha = rng.dirichlet(np.full(729, 0.05), size=400)  # a few strong rules per state
    vote = np.zeros((400, 6))
    for a in range(6):
        vote[:, a] = (alpha * (cons == a + 1)).sum(axis=1)
    expert_choice = np.argmax(vote, axis=1) + 1
    before = qmax_action(alpha, q[0, :, :, 0])
    assert (before != expert_choice).mean() > 0.1  # the values out-vote the expert rules
    release_warm_start(q, cons, 1.0)
    assert np.array_equal(qmax_action(alpha, q[0, :, :, 0]), expert_choice)


def test_trainer_releases_the_warm_start_at_its_trial(tmp_path: Path) -> None:
    cfg = TrainConfig(**{**TINY, "trials": 2, "curriculum": ["tier1"],  # type: ignore[arg-type]
                         "initial_q": -1000.0, "warm_start_trials": 1,
                         "warm_start_margin": 0.5})
    trainer = Trainer(cfg, tmp_path)
    cons = trainer.learner.consequents
    trainer.step_trial()
    q = trainer.learner.fq.q
    expert = q[:, np.arange(729), cons - 1, :]
    assert np.any(expert != 0.0)  # the warm-start trial learned expert values
    others = np.ones((4, 729, 6), dtype=bool)
    others[:, np.arange(729), cons - 1] = False
    gap = expert[:, :, None, :] - q  # (4, 729, 6, K)
    assert np.allclose(gap[others], 0.5) and q.min() > -1000.0
    for bad in (dict(warm_start_trials=1), dict(initial_policy="expert", warm_start_trials=5,
                                                trials=4)):
        with pytest.raises(ValueError, match="warm_start_trials"):
            TrainConfig(**bad)  # type: ignore[arg-type]


# --- curriculum 'expert' and 'self' -------------------------------------------------------


def test_config_accepts_engine_opponents() -> None:
    TrainConfig(curriculum=["tier1", "expert", "self"])
    for bad in (dict(curriculum=["tier5"]), dict(selfplay_period=0),
                dict(initial_policy="rules")):
        with pytest.raises(ValueError, match="TrainConfig"):
            TrainConfig(**bad)  # type: ignore[arg-type]


@pytest.mark.slow
def test_selfplay_snapshot_and_resume_bit_identical(tmp_path: Path) -> None:
    cfg = TrainConfig(**TINY)  # type: ignore[arg-type]
    straight = tmp_path / "straight"
    trainer = run_training(cfg, straight, progress=False)
    assert [r["tier"] for r in trainer.rows] == ["expert", "self", "self", "self"]
    # snapshots at trial 1 (the first 'self' trial) and 3 (2 = selfplay_period later)
    arrays, meta = load_checkpoint(straight / CHECKPOINT)
    assert meta["selfplay_trial"] == 3
    # stopped after trial 2 and resumed, trial 2 plays the snapshot of trial 1 from the
    # checkpoint; stopped again after trial 3, the run holds the state the last snapshot
    # was taken from; resumed to the end, the same run as the straight one
    split = tmp_path / "split"
    run_training(cfg, split, progress=False, stop_after=2)
    _, mid = load_checkpoint(split / CHECKPOINT)
    assert mid["selfplay_trial"] == 1
    run_training(cfg, split, progress=False, resume=True, stop_after=1)
    t3 = Trainer(cfg, split)
    t3.load()
    assert t3.trial == 3
    want, _ = tables_from_state(cfg, t3.learner.fq.q, t3.learner.pnn)
    assert arrays["selfplay_tables"].tobytes() == want
    run_training(cfg, split, resume=True, progress=False)
    a, b = load_checkpoint(straight / CHECKPOINT)[0], load_checkpoint(split / CHECKPOINT)[0]
    assert a.keys() == b.keys()
    for k in a:
        assert np.array_equal(a[k], b[k]), k
    assert (straight / "metrics.json").read_text() == (split / "metrics.json").read_text()


@pytest.mark.slow
def test_selfplay_parallel_resume_bit_identical(tmp_path: Path) -> None:
    cfg = TrainConfig(**dict(TINY, workers=2, curriculum=["self"], trials=3))  # type: ignore[arg-type]
    straight = tmp_path / "straight"
    run_training(cfg, straight, progress=False)
    split = tmp_path / "split"
    run_training(cfg, split, progress=False, stop_after=2)
    run_training(cfg, split, resume=True, progress=False)
    a, b = load_checkpoint(straight / CHECKPOINT)[0], load_checkpoint(split / CHECKPOINT)[0]
    assert "selfplay_tables" in a and a.keys() == b.keys()
    for k in a:
        assert np.array_equal(a[k], b[k]), k


def test_committed_default_config_is_the_recorded_run() -> None:
    """host_trainer/configs/default.toml loads and is the config benchmarks/learned_team
    records (so the documented command reproduces the recorded team)."""
    root = Path(__file__).resolve().parents[1]
    cfg = TrainConfig.from_toml(root / "host_trainer" / "configs" / "default.toml")
    assert cfg.initial_policy == "expert" and cfg.selection == "qmax"
    assert cfg.decision_frames == 3 and cfg.workers == 1
    record = json.loads((root / "benchmarks" / "learned_team.json").read_text())
    now = cfg.to_dict()  # fields added after the record keep their defaults
    assert {k: now.get(k) for k in record["config"]} == record["config"]
