"""Training throughput of this build against an earlier one, side by side in one run.

    git worktree add ../old 1ec0874 --detach
    (cd ../old && ../main/.venv/bin/python setup.py -q build_ext --inplace)
    .venv/bin/python studies/train_speed/side_by_side.py --old ../old \
        --out studies/train_speed/record_1ec0874.json
    .venv/bin/python studies/train_speed/side_by_side.py --attach \
        studies/train_speed/record_1ec0874.json --bench benchmarks   # into train.json/.md

Each measurement is a child process with the build's tree first on PYTHONPATH (checked:
the child reports where host_trainer came from): a run of 2 rollout workers
(ParallelTrainer) on the bench's trial (10 s, decision_frames 6, tier2, a worker
synchronisation after every trial), one untimed warm-up trial, then `--trials` timed
trials; the rate of a measurement is the median over its trials of match frames / wall s.
The builds alternate within every round, so outside load on the shared machine falls on
both. The earlier build runs at the batch sizes it was used with (16, the bench's) and
at 64; this one at 256 (its bench batch). The ratio per m compares the best batch of each.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

CHILD = r"""
import json, statistics, sys, tempfile, time
from pathlib import Path
import host_trainer
try:  # this tree (host_trainer/method, training: issue 20) or an earlier, flat one
    from host_trainer.method.config import TrainConfig
    from host_trainer.training.parallel import ParallelTrainer, ProcessPool
except ImportError:
    from host_trainer.config import TrainConfig
    from host_trainer.parallel import ParallelTrainer, ProcessPool
m, matches, trials = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
cfg = TrainConfig(seed=0, matches=matches, trial_seconds=10.0, decision_frames=6,
                  n_joint_teammates=m, sharing_period=1, pnn_relabel_period=1, eval_period=1,
                  curriculum=["tier2"], trials=trials + 2, checkpoint_period=10**6, workers=2)
rates, steps = [], []
with tempfile.TemporaryDirectory() as tmp:
    t = ParallelTrainer(cfg, Path(tmp), ProcessPool(cfg, 2))
    try:
        t.step_trial()
        for _ in range(trials):
            t0 = time.perf_counter()
            s = t.step_trial()
            dt = time.perf_counter() - t0
            rates.append(s.frames / dt)
            steps.append(s.decisions / dt)
    finally:
        t.close()
print(json.dumps({"tree": host_trainer.__file__, "frames_per_s": rates,
                  "decision_steps_per_s": steps}))
"""


def measure(tree: Path, m: int, matches: int, trials: int) -> dict[str, object]:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    out = subprocess.run([sys.executable, "-c", CHILD, str(m), str(matches), str(trials)],
                         env=env, cwd="/tmp", capture_output=True, text=True, check=True)
    rec = json.loads(out.stdout.strip().splitlines()[-1])
    if not str(rec["tree"]).startswith(str(tree)):
        raise RuntimeError(f"child imported {rec['tree']}, not the tree {tree}")
    return rec


def attach(record_path: Path, bench_dir: Path, baseline: str = "1ec0874") -> None:
    """Add the record as `side_by_side` to bench_dir/train.json and rewrite train.md."""
    from host_trainer.training.bench import markdown

    rec = json.loads(record_path.read_text())
    med = rec["median_match_frames_per_s"]
    rows = ["| build, m, batch | match frames / s (median, wall clock, 2 workers) |",
            "|---|---|"] + [f"| {k} | {v:.0f} |" for k, v in sorted(med.items())]
    ratio = rec["ratio_new_over_old_best"]
    text = "\n".join(rows) + (
        f"\n\nRatio of the best batch of each build: **m = 1: {ratio['1']:.2f}x, m = 3: "
        f"{ratio['3']:.2f}x** ({rec['rounds']} rounds x {rec['trials_per_measurement']} "
        f"timed trials per measurement, the builds alternating; {rec['cpu']}, "
        f"{rec['nproc']} CPUs, load average {rec['load_average_at_end']:.1f} at the end, "
        "of which about 2 is the measurement's own two workers; "
        f"{record_path.as_posix()}, made by studies/train_speed/side_by_side.py). "
        "Against the earlier build at the batch its bench used (B = 16): "
        + ", ".join(f"m = {m}: {med[f'new m={m} B=256'] / med[f'old m={m} B=16']:.2f}x"
                    for m in (1, 3)) + ".")
    train_json = bench_dir / "train.json"
    result = json.loads(train_json.read_text())
    result["side_by_side"] = {"baseline": baseline, "text": text, "record": rec}
    train_json.write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
    (bench_dir / "train.md").write_text(markdown(result))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--attach", type=Path, help="a record to add to --bench DIR/train.json")
    ap.add_argument("--bench", type=Path, default=Path("benchmarks"))
    ap.add_argument("--old", type=Path, help="the earlier build's tree")
    ap.add_argument("--new", type=Path, default=Path(__file__).resolve().parents[2])
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--trials", type=int, default=2)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    if args.attach is not None:
        attach(args.attach, args.bench)
        return 0
    if args.old is None or args.out is None:
        ap.error("--old and --out are needed for a measurement")
    plan = [("old", 1, 16), ("old", 1, 64), ("new", 1, 256),
            ("old", 3, 16), ("old", 3, 64), ("new", 3, 256)]
    rates: dict[str, list[float]] = {}
    steps: dict[str, list[float]] = {}
    for r in range(args.rounds):
        for build, m, b in plan:
            tree = args.old.resolve() if build == "old" else args.new.resolve()
            t0 = time.perf_counter()
            rec = measure(tree, m, b, args.trials)
            key = f"{build} m={m} B={b}"
            rates.setdefault(key, []).extend(rec["frames_per_s"])  # type: ignore[arg-type]
            steps.setdefault(key, []).extend(rec["decision_steps_per_s"])  # type: ignore[arg-type]
            print(f"round {r}: {key}: {statistics.median(rec['frames_per_s']):.0f} "  # type: ignore[arg-type]
                  f"frames/s ({time.perf_counter() - t0:.0f} s)", flush=True)
    med = {k: statistics.median(v) for k, v in rates.items()}
    ratio = {}
    for m in (1, 3):
        old = max(v for k, v in med.items() if k.startswith(f"old m={m} "))
        new = max(v for k, v in med.items() if k.startswith(f"new m={m} "))
        ratio[str(m)] = round(new / old, 2)
    cpu = next((ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text()
                .splitlines() if ln.startswith("model name")), "unknown")
    record = {"median_match_frames_per_s": {k: round(v, 1) for k, v in med.items()},
              "median_decision_steps_per_s": {k: round(statistics.median(v), 1)
                                              for k, v in steps.items()},
              "all_trial_rates": rates, "ratio_new_over_old_best": ratio,
              "rounds": args.rounds, "trials_per_measurement": args.trials,
              "cpu": cpu, "nproc": os.cpu_count(), "load_average_at_end": os.getloadavg()[0],
              "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}
    args.out.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
    print(json.dumps({"ratio_new_over_old_best": ratio, "median": record[
        "median_match_frames_per_s"]}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
