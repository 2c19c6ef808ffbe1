"""The greedy team's learning curve of one run: train `--every` trials at a time, export
and evaluate the checkpoint after each stretch (the same seeds as run.sh).

    .venv/bin/python studies/batch_step/curve.py quick_mean_x4 --every 12
"""

from __future__ import annotations

import argparse
import json
import subprocess
from pathlib import Path

from host_trainer.method.config import TrainConfig
from host_trainer.training.run import run_training


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("arm")
    ap.add_argument("--every", type=int, default=12)
    ap.add_argument("--matches", type=int, default=40)
    a = ap.parse_args()
    cfg = TrainConfig.from_toml(f"studies/batch_step/{a.arm}.toml")
    run = Path(f"runs/batch_step/{a.arm}")
    out = Path("out/batch_step")
    out.mkdir(parents=True, exist_ok=True)
    done = json.loads((run / "checkpoint_trial.json").read_text())["trial"] if (
        run / "checkpoint_trial.json").exists() else 0
    while done < cfg.trials:
        trainer = run_training(cfg, run, resume=True, progress=False, stop_after=a.every)
        done = trainer.trial
        (run / "checkpoint_trial.json").write_text(json.dumps({"trial": done}))
        tables = out / f"{a.arm}_t{done}.bin"
        subprocess.run([".venv/bin/mirosot", "export", str(run), "--out", str(tables)], check=True,
                       capture_output=True)
        res = subprocess.run([".venv/bin/mirosot", "eval", "--tables", str(tables), "--opponent",
                              "tier1,tier2,tier3", "--matches", str(a.matches), "--seconds", "30",
                              "--seed", "7000", "--json"],
                             check=True, capture_output=True, text=True)
        (out / f"{a.arm}_t{done}.json").write_text(res.stdout)
        print(f"{a.arm}: trial {done} evaluated", flush=True)


if __name__ == "__main__":  # the workers are spawned processes
    main()
