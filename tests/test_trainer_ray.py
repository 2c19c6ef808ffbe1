"""Training on a Ray cluster (the optional `cluster` extra), on a local Ray instance."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from host_trainer.method.config import TrainConfig
from host_trainer.training.checkpoint import load_checkpoint
from host_trainer.training.run import run_training
from host_trainer.training.train import CHECKPOINT

TINY = dict(seed=9, matches=3, trials=3, trial_seconds=4.0, n_joint_teammates=1,
            eval_period=3, checkpoint_period=1, sharing_period=2, pnn_relabel_period=2,
            pnn_add_threshold=-100.0, workers=2)

HAS_RAY = importlib.util.find_spec("ray") is not None


def test_missing_ray_is_a_clear_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray now raises ImportError
    with pytest.raises(RuntimeError, match=r"cluster' extra"):
        run_training(TrainConfig(**TINY), tmp_path, progress=False, ray_address="auto")
    from mirosot.cli import main

    toml = tmp_path / "c.toml"
    toml.write_text("matches = 2\ntrials = 1\ntrial_seconds = 3.5\nn_joint_teammates = 0\n")
    assert main(["train", "--config", str(toml), "--out", str(tmp_path / "r"),
                 "--no-progress", "--ray", "auto"]) == 2


@pytest.mark.slow
@pytest.mark.skipif(not HAS_RAY, reason="ray is not installed (the optional 'cluster' extra: "
                                        "pip install 'mirosot-masrl[cluster]')")
def test_ray_run_equals_local_workers(tmp_path: Path) -> None:
    import ray

    cfg = TrainConfig(**TINY)
    run_training(cfg, tmp_path / "local", progress=False)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        t = run_training(cfg, tmp_path / "ray", progress=False, ray_address="auto")
    finally:
        ray.shutdown()
    a, meta_a = load_checkpoint(tmp_path / "local" / CHECKPOINT)
    b, meta_b = load_checkpoint(tmp_path / "ray" / CHECKPOINT)
    assert meta_b["workers"] == 2 and meta_b["trial"] == TINY["trials"]
    for k in a:  # the same seeds, worker order and merge: bit-identical tables
        assert np.array_equal(a[k], b[k]), k
    assert meta_a["worker_rngs"] == meta_b["worker_rngs"]
    assert np.any(t.learner.fq.q != 0.0)
    assert ((tmp_path / "local" / "metrics.json").read_text()
            == (tmp_path / "ray" / "metrics.json").read_text())
