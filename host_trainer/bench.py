"""`mirosot bench train`: training throughput with 1 and 2 rollout workers, side by side.

One decision step = one agent's decision at a decision tick (TrialStats.decisions, the
same count as the metrics' `decisions`). Both runs train the same config from the same
seed; after one untimed warm-up trial each (process start, first imports), they play
alternating blocks of `sharing_period` trials - so every block includes one worker
synchronisation with its merge - and each block gives one rate (decision steps / wall
seconds). The result is the median over the blocks. Alternating the two runs spreads
any outside load on a shared machine over both.

On a machine shared with other work the wall-clock rate measures the share of the cores
this run got, not what the workers can do. So each block also records CPU seconds on the
critical path - the coordinator's CPU time plus the largest worker's (Linux
/proc/PID/stat) - and `cpu_decision_steps_per_s` = decision steps / those seconds: the
rate the run reaches when every worker has a core of its own.
"""

from __future__ import annotations

import os
import platform
import statistics
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from host_trainer.config import TrainConfig
from sim import bench as sim_bench

BENCH_CONFIG = dict(seed=0, matches=16, trial_seconds=6.0, decision_frames=6,
                    n_joint_teammates=3, sharing_period=2, pnn_relabel_period=2,
                    eval_period=2, curriculum=["tier2"])


def machine() -> dict[str, Any]:
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    return {"nproc": os.cpu_count(), "cpu_model": sim_bench.cpu_model(),
            "python": platform.python_version(), "platform": platform.platform(),
            "load_average_1min_at_start": round(load[0], 2)}


