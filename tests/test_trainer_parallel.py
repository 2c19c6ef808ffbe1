"""Parallel rollout workers: the split, the merge at policy sharing, determinism, resume,
worker failures."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from host_trainer.method.config import TrainConfig
from host_trainer.method.pnn import PNN
from host_trainer.training.bench import markdown
from host_trainer.training.checkpoint import load_checkpoint
from host_trainer.training.parallel import (
    ProcessPool,
    match_shares,
    merge_pnn,
    merge_q,
    resolve_workers,
    sync_due,
    worker_seeds,
)
from host_trainer.training.run import run_training
from host_trainer.training.train import CHECKPOINT, trial_seeds

TINY = dict(seed=5, matches=3, trials=4, trial_seconds=4.0, n_joint_teammates=1,
            eval_period=2, checkpoint_period=1, sharing_period=2, pnn_relabel_period=2,
            pnn_add_threshold=-100.0, promote_min_trials=1, promote_win_rate=0.0, workers=2)


# --- the split ----------------------------------------------------------------------


def test_resolve_workers() -> None:
    assert resolve_workers(0, 16, available=2) == 2  # all local cores
    assert resolve_workers(0, 1, available=8) == 1  # never more than matches
    assert resolve_workers(3, 8) == 3
    assert resolve_workers(0, 64) >= 1  # os.cpu_count()
    with pytest.raises(ValueError, match="workers must be >= 0"):
        resolve_workers(-1, 4)


def test_config_workers_range() -> None:
    assert TrainConfig().workers == 0  # every local core by default
    with pytest.raises(ValueError, match="TrainConfig.workers must be <= matches"):
        TrainConfig(matches=2, workers=3)
    with pytest.raises(ValueError, match="TrainConfig.workers"):
        TrainConfig(workers=-1)


@given(st.integers(1, 300), st.integers(1, 64))
def test_match_shares_cover_the_batch(matches: int, workers: int) -> None:
    if workers > matches:
        with pytest.raises(ValueError):
            match_shares(matches, workers)
        return
    shares = match_shares(matches, workers)
    assert sum(shares) == matches and len(shares) == workers
    assert max(shares) - min(shares) <= 1 and min(shares) >= 1


def test_worker_seeds() -> None:
    assert worker_seeds(7, 3, 0, 1) == trial_seeds(7, 3)  # one worker = one process
    seen = {tuple(worker_seeds(7, t, w, 4)) for t in range(3) for w in range(4)}
    assert len(seen) == 12  # every worker and trial its own streams


def test_sync_schedule() -> None:
    cfg = TrainConfig(trials=10, sharing_period=4, checkpoint_period=3)
    assert [t for t in range(1, 11) if sync_due(t, cfg)] == [4, 8, 10]
    off = replace(cfg, sharing_period=0)  # sharing off: the checkpoint period, and the end
    assert [t for t in range(1, 11) if sync_due(t, off)] == [3, 6, 9, 10]


# --- the merge ----------------------------------------------------------------------


def test_merge_q_means_workers_then_agents() -> None:
    q0 = np.arange(8.0).reshape(4, 2)
    q1 = 10.0 * np.ones((4, 2))
    assert np.array_equal(merge_q(q0 + q1, 2, share=False), (q0 + q1) / 2)
    shared = merge_q(q0 + q1, 2, share=True)  # Eq 34 over agents and workers
    assert np.allclose(shared, np.concatenate([q0, q1]).mean(axis=0))
    assert np.all(shared == shared[0])


def _pnn(m: int) -> PNN:
    return PNN(sigma=0.3, max_per_class=m)


def _state(p: PNN) -> dict[str, np.ndarray]:
    return {k: np.array(v, copy=True) for k, v in p.state_arrays().items()}


def _insert(p: PNN, rows: list[tuple[int, float]], agent: int) -> None:
    """Insert samples (action, marker value) as pnn.add does in a rollout."""
    for action, marker in rows:
        x = np.full((1, 24), marker)
        p.add(x, np.array([action]), np.array([agent]), np.array([1.0]), 0.0)
        p.count_actions(np.array([action]))
        p.record_rewards(np.array([action]), np.array([marker]))
        p.track(np.array([action]), np.array([action]))


sample_rows = st.lists(st.tuples(st.integers(1, 6), st.floats(0.0, 1.0)), max_size=12)


@settings(max_examples=60)
@given(st.integers(1, 4), sample_rows, sample_rows, sample_rows)
def test_merge_pnn_is_sequential_fifo(m: int, base_rows: list[tuple[int, float]],
                                      rows0: list[tuple[int, float]],
                                      rows1: list[tuple[int, float]]) -> None:
    base = _pnn(m)
    _insert(base, base_rows, agent=3)
    workers = []
    for rows, agent in ((rows0, 0), (rows1, 1)):
        w = _pnn(m)
        w.load_arrays(_state(base))
        _insert(w, rows, agent)
        workers.append(w)
    merged = merge_pnn(_state(base), [_state(w) for w in workers], m)
    # the same samples as one PNN that got worker 0's inserts, then worker 1's
    seq = _pnn(m)
    seq.load_arrays(_state(base))
    _insert(seq, rows0, 0)
    _insert(seq, rows1, 1)
    expect = _state(seq)
    for k in range(6):
        n = int(expect["pnn_n"][k])
        assert int(merged["pnn_n"][k]) == n
        order_m = np.argsort(merged["pnn_serial"][k, :n])
        order_e = np.argsort(expect["pnn_serial"][k, :n])
        assert np.array_equal(merged["pnn_samples"][k, order_m], expect["pnn_samples"][k, order_e])
        assert np.array_equal(merged["pnn_sample_agent"][k, order_m],
                              expect["pnn_sample_agent"][k, order_e])
    assert np.array_equal(merged["pnn_class_count"], expect["pnn_class_count"])
    assert np.array_equal(merged["pnn_counters"], expect["pnn_counters"])
    seen = merged["pnn_reward_seen"]
    assert np.array_equal(seen, expect["pnn_reward_seen"])
    # Eq 10's running means: the mean of the workers that saw the class
    for k in np.flatnonzero(seen):
        means = [w.reward_mean[k] for w in workers if w.reward_seen[k]]
        assert merged["pnn_reward_mean"][k] == pytest.approx(np.mean(means))


def test_merge_pnn_one_worker_is_identity() -> None:
    base = _pnn(3)
    _insert(base, [(1, 0.1), (2, 0.2)], 0)
    w = _pnn(3)
    w.load_arrays(_state(base))
    _insert(w, [(1, 0.3), (1, 0.4), (1, 0.5), (6, 0.6)], 2)
    merged = merge_pnn(_state(base), [_state(w)], 3)
    ws = _state(w)
    for key, value in ws.items():
        if key in ("pnn_samples", "pnn_sample_agent", "pnn_serial"):
            for k in range(6):  # same samples, stored oldest first
                n = int(ws["pnn_n"][k])
                oldest_first = np.argsort(ws["pnn_serial"][k, :n])
                assert np.array_equal(merged[key][k, :n], value[k, oldest_first])
        else:
            assert np.array_equal(merged[key], value), key


# --- whole runs ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def straight(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("straight")
    run_training(TrainConfig(**TINY), out, progress=False)
    return out


def _arrays(out: Path) -> tuple[dict[str, np.ndarray], dict]:
    return load_checkpoint(out / CHECKPOINT)


@pytest.mark.slow
def test_two_workers_deterministic_and_shared(straight: Path, tmp_path: Path) -> None:
    again = run_training(TrainConfig(**TINY), tmp_path / "again", progress=False)
    a, meta = _arrays(straight)
    assert meta["workers"] == 2 and len(meta["worker_rngs"]) == 2
    assert meta["trial"] == TINY["trials"]
    for k, v in a.items():
        assert np.array_equal(v, _arrays(tmp_path / "again")[0][k]), k
    q = again.learner.fq.q
    assert np.any(q != 0.0)  # learned
    assert all(np.array_equal(q[0], q[i]) for i in range(1, 4))  # Eq 34 at the last trial
    rows = json.loads((straight / "metrics.json").read_text())
    assert [r["trial"] for r in rows] == [2, 4]
    assert rows[0]["matches"] == 2 * TINY["matches"]  # both workers' shares, both trials
    one = run_training(TrainConfig(**{**TINY, "workers": 1}), tmp_path / "one", progress=False)
    assert not np.array_equal(one.learner.fq.q, q)  # other seeds per worker: another run


@pytest.mark.slow
def test_resume_with_two_workers_is_bit_identical(straight: Path, tmp_path: Path) -> None:
    split = tmp_path / "split"
    run_training(TrainConfig(**TINY), split, progress=False, stop_after=3)
    _, meta = _arrays(split)
    assert meta["trial"] == 2  # checkpoints are written at synchronisations
    run_training(TrainConfig(**TINY), split, resume=True, progress=False)
    a, b = _arrays(straight)[0], _arrays(split)[0]
    for k in a:
        assert np.array_equal(a[k], b[k]), k
    assert (straight / "metrics.json").read_text() == (split / "metrics.json").read_text()
    with pytest.raises(ValueError, match="written by 2 worker"):
        run_training(TrainConfig(**{**TINY, "workers": 3}), split, resume=True,
                     progress=False)


def test_worker_failures_are_clear_errors() -> None:
    cfg = TrainConfig(**{**TINY, "matches": 2})
    pool = ProcessPool(cfg, 2)
    try:
        with pytest.raises(RuntimeError, match="rollout worker 0 failed"):
            pool.run_trial(0, "tier9", 0.1, 1.0)  # an unknown opponent, inside the worker
        pool.set_rng_states(pool.rng_states())  # the pool still answers after an error
        pool._procs[1].kill()
        pool._procs[1].join()
        with pytest.raises(RuntimeError, match="rollout worker 1 died"):
            pool.rng_states()
    finally:
        pool.close()
    assert pool._procs == []


def test_bench_markdown_reports_both_counts() -> None:
    result = {"decision_steps_per_s": {"1": 100.0, "2": 150.0},
              "match_frames_per_s": {"1": 400.0, "2": 600.0}, "speedup_2_vs_1": 1.5,
              "block_rates": {"1": [99.0, 100.0], "2": [150.0, 151.0]}, "blocks": 2,
              "trials_per_block": 2,
              "config": {"matches": 16, "trial_seconds": 6.0, "n_joint_teammates": 3,
                         "decision_frames": 6, "curriculum": ["tier2"]},
              "machine": {"nproc": 2, "cpu_model": "X", "python": "3.11", "platform": "L",
                          "load_average_1min_at_start": 1.0},
              "command": "mirosot bench train", "definition": "d"}
    text = markdown(result)
    assert "| 1 | 100 | 400 | 99, 100 | n/a |" in text
    assert "| 2 | 150 | 600 | 150, 151 | n/a |" in text
    assert "1.50x" in text and "2 CPUs (X)" in text
    result.update(cpu_decision_steps_per_s={"1": 120.0, "2": 210.0}, cpu_speedup_2_vs_1=1.75)
    text = markdown(result)
    assert "| 2 | 150 | 600 | 150, 151 | 210 |" in text and "**1.75x**" in text


def test_process_cpu_seconds_of_this_process() -> None:
    import os

    from host_trainer.training.bench import process_cpu_seconds

    sum(i * i for i in range(200_000))  # spend some CPU
    cpu = process_cpu_seconds(os.getpid())
    assert cpu is None or cpu > 0.0  # None only where /proc is missing
    assert process_cpu_seconds(-1) is None
