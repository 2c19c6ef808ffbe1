"""Checkpoints: atomic format, no pickle, kill-and-resume equality."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from trainer_helpers import TrainedRuns

from host_trainer.method.config import TrainConfig
from host_trainer.training.checkpoint import (
    load_checkpoint,
    rng_from_state,
    rng_state,
    save_checkpoint,
)
from host_trainer.training.run import run_training
from host_trainer.training.train import CHECKPOINT
from mirosot.cli import main

ROOT = Path(__file__).resolve().parents[1]
TINY = dict(seed=5, matches=2, trials=4, trial_seconds=4.0, n_joint_teammates=1,
            eval_period=2, checkpoint_period=1, sharing_period=2, pnn_relabel_period=2,
            pnn_add_threshold=-100.0, promote_min_trials=1, promote_win_rate=0.0,
            workers=1)  # the single-process path; tests/test_trainer_parallel.py covers W > 1


def test_roundtrip_and_rng_state(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    rng.random(5)
    path = tmp_path / "c.npz"
    save_checkpoint(path, {"a": np.arange(3)}, {"rng": rng_state(rng), "x": 1})
    arrays, meta = load_checkpoint(path)
    assert list(arrays) == ["a"] and meta["x"] == 1
    assert rng_from_state(meta["rng"]).random() == rng.random()
    assert [p.name for p in tmp_path.iterdir()] == ["c.npz"]  # no temporary left


def test_bad_files_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="no checkpoint"):
        load_checkpoint(tmp_path / "none.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a readable checkpoint"):
        load_checkpoint(junk)
    obj = tmp_path / "obj.npz"
    np.savez(obj, meta_json=np.array([{"a": 1}], dtype=object))
    with pytest.raises(ValueError):
        load_checkpoint(obj)  # object arrays need pickle: refused


def _final(out: Path) -> dict[str, np.ndarray]:
    arrays, meta = load_checkpoint(out / CHECKPOINT)
    assert meta["trial"] == TINY["trials"]
    return arrays


@pytest.mark.slow
def test_resume_in_fresh_process_is_bit_identical(trained_runs: TrainedRuns,
                                                  tmp_path: Path) -> None:
    cfg = TrainConfig(**TINY)
    straight = trained_runs.get(cfg)  # the uninterrupted run, shared with the kill test
    split = tmp_path / "split"
    run_training(cfg, split, progress=False, stop_after=2)
    with pytest.raises(ValueError, match="already holds a checkpoint"):
        run_training(cfg, split, progress=False)
    code = ("import sys; from host_trainer.method.config import TrainConfig; "
            "from host_trainer.training.run import run_training; "
            f"run_training(TrainConfig(**{TINY!r}), sys.argv[1], resume=True, progress=False)")
    subprocess.run([sys.executable, "-c", code, str(split)], check=True, cwd=ROOT,
                   env=dict(os.environ, PYTHONPATH=str(ROOT)))
    a, b = _final(straight), _final(split)
    assert a.keys() == b.keys()
    for k in a:
        assert np.array_equal(a[k], b[k]), k
    assert (straight / "metrics.json").read_text() == (split / "metrics.json").read_text()


@pytest.mark.slow
def test_kill_during_run_then_resume(trained_runs: TrainedRuns, tmp_path: Path,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    """`mirosot train` as a subprocess, SIGKILLed right after its first checkpoint, then
    `mirosot train --resume` (through the CLI, in-process): the same final state as an
    uninterrupted run with the same config."""
    straight = trained_runs.get(TrainConfig(**TINY))
    killed = tmp_path / "killed"
    toml = tmp_path / "tiny.toml"
    toml.write_text("".join(f"{k} = {v!r}\n" for k, v in TINY.items()))
    proc = subprocess.Popen([sys.executable, "-m", "mirosot", "train", "--config", str(toml),
                             "--out", str(killed), "--no-progress"], cwd=ROOT,
                            env=dict(os.environ, PYTHONPATH=str(ROOT)),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not (killed / CHECKPOINT).exists() and proc.poll() is None:
        if time.monotonic() > deadline:
            proc.kill()
            pytest.fail("no checkpoint within 120 s")
        time.sleep(0.01)
    # kill at once on the first checkpoint (trial 1 of 4): the run is cut in a later
    # trial or a later write, and the test checks that it really was cut
    if proc.poll() is None:
        proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL, "the run ended before it was killed"
    assert load_checkpoint(killed / CHECKPOINT)[1]["trial"] < TINY["trials"]
    capsys.readouterr()
    assert main(["train", "--config", str(toml), "--out", str(killed), "--resume",
                 "--no-progress"]) == 0
    assert f"trained {TINY['trials']} trials into {killed}" in capsys.readouterr().out
    a, b = _final(straight), _final(killed)
    for k in a:
        assert np.array_equal(a[k], b[k]), k


def test_resume_with_other_config_refused(tmp_path: Path) -> None:
    run_training(TrainConfig(**{**TINY, "trials": 1}), tmp_path, progress=False)
    with pytest.raises(ValueError, match="another config"):
        run_training(TrainConfig(**{**TINY, "trials": 1, "gamma": 0.5}), tmp_path,
                     resume=True, progress=False)
