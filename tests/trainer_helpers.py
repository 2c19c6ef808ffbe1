"""Shared checks of the trainer tests: a straight run against a stopped-and-resumed one,
and the single-process refusal of ParallelTrainer."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from host_trainer.method.config import TrainConfig
from host_trainer.training.checkpoint import load_checkpoint
from host_trainer.training.run import run_training
from host_trainer.training.train import CHECKPOINT


def assert_resume_bit_identical(cfg: TrainConfig, root: Path, stop_after: int,
                                must_hold: str) -> None:
    """A run stopped after `stop_after` trials and resumed ends with the same checkpoint
    arrays, `must_hold` among them, as an uninterrupted run."""
    run_training(cfg, root / "straight", progress=False)
    run_training(cfg, root / "split", progress=False, stop_after=stop_after)
    run_training(cfg, root / "split", progress=False, resume=True)
    a, _ = load_checkpoint(root / "straight" / CHECKPOINT)
    b, _ = load_checkpoint(root / "split" / CHECKPOINT)
    assert a.keys() == b.keys() and must_hold in a
    for k in a:
        assert np.array_equal(a[k], b[k]), k


def assert_parallel_refused(cfg: TrainConfig, match: str) -> None:
    """ParallelTrainer refuses cfg with a ValueError matching `match` and closes its pool."""
    from host_trainer.training.parallel import ParallelTrainer

    class Pool:
        closed = False
        workers = 1

        def close(self) -> None:
            Pool.closed = True

    with pytest.raises(ValueError, match=match):
        ParallelTrainer(cfg, Path("unused"), Pool())  # type: ignore[arg-type]
    assert Pool.closed
