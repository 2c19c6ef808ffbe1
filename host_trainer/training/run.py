"""`run_training`: a run from its config to its directory, on the trainer it needs.

`make_trainer` picks the single-process `train.Trainer` when the run resolves to one
local worker, else `parallel.ParallelTrainer` over worker processes or, with a Ray
address, over Ray actors (`ray_backend.RayPool`); `run_training` resumes it from the run
directory's checkpoint when asked and steps it trial by trial, with a progress bar. The
three trainers share one checkpoint format (train.py's module docstring lists what a run
directory holds). This module sits above train.py, parallel.py and ray_backend.py so
that none of them imports another's importer.
"""

from __future__ import annotations

import json
from pathlib import Path

from host_trainer.method.config import TrainConfig
from host_trainer.training.parallel import ParallelTrainer, ProcessPool, resolve_workers
from host_trainer.training.train import CHECKPOINT, Trainer, _atomic_text


def make_trainer(config: TrainConfig, out: Path, ray_address: str | None = None) -> Trainer:
    """The single-process Trainer when the run resolves to one local worker, else a
    ParallelTrainer over worker processes or, with `ray_address`, Ray actors."""
    if ray_address is not None:
        from host_trainer.training.ray_backend import RayPool  # the optional extra

        return ParallelTrainer(config, out, RayPool(config, ray_address))
    workers = resolve_workers(config.workers, config.matches)
    if workers == 1:
        return Trainer(config, out)
    return ParallelTrainer(config, out, ProcessPool(config, workers))


def run_training(config: TrainConfig, out_dir: str | Path, resume: bool = False,
                 progress: bool = True, stop_after: int | None = None,
                 ray_address: str | None = None) -> Trainer:
    """Train into out_dir (what it writes: train.py's module docstring). `resume` continues from the
    checkpoint there; without it an existing checkpoint is refused. `stop_after` ends
    the call after that many trials (the run can be resumed). `config.workers` rollout
    workers on this machine, or Ray actors on the cluster at `ray_address`
    (host_trainer/training/parallel.py, ray_backend.py)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    has_ckpt = (out / CHECKPOINT).exists()
    if has_ckpt and not resume:
        raise ValueError(f"{out} already holds a checkpoint; pass resume=True (--resume) to "
                         "continue it, or choose another output directory")
    trainer = make_trainer(config, out, ray_address)
    try:
        if resume and has_ckpt:
            trainer.load()
        _train_loop(trainer, config, out, progress, stop_after)
    finally:
        trainer.close()
    return trainer


def _train_loop(trainer: Trainer, config: TrainConfig, out: Path, progress: bool,
                stop_after: int | None) -> None:
    _atomic_text(out / "config.json", json.dumps(config.to_dict(), indent=1))
    todo = config.trials - trainer.trial
    if stop_after is not None:
        todo = min(todo, stop_after)
    if not progress:
        for _ in range(todo):
            trainer.step_trial()
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn("[bold]train"), BarColumn(), MofNCompleteColumn(),
                  TextColumn("{task.fields[info]}"), TimeElapsedColumn()) as bar:
        task = bar.add_task("train", total=config.trials, completed=trainer.trial, info="")
        for _ in range(todo):
            stats = trainer.step_trial()
            acc = (stats.pnn_correct / stats.pnn_predicted) if stats.pnn_predicted else 0.0
            bar.update(task, completed=trainer.trial,
                       info=f"tier {trainer.last_tier}  win {stats.wins}/{stats.matches}  "
                            f"goals {stats.goals_for}:{stats.goals_against}  pred {acc:.0%}")
