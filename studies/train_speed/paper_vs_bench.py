"""Why the paper run trained at a third of `mirosot bench train`'s rate (issue 18).

    .venv/bin/python studies/train_speed/paper_vs_bench.py --rounds 2 \
        --out studies/train_speed/record_paper_vs_bench.json

Three measurements, alternated within each round so outside load falls on all of them,
each a child process running 2 rollout workers (ParallelTrainer) with one untimed warm-up
trial and then `--trials` timed trials; a rate is match frames / wall s of one trial:

- bench: the bench's trial (BENCH_CONFIG: m = 3, 256 matches x 10 s, tier2, a worker
  synchronisation after every trial), what benchmarks/train.md records;
- paper: host_trainer/configs/paper.toml from q = 0 (250 matches x 30 s, Eq 26, PNN,
  tier1), without its evaluation games (eval_games = 0) or checkpoints;
- paper@14: the same config resumed from the paper run's trial-14 checkpoint
  (studies/paper_run/checkpoint.npz.gz: tier2, a learned q and a PNN grown to its size
  then), so what grows during a run (PNN samples, the q's spread) is in the figure.

Each child also reports its CPU seconds (coordinator and workers), so a rate per CPU
second separates the machine's load from the work.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

CHILD = r"""
import dataclasses, gzip, json, shutil, sys, tempfile, time
from pathlib import Path
from host_trainer.method.config import TrainConfig
from host_trainer.training.bench import BENCH_CONFIG, worker_cpu_seconds
from host_trainer.training.parallel import ParallelTrainer, ProcessPool
kind, trials, root = sys.argv[1], int(sys.argv[2]), Path(sys.argv[3])
if kind == "bench":
    cfg = TrainConfig(**{**BENCH_CONFIG, "n_joint_teammates": 3}, trials=100,
                      checkpoint_period=10**6, workers=2)
else:
    cfg = TrainConfig.from_toml(root / "host_trainer/configs/paper.toml")
    if kind == "paper":
        cfg = dataclasses.replace(cfg, eval_games=0, checkpoint_period=10**6, workers=2)
rates, cpu_rates = [], []
with tempfile.TemporaryDirectory() as tmp:
    if kind == "paper14":
        with gzip.open(root / "studies/paper_run/checkpoint.npz.gz") as src, \
                open(Path(tmp) / "checkpoint.npz", "wb") as dst:
            shutil.copyfileobj(src, dst)
    t = ParallelTrainer(cfg, Path(tmp), ProcessPool(cfg, 2))
    try:
        if kind == "paper14":  # the checkpoint's own config, then no games or checkpoints
            t.load()
            t.cfg = dataclasses.replace(t.cfg, eval_games=0, checkpoint_period=10**6)
        t.step_trial()
        for _ in range(trials):
            w0, c0 = worker_cpu_seconds(t), time.process_time()
            t0 = time.perf_counter()
            s = t.step_trial()
            dt = time.perf_counter() - t0
            w1, c1 = worker_cpu_seconds(t), time.process_time()
            busiest = max(b - a for a, b in zip(w0, w1))
            rates.append(s.frames / dt)
            cpu_rates.append(s.frames / (busiest + c1 - c0) * 1.0)
    finally:
        t.close()
print(json.dumps({"frames_per_s": rates, "frames_per_critical_cpu_s": cpu_rates,
                  "matches": cfg.matches, "trial_seconds": cfg.trial_seconds}))
"""


def measure(kind: str, trials: int) -> dict[str, object]:
    out = subprocess.run([sys.executable, "-c", CHILD, kind, str(trials), str(ROOT)],
                         cwd="/tmp", capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    if out.returncode != 0:
        raise RuntimeError(f"{kind} failed:\n{out.stderr}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--trials", type=int, default=2)
    ap.add_argument("--kinds", default="bench,paper,paper14")
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args()
    kinds = a.kinds.split(",")
    runs: dict[str, list[dict[str, object]]] = {k: [] for k in kinds}
    loads = [os.getloadavg()[0]]
    for r in range(a.rounds):
        for k in kinds:
            rec = measure(k, a.trials)
            runs[k].append(rec)
            print(f"round {r} {k}: {rec}", flush=True)
            loads.append(os.getloadavg()[0])
    summary = {k: {"median_frames_per_s": statistics.median(
                       x for rec in v for x in rec["frames_per_s"]),  # type: ignore[attr-defined]
                   "median_frames_per_critical_cpu_s": statistics.median(
                       x for rec in v for x in rec["frames_per_critical_cpu_s"])}  # type: ignore[attr-defined]
               for k, v in runs.items()}
    cpu = next((ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text()
                .splitlines() if ln.startswith("model name")), "unknown")
    record = {"summary": summary, "runs": runs, "load_1min": loads, "cpu": cpu,
              "cpus": os.cpu_count(), "rounds": a.rounds, "trials": a.trials}
    a.out.write_text(json.dumps(record, indent=1) + "\n")
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
