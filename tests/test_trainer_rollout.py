"""A tiny training run: deterministic for a seed, learns something, writes its metrics."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from host_trainer.config import TrainConfig
from host_trainer.train import run_training

TINY = dict(seed=2, matches=2, trials=2, trial_seconds=4.0, n_joint_teammates=1,
            eval_period=1, pnn_add_threshold=-100.0,
            workers=1)  # the single-process path; tests/test_trainer_parallel.py covers W > 1


def test_tiny_run_is_deterministic_and_learns(tmp_path: Path) -> None:
    cfg = TrainConfig(**TINY)
    a = run_training(cfg, tmp_path / "a", progress=False)
    b = run_training(cfg, tmp_path / "b", progress=False)
    assert np.array_equal(a.learner.fq.q, b.learner.fq.q)
    assert np.array_equal(a.learner.pnn.samples, b.learner.pnn.samples)
    assert np.any(a.learner.fq.q != 0.0)  # TD updates happened
    assert a.learner.pnn.n.sum() > 0  # samples were stored
    c = run_training(TrainConfig(**{**TINY, "seed": 3}), tmp_path / "c", progress=False)
    assert not np.array_equal(a.learner.fq.q, c.learner.fq.q)
    rows = json.loads((tmp_path / "a" / "metrics.json").read_text())
    assert [r["trial"] for r in rows] == [1, 2]
    assert rows[0]["decisions"] > 0 and 0.0 <= rows[0]["possession"] <= 1.0
    with open(tmp_path / "a" / "metrics.csv", newline="") as fh:
        assert len(list(csv.DictReader(fh))) == 2


def test_sharing_makes_tables_equal(tmp_path: Path) -> None:
    cfg = TrainConfig(**{**TINY, "trials": 1, "sharing_period": 1})
    t = run_training(cfg, tmp_path, progress=False)
    q = t.learner.fq.q
    assert all(np.array_equal(q[0], q[i]) for i in range(1, 4))


def test_cli_train(tmp_path: Path) -> None:
    from mirosot.cli import main

    toml = tmp_path / "c.toml"
    toml.write_text("seed = 1\nmatches = 1\ntrials = 1\ntrial_seconds = 3.5\n"
                    "n_joint_teammates = 0\n")
    assert main(["train", "--config", str(toml), "--out", str(tmp_path / "r"),
                 "--no-progress"]) == 0
    assert (tmp_path / "r" / "checkpoint.npz").exists()
    assert main(["train", "--config", str(toml), "--out", str(tmp_path / "r"),
                 "--no-progress"]) == 2  # existing run without --resume
    bad = tmp_path / "bad.toml"
    bad.write_text("matches = 0\n")
    assert main(["train", "--config", str(bad), "--out", str(tmp_path / "x")]) == 2
