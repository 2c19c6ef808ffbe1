"""`mirosot train --config FILE --out runs/NAME [--resume]`."""

from __future__ import annotations

import argparse
from typing import Any


def register(commands: Any, bench: Any) -> None:
    p = commands.add_parser("train", help="train the team (multi-agent fuzzy Q-learning + PNN)")
    p.add_argument("--config", required=True, help="TOML file of TrainConfig fields")
    p.add_argument("--out", required=True, help="run directory (checkpoint, metrics)")
    p.add_argument("--resume", action="store_true", help="continue the checkpoint in --out")
    p.add_argument("--no-progress", action="store_true", help="no live progress bar")
    p.set_defaults(func=_train)


def _train(args: argparse.Namespace) -> int:
    import sys

    from host_trainer.config import TrainConfig
    from host_trainer.train import run_training

    try:
        cfg = TrainConfig.from_toml(args.config)
        trainer = run_training(cfg, args.out, resume=args.resume, progress=not args.no_progress)
    except ValueError as err:
        print(f"mirosot train: {err}", file=sys.stderr)
        return 2
    last = trainer.rows[-1] if trainer.rows else {}
    print(f"trained {trainer.trial} trials into {args.out}; last period: "
          f"win rate {last.get('win_rate', float('nan')):.2f}, "
          f"prediction accuracy {last.get('prediction_accuracy', float('nan'))}")
    return 0