def process_cpu_seconds(pid: int) -> float | None:
    """User + system CPU seconds of a live process (Linux), None where unknown."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


def worker_cpu_seconds(trainer: Any) -> list[float] | None:
    """CPU seconds so far of each worker process of a ParallelTrainer ([] for the
    single-process Trainer; None if a worker's time is unknown)."""
    procs = getattr(getattr(trainer, "pool", None), "_procs", [])
    times = [process_cpu_seconds(p.pid) for p in procs]
    return None if any(t is None for t in times) else [float(t) for t in times if t is not None]


def run(blocks: int = 3, quick: bool = False, matches: int | None = None) -> dict[str, Any]:
    """Time 1 and 2 workers on BENCH_CONFIG (`matches` overrides its batch size); `quick`
    plays 1 block of shorter trials."""
    from host_trainer.parallel import ParallelTrainer, ProcessPool
    from host_trainer.train import Trainer

    if blocks < 1:
        raise ValueError(f"blocks must be >= 1, got {blocks}")
    settings = dict(BENCH_CONFIG)
    if matches is not None:
        if matches < 2:
            raise ValueError(f"matches must be >= 2 (one per worker), got {matches}")
        settings["matches"] = matches
    if quick:
        blocks, settings["trial_seconds"] = 1, 5.0
    period = int(settings["sharing_period"])  # type: ignore[call-overload]
    # never reach the last trial, so the end-of-run checkpoint is not timed
    base = TrainConfig(**settings, trials=1 + blocks * period + 1,  # type: ignore[arg-type]
                       checkpoint_period=10**6)
    result_machine = machine()
    with tempfile.TemporaryDirectory(prefix="mirosot-bench-train-") as tmp:
        for w in (1, 2):
            (Path(tmp) / f"w{w}").mkdir()
        runs = {1: Trainer(replace(base, workers=1), Path(tmp) / "w1"),
                2: ParallelTrainer(replace(base, workers=2), Path(tmp) / "w2",
                                   ProcessPool(replace(base, workers=2), 2))}
        rates: dict[int, list[float]] = {1: [], 2: []}
        frame_rates: dict[int, list[float]] = {1: [], 2: []}
        cpu_rates: dict[int, list[float]] = {1: [], 2: []}
        try:
            for trainer in runs.values():
                trainer.step_trial()  # warm-up, untimed
            for _ in range(blocks):
                for w, trainer in runs.items():
                    decisions = frames = 0
                    own0, workers0 = time.process_time(), worker_cpu_seconds(trainer)
                    t0 = time.perf_counter()
                    for _ in range(period):
                        stats = trainer.step_trial()
                        decisions += stats.decisions
                        frames += stats.frames
                    dt = time.perf_counter() - t0
                    own, workers1 = time.process_time() - own0, worker_cpu_seconds(trainer)
                    rates[w].append(decisions / dt)
                    frame_rates[w].append(frames / dt)
                    if workers0 is not None and workers1 is not None:
                        busiest = max((b - a for a, b in zip(workers0, workers1, strict=True)),
                                      default=0.0)
                        cpu_rates[w].append(decisions / max(own + busiest, 1e-9))
        finally:
            for trainer in runs.values():
                trainer.close()
    med = {w: statistics.median(r) for w, r in rates.items()}
    return {
        "decision_steps_per_s": {str(w): round(v, 1) for w, v in med.items()},
        "match_frames_per_s": {str(w): round(statistics.median(r), 1)
                               for w, r in frame_rates.items()},
        "speedup_2_vs_1": round(med[2] / med[1], 3),
        "cpu_decision_steps_per_s": {str(w): round(statistics.median(r), 1) if r else None
                                     for w, r in cpu_rates.items()},
        "cpu_speedup_2_vs_1": (round(statistics.median(cpu_rates[2])
                                     / statistics.median(cpu_rates[1]), 3)
                               if cpu_rates[1] and cpu_rates[2] else None),
        "block_rates": {str(w): [round(v, 1) for v in r] for w, r in rates.items()},
        "blocks": blocks, "trials_per_block": period,
        "config": {k: v for k, v in base.to_dict().items()
                   if k in (*settings, "trials")},
        "machine": result_machine,
        "command": "mirosot bench train" + (" --quick" if quick else "")
                   + (f" --blocks {blocks}" if blocks != 3 and not quick else "")
                   + (f" --matches {matches}" if matches is not None else ""),
        "definition": "decision steps = agent decisions (TrialStats.decisions); rate per "
                      "block of sharing_period trials incl. one worker synchronisation; "
                      "median over blocks; warm-up trial untimed; cpu_* rates divide by "
                      "the coordinator's CPU seconds plus the busiest worker's",
    }


def markdown(result: dict[str, Any]) -> str:
    """benchmarks/train.md from a result of `run`."""
    m, c = result["machine"], result["config"]
    rates, frames = result["decision_steps_per_s"], result["match_frames_per_s"]
    lines = [
        "# Training throughput: 1 vs 2 rollout workers",
        "",
        f"Command: `{result['command']}` (JSON: `--json`; this page: `--record benchmarks`).",
        "",
        "| workers | decision steps / s (median, wall clock) | match frames / s | block rates "
        "| decision steps / critical-path CPU s |",
        "|---|---|---|---|---|",
    ]
    cpu = result.get("cpu_decision_steps_per_s", {})
    for w in ("1", "2"):
        blocks = ", ".join(f"{v:.0f}" for v in result["block_rates"][w])
        on_cpu = cpu.get(w)
        lines.append(f"| {w} | {rates[w]:.0f} | {frames[w]:.0f} | {blocks} | "
                     f"{'n/a' if on_cpu is None else f'{on_cpu:.0f}'} |")
    cpu_speedup = result.get("cpu_speedup_2_vs_1")
    lines += [
        "",
        f"Speed-up of 2 workers over 1, wall clock: **{result['speedup_2_vs_1']:.2f}x**; "
        "by critical-path CPU time (each worker on a core of its own): "
        f"**{'n/a' if cpu_speedup is None else f'{cpu_speedup:.2f}x'}**.",
        "",
        f"Machine: {m['nproc']} CPUs ({m['cpu_model']}), Python {m['python']}, "
        f"{m['platform']}; 1-minute load average at the start {m['load_average_1min_at_start']}"
        " (the machine is shared, so other work competes for the same cores).",
        "",
        f"Run: {result['blocks']} blocks of {result['trials_per_block']} trials per worker "
        f"count after one warm-up trial; matches {c['matches']}, trial_seconds "
        f"{c['trial_seconds']}, n_joint_teammates {c['n_joint_teammates']}, decision_frames "
        f"{c['decision_frames']}, opponent {c['curriculum'][0]}.",
        "",
        f"Definition: {result['definition']}.",
        "",
    ]
    return "\n".join(lines)
