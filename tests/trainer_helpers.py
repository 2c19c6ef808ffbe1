"""Shared pieces of the trainer tests: runs trained once per test module and served to
every test that asks for the same config (TrainedRuns, behind conftest's `trained_runs`
fixture), a run trained in pieces (stopped and resumed), two runs' checkpoints compared
array by array, and the single-process refusal of ParallelTrainer."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest

from host_trainer.method.config import TrainConfig
from host_trainer.training.checkpoint import load_checkpoint
from host_trainer.training.run import run_training
from host_trainer.training.train import CHECKPOINT, Trainer


class TrainedRuns:
    """Runs trained once into `root` and served by config: `get(cfg)` trains `cfg` the first
    time it is asked for and returns the same directory afterwards, so the tests of a module
    that need the same run share one training (tests/conftest.py's module-scoped
    `trained_runs` fixture holds the instance;
    pytest-xdist's --dist loadfile keeps a module's tests in one process). A served run is
    read-only by agreement: a test that resumes or trains must use its own directory."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self._dirs: dict[str, Path] = {}

    def get(self, cfg: TrainConfig, stop_after: int | None = None) -> Path:
        """The run of `cfg` (stopped after `stop_after` trials if given; 0: the untrained
        start's checkpoint, as `Trainer.save` writes it before the first trial)."""
        key = json.dumps([cfg.to_dict(), stop_after], sort_keys=True)
        if key not in self._dirs:
            out = self.root / f"run{len(self._dirs)}"
            if stop_after == 0:
                out.mkdir(parents=True)
                Trainer(cfg, out).save()
            else:
                run_training(cfg, out, progress=False, stop_after=stop_after)
            self._dirs[key] = out
        return self._dirs[key]


def train_in_pieces(cfg: TrainConfig, out: Path,
                    stops: Sequence[int]) -> list[dict[str, np.ndarray]]:
    """Train `cfg` into `out` stopping after each trial count in `stops` (increasing, below
    cfg.trials) and resuming, then to the end: the checkpoint arrays at each stop."""
    held: list[dict[str, np.ndarray]] = []
    done = 0
    for stop in stops:
        assert done < stop < cfg.trials, (stops, cfg.trials)
        run_training(cfg, out, progress=False, resume=done > 0, stop_after=stop - done)
        arrays, meta = load_checkpoint(out / CHECKPOINT)
        assert meta["trial"] == stop
        held.append(arrays)
        done = stop
    run_training(cfg, out, progress=False, resume=True)
    return held


def assert_same_checkpoint(a_dir: Path, b_dir: Path, must_hold: str) -> None:
    """Two runs end with the same checkpoint arrays, `must_hold` among them."""
    a, _ = load_checkpoint(a_dir / CHECKPOINT)
    b, _ = load_checkpoint(b_dir / CHECKPOINT)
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
